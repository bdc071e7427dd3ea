// Bad input by file kind, name, strictness and budget (the bad-input corpus, issue #14). Each case
// runs the naograsp command on an input made here (FIFOs, symlink loops and odd names cannot be stored in
// git) and asserts the exit status, one printable line naming the file/option/key and the problem, and
// that the previous outputs are intact and nothing else was written.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

#include "naograsp/core/atomic_file.hpp"
#include "naograsp/perception/pcd_io.hpp"
#include "test_support.hpp"

namespace naograsp {
namespace {
namespace fs = std::filesystem;

int lines(const std::string& s) { return int(std::count(s.begin(), s.end(), '\n')); }

bool printable(const std::string& s) {
  for (unsigned char c : s)
    if ((c < 0x20 && c != '\n') || c == 0x7F) return false;
  return true;
}

// Runs the command and checks: exit `code`, one printable line on stderr matching `pattern`.
void expectRefused(const std::string& args, int code, const std::string& pattern) {
  SCOPED_TRACE(args);
  const test::RunResult r = test::runApp(args);
  EXPECT_EQ(r.exit_code, code) << "stderr: " << r.err << "\nstdout: " << r.out;
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_TRUE(printable(r.err)) << r.err;
  EXPECT_TRUE(std::regex_search(r.err, std::regex(pattern, std::regex::icase))) << "/" << pattern << "/ vs " << r.err;
}

std::string q(const std::string& s) { return "'" + s + "'"; }

class BadFileKinds : public ::testing::Test {
 protected:
  void SetUp() override { tmp_ = test::makeTempDir("bad_input_round2"); }
  void TearDown() override { fs::remove_all(tmp_); }
  std::string tmp_;
  const std::string scene_ = test::sourceDir() + "/clouds/clear.yaml";
  const std::string calib_ = test::sourceDir() + "/calib/calib.yaml";
};

// Class 3: inputs that are not regular files are refused at once, naming the file and its kind.
TEST_F(BadFileKinds, FifoDeviceDirectoryAndSymlinkLoopInputsAreRefused) {
  const std::string fifo = tmp_ + "/pairs.csv";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  expectRefused("calibrate --pairs " + q(fifo) + " --out " + q(tmp_ + "/c.yaml"), 2, R"(pairs\.csv: is a FIFO)");
  expectRefused("calibrate --pairs /dev/zero --out " + q(tmp_ + "/c.yaml"), 2, R"(/dev/zero: is a character device)");
  fs::create_directory(tmp_ + "/dir.yaml");
  expectRefused("plan --scenario " + q(tmp_ + "/dir.yaml") + " --out " + q(tmp_ + "/p"), 2, R"(dir\.yaml: is a directory)");
  fs::create_symlink("loop.pcd", tmp_ + "/loop.pcd");
  expectRefused("cloud " + q(tmp_ + "/loop.pcd") + " --out " + q(tmp_ + "/o"), 2, R"(loop\.pcd: .*symbolic link loop)");
  EXPECT_FALSE(fs::exists(tmp_ + "/c.yaml"));
  EXPECT_FALSE(fs::exists(tmp_ + "/o"));
}

// Class 3: an output path that is a symlink or a device is not replaced.
TEST_F(BadFileKinds, OutputOntoASymlinkOrADeviceIsRefusedAndLeavesItIntact) {
  writeFileAtomic(tmp_ + "/precious.pcd", "keep me");
  fs::create_symlink("precious.pcd", tmp_ + "/link.pcd");
  expectRefused("simulate " + q(scene_) + " --out " + q(tmp_ + "/link.pcd"), 2, R"(link\.pcd: exists and is a symbolic link)");
  EXPECT_TRUE(fs::is_symlink(tmp_ + "/link.pcd"));
  EXPECT_EQ(readFile(tmp_ + "/precious.pcd"), "keep me");
  expectRefused("simulate " + q(scene_) + " --out /dev/null", 2, R"(/dev/null: exists and is a character device)");
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
}

// Class 3: a legal long name gets a legal temporary name; odd names stay inside the output folder; a
// Latin-1 (not UTF-8) name reaches the JSON report escaped.
TEST_F(BadFileKinds, LongOddAndNonUtf8NamesWork) {
  const std::string long_name = tmp_ + "/" + std::string(246, 'a') + ".pcd";  // 250 bytes
  const test::RunResult r = test::runApp("simulate " + q(scene_) + " --out " + q(long_name));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::is_regular_file(long_name));

