// Tests of `naograsp calibrate`: a known transform recovered through the CSV -> YAML/JSON path, and bad input
// (malformed CSV, bad options) giving one line with file/line/column, exit status 2 and nothing written.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "naograsp/calibration/calibrate.hpp"
#include "naograsp/calibration/similarity.hpp"
#include "naograsp/core/rng.hpp"
#include <yaml-cpp/yaml.h>
#include "test_support.hpp"

namespace naograsp::calibration {
namespace {
namespace fs = std::filesystem;

struct Fixture {
  std::string dir, csv;
  Similarity T_true;
};

// Writes a pairs CSV for a known T_torso_camera: 15 points over the arm workspace, 1 mm noise on the camera
// points, and optionally one gross outlier (line `outlier_line`).
Fixture writePairs(const std::string& tag, bool with_outlier) {
  Fixture f;
  f.dir = test::makeTempDir(tag);
  f.csv = f.dir + "/pairs.csv";
  Rng rng(123);
  f.T_true = Similarity::fromParts(1.01, Eigen::Quaterniond(preRotationOptical()) *
                                             Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Vec3(1, 2, 3).normalized())),
                                   Vec3(-0.9, 0.1, 0.4));
  const Similarity T_ct = f.T_true.inverse();
  std::ofstream o(f.csv);
  o.precision(17);
  o << "kx,ky,kz,rx,ry,rz\n";
  for (int i = 0; i < 15; ++i) {
    Vec3 p_t(rng.uniform(-0.05, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(-0.1, 0.35));
    Vec3 p_c = T_ct.apply(p_t) + Vec3(rng.normal(0, 1e-3), rng.normal(0, 1e-3), rng.normal(0, 1e-3));
    if (with_outlier && i == 6) p_t += Vec3(0.0, 0.12, 0.0);  // file line 8
    o << p_c.x() << "," << p_c.y() << "," << p_c.z() << "," << p_t.x() << "," << p_t.y() << "," << p_t.z() << "\n";
  }
  return f;
}

TEST(CalibrateCli, RecoversKnownTransformAndWritesCalibrationFile) {
  const Fixture f = writePairs("calib_cli_ok", true);
  const std::string out = f.dir + "/calib.yaml";
  const auto r = test::runApp("calibrate --pairs '" + f.csv + "' --out '" + out + "' --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["status"], "ok");
  EXPECT_EQ(j["method_chain"], nlohmann::json({"ltls", "ceres"}));
  ASSERT_EQ(j["rejected"].size(), 1u);
  EXPECT_EQ(j["rejected"][0]["line"], 8);
  EXPECT_LT(j["residuals"]["rms_m"].get<double>(), 0.004);
  const Similarity L = loadCalibration(out);
  EXPECT_LT(radToDeg(rotationDistance(L.rotation, f.T_true.rotation)), 0.3);
  EXPECT_LT((L.translation - f.T_true.translation).norm(), 0.005);
  EXPECT_NEAR(L.scale, f.T_true.scale, 3e-3);
  // The YAML names the input and the rejected point's reason.
  std::ifstream in(out);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("pairs.csv"), std::string::npos);
  EXPECT_NE(text.find("line 8: residual"), std::string::npos);
  EXPECT_NE(text.find("std_dev"), std::string::npos);
  fs::remove_all(f.dir);
}

TEST(CalibrateCli, HumanReadableSummaryAndLtlsOnly) {
  const Fixture f = writePairs("calib_cli_txt", false);
  const auto r = test::runApp("calibrate --pairs '" + f.csv + "' --ltls-only");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("T_torso_camera (ltls,"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("accepted"), std::string::npos);
  fs::remove_all(f.dir);
}

TEST(CalibrateCli, MalformedCsvNamesFileLineColumnAndWritesNothing) {
  const Fixture f = writePairs("calib_cli_bad", false);
  const std::string out = f.dir + "/calib.yaml";
  std::ofstream(out) << "previous contents\n";
  auto runWith = [&](const std::string& text) {
    const std::string bad = f.dir + "/bad.csv";
    std::ofstream(bad) << text;
    return test::runApp("calibrate --pairs '" + bad + "' --out '" + out + "'");
  };
  const std::string h = "kx,ky,kz,rx,ry,rz\n";
  const std::string rows = "0,0,1,1,0,0\n0.1,0,1,1,-0.1,0\n0,0.1,1,1,0,-0.1\n";
  struct Case {
    std::string text, expect;
  } cases[] = {
      {h + rows + "0,0.1,abc,1,0,-0.1\n", "bad.csv:5:3"},
      {h + rows + "0,0.1,1,1,0\n", "bad.csv:5"},
      {rows, "bad.csv:1"},
      {"kx,ky,kz,rx,ry,rz,weight\n0,0,1,1,0,0,1\n0.1,0,1,1,-0.1,0,0\n0,0.1,1,1,0,-0.1,1\n", "bad.csv:3:7"},
      {h + "0,0,1,1,0,0\n0.1,0,1,1,-0.1,0\n0.2,0,1,1,-0.2,0\n", "collinear"},
  };
  for (const Case& c : cases) {
    const auto r = runWith(c.text);
    EXPECT_EQ(r.exit_code, 2) << c.expect << ": " << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line: " << r.err;
    std::ifstream in(out);
    std::string line;
    std::getline(in, line);
    EXPECT_EQ(line, "previous contents") << "the output was touched for " << c.expect;
  }
  const auto missing = test::runApp("calibrate --pairs '" + f.dir + "/nope.csv'");
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("nope.csv"), std::string::npos);
  fs::remove_all(f.dir);
}

