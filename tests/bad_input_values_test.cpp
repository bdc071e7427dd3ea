// Bad values (the bad-input corpus, issue #14, classes 2 and 6):
// magnitudes validated before Ceres sees them (no glog internals), a calibration file's bad translation
// named, byte order marks, hues echoed with their range, long and NUL-carrying cells escaped and cut, the
// work a map config implies refused before it starts, and a map insertion stopped by a signal at once.
// Each case asserts the exit status, one printable line naming the file/option/key and the problem, and
// that nothing was written.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "naograsp/core/atomic_file.hpp"
#include "test_support.hpp"

namespace naograsp {
namespace {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

int lines(const std::string& s) { return int(std::count(s.begin(), s.end(), '\n')); }

bool printable(const std::string& s) {
  for (unsigned char c : s)
    if ((c < 0x20 && c != '\n') || c == 0x7F) return false;
  return true;
}

// Runs the command and checks: exit `code`, one printable line on stderr matching `pattern`.
test::RunResult expectRefused(const std::string& args, int code, const std::string& pattern) {
  SCOPED_TRACE(args.substr(0, 300));
  const test::RunResult r = test::runApp(args);
  EXPECT_EQ(r.exit_code, code) << "stderr: " << r.err.substr(0, 2000) << "\nstdout: " << r.out.substr(0, 2000);
  EXPECT_EQ(lines(r.err), 1) << r.err.substr(0, 2000);
  EXPECT_TRUE(printable(r.err)) << r.err.substr(0, 2000);
  EXPECT_TRUE(std::regex_search(r.err, std::regex(pattern, std::regex::icase)))
      << "/" << pattern << "/ vs " << r.err.substr(0, 2000);
  return r;
}

std::string q(const std::string& s) { return "'" + s + "'"; }

/// Sets an environment variable for the commands run by this test (they inherit it), restored after.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const std::string& value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old, had_ = true;
    ::setenv(name, value.c_str(), 1);
  }
  ~ScopedEnv() {
    if (had_) ::setenv(name_, old_.c_str(), 1);
    else ::unsetenv(name_);
  }

 private:
  const char* name_;
  std::string old_;
  bool had_ = false;
};

class BadValues : public ::testing::Test {
 protected:
  void SetUp() override { tmp_ = test::makeTempDir("bad_input_round2b"); }
  void TearDown() override { fs::remove_all(tmp_); }
  std::string pairs() const { return readFile(test::sourceDir() + "/calib/pairs_canonical.csv"); }
  std::string tmp_;
  const std::string calib_ = test::sourceDir() + "/calib/calib.yaml";
  const std::string capture_ = test::sourceDir() + "/clouds/clear.pcd";
};

// Class 6: a coordinate far beyond any Kinect range is refused naming file:line:column before LTLS or Ceres
// run (Ceres and glog printed a pointer and -nan for 1e300), and so is a marker offset beyond the hand.
TEST_F(BadValues, HugeCoordinatesAndMarkerOffsetsAreRefusedBeforeTheSolvers) {
  std::string text = pairs();
  const std::size_t header = text.find("kx,ky,kz,rx,ry,rz\n");
  ASSERT_NE(header, std::string::npos);
  const std::size_t row = header + std::string("kx,ky,kz,rx,ry,rz\n").size();
  // The first data row's ry becomes 1e300 (column 5).
  const std::size_t eol = text.find('\n', row);
  std::string cells = text.substr(row, eol - row);
  std::vector<std::string> v;
  for (std::size_t b = 0, c; b <= cells.size(); b = c + 1) {
    c = cells.find(',', b);
    if (c == std::string::npos) c = cells.size();
    v.push_back(cells.substr(b, c - b));
  }
  ASSERT_GE(v.size(), 6u);
  v[4] = "1e300";
  std::string joined;
  for (std::size_t i = 0; i < v.size(); ++i) joined += (i ? "," : "") + v[i];
  text.replace(row, eol - row, joined);
  const int line = int(std::count(text.begin(), text.begin() + long(row), '\n')) + 1;
  writeFileAtomic(tmp_ + "/huge.csv", text);
  expectRefused("calibrate --pairs " + q(tmp_ + "/huge.csv") + " --out " + q(tmp_ + "/c.yaml"), 2,
                R"(huge\.csv:)" + std::to_string(line) + R"(:5 \(ry\): 1e\+300 m is beyond \+-1000 m)");
  EXPECT_FALSE(fs::exists(tmp_ + "/c.yaml"));

  expectRefused("calibrate --captures " + q(tmp_) + " --joints " + q(tmp_ + "/joints.csv") +
                    " --marker-offset 1e300,0,0 --out " + q(tmp_ + "/c.yaml"),
                2, R"(option --marker-offset: value 1 = 1e\+300 m is beyond \+-0\.5 m)");
  expectRefused("calibrate --captures " + q(tmp_) + " --joints " + q(tmp_ + "/joints.csv") +
                    " --marker-offset 0,0,-0.7 --out " + q(tmp_ + "/c.yaml"),
                2, R"(option --marker-offset: value 3 = -0\.7 m is beyond \+-0\.5 m)");
  EXPECT_FALSE(fs::exists(tmp_ + "/c.yaml"));
}

