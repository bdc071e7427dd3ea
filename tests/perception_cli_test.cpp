// Tests of `naograsp simulate` and `naograsp cloud`: outputs, report keys, bad input (one line, exit 2),
// folder mode continuing past bad files.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>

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

// annotated.png outlines the target instead of painting over it, under a text banner; unorganized clouds
// get a projected picture with the same outline.
TEST(CloudCli, AnnotatedPictureOutlinesTheTargetAndExistsForUnorganizedClouds) {
  const std::string dir = test::makeTempDir("cloudpng");
  ASSERT_EQ(test::runApp("simulate " + q(scene("obstacle")) + " --out " + q(dir + "/cap.pcd") + " --seed 2").exit_code, 0);
  ASSERT_EQ(test::runApp("cloud " + q(dir + "/cap.pcd") + " --out " + q(dir + "/out") + " --target-hsv 170:10,100:255,50:255")
                .exit_code,
            0);
  const perception::Cloud cap = perception::loadPcd(dir + "/cap.pcd");
  const cv::Mat png = cv::imread(dir + "/out/cap/annotated.png", cv::IMREAD_COLOR);
  const cv::Mat mask = cv::imread(dir + "/out/cap/mask.png", cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(png.empty());
  ASSERT_EQ(png.cols, int(cap.width));
  const int banner = png.rows - int(cap.height);
  ASSERT_GT(banner, 20) << "a text banner above the image";
  // The target's inside (4 px away from its edge, where the outline is drawn).
  cv::Mat inside;
  cv::erode(mask, inside, cv::getStructuringElement(cv::MORPH_RECT, {9, 9}));
  int target = 0, untouched = 0, green_near = 0;
  for (int y = 0; y < mask.rows; ++y)
    for (int x = 0; x < mask.cols; ++x) {
      const cv::Vec3b a = png.at<cv::Vec3b>(y + banner, x);
      const std::uint32_t c = cap.rgba[std::size_t(y) * cap.width + x];
      if (inside.at<std::uint8_t>(y, x)) {
        ++target;
        untouched += a == cv::Vec3b(c & 0xFF, (c >> 8) & 0xFF, (c >> 16) & 0xFF);
      }
      if (a == cv::Vec3b(0, 255, 0)) {
        cv::Mat near = mask(cv::Rect(std::max(0, x - 4), std::max(0, y - 4), 9, 9) & cv::Rect(0, 0, mask.cols, mask.rows));
        green_near += cv::countNonZero(near) > 0;
      }
    }
  ASSERT_GT(target, 100);
  EXPECT_GT(untouched, 0.5 * target) << "the target's pixels are painted over (only the centroid cross and cluster boxes may cross them)";
  EXPECT_GT(green_near, 20) << "no outline along the target";
  // The same capture without its image shape.
  perception::Cloud flat;
  std::size_t n = 0;
  for (const auto& p : cap.xyz) n += p.finite();
  flat.resize(std::uint32_t(n), 1, true);
  for (std::size_t i = 0, k = 0; i < cap.size(); ++i)
    if (cap.xyz[i].finite()) {
      flat.xyz[k] = cap.xyz[i];
      flat.rgba[k++] = cap.rgba[i];
    }
  perception::savePcd(dir + "/flat.pcd", flat);
  const auto r = test::runApp("cloud " + q(dir + "/flat.pcd") + " --out " + q(dir + "/out2") + " --target-hsv 170:10,100:255,50:255");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const cv::Mat proj = cv::imread(dir + "/out2/flat/annotated.png", cv::IMREAD_COLOR);
  ASSERT_FALSE(proj.empty()) << "no picture for an unorganized cloud";
  cv::Mat green;
  cv::inRange(proj, cv::Scalar(0, 255, 0), cv::Scalar(0, 255, 0), green);
  EXPECT_GT(cv::countNonZero(green), 20);
  EXPECT_FALSE(fs::exists(dir + "/out2/flat/mask.png"));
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

// --- naograsp cloud --jobs ---

/// Every file under `dir` by relative path; report.json without its timing_ms (measurements, the one part
/// of the outputs allowed to differ between runs).
std::map<std::string, std::string> outputTree(const std::string& dir) {
  std::map<std::string, std::string> m;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    std::string bytes = readFile(e.path().string());
    if (e.path().filename() == "report.json") {
      auto j = nlohmann::json::parse(bytes);
      EXPECT_TRUE(j.contains("timing_ms")) << e.path();
      j.erase("timing_ms");
      bytes = j.dump(2);
    }
    m[fs::relative(e.path(), dir).string()] = bytes;
  }
  return m;
}

/// The --json document without the timings of each report.
nlohmann::json withoutTimings(nlohmann::json j) {
  for (auto& f : j["files"]) f.erase("timing_ms");
  return j;
}

/// Runs `cloud in --out dir/<tag> --json` with the given --jobs; checks the run and returns its outputs.
std::map<std::string, std::string> runJobs(const std::string& in, const std::string& dir, const std::string& jobs,
                                           const std::string& extra, int expect_rc, nlohmann::json& doc) {
  const std::string out = dir + "/out_j" + jobs;
  const auto r = test::runApp("cloud " + q(in) + " --out " + q(out) + " --jobs " + jobs + " --json" + extra);
  EXPECT_EQ(r.exit_code, expect_rc) << r.err;
  doc = withoutTimings(nlohmann::json::parse(r.out));
  return outputTree(out);
}

void expectSameTrees(const std::map<std::string, std::string>& a, const std::map<std::string, std::string>& b,
                     const std::string& what) {
  std::vector<std::string> ka, kb;
  for (const auto& [k, v] : a) ka.push_back(k);
  for (const auto& [k, v] : b) kb.push_back(k);
  ASSERT_EQ(ka, kb) << what << ": different sets of output files";
  for (const auto& [k, v] : a) EXPECT_TRUE(v == b.at(k)) << what << ": " << k << " differs";
}

TEST(CloudCli, JobsGiveTheSameOutputsByteForByteAsOneAfterAnother) {
  const std::string dir = test::makeTempDir("cloudjobs");
  const std::string in = dir + "/in";
  fs::create_directory(in);
  // Simulated captures of every scene (different seeds), the project's own clouds, and a truncated file
  // in the middle (its failure must be reported the same way whatever the jobs).
  int k = 0;
  for (const char* s : {"clear", "obstacle", "cluttered", "clear", "obstacle"}) {
    char name[64];
    std::snprintf(name, sizeof name, "/in/%02d_%s.pcd", k, s);
    ASSERT_EQ(test::runApp("simulate " + q(scene(s)) + " --out " + q(dir + name) + " --seed " + std::to_string(k + 3))
                  .exit_code, 0);
    ++k;
  }
  for (const char* c : {"grasp_clear", "grasp_obstacle"}) fs::copy_file(test::sourceDir() + "/clouds/" + c + ".pcd", in + "/" + c + ".pcd");
  writeFileAtomic(in + "/05_truncated.pcd", readFile(in + "/00_clear.pcd").substr(0, 4000));
  nlohmann::json d1, d2, d4;
  const std::string hsv = " --target-hsv 170:10,100:255,50:255";
  const auto one = runJobs(in, dir, "1", hsv, 2, d1);
  const auto two = runJobs(in, dir, "2", hsv, 2, d2);
  const auto four = runJobs(in, dir, "4", hsv, 2, d4);  // more jobs than cores and a last round not full
  ASSERT_GE(one.size(), 6u * 8u);
  EXPECT_FALSE(one.count("05_truncated/report.json"));
  expectSameTrees(one, two, "--jobs 2");
  expectSameTrees(one, four, "--jobs 4");
  EXPECT_EQ(d1["files"].size(), 8u);
  EXPECT_EQ(d1["failed"], 1);
  EXPECT_EQ(d1["files"][5]["status"], "failed");
  EXPECT_EQ(d1, d2);
  EXPECT_EQ(d1, d4);
  fs::remove_all(dir);
}

TEST(CloudCli, JobsOnRealCapturesGiveTheSameOutputs) {
  NAOGRASP_REQUIRE_SHARED("clouds/mosd_learn");
  const std::string dir = test::makeTempDir("cloudjobsreal");
  fs::create_directory(dir + "/in");
  for (int k : {0, 7, 21, 25, 33, 44})  // learn25 fails (two equal candidates): reported alike too
    fs::copy_file(test::sharedDir() + "/clouds/mosd_learn/learn" + std::to_string(k) + ".pcd",
                  dir + "/in/learn" + std::to_string(k) + ".pcd");
  nlohmann::json d1, d2;
  const auto one = runJobs(dir + "/in", dir, "1", "", 2, d1);
  const auto two = runJobs(dir + "/in", dir, "2", "", 2, d2);
  ASSERT_GE(one.size(), 5u * 7u);
  expectSameTrees(one, two, "--jobs 2");
  EXPECT_EQ(d1["failed"], 1);
  EXPECT_EQ(d1, d2);
  fs::remove_all(dir);
}

TEST(CloudCli, AnOutFolderNaograspDidNotWriteIsRefusedWhateverTheJobs) {
  // --out is published whole (OutputFolder): a folder holding someone else's files is never replaced, and
  // nothing is processed into it.
  const std::string dir = test::makeTempDir("cloudjobswrite");
  fs::create_directory(dir + "/in");
  for (const char* c : {"clear", "cluttered", "obstacle"})
    fs::copy_file(test::sourceDir() + "/clouds/" + c + ".pcd", dir + "/in/" + c + ".pcd");
  for (const char* jobs : {"1", "2", "3"}) {
    const std::string out = dir + "/out" + jobs;
    fs::create_directories(out);
    writeFileAtomic(out + "/cluttered", "a file of the user's\n");
    const auto r = test::runApp("cloud " + q(dir + "/in") + " --out " + q(out) + " --jobs " + jobs +
                                " --target-hsv 170:10,100:255,50:255");
    EXPECT_EQ(r.exit_code, 2) << jobs << ": " << r.err;
    EXPECT_NE(r.err.find(out + ": exists and holds files not written by naograsp"), std::string::npos) << r.err;
    EXPECT_EQ(readFile(out + "/cluttered"), "a file of the user's\n");
    EXPECT_FALSE(fs::exists(out + "/clear"));
    for (const auto& e : fs::directory_iterator(dir))
      EXPECT_EQ(e.path().filename().string().find(".naograsp-new"), std::string::npos) << e.path();
  }
  fs::remove_all(dir);
}

TEST(CloudCli, BadJobsValuesGiveOneLineNamingTheOptionAndStatus2) {
  const std::string dir = test::makeTempDir("cloudjobsbad");
  const std::string cap = test::sourceDir() + "/clouds/clear.pcd";
  for (const char* v : {"0", "-1", "x", "2.5", "257", "1e3", "' '", "99999999999999999999"}) {
    const auto r = test::runApp("cloud " + q(cap) + " --out " + q(dir + "/o") + " --jobs " + v);
    EXPECT_EQ(r.exit_code, 2) << v << ": " << r.err;
    EXPECT_EQ(lines(r.err), 1) << v << ": " << r.err;
    EXPECT_NE(r.err.find("--jobs"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir + "/o")) << v << ": wrote outputs";
  }
  // The limits themselves are accepted.
  for (const char* v : {"1", "256"}) {
    const auto r = test::runApp("cloud " + q(cap) + " --out " + q(dir + "/ok" + v) + " --jobs " + v);
    EXPECT_EQ(r.exit_code, 0) << v << ": " << r.err;
    EXPECT_TRUE(fs::exists(dir + "/ok" + std::string(v) + "/clear/report.json")) << v;
  }
  fs::remove_all(dir);
}

// --- naograsp eval ---

// A labelled capture made from a simulated one: table top 1, object k -> label 10 k + 20.
std::string labelledCapture(const std::string& dir, const std::string& name, std::uint64_t seed) {
  const std::string raw = dir + "/" + name + ".raw.pcd";
  EXPECT_EQ(test::runApp("simulate " + q(scene("clear")) + " --out " + q(raw) + " --seed " + std::to_string(seed)).exit_code, 0);
  perception::Cloud c = perception::loadPcd(raw);
  fs::remove(raw);
  c.label.assign(c.size(), 0);
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (!c.xyz[i].finite()) continue;
    // The clear scene: red box (saturated) on a light table; colour tells them apart.
    const std::uint32_t col = c.rgba[i];
    const int r = (col >> 16) & 255, g = (col >> 8) & 255;
    c.label[i] = r > 120 && g < 90 ? 20 : 1;
  }
  const std::string out = dir + "/" + name + ".pcd";
  perception::savePcd(out, c);
  return out;
}