TEST(CalibrateCli, BadOptionsExitWithStatus2) {
  const Fixture f = writePairs("calib_cli_opt", false);
  const std::string base = "calibrate --pairs '" + f.csv + "' ";
  const std::pair<std::string, std::string> cases[] = {{base + "--loss square", "--loss"},
                                                       {base + "--pre-rotation sideways", "--pre-rotation"},
                                                       {base + "--loss-scale -1", "--loss-scale"},
                                                       {base + "--outlier-sigmas 0.5", "--outlier-sigmas"},
                                                       {base + "--accept-rms-m 0", "--accept-rms-m"},
                                                       {"calibrate", "--pairs"},
                                                       {base + "--captures x", "--captures"}};
  for (const auto& [args, option] : cases) {
    const auto r = test::runApp(args);
    EXPECT_EQ(r.exit_code, 2) << args << ": " << r.err;
    EXPECT_NE(r.err.find(option), std::string::npos) << args << ": " << r.err;
  }
  fs::remove_all(f.dir);
}

std::string fileText(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

TEST(CalibrateCli, StaticTfIsWrittenBesideTheCalibrationWithTheScaleWarned) {
  const Fixture f = writePairs("calib_cli_tf", false);  // true scale 1.01
  const std::string out = f.dir + "/calib.yaml", tf = f.dir + "/tf.yaml";
  const auto r = test::runApp("calibrate --pairs '" + f.csv + "' --out '" + out + "' --tf-out '" + tf +
                              "' --tf-child kinect_rgb_optical_frame --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Similarity L = loadCalibration(out);
  const YAML::Node m = YAML::LoadFile(tf)["transforms"][0];
  EXPECT_EQ(m["header"]["frame_id"].as<std::string>(), "torso");
  EXPECT_EQ(m["child_frame_id"].as<std::string>(), "kinect_rgb_optical_frame");
  const YAML::Node t = m["transform"]["translation"], q = m["transform"]["rotation"];
  const Eigen::Quaterniond rq(q["w"].as<double>(), q["x"].as<double>(), q["y"].as<double>(), q["z"].as<double>());
  EXPECT_NEAR(rq.norm(), 1.0, 1e-15);
  EXPECT_LT((rq.toRotationMatrix() - L.rotationMatrix()).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((Vec3(t["x"].as<double>(), t["y"].as<double>(), t["z"].as<double>()) - L.translation).norm(), 1e-9);
  // The scale (about 1.01) cannot go into a tf: one warning line on stderr, and the same in the file.
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  const std::string said = "warning: " + tf + ": the calibration's scale ";
  const auto at = r.err.find(said);
  ASSERT_NE(at, std::string::npos) << r.err;
  EXPECT_NEAR(std::stod(r.err.substr(at + said.size())), 1.01, 3e-3) << r.err;
  EXPECT_NE(r.err.find("is not 1"), std::string::npos) << r.err;
  const std::string warning = r.err.substr(r.err.find("the calibration's scale "));
  EXPECT_NE(fileText(tf).find("# WARNING: " + warning), std::string::npos) << "the same line in the file";
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["static_transform"]["out"], tf);
  EXPECT_FALSE(j["static_transform"]["warning"].is_null());
  fs::remove_all(f.dir);
}

TEST(CalibrateCli, RigidCalibrationGivesATfWithoutWarning) {
  // Noise-free points of a rigid transform: the fitted scale is 1.
  const std::string dir = test::makeTempDir("calib_cli_tf_rigid");
  const Similarity T = Similarity::fromParts(1.0, Eigen::Quaterniond(preRotationOptical()), Vec3(0.8, -0.1, 0.4));
  std::ofstream o(dir + "/pairs.csv");
  o.precision(17);
  o << "kx,ky,kz,rx,ry,rz\n";
  Rng rng(9);
  for (int i = 0; i < 12; ++i) {
    const Vec3 p_c(rng.uniform(-0.3, 0.3), rng.uniform(-0.2, 0.2), rng.uniform(0.5, 1.2));
    const Vec3 p_t = T.apply(p_c);
    o << p_c.x() << "," << p_c.y() << "," << p_c.z() << "," << p_t.x() << "," << p_t.y() << "," << p_t.z() << "\n";
  }
  o.close();
  const auto r = test::runApp("calibrate --pairs '" + dir + "/pairs.csv' --tf-out '" + dir + "/tf.yaml'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  EXPECT_EQ(fileText(dir + "/tf.yaml").find("WARNING"), std::string::npos);
  const std::string label = "static tf (static_transform_publisher): ";
  const auto at = r.out.find(label);
  ASSERT_NE(at, std::string::npos) << r.out;
  std::istringstream args(r.out.substr(at + label.size()));
  double x = 0, y = 0, z = 0;
  args >> x >> y >> z;
  EXPECT_LT((Vec3(x, y, z) - Vec3(0.8, -0.1, 0.4)).norm(), 1e-9) << r.out;
  fs::remove_all(dir);
}

TEST(CalibrateCli, BadTfOptionsAndRejectedCalibrationsWriteNoTf) {
  const Fixture f = writePairs("calib_cli_tf_bad", false);
  const std::string out = f.dir + "/calib.yaml", tf = f.dir + "/tf.yaml";
  fs::create_directories(f.dir + "/folder");
  const std::string base = "calibrate --pairs '" + f.csv + "' --out '" + out + "' ";
  const std::pair<std::string, std::string> cases[] = {
      {base + "--tf-out '" + tf + "' --tf-child 'camera rgb'", "option --tf-child: 'camera rgb' is not a ROS frame id"},
      {base + "--tf-out '" + tf + "' --tf-parent /torso", "option --tf-parent: '/torso'"},
      {base + "--tf-out '" + tf + "' --tf-parent cam --tf-child cam", "option --tf-child"},
      {base + "--tf-out '" + out + "'", "option --tf-out"},
      {base + "--tf-out '" + f.dir + "/folder'", f.dir + "/folder: exists and is a directory"},
      // Rejected (the residuals are above 1 micrometre): neither file is written.
      {base + "--tf-out '" + tf + "' --accept-rms-m 1e-6", "tf.yaml left untouched"},
  };
  for (const auto& [args, needle] : cases) {
    const auto r = test::runApp(args);
    EXPECT_EQ(r.exit_code, 2) << args << ": " << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << args << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line: " << r.err;
    EXPECT_FALSE(fs::exists(out)) << args;
    EXPECT_FALSE(fs::exists(tf)) << args;
  }
  fs::remove_all(f.dir);
}

}  // namespace
}  // namespace naograsp::calibration
