// Output sets (issue #14, class 1): a run's outputs appear as one complete set or not at all. A rerun leaves
// no stale file of the earlier set, a full disk (RLIMIT_FSIZE, set by the shell's ulimit, with SIGXFSZ
// ignored so the write fails with EFBIG instead of killing) leaves the previous set intact, a second writer
// is refused while one holds the folder, and a folder naograsp did not write is never replaced.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <filesystem>
#include <map>
#include <optional>
#include <regex>
#include <atomic>
#include <thread>
#include <vector>
#include <string>

#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/error.hpp"
#include "naograsp/core/output_set.hpp"
#include "test_support.hpp"

namespace naograsp {
namespace {
namespace fs = std::filesystem;

std::string q(const std::string& s) { return "'" + s + "'"; }

// Every file below `dir` (relative path -> contents).
std::map<std::string, std::string> snapshot(const std::string& dir) {
  std::map<std::string, std::string> m;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) m[fs::relative(e.path(), dir).string()] = readFile(e.path().string());
  return m;
}

// Nothing but `keep` (names) in `dir`: no staging folder, lock file or temporary file left beside the outputs.
void expectOnly(const std::string& dir, const std::vector<std::string>& keep) {
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    EXPECT_TRUE(std::find(keep.begin(), keep.end(), n) != keep.end()) << e.path() << " left behind";
  }
}

// Runs `naograsp args` through the shell with `prefix` (ulimit, trap) before it.
test::RunResult runWith(const std::string& prefix, const std::string& args) {
  const std::string dir = test::makeTempDir("run_with");
  writeFileAtomic(dir + "/run.sh", prefix + "\nexec '" + std::string(NAOGRASP_APP) + "' " + args + " >'" + dir +
                                       "/o' 2>'" + dir + "/e'\n");
  const int st = std::system(("bash " + q(dir + "/run.sh")).c_str());
  test::RunResult r;
  r.exit_code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  r.out = readFile(dir + "/o");
  r.err = readFile(dir + "/e");
  fs::remove_all(dir);
  return r;
}

class OutputSets : public ::testing::Test {
 protected:
  void SetUp() override { tmp_ = test::makeTempDir("output_sets"); }
  void TearDown() override { fs::remove_all(tmp_); }
  std::string plan(const std::string& out, const std::string& extra) const {
    return "plan --scenario " + q(test::sourceDir() + "/tests/data/scenarios/plane2d_two_quads.yaml") + " --out " +
           q(out) + " " + extra;
  }
  std::string tmp_;
};

TEST_F(OutputSets, ARerunLeavesNoStaleFileOfTheEarlierSet) {
  const std::string out = tmp_ + "/p";
  ASSERT_EQ(test::runApp(plan(out, "--iterations 7000")).exit_code, 0);
  ASSERT_TRUE(fs::exists(out + "/path.csv"));
  // Two iterations find no path: the new set has no path.csv, and the old one must not linger beside it.
  const test::RunResult r = test::runApp(plan(out, "--iterations 2"));
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_TRUE(fs::exists(out + "/result.json"));
  EXPECT_FALSE(fs::exists(out + "/path.csv")) << "stale path.csv of the earlier run beside a no-path result";
  EXPECT_NE(readFile(out + "/result.json").find("\"solved\": false"), std::string::npos);
  expectOnly(tmp_, {"p"});
}