  const std::string in = tmp_ + "/in";
  fs::create_directory(in);
  fs::copy_file(test::sourceDir() + "/clouds/clear.pcd", in + "/...pcd");
  fs::copy_file(test::sourceDir() + "/clouds/clear.pcd", in + "/caf\xE9.pcd");  // Latin-1 e-acute
  const test::RunResult c = test::runApp("cloud " + q(in) + " --out " + q(tmp_ + "/out"));
  EXPECT_EQ(c.exit_code, 0) << c.err;
  for (const auto& e : fs::directory_iterator(tmp_))
    EXPECT_TRUE(e.path().filename() == "in" || e.path().filename() == "out" || e.path() == long_name)
        << e.path() << " was written outside the output folder";
  bool escaped = false;
  for (const auto& e : fs::recursive_directory_iterator(tmp_ + "/out"))
    if (e.path().filename() == "report.json" && readFile(e.path().string()).find("caf\\\\xE9.pcd") != std::string::npos)
      escaped = true;
  EXPECT_TRUE(escaped) << "no report carries the Latin-1 name, escaped as caf\\xE9.pcd";
}

// Class 3: a scenario's name is not a path.
TEST_F(BadFileKinds, AScenarioNameCannotMakeBenchWriteOutsideItsFolder) {
  std::string text = readFile(test::sourceDir() + "/tests/data/scenarios/plane2d_two_quads.yaml");
  text = std::regex_replace(text, std::regex("^name: .*$", std::regex::multiline), "name: /../../escaped");
  const std::string work = tmp_ + "/w";
  fs::create_directory(work);
  writeFileAtomic(work + "/s.yaml", text);
  const std::string cmd = "cd " + q(work) + " && '" + std::string(NAOGRASP_APP) +
                          "' bench planners --scenario s.yaml --runs 1 --time-s 0.05 --no-ompl >/dev/null 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0);
  EXPECT_FALSE(fs::exists(tmp_ + "/escaped"));
  EXPECT_FALSE(fs::exists(fs::path(tmp_).parent_path() / "escaped"));
  // Without --out nothing is written at all (the name makes no folder); with it, only that folder.
  int inside = 0;
  for (const auto& e : fs::directory_iterator(work)) inside += e.is_directory() ? 1 : 0;
  EXPECT_EQ(inside, 0) << "bench planners without --out wrote a folder";
  const std::string with_out = "cd " + q(work) + " && '" + std::string(NAOGRASP_APP) +
                               "' bench planners --scenario s.yaml --runs 1 --time-s 0.05 --no-ompl --out b >/dev/null 2>&1";
  EXPECT_EQ(std::system(with_out.c_str()), 0);
  EXPECT_TRUE(fs::exists(work + "/b/bench.json"));
  EXPECT_FALSE(fs::exists(tmp_ + "/escaped"));
  inside = 0;
  for (const auto& e : fs::directory_iterator(work)) inside += e.is_directory() ? 1 : 0;
  EXPECT_EQ(inside, 1);
}

// Class 5: strictness of YAML and PCD.
TEST_F(BadFileKinds, DuplicateKeysHexNumbersAndShortAsciiRowsAreRefused) {
  const std::string grasp = readFile(test::sourceDir() + "/grasp/grasp.yaml");
  ASSERT_NE(grasp.find("\narm:"), std::string::npos) << "grasp.yaml is expected to set arm";
  writeFileAtomic(tmp_ + "/dup.yaml", grasp + "\narm: left\n");
  expectRefused("grasp " + q(test::sourceDir() + "/clouds/grasp_clear.pcd") + " --calib " + q(calib_) + " --config " +
                    q(tmp_ + "/dup.yaml") + " --out " + q(tmp_ + "/g"),
                2, R"(dup\.yaml: line \d+: key arm appears twice \(first on line \d+\))");
  EXPECT_FALSE(fs::exists(tmp_ + "/g"));

  for (const char* number : {"0x10", "0x1p-3", "0o17"}) {
    std::string s = readFile(test::sourceDir() + "/tests/data/scenarios/plane2d_two_quads.yaml");
    s = std::regex_replace(s, std::regex("^iterations: .*$", std::regex::multiline), std::string("iterations: ") + number);
    writeFileAtomic(tmp_ + "/hex.yaml", s);
    expectRefused("plan --scenario " + q(tmp_ + "/hex.yaml") + " --out " + q(tmp_ + "/p"), 2,
                  std::string(R"(hex\.yaml: .*iterations = ')") + number + R"(' \(must be an integer( in decimal notation)?\))");
    // A real-valued key: yaml-cpp reads all three as numbers.
    std::string t = readFile(test::sourceDir() + "/tests/data/scenarios/plane2d_two_quads.yaml");
    t = std::regex_replace(t, std::regex("^step: .*$", std::regex::multiline), std::string("step: ") + number);
    writeFileAtomic(tmp_ + "/hexstep.yaml", t);
    expectRefused("plan --scenario " + q(tmp_ + "/hexstep.yaml") + " --out " + q(tmp_ + "/p"), 2,
                  std::string(R"(hexstep\.yaml: .*step = ')") + number + R"(' \(must be a number( in decimal notation)?\))");
  }

  writeFileAtomic(tmp_ + "/short.pcd",
                  "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\n"
                  "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA ascii\n1.000 2.000 3.000\n4.000 5.000\n6.000 7.000 8.000\n");
  expectRefused("cloud " + q(tmp_ + "/short.pcd") + " --out " + q(tmp_ + "/o"), 2,
                R"(short\.pcd: ascii point 2 has 2 values on its line \(3 expected\))");
  writeFileAtomic(tmp_ + "/long.pcd",
                  "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\n"
                  "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n1.000 2.000 3.000 9\n4.000 5.000 6.000\n");
  expectRefused("cloud " + q(tmp_ + "/long.pcd") + " --out " + q(tmp_ + "/o"), 2,
                R"(long\.pcd: ascii point 1 has more than 3 values)");
}

// Class 6: a configuration that can never give a path is a configuration error (exit 2 naming the key),
// not "no path" (exit 3) after the whole planning budget.
TEST_F(BadFileKinds, AJointJumpLimitNoHandEdgeCanMeetIsAConfigurationError) {
  std::string grasp = readFile(test::sourceDir() + "/grasp/grasp.yaml");
  const std::string res_line = "  resolution_m: 0.004\n";
  const auto at = grasp.find(res_line);
  ASSERT_NE(at, std::string::npos) << "grasp.yaml is expected to set planner.resolution_m: 0.004";
  grasp.insert(at + res_line.size(), "  max_joint_jump_rad: 0.001\n");
  grasp = std::regex_replace(grasp, std::regex("collision_config: collision.yaml"),
                             "collision_config: " + test::sourceDir() + "/grasp/collision.yaml");
  writeFileAtomic(tmp_ + "/jump.yaml", grasp);
  expectRefused("grasp " + q(test::sourceDir() + "/clouds/grasp_obstacle.pcd") + " --calib " + q(calib_) +
                    " --config " + q(tmp_ + "/jump.yaml") + " --out " + q(tmp_ + "/g"),
                2, R"(jump\.yaml: planner\.max_joint_jump_rad = 0\.001 \(must be >= 0\.00[0-9]+ rad with planner\.resolution_m = 0\.004 m)");
  EXPECT_FALSE(fs::exists(tmp_ + "/g"));
}

// Class 5: options.
TEST_F(BadFileKinds, SameOutputTwiceAndHugeAnglesAreRefused) {
  expectRefused("simulate " + q(scene_) + " --out " + q(tmp_ + "/x") + " --truth " + q(tmp_ + "/x"), 2,
                R"(option --truth: .*same file as --out)");
  EXPECT_FALSE(fs::exists(tmp_ + "/x"));
  expectRefused("fk --no-limits --deg 1e308 0 0 0", 2, R"(option --deg: value 1 = 1e\+308 deg is out of range)");
}

// Class 2: sizes that would exhaust memory are refused before the work starts.
TEST_F(BadFileKinds, ACompressedPcdDeclaringGigabytesAndHugeRunCountsAreRefusedAtOnce) {
  // A valid LZF stream of 4 MB of zeros declaring 500 M points x 12 bytes: refused from the header, in
  // well under a second, by the memory budget (the whole point of the check is not to decompress it).
  perception::Cloud small;
  small.resize(1000, 1, false);
  perception::savePcd(tmp_ + "/small.pcd", small, perception::PcdEncoding::kBinaryCompressed);
  std::string bytes = readFile(tmp_ + "/small.pcd");
  bytes = std::regex_replace(bytes, std::regex("WIDTH 1000"), "WIDTH 500000000");
  bytes = std::regex_replace(bytes, std::regex("POINTS 1000"), "POINTS 500000000");
  writeFileAtomic(tmp_ + "/big.pcd", bytes);
  expectRefused("cloud " + q(tmp_ + "/big.pcd") + " --out " + q(tmp_ + "/o"), 2,
                R"(big\.pcd: .*(memory budget|inconsistent))");
  expectRefused("bench planners --scenario " + q(test::sourceDir() + "/tests/data/scenarios/plane2d_two_quads.yaml") +
                    " --runs 2147483647 --out " + q(tmp_ + "/b"),
                2, R"(option --runs: = 2147483647 \(must be in \[1, 100000\]\))");
  EXPECT_FALSE(fs::exists(tmp_ + "/b"));
}

}  // namespace
}  // namespace naograsp
