// Tests of `naograsp simulate` and `naograsp cloud`: outputs, report keys, bad input (one line, exit 2),
// folder mode continuing past bad files.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>

#include "naograsp/core/atomic_file.hpp"
#include "naograsp/perception/pcd_io.hpp"
#include "test_support.hpp"

namespace naograsp {
namespace {
namespace fs = std::filesystem;

std::string q(const std::string& s) { return "'" + s + "'"; }
std::string scene(const std::string& n) { return test::sourceDir() + "/clouds/" + n + ".yaml"; }
int lines(const std::string& s) { return int(std::count(s.begin(), s.end(), '\n')); }

TEST(SimulateCli, WritesPcdAndTruthDeterministically) {
  const std::string dir = test::makeTempDir("simcli");
  for (const char* name : {"a", "b"}) {
    const auto r = test::runApp("simulate " + q(scene("clear")) + " --out " + q(dir + "/" + name + ".pcd") +
                                " --truth " + q(dir + "/" + name + ".json") + " --seed 4 --compressed");
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  EXPECT_EQ(readFile(dir + "/a.pcd"), readFile(dir + "/b.pcd"));
  EXPECT_NE(readFile(dir + "/a.pcd").find("DATA binary_compressed"), std::string::npos);
  const auto truth = nlohmann::json::parse(readFile(dir + "/a.json"));
  EXPECT_EQ(truth["seed"], 4);
  EXPECT_EQ(truth["target"], "red_box");
  EXPECT_EQ(truth["objects"][1]["center_torso_m"][0].get<double>(), 0.17);
  const auto cloud = perception::loadPcd(dir + "/a.pcd");
  EXPECT_EQ(cloud.width, 640u);
  EXPECT_EQ(cloud.height, 480u);
  fs::remove_all(dir);
}

TEST(SimulateCli, BadSceneGivesOneLineAndStatus2) {
  const std::string dir = test::makeTempDir("simbad");
  writeFileAtomic(dir + "/s.yaml", "name: x\ncamera: {T_torso_camera: {position_m: [1, 0, 0.5], look_at_m: [0, 0, 0]}}\n"
                                   "table: {name: t, center_m: [0, 0, 0], size_m: [1, 1, 0.1], colour: [1, 2, 3]}\n");
  const auto r = test::runApp("simulate " + q(dir + "/s.yaml") + " --out " + q(dir + "/o.pcd"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("s.yaml"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("colour"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/o.pcd"));
  fs::remove_all(dir);
}

TEST(CloudCli, SingleFileWritesEveryOutputAndTheReportKeys) {
  const std::string dir = test::makeTempDir("cloudcli");
  ASSERT_EQ(test::runApp("simulate " + q(scene("obstacle")) + " --out " + q(dir + "/cap.pcd") + " --seed 2").exit_code, 0);
  const auto r = test::runApp("cloud " + q(dir + "/cap.pcd") + " --out " + q(dir + "/out") +
                              " --target-hsv 170:10,100:255,50:255 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* k : {"coefficients", "normal"}) EXPECT_TRUE(j["plane"].contains(k)) << k;
  for (const char* k : {"centroid_camera_m", "center_camera_m", "bbox", "points"}) EXPECT_TRUE(j["target"].contains(k)) << k;
  EXPECT_TRUE(j["clusters"].is_array());
  EXPECT_GE(j["clusters"].size(), 2u);  // target and obstacle
  EXPECT_TRUE(j["timing_ms"].contains("plane"));
  EXPECT_TRUE(j["timing_ms"].contains("color"));
  const std::string o = dir + "/out/cap/";
  for (const char* f : {"filtered.pcd", "plane_inliers.pcd", "cluster_00.pcd", "cluster_01.pcd", "target.pcd",
                        "mask.png", "annotated.png", "report.json"})
    EXPECT_TRUE(fs::exists(o + f)) << f;
  EXPECT_TRUE(fs::exists(dir + "/out/perception_config.yaml"));
  EXPECT_EQ(perception::loadPcd(o + "target.pcd").size(), j["target"]["points"].get<std::size_t>());
  // No temporary files are left behind.
  for (const auto& e : fs::recursive_directory_iterator(dir + "/out"))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
  fs::remove_all(dir);
}

TEST(CloudCli, BadInputsGiveOneLineNamingFileAndStatus2) {
  const std::string dir = test::makeTempDir("cloudbad");
  writeFileAtomic(dir + "/junk.pcd", "this is not a point cloud\n");
  perception::Cloud nan;
  nan.resize(64, 48, true);
  perception::savePcd(dir + "/nan.pcd", nan);
  writeFileAtomic(dir + "/bad.yaml", "plane: {iterations: 0}\n");
  struct Case {
    std::string args, must;
  };
  const std::vector<Case> cases = {
      {"cloud " + q(dir + "/junk.pcd") + " --out " + q(dir + "/o"), "junk.pcd"},
      {"cloud " + q(dir + "/nan.pcd") + " --out " + q(dir + "/o"), "stage nan_removal"},
      {"cloud " + q(dir + "/missing.pcd"), "missing.pcd"},
      {"cloud " + q(dir + "/nan.pcd") + " --target-hsv 1:2", "--target-hsv"},
      {"cloud " + q(dir + "/nan.pcd") + " --config " + q(dir + "/bad.yaml"), "plane.iterations"},
  };
  for (const auto& c : cases) {
    const auto r = test::runApp(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.err;
    EXPECT_EQ(lines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find(c.must), std::string::npos) << r.err;
  }
  fs::remove_all(dir);
}

TEST(CloudCli, FolderModeContinuesPastBadFilesWithASummary) {
  const std::string dir = test::makeTempDir("cloudfold");
  fs::create_directory(dir + "/in");
  ASSERT_EQ(test::runApp("simulate " + q(scene("clear")) + " --out " + q(dir + "/in/a_clear.pcd")).exit_code, 0);
  writeFileAtomic(dir + "/in/b_truncated.pcd", readFile(dir + "/in/a_clear.pcd").substr(0, 5000));
  ASSERT_EQ(test::runApp("simulate " + q(scene("cluttered")) + " --out " + q(dir + "/in/c_cluttered.pcd")).exit_code, 0);
  const auto r = test::runApp("cloud " + q(dir + "/in") + " --out " + q(dir + "/out") + " --target-hsv 170:10,100:255,50:255");
  EXPECT_EQ(r.exit_code, 2) << r.err;  // one file failed
  EXPECT_NE(r.out.find("b_truncated.pcd"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("failed"), std::string::npos);
  EXPECT_NE(r.out.find("3 files, 2 ok, 1 failed"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(dir + "/out/a_clear/report.json"));
  EXPECT_TRUE(fs::exists(dir + "/out/c_cluttered/report.json"));
  EXPECT_FALSE(fs::exists(dir + "/out/b_truncated/report.json"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace naograsp
