#include "test_support.hpp"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "naograsp/core/atomic_file.hpp"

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

int spawnApp(const std::vector<std::string>& args, const std::string& out_file, const std::string& err_file) {
#ifdef NAOGRASP_APP
  std::vector<std::string> all = {NAOGRASP_APP};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int in = ::open("/dev/null", O_RDONLY);
    const int out = ::open(out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (in < 0 || out < 0 || err < 0) ::_exit(126);
    ::dup2(in, 0), ::dup2(out, 1), ::dup2(err, 2);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return int(pid);
#else
  (void)args, (void)out_file, (void)err_file;
  throw std::runtime_error("the naograsp app was not built");
#endif
}

bool catchesSignal(int pid, int sig) {
  std::string status;
  try {
    status = naograsp::readFile("/proc/" + std::to_string(pid) + "/status");
  } catch (const std::exception&) {
    return false;
  }
  const std::size_t p = status.find("SigCgt:");
  if (p == std::string::npos) return false;
  const unsigned long long mask = std::strtoull(status.c_str() + p + 7, nullptr, 16);
  return (mask >> (sig - 1)) & 1ull;
}

int waitExit(int pid) {
  int st = 0;
  while (::waitpid(pid_t(pid), &st, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

}  // namespace naograsp::test
