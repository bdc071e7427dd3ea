// Crash safety and clean stops of long runs.
//  - SIGKILL: a folder run of `naograsp cloud` over copies of clouds/*.pcd is run once to completion, then
//    again into the same folder and killed with SIGKILL at seeded random moments. After every kill each
//    output present must be complete (PCD loads, JSON parses, PNG decodes with OpenCV, YAML loads), every
//    earlier output must still be there, intact or replaced by a complete new version (the run is
//    deterministic, so equal up to timings), and the only other files allowed are atomic_file's temporaries,
//    recognisable by name: ".<stem>.tmp<pid><ext>".
//  - SIGINT/SIGTERM: folder runs, map, workspace, grasp and plan stop with exit status 130, one line saying
//    what was not done, no partial or temporary files, and every finished capture complete.
// NAOGRASP_SANITIZED=1 (set by scripts/run-tests.sh for the sanitizer pass) selects a smaller workload.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <regex>
#include <thread>
#include <tuple>

#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/output_set.hpp"
#include "naograsp/core/rng.hpp"
#include "naograsp/perception/pcd_io.hpp"
#include "naograsp/perception/pipeline.hpp"
#include "test_support.hpp"

namespace naograsp {
namespace {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

#ifdef NAOGRASP_APP
bool sanitized() {
  const char* s = std::getenv("NAOGRASP_SANITIZED");
  return s && std::string(s) == "1";
}

using test::spawnApp;
using test::waitExit;

bool isTemporaryName(const std::string& name) {
  static const std::regex tmp(R"(^\..+\.tmp[0-9]+(\.[A-Za-z0-9]+)?$)");
  return std::regex_match(name, tmp);
}

/// Throws or fails unless the file at `p` is a complete file of its kind.
void expectComplete(const fs::path& p) {
  const std::string ext = p.extension().string();
  SCOPED_TRACE(p.string());
  if (p.filename() == OutputFolder::kMarker) {
    EXPECT_EQ(readFile(p.string()).rfind("written by naograsp ", 0), 0u);
  } else if (ext == ".pcd") {
    EXPECT_NO_THROW(perception::loadPcd(p.string()));
  } else if (ext == ".json") {
    EXPECT_FALSE(nlohmann::json::parse(readFile(p.string()), nullptr, false).is_discarded()) << "JSON does not parse";
  } else if (ext == ".png") {
    EXPECT_FALSE(cv::imread(p.string(), cv::IMREAD_UNCHANGED).empty()) << "PNG does not decode";
  } else if (ext == ".yaml") {
    EXPECT_NO_THROW(perception::loadPerceptionConfig(p.string()));
  } else if (ext == ".bt") {
    EXPECT_GT(fs::file_size(p), 0u);
  } else {
    ADD_FAILURE() << "unexpected output file";
  }
}

/// Every regular file under `dir`, by path relative to it.
std::map<std::string, std::string> snapshot(const fs::path& dir) {
  std::map<std::string, std::string> m;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) m[fs::relative(e.path(), dir).string()] = readFile(e.path().string());
  return m;
}

/// Reports differ only in timings between two complete runs on the same input.
nlohmann::json withoutTimings(const std::string& text) {
  nlohmann::json j = nlohmann::json::parse(text);
  if (j.is_object()) j.erase("timing_ms");
  return j;
}

/// A fresh folder of `count` captures: copies of the project's own clouds/*.pcd, taken in turn.
std::string makeCaptureFolder(const std::string& tag, int count) {
  const std::string dir = test::makeTempDir(tag);
  std::vector<fs::path> src;
  for (const auto& e : fs::directory_iterator(fs::path(test::sourceDir()) / "clouds"))
    if (e.path().extension() == ".pcd") src.push_back(e.path());
  std::sort(src.begin(), src.end());
  for (int i = 0; i < count; ++i) {
    const fs::path& s = src[std::size_t(i) % src.size()];
    char name[64];
    std::snprintf(name, sizeof name, "%02d_%s.pcd", i, s.stem().c_str());
    fs::copy_file(s, fs::path(dir) / name);
  }
  return dir;
}

std::size_t countPcd(const std::string& dir) {
  std::size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.path().extension() == ".pcd";
  return n;
}

TEST(CrashSafety, SigkillAtRandomMomentsLeavesOnlyCompleteOutputsAndKeepsEarlierOnes) {
  // About 0.3 s per capture in Release on a quiet machine; ASan+UBSan is several times slower.
  const int captures = sanitized() ? 2 : 8;
  const int kills = sanitized() ? 3 : 6;
  const std::string in = makeCaptureFolder("crash_in", captures);
  const std::string work = test::makeTempDir("crash_out");
  const std::string out = work + "/out";
  const std::vector<std::string> args = {"cloud", in, "--out", out};

  // Reference: one complete run.
  const auto t0 = Clock::now();
  ASSERT_EQ(waitExit(spawnApp(args, work + "/ref.out", work + "/ref.err")), 0) << readFile(work + "/ref.err");
  const double full_s = std::chrono::duration<double>(Clock::now() - t0).count();
  const auto reference = snapshot(out);
  ASSERT_GT(reference.size(), countPcd(in) * 4) << "expected several outputs per capture";
  for (const auto& [rel, bytes] : reference) expectComplete(fs::path(out) / rel);

  Rng rng(8);
  std::size_t temporaries = 0;
  for (int k = 0; k < kills; ++k) {
    const double delay_s = rng.uniform(0.05, 0.95) * full_s;
    SCOPED_TRACE("kill " + std::to_string(k) + " after " + std::to_string(delay_s) + " s");
    const pid_t pid = spawnApp(args, work + "/run.out", work + "/run.err");
    std::this_thread::sleep_for(std::chrono::duration<double>(delay_s));
    ::kill(pid, SIGKILL);
    const int rc = waitExit(pid);
    EXPECT_TRUE(rc == 128 + SIGKILL || rc == 0) << "exit " << rc;
    for (const auto& e : fs::recursive_directory_iterator(out)) {
      if (!e.is_regular_file()) continue;
      const std::string rel = fs::relative(e.path(), out).string();
      if (isTemporaryName(e.path().filename().string())) {
        ++temporaries;
        continue;
      }
      ASSERT_TRUE(reference.count(rel)) << rel << ": a file the complete run does not write";
      expectComplete(e.path());
      const std::string now = readFile(e.path().string());
      if (e.path().extension() == ".json")
        EXPECT_EQ(withoutTimings(now), withoutTimings(reference.at(rel))) << rel;
      else
        EXPECT_TRUE(now == reference.at(rel)) << rel << " differs from the complete run's version";
    }
    for (const auto& [rel, bytes] : reference)
      EXPECT_TRUE(fs::exists(fs::path(out) / rel)) << rel << " (written by the earlier run) is gone";
  }
  // And a run to completion afterwards still gives the reference.
  ASSERT_EQ(waitExit(spawnApp(args, work + "/last.out", work + "/last.err")), 0) << readFile(work + "/last.err");
  std::size_t same = 0;
  for (const auto& [rel, bytes] : snapshot(out)) {
    if (isTemporaryName(fs::path(rel).filename().string())) continue;
    ASSERT_TRUE(reference.count(rel)) << rel;
    same += fs::path(rel).extension() == ".json" ? withoutTimings(bytes) == withoutTimings(reference.at(rel))
                                                 : bytes == reference.at(rel);
  }
  EXPECT_EQ(same, reference.size());
  std::printf("[crash safety] full run %.2f s, %d kills, %zu temporary files left (pattern .<stem>.tmp<pid><ext>)\n",
              full_s, kills, temporaries);
  fs::remove_all(in);
  fs::remove_all(work);
}

/// Waits until `pred` holds (polling), at most `limit_s`.
template <class P>
bool waitFor(P pred, double limit_s) {
  const auto end = Clock::now() + std::chrono::duration<double>(limit_s);
  while (Clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return pred();
}

bool catches(pid_t pid, int sig) { return test::catchesSignal(int(pid), sig); }

void checkNoTemporaries(const std::string& dir) {
  for (const auto& e : fs::recursive_directory_iterator(dir))
    EXPECT_FALSE(isTemporaryName(e.path().filename().string())) << e.path() << ": left by a clean stop";
}

// (signal, --jobs): captures one after another, and several at once (each running one is finished).
class StopCleanly : public ::testing::TestWithParam<std::tuple<int, int>> {};

TEST_P(StopCleanly, FolderRunFinishesTheCurrentCaptureAndNamesWhatWasNotDone) {
  const int sig = std::get<0>(GetParam());
  const int njobs = std::get<1>(GetParam());
  const std::string jobs = std::to_string(njobs);
  // Captures of one size started together finish together: the signal comes after the first wave, so there
  // must be more than two waves left for "some not done" to be certain (CI failed with 4 captures, 3 jobs).
  const std::string in = makeCaptureFolder("stop_in", std::max(sanitized() ? 4 : 10, 4 * njobs));
  const std::size_t total = countPcd(in);
  const std::string work = test::makeTempDir("stop_out");
  const std::string out = work + "/out";
  const pid_t pid = spawnApp({"cloud", in, "--out", out, "--jobs", jobs}, work + "/o", work + "/e");
  // Signal as soon as the first capture is complete (its report.json is written last).
  const bool started = waitFor(
      [&] {
        // The captures' folders appear in the staging folder of the output set first.
        std::error_code ec;
        for (const std::string& d : {out, work + "/.out.naograsp-new"})
          for (const auto& e : fs::directory_iterator(d, ec))
            if (fs::exists(e.path() / "report.json")) return true;
        return false;
      },
      120);
  ASSERT_TRUE(started) << readFile(work + "/e");
  ::kill(pid, sig);
  const int rc = waitExit(pid);
  ASSERT_EQ(rc, 130) << readFile(work + "/e");
  const std::string err = readFile(work + "/e");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(err, m, std::regex(R"(naograsp cloud: interrupted: (\d+) of (\d+) files not processed \(first: [^)]+\.pcd\))")))
      << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  const std::size_t not_done = std::stoul(m[1]);
  EXPECT_EQ(std::stoul(m[2]), total);
  EXPECT_GE(not_done, 1u);
  EXPECT_LT(not_done, total);
  EXPECT_NE(readFile(work + "/o").find("(interrupted)"), std::string::npos);
  // Every capture folder present is finished (report.json written last), and they are the ones done.
  std::size_t dirs = 0;
  for (const auto& e : fs::directory_iterator(out)) {
    if (!e.is_directory()) continue;
    ++dirs;
    EXPECT_TRUE(fs::exists(e.path() / "report.json")) << e.path() << " is a partial capture folder";
    for (const auto& f : fs::directory_iterator(e.path())) expectComplete(f.path());
  }
  EXPECT_EQ(dirs, total - not_done);
  // ... and they are the first captures in file order (the ones not done are named from the first left out).
  std::vector<std::string> inputs, present;
  for (const auto& e : fs::directory_iterator(in)) inputs.push_back(e.path().stem().string());
  for (const auto& e : fs::directory_iterator(out))
    if (e.is_directory()) present.push_back(e.path().filename().string());
  std::sort(inputs.begin(), inputs.end());
  std::sort(present.begin(), present.end());
  ASSERT_LT(present.size(), inputs.size());
  const std::string first_left_out = (fs::path(in) / (inputs[present.size()] + ".pcd")).string();
  inputs.resize(present.size());
  EXPECT_EQ(present, inputs);
  EXPECT_NE(err.find("(first: " + first_left_out + ")"), std::string::npos) << err;
  EXPECT_TRUE(fs::exists(out + "/perception_config.yaml"));
  checkNoTemporaries(out);
  fs::remove_all(in);
  fs::remove_all(work);
}

// SIGHUP (a closed terminal) stops a run like SIGTERM.
INSTANTIATE_TEST_SUITE_P(Signals, StopCleanly,
                         ::testing::Values(std::make_tuple(SIGINT, 1), std::make_tuple(SIGINT, 2), std::make_tuple(SIGINT, 3),
                                           std::make_tuple(SIGTERM, 2), std::make_tuple(SIGHUP, 2)),
                         [](const auto& info) {
                           const int sig = std::get<0>(info.param);
                           return std::string(sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "SIGHUP") +
                                  "_jobs" + std::to_string(std::get<1>(info.param));
                         });

// Runs `naograsp args...` with stdout/stderr in work/o and work/e, waits until its handler for `sig` is
// installed, lets it run `settle_ms` more, sends `sig` and waits for the exit. rc is -1 (and the process
// killed) if the handler never appeared.
struct Stopped {
  int rc;
  std::string err;
};
Stopped stopWhileRunning(const std::vector<std::string>& args, const std::string& work, int sig, int settle_ms) {
  const pid_t pid = spawnApp(args, work + "/o", work + "/e");
  if (!waitFor([&] { return catches(pid, sig); }, 120)) {
    ::kill(pid, SIGKILL);
    waitExit(pid);
    return {-1, "the signal handler was never installed"};
  }
  if (settle_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(settle_ms));
  ::kill(pid, sig);
  const int rc = waitExit(pid);
  return {rc, readFile(work + "/e")};
}

TEST(StopCleanlyOther, MapInterruptedWritesNothingAndSaysHowFarItGot) {
  const std::string in = makeCaptureFolder("stop_map_in", sanitized() ? 3 : 8);
  const std::string work = test::makeTempDir("stop_map");
  std::vector<std::string> args = {"map"};
  for (const auto& e : fs::directory_iterator(in)) args.push_back(e.path().string());
  args.insert(args.end(), {"--calib", test::sourceDir() + "/calib/calib.yaml", "--out", work + "/map.bt"});
  // The handlers are installed just before the captures are loaded; loading 8 takes well over a second.
  const auto [rc, err] = stopWhileRunning(args, work, SIGINT, 0);
  ASSERT_NE(rc, -1) << err;
  if (rc == 0) GTEST_SKIP() << "the map was complete before the signal arrived (machine too fast for this workload)";
  EXPECT_EQ(rc, 130) << err;
  EXPECT_TRUE(std::regex_search(err, std::regex(R"(^naograsp map: interrupted while \w+ \(\d+ of \d+ captures done\); nothing written\n$)")))
      << err;
  EXPECT_FALSE(fs::exists(work + "/map.bt"));
  EXPECT_FALSE(fs::exists(work + "/map.json"));
  checkNoTemporaries(work);
  fs::remove_all(in);
  fs::remove_all(work);
}

TEST(StopCleanlyOther, WorkspaceInterruptedWhileSamplingWritesNothing) {
  const std::string work = test::makeTempDir("stop_ws");
  // A 2.5-degree joint grid of the 4-DOF arm (1.3e7 samples) takes about a second even in Release; the
  // handler is installed just before the sampling starts.
  const auto [rc, err] = stopWhileRunning({"workspace", "--step-deg", "2.5", "--out", work + "/ws.pcd"}, work, SIGTERM, 0);
  ASSERT_NE(rc, -1) << err;
  EXPECT_EQ(rc, 130) << err;
  EXPECT_EQ(err, "naograsp workspace: interrupted while sampling; nothing written\n");
  EXPECT_FALSE(fs::exists(work + "/ws.pcd"));
  checkNoTemporaries(work);
  fs::remove_all(work);
}
TEST(StopCleanlyOther, GraspWithALargeBudgetIsCancelledAndWritesNothing) {
  const std::string work = test::makeTempDir("stop_grasp");
  // The shipped config, improving the path without end (no first-path stop, huge budget).
  std::string cfg = readFile(test::sourceDir() + "/grasp/grasp.yaml");
  const std::pair<std::string, std::string> edits[] = {
      {"stop_at_first: true", "stop_at_first: false"},
      {"iterations: 3000", "iterations: 100000000"},
      {"time_s: 2.0", "time_s: 10000.0"},
      {"collision_config: collision.yaml", "collision_config: " + test::sourceDir() + "/grasp/collision.yaml"}};
  for (const auto& [from, to] : edits) {
    const std::size_t p = cfg.find(from);
    ASSERT_NE(p, std::string::npos) << "grasp/grasp.yaml no longer has '" << from << "'";
    cfg.replace(p, from.size(), to);
  }
  writeFileAtomic(work + "/grasp.yaml", cfg);
  const auto [rc, err] = stopWhileRunning({"grasp", test::sourceDir() + "/clouds/grasp_obstacle.pcd", "--calib",
                                           test::sourceDir() + "/calib/calib.yaml", "--config", work + "/grasp.yaml",
                                           "--out", work + "/out"},
                                          work, SIGINT, 500);
  ASSERT_NE(rc, -1) << err;
  EXPECT_EQ(rc, 130) << err;
  EXPECT_TRUE(std::regex_search(err, std::regex(R"(^naograsp grasp: .*grasp_obstacle\.pcd: cancelled.*\(nothing written\)\n$)")))
      << err;
  EXPECT_FALSE(fs::exists(work + "/out"));
  fs::remove_all(work);
}

TEST(StopCleanlyOther, PlanWithALargeBudgetKeepsTheBestPathSoFar) {
  const std::string work = test::makeTempDir("stop_plan");
  const auto [rc, err] =
      stopWhileRunning({"plan", "--scenario", test::sourceDir() + "/tests/data/scenarios/box3d_four_spheres.yaml",
                        "--iterations", "100000000", "--out", work + "/out"},
                       work, SIGINT, 500);
  ASSERT_NE(rc, -1) << err;
  EXPECT_EQ(rc, 130) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_NE(err.find("interrupted"), std::string::npos) << err;
  // Whatever it wrote is complete.
  if (fs::exists(work + "/out"))
    for (const auto& e : fs::directory_iterator(work + "/out"))
      if (e.path().extension() != ".csv") expectComplete(e.path());
  checkNoTemporaries(work);
  fs::remove_all(work);
}
#endif

}  // namespace
}  // namespace naograsp