// Class 6: a calibration whose translation is 1e300 fails naming the file and the key, for every consumer.
TEST_F(BadValues, ACalibrationWithAHugeTranslationNamesTheFileAndKey) {
  std::string text = readFile(calib_);
  const std::regex tr(R"(\n  translation_m: \[[^\]]*\])");
  ASSERT_TRUE(std::regex_search(text, tr)) << "calib/calib.yaml is expected to hold T_torso_camera.translation_m";
  text = std::regex_replace(text, tr, "\n  translation_m: [1e300, 0, 0]", std::regex_constants::format_first_only);
  writeFileAtomic(tmp_ + "/far.yaml", text);
  const std::string key = R"(far\.yaml: T_torso_camera\.translation_m = 1e\+300 \(each component must be within \+-1000 m\))";
  expectRefused("map " + q(capture_) + " --calib " + q(tmp_ + "/far.yaml") + " --out " + q(tmp_ + "/m.bt"), 2, key);
  expectRefused("cloud " + q(capture_) + " --calib " + q(tmp_ + "/far.yaml") + " --out " + q(tmp_ + "/o"), 2, key);
  expectRefused("grasp " + q(test::sourceDir() + "/clouds/grasp_clear.pcd") + " --calib " + q(tmp_ + "/far.yaml") +
                    " --config " + q(test::sourceDir() + "/grasp/grasp.yaml") + " --out " + q(tmp_ + "/g"),
                2, key);
  EXPECT_FALSE(fs::exists(tmp_ + "/m.bt"));
  EXPECT_FALSE(fs::exists(tmp_ + "/o"));
  EXPECT_FALSE(fs::exists(tmp_ + "/g"));
}

// Class 6: a UTF-8 byte order mark (spreadsheets and Windows editors write one) is not part of the first
// header name or key: the file reads as without it.
TEST_F(BadValues, ByteOrderMarksAreSkipped) {
  const std::string bom = "\xEF\xBB\xBF";
  writeFileAtomic(tmp_ + "/bom.csv", bom + pairs());
  const test::RunResult c = test::runApp("calibrate --pairs " + q(tmp_ + "/bom.csv") + " --out " + q(tmp_ + "/c.yaml"));
  EXPECT_EQ(c.exit_code, 0) << c.err;
  EXPECT_TRUE(fs::is_regular_file(tmp_ + "/c.yaml"));

  writeFileAtomic(tmp_ + "/bom.yaml", bom + readFile(test::sourceDir() + "/tests/data/scenarios/plane2d_two_quads.yaml"));
  const test::RunResult p = test::runApp("plan --scenario " + q(tmp_ + "/bom.yaml") + " --out " + q(tmp_ + "/p"));
  EXPECT_EQ(p.exit_code, 0) << p.err;
  EXPECT_TRUE(fs::is_regular_file(tmp_ + "/p/result.json"));
}

// Class 6: a hue (or saturation, value) out of range is reported as the value given with its range, never
// as a wrapped-around number (4294967295 was reported as "hue = -1") or as another field's value.
TEST_F(BadValues, OutOfRangeHsvValuesEchoTheValueAndTheRange) {
  const std::string out = " --out " + q(tmp_ + "/o");
  expectRefused("cloud " + q(capture_) + " --target-hsv 4294967295:10,100:255,40:255" + out, 2,
                R"(option --target-hsv: hue H1 = 4294967295 in '4294967295:10,100:255,40:255' \(must be 0\.\.179\))");
  expectRefused("cloud " + q(capture_) + " --target-hsv 10:180,100:255,40:255" + out, 2,
                R"(option --target-hsv: hue H2 = 180 in '10:180,100:255,40:255' \(must be 0\.\.179\))");
  expectRefused("cloud " + q(capture_) + " --target-hsv 10:20,100:99999999999999999999,40:255" + out, 2,
                R"(option --target-hsv: saturation S2 = 99999999999999999999 in .* \(must be 0\.\.255\))");
  expectRefused("cloud " + q(capture_) + " --target-hsv 10:20,100:255,-1:255" + out, 2,
                R"(option --target-hsv: value V1 = -1 in .* \(must be 0\.\.255\))");
  expectRefused("cloud " + q(capture_) + " --target-hsv 10:20,200:100,40:255" + out, 2,
                R"(option --target-hsv: range saturation S1 = 200 \(need S1 <= S2 = 100\))");
  EXPECT_FALSE(fs::exists(tmp_ + "/o"));
}

