#include "test_support.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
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