TEST_F(OutputSets, AFullDiskLeavesThePreviousSetIntact) {
  const std::string out = tmp_ + "/p";
  ASSERT_EQ(test::runApp(plan(out, "--iterations 7000")).exit_code, 0);
  const auto before = snapshot(out);
  // 8 KB per file: the JSON files fit, plan.png does not.
  const test::RunResult r = runWith("trap '' XFSZ; ulimit -f 8;", plan(out, "--iterations 7000 --seed 9"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_TRUE(std::regex_search(r.err, std::regex(R"(/p/plan\.png: cannot write \(File too large\))"))) << r.err;
  EXPECT_EQ(snapshot(out), before) << "the previous set changed";
  expectOnly(tmp_, {"p"});

  // The same for a map's .bt and .json pair.
  const std::string calib = test::sourceDir() + "/calib/calib.yaml", cap = test::sourceDir() + "/clouds/clear.pcd";
  ASSERT_EQ(test::runApp("map " + q(cap) + " --calib " + q(calib) + " --out " + q(tmp_ + "/m.bt")).exit_code, 0);
  const std::string bt = readFile(tmp_ + "/m.bt"), js = readFile(tmp_ + "/m.json");
  const test::RunResult m = runWith("trap '' XFSZ; ulimit -f 4;", "map " + q(cap) + " --calib " + q(calib) +
                                                                     " --resolution 0.005 --out " + q(tmp_ + "/m.bt"));
  EXPECT_EQ(m.exit_code, 2) << m.err;
  EXPECT_EQ(readFile(tmp_ + "/m.bt"), bt);
  EXPECT_EQ(readFile(tmp_ + "/m.json"), js);
  expectOnly(tmp_, {"p", "m.bt", "m.json"});
}

TEST_F(OutputSets, ASecondWriterIsRefusedWhileOneHoldsTheFolder) {
  const std::string out = tmp_ + "/p";
  // Hold the lock as a running writer would.
  std::optional<OutputFolder> holder;
  holder.emplace(out, "test");
  const test::RunResult r = test::runApp(plan(out, "--iterations 7000"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(std::regex_search(r.err, std::regex(R"(/p: another naograsp run is writing this folder)"))) << r.err;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_TRUE(fs::exists(tmp_ + "/.p.naograsp-lock"));  // the refused run left the holder's lock in place
  holder.reset();  // released (not committed): the next run goes ahead
  EXPECT_FALSE(fs::exists(tmp_ + "/.p.naograsp-lock"));
  EXPECT_EQ(test::runApp(plan(out, "--iterations 7000")).exit_code, 0);
  EXPECT_TRUE(fs::exists(out + "/path.csv"));
  expectOnly(tmp_, {"p"});
}

// The lock file is removed when the lock is released; writers racing for the same folder still never
// hold it at the same time (one that locked a file unlinked meanwhile takes the lock again).
TEST_F(OutputSets, RacingWritersNeverHoldTheFolderTogether) {
  const std::string out = tmp_ + "/race";
  std::atomic<int> inside{0}, most{0}, held{0}, refused{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&] {
      for (int k = 0; k < 300; ++k) {
        try {
          OutputFolder f(out, "test");
          const int n = ++inside;
          int m = most.load();
          while (n > m && !most.compare_exchange_weak(m, n)) {
          }
          ++held;
          std::this_thread::yield();
          --inside;
        } catch (const IoError&) {
          ++refused;
        }
      }
    });
  for (auto& th : threads) th.join();
  EXPECT_EQ(most.load(), 1) << "two writers held the folder at once";
  EXPECT_GT(held.load(), 0);
  EXPECT_EQ(held.load() + refused.load(), 1200);
  expectOnly(tmp_, {});
}

TEST_F(OutputSets, AFolderNaograspDidNotWriteIsNeverReplaced) {
  const std::string out = tmp_ + "/mine";
  fs::create_directory(out);
  writeFileAtomic(out + "/thesis.tex", "years of work");
  const test::RunResult r = test::runApp(plan(out, "--iterations 7000"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(std::regex_search(r.err, std::regex(R"(mine: exists and holds files not written by naograsp)"))) << r.err;
  EXPECT_EQ(readFile(out + "/thesis.tex"), "years of work");
  EXPECT_EQ(snapshot(out).size(), 1u);
}

TEST_F(OutputSets, AKilledRunLeavesThePreviousSetAndTheNextRunCleansUp) {
  const std::string out = tmp_ + "/p";
  ASSERT_EQ(test::runApp(plan(out, "--iterations 7000")).exit_code, 0);
  const auto before = snapshot(out);
  // A writer killed after writing part of its set: its staging folder is all that is left of it.
  {
    OutputFolder killed(out, "test");
    writeFileAtomic(killed.path("result.json"), "{\"partial\": true}\n");
    // Simulate the kill: keep the staging folder by copying it away and back after the destructor.
    fs::copy(killed.staging(), tmp_ + "/saved", fs::copy_options::recursive);
  }
  fs::rename(tmp_ + "/saved", tmp_ + "/.p.naograsp-new");
  EXPECT_EQ(snapshot(out), before) << "the previous set must be what a reader sees";
  EXPECT_EQ(test::runApp(plan(out, "--iterations 7000 --seed 3")).exit_code, 0);
  EXPECT_EQ(readFile(out + "/result.json").find("partial"), std::string::npos);
  expectOnly(tmp_, {"p"});
}

}  // namespace
}  // namespace naograsp