TEST(EvalCli, LabelledFolderGivesSummaryJsonCsvAndPng) {
  const std::string dir = test::makeTempDir("evalcli");
  fs::create_directories(dir + "/frames");
  labelledCapture(dir + "/frames", "a", 1);
  labelledCapture(dir + "/frames", "b", 2);
  const auto r = test::runApp("eval " + q(dir + "/frames") + " --json --out " + q(dir + "/out"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["summary"]["frames"], 2);
  EXPECT_EQ(j["summary"]["targets"], 2);
  EXPECT_EQ(j["summary"]["within_10mm"], 2);
  EXPECT_GT(j["summary"]["median_iou"].get<double>(), 0.8);
  EXPECT_TRUE(j["categories"].contains("uncategorised"));
  for (const auto& o : j["objects"]) {
    EXPECT_TRUE(o["colour_unique"].get<bool>());
    EXPECT_TRUE(o.contains("centroid_error_mm") && o.contains("iou") && o.contains("plane_angle_deg") &&
                o.contains("center_model") && o.contains("selection"));
  }
  EXPECT_EQ(readFile(dir + "/out/eval.png").substr(1, 3), "PNG");
  EXPECT_EQ(nlohmann::json::parse(readFile(dir + "/out/eval.json"))["summary"], j["summary"]);
  EXPECT_EQ(lines(readFile(dir + "/out/eval.csv")), 1 + 2);  // header + one row per object
  // The centroid CSV as the alternative truth, on the same frames without their labels.
  const auto& o = j["objects"][0];
  perception::Cloud c = perception::loadPcd(dir + "/frames/a.pcd");
  c.label.clear();
  fs::create_directories(dir + "/nolabels");
  perception::savePcd(dir + "/nolabels/a.pcd", c);
  const auto cen = o["centroid_camera_m"];
  writeFileAtomic(dir + "/truth.csv", "file,object,cx,cy,cz,hue_band,colour_unique\na.pcd,2," +
                                         std::to_string(cen[0].get<double>()) + "," + std::to_string(cen[1].get<double>()) +
                                         "," + std::to_string(cen[2].get<double>()) + ",170:10,1\n");
  const auto rc = test::runApp("eval " + q(dir + "/nolabels") + " --truth " + q(dir + "/truth.csv") + " --json");
  ASSERT_EQ(rc.exit_code, 0) << rc.err;
  const auto jc = nlohmann::json::parse(rc.out);
  EXPECT_EQ(jc["summary"]["targets"], 1);
  EXPECT_LT(jc["objects"][0]["centroid_error_mm"].get<double>(), 1.0);
  EXPECT_TRUE(jc["objects"][0]["iou"].is_null());
  fs::remove_all(dir);
}

TEST(EvalCli, EveryBadInputIsOneLineNamingTheFileStatus2AndNothingWritten) {
  const std::string dir = test::makeTempDir("evalbad");
  const std::string good = labelledCapture(dir, "good", 3);
  // Unlabelled cloud.
  ASSERT_EQ(test::runApp("simulate " + q(scene("clear")) + " --out " + q(dir + "/unlabelled.pcd")).exit_code, 0);
  // A label field of the wrong type (F 4).
  writeFileAtomic(dir + "/floatlabel.pcd",
                  "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgba label\nSIZE 4 4 4 4 4\nTYPE F F F U F\nCOUNT 1 1 1 1 1\n"
                  "WIDTH 1\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1\nDATA ascii\n0 0 1 4278190080 1.5\n");
  fs::create_directories(dir + "/empty");
  fs::create_directories(dir + "/mixed");
  fs::copy_file(good, dir + "/mixed/a.pcd");
  fs::copy_file(dir + "/unlabelled.pcd", dir + "/mixed/b.pcd");
  fs::create_directories(dir + "/dir.pcd");
  const std::string fifo = dir + "/fifo.pcd";
  ASSERT_EQ(std::system(("mkfifo " + q(fifo)).c_str()), 0);
  fs::create_directories(dir + "/withfifo");
  fs::copy_file(good, dir + "/withfifo/a.pcd");
  ASSERT_EQ(std::system(("mkfifo " + q(dir + "/withfifo/b.pcd")).c_str()), 0);
  struct Case {
    std::string args, file, what;
  };
  const std::string out = " --out " + q(dir + "/out");
  const std::vector<Case> cases = {
      {"eval " + q(dir + "/unlabelled.pcd") + out, "unlabelled.pcd", "no label field"},
      {"eval " + q(dir + "/floatlabel.pcd") + out, "floatlabel.pcd", "label"},
      {"eval " + q(dir + "/empty") + out, "empty", "no .pcd files"},
      {"eval " + q(dir + "/missing.pcd") + out, "missing.pcd", "no such file"},
      {"eval " + q(dir + "/mixed") + out, "b.pcd", "no label field"},
      {"eval " + q(fifo) + out, "fifo.pcd", "not a regular file"},
      {"eval " + q(dir + "/withfifo") + out, "b.pcd", "not a regular file"},
      {"eval " + q(good) + " --truth " + q(dir + "/dir.pcd") + out, "dir.pcd", "is a folder"},
      {"eval " + q(good) + " --truth " + q(fifo) + out, "fifo.pcd", "not a regular file"},
      {"eval " + q(good) + " --truth " + q(dir + "/floatlabel.pcd") + out, "floatlabel.pcd", "no column"},
  };
  for (const auto& c : cases) {
    const auto r = test::runApp(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.err;
    EXPECT_EQ(lines(r.err), 1) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.file), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(c.what), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir + "/out")) << c.args << " wrote outputs";
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace naograsp
