// Tests of `naograsp calibrate`: a known transform recovered through the CSV -> YAML/JSON path, and bad input
// (malformed CSV, bad options) giving one line with file/line/column, exit status 2 and nothing written.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "naograsp/calibration/calibrate.hpp"
#include "naograsp/calibration/similarity.hpp"
#include "naograsp/core/rng.hpp"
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

}  // namespace
}  // namespace naograsp::calibration