// Class 6: a message that echoes a cell stays short and printable: a 10 MB cell is cut, a NUL byte is
// escaped instead of ending the message.
TEST_F(BadValues, LongAndNulCellsAreEscapedAndCut) {
  const std::string head = "kx,ky,kz,rx,ry,rz\n";
  writeFileAtomic(tmp_ + "/long.csv", head + "1," + std::string(10 << 20, 'a') + ",3,4,5,6\n");
  const test::RunResult r = expectRefused("calibrate --pairs " + q(tmp_ + "/long.csv") + " --out " + q(tmp_ + "/c.yaml"), 2,
                                          R"(long\.csv:2:2 \(ky\): 'a+\.\.\. \(\d+ more bytes\)' is not a number)");
  EXPECT_LT(r.err.size(), 1000u);
  writeFileAtomic(tmp_ + "/nul.csv", head + "1,2" + std::string(1, '\0') + "junk,3,4,5,6\n");
  expectRefused("calibrate --pairs " + q(tmp_ + "/nul.csv") + " --out " + q(tmp_ + "/c.yaml"), 2,
                R"(nul\.csv:2:2 \(ky\): '2\\x00junk' is not a number)");
  writeFileAtomic(tmp_ + "/hdr.csv", "kx,ky,k\x1b[31mz,rx,ry,rz\n1,2,3,4,5,6\n");
  expectRefused("calibrate --pairs " + q(tmp_ + "/hdr.csv") + " --out " + q(tmp_ + "/c.yaml"), 2,
                R"(hdr\.csv:1:3: header column 'k\\x1B\[31mz')");
  EXPECT_FALSE(fs::exists(tmp_ + "/c.yaml"));
}

// Class 2: a pairs CSV far beyond any calibration (10^6 rows ran minutes without progress) is refused at
// once above a stated budget, NAOGRASP_MAX_PAIRS (default 200000), naming the file; below it, it runs.
TEST_F(BadValues, PairsBeyondTheBudgetAreRefusedAtOnce) {
  writeFileAtomic(tmp_ + "/p.csv", pairs());
  {
    ScopedEnv small("NAOGRASP_MAX_PAIRS", "10");
    expectRefused("calibrate --pairs " + q(tmp_ + "/p.csv") + " --out " + q(tmp_ + "/c.yaml"), 2,
                  R"(^naograsp calibrate: \S*p\.csv: \d+ point pairs, above the budget of 10 \(NAOGRASP_MAX_PAIRS allows more\)\n$)");
  }
  EXPECT_FALSE(fs::exists(tmp_ + "/c.yaml"));
  std::string big = "kx,ky,kz,rx,ry,rz\n";
  for (int i = 0; i < 250000; ++i) big += "0,0,0,0,0,0\n";
  writeFileAtomic(tmp_ + "/big.csv", big);
  const Clock::time_point t0 = Clock::now();
  expectRefused("calibrate --pairs " + q(tmp_ + "/big.csv") + " --out " + q(tmp_ + "/c.yaml"), 2,
                R"(big\.csv: 250001 lines, above the budget of 200000 point pairs)");
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 30.0);
  EXPECT_FALSE(fs::exists(tmp_ + "/c.yaml"));
  const test::RunResult ok = test::runApp("calibrate --pairs " + q(tmp_ + "/p.csv") + " --out " + q(tmp_ + "/c.yaml"));
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
}

// Class 2: the work a map config implies (rays x cells per ray) and the memory of the cells it may touch
// are estimated before the first ray and refused above a stated budget, naming the keys.
TEST_F(BadValues, MapWorkBeyondTheBudgetIsRefusedBeforeItStarts) {
  const std::string args = "map " + q(capture_) + " --calib " + q(calib_) + " --out " + q(tmp_ + "/m.bt");
  {
    ScopedEnv small("NAOGRASP_MAX_RAY_STEPS", "1000");
    expectRefused(args, 2,
                  R"(^naograsp map: resolution_m = 0\.01 with max_range_m = 3 for 1 capture\(s\) needs about \S+ voxel steps, )"
                  R"(above the budget of 1000 \(.*NAOGRASP_MAX_RAY_STEPS allows more\)\n$)");
  }
  // The finest resolution with an unlimited range: its free cells would not fit the memory budget.
  writeFileAtomic(tmp_ + "/fine.yaml", "resolution_m: 0.002\nmax_range_m: 0\n");
  {
    ScopedEnv small("NAOGRASP_MAX_MEMORY_BYTES", std::to_string(200ull << 20));
    const Clock::time_point t0 = Clock::now();
    expectRefused("map " + q(capture_) + " --calib " + q(calib_) + " --config " + q(tmp_ + "/fine.yaml") + " --out " +
                      q(tmp_ + "/m.bt"),
                  2, R"(resolution_m = 0\.002 with max_range_m = 0 .* MB for its cells, above the memory budget of 210 MB)");
    EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 30.0) << "refused only after the work";
  }
  EXPECT_FALSE(fs::exists(tmp_ + "/m.bt"));
  EXPECT_FALSE(fs::exists(tmp_ + "/m.json"));
}

