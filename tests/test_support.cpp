#include "test_support.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace naograsp::test {
namespace fs = std::filesystem;

std::string sharedDir() { return NAOGRASP_SHARED_DIR; }
std::string sourceDir() { return NAOGRASP_SOURCE_DIR; }
bool haveShared(const std::string& rel) { return fs::exists(fs::path(sharedDir()) / rel); }

std::string makeTempDir(const std::string& tag) {
  std::string tmpl = (fs::temp_directory_path() / ("naograsp_" + tag + "_XXXXXX")).string();
  if (!::mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
  return tmpl;
}

double rayBox(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  double t0 = 0, t1 = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-12) {
      if (o[a] < lo[a] || o[a] > hi[a]) return std::numeric_limits<double>::infinity();
      continue;
    }
    double ta = (lo[a] - o[a]) / d[a], tb = (hi[a] - o[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return std::numeric_limits<double>::infinity();
  }
  return t0;
}

namespace {
std::string slurp(const std::string& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
}  // namespace

RunResult runApp(const std::string& args) {
#ifdef NAOGRASP_APP
  const std::string dir = makeTempDir("run");
  const std::string out = dir + "/out", err = dir + "/err";
  const std::string cmd = std::string("'") + NAOGRASP_APP + "' " + args + " >'" + out + "' 2>'" + err + "' </dev/null";
  const int st = std::system(cmd.c_str());
  RunResult r;
  r.exit_code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  r.out = slurp(out);
  r.err = slurp(err);
  fs::remove_all(dir);
  return r;
#else
  (void)args;
  throw std::runtime_error("the naograsp app was not built");
#endif
}

}  // namespace naograsp::test
