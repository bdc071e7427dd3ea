#pragma once
// Helpers shared by the tests: where ../shared and our fixtures are, a skip for absent shared data, and a
// runner for the naograsp command that captures its exit code, stdout and stderr.

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <string>
#include <vector>

namespace naograsp::test {

/// ../shared next to the checkout (may be absent).
std::string sharedDir();
/// The repository root.
std::string sourceDir();
/// True if ../shared/<rel> exists.
bool haveShared(const std::string& rel);
/// A fresh empty temporary folder for one test (removed at process exit is not guaranteed).
std::string makeTempDir(const std::string& tag);

/// Ray/box intersection (slab method): entry distance along `d` from `o` into the axis-aligned box
/// [lo, hi], or infinity when the ray misses it.
double rayBox(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi);

/// Result of running the naograsp command.
struct RunResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};
/// Runs `naograsp <args>` (args is a shell-quoted string) and captures everything.
RunResult runApp(const std::string& args);
/// Starts `naograsp args...` in a child process (stdin /dev/null, stdout/stderr into the files); its pid.
int spawnApp(const std::vector<std::string>& args, const std::string& out_file, const std::string& err_file);
/// Waits for a child: its exit status, or 128 + signal.
int waitExit(int pid);
/// True once process `pid` catches signal `sig` (Linux: the SigCgt mask in /proc/<pid>/status), i.e. the
/// command has reached the part of the run that handles it.
bool catchesSignal(int pid, int sig);

}  // namespace naograsp::test

/// Skips the current test with a clear message when ../shared/<rel> is absent.
#define NAOGRASP_REQUIRE_SHARED(rel)                                                                 \
  do {                                                                                               \
    if (!::naograsp::test::haveShared(rel))                                                          \
      GTEST_SKIP() << "../shared/" << (rel) << " is absent: this test needs the shared reference data"; \
  } while (0)