#ifdef NAOGRASP_APP
using test::spawnApp;
using test::waitExit;

// Class 2: a map insertion that runs for seconds (a fine resolution, OctoMap's hash-set insertion beyond
// the dense scratch grid) stops within about a second of SIGINT or SIGTERM, exit 130, nothing written.
// (It used to be honoured only after the whole insertion: 63 s.)
class MapStop : public ::testing::TestWithParam<int> {};

bool catches(pid_t pid, int sig) { return test::catchesSignal(int(pid), sig); }

TEST_P(MapStop, ASignalDuringInsertionStopsItAtOnce) {
  const int sig = GetParam();
  const std::string work = test::makeTempDir("round2b_map_stop");
  writeFileAtomic(work + "/fine.yaml", "resolution_m: 0.002\nmax_range_m: 3\n");
  ScopedEnv mem("NAOGRASP_MAX_MEMORY_BYTES", std::to_string(64ull << 30));
  ScopedEnv steps("NAOGRASP_MAX_RAY_STEPS", "1e12");
  // One capture at 2 mm by OctoMap's own insertion (every ray cast, hash sets): about 10 s of insertion
  // after a fraction of a second of loading. Before the insertion polled, SIGINT waited for all of it.
  const std::vector<std::string> args = {"map", test::sourceDir() + "/clouds/clear.pcd", "--calib",
                                         test::sourceDir() + "/calib/calib.yaml", "--config", work + "/fine.yaml",
                                         "--method", "stock", "--out", work + "/m.bt"};
  const pid_t pid = spawnApp(args, work + "/o", work + "/e");
  const Clock::time_point deadline = Clock::now() + std::chrono::seconds(120);
  while (!catches(pid, sig) && Clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  int st = 0;
  if (::waitpid(pid, &st, WNOHANG) == pid) {
    const std::string err = readFile(work + "/e");
    fs::remove_all(work);
    ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << err;
    GTEST_SKIP() << "the map was complete before the signal (machine too fast for this workload)";
  }
  const Clock::time_point t0 = Clock::now();
  ::kill(pid, sig);
  const int rc = waitExit(pid);
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  const std::string err = readFile(work + "/e");
  EXPECT_EQ(rc, 130) << err;
  EXPECT_LT(s, 1.5) << "the stop took " << s << " s";
  EXPECT_TRUE(std::regex_search(err, std::regex(R"(^naograsp map: interrupted while inserting \(0 of 1 captures done\); nothing written\n$)")))
      << err;
  EXPECT_FALSE(fs::exists(work + "/m.bt"));
  EXPECT_FALSE(fs::exists(work + "/m.json"));
  fs::remove_all(work);
}

INSTANTIATE_TEST_SUITE_P(Signals, MapStop, ::testing::Values(SIGINT, SIGTERM),
                         [](const auto& info) { return info.param == SIGINT ? "SIGINT" : "SIGTERM"; });
#endif

// Class 6: a folder that cannot be read is reported as such, not as missing (root reads everything: skipped).
TEST_F(BadValues, AnUnreadableCaptureFolderSaysPermissionDenied) {
  if (::geteuid() == 0) GTEST_SKIP() << "running as root: permissions are not enforced";
  fs::create_directory(tmp_ + "/locked");
  fs::create_directory(tmp_ + "/locked/caps");
  ::chmod((tmp_ + "/locked").c_str(), 0);
  writeFileAtomic(tmp_ + "/joints.csv", "capture,shoulder_pitch_deg,shoulder_roll_deg,elbow_yaw_deg,elbow_roll_deg\n");
  expectRefused("calibrate --captures " + q(tmp_ + "/locked/caps") + " --joints " + q(tmp_ + "/joints.csv") + " --out " +
                    q(tmp_ + "/c.yaml"),
                2, R"(locked/caps: .*Permission denied)");
  ::chmod((tmp_ + "/locked").c_str(), 0700);
}

}  // namespace
}  // namespace naograsp
