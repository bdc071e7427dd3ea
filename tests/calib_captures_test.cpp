// Tests of the capture mode of `naograsp calibrate` (issue 4): the joint-log parser, the marker finder, FK +
// marker offset, the whole captures -> LTLS -> Ceres chain on capture sets rendered here with known truth and on
// the shipped set calib/captures (truth read from its scene YAMLs), skipped captures, bad input and stopping.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>

#include "naograsp/workflow/capture_calibration.hpp"
#include "naograsp/calibration/calibrate.hpp"
#include "naograsp/calibration/joint_log.hpp"
#include "naograsp/calibration/similarity.hpp"
#include "naograsp/core/error.hpp"
#include "naograsp/core/rng.hpp"
#include "naograsp/kinematics/arm_model.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "naograsp/perception/pcd_io.hpp"
#include "naograsp/perception/simulate.hpp"
#include "test_support.hpp"

namespace naograsp {
namespace {
namespace fs = std::filesystem;
using calibration::JointLog;
using calibration::parseJointLog;

std::string q(const std::string& s) { return "'" + s + "'"; }

// Message of the ConfigError that parsing `text` throws ("" if none).
std::string parseError(const std::string& text) {
  try {
    parseJointLog(text, "log.csv");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

// ------------------------------------------------------------------------------------------ joint log

TEST(JointLog, ParsesDegreesAndRadiansPerColumnAsWritten) {
  Rng rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    const int dof = trial % 2 ? 5 : 4;
    std::vector<bool> deg(dof);
    std::string text = "# a comment\n\ncapture";
    const char* names[] = {"shoulder_pitch", "shoulder_roll", "elbow_yaw", "elbow_roll", "wrist_yaw"};
    for (int j = 0; j < dof; ++j) {
      deg[j] = rng.uniform01() < 0.5;
      text += std::string(",") + names[j] + (deg[j] ? "_deg" : "_rad");
    }
    text += "\r\n";
    const int rows = 1 + static_cast<int>(rng.uniformInt(0, 5));
    std::vector<std::vector<double>> want(rows, std::vector<double>(dof));
    for (int r = 0; r < rows; ++r) {
      char buf[64];
      text += " c" + std::to_string(r) + ".pcd ";
      for (int j = 0; j < dof; ++j) {
        want[r][j] = rng.uniform(-2.0, 2.0);
        std::snprintf(buf, sizeof buf, ", %.17g", deg[j] ? radToDeg(want[r][j]) : want[r][j]);
        text += buf;
      }
      text += r % 2 ? "\n# between rows\n" : "\n";
    }
    const JointLog log = parseJointLog(text, "log.csv");
    ASSERT_EQ(log.dof(), dof);
    ASSERT_EQ(static_cast<int>(log.entries.size()), rows);
    for (int r = 0; r < rows; ++r) {
      ASSERT_EQ(log.entries[r].capture, "c" + std::to_string(r) + ".pcd");
      for (int j = 0; j < dof; ++j) ASSERT_NEAR(log.entries[r].joints_rad[j], want[r][j], 1e-12);
    }
    // Line numbers are those of the text: header on line 3, rows after it (plus the interleaved comments).
    EXPECT_EQ(log.entries[0].line, 4);
  }
}

TEST(JointLog, ErrorsNameSourceLineAndColumn) {
  const std::string h = "capture,shoulder_pitch_deg,shoulder_roll_deg,elbow_yaw_deg,elbow_roll_deg\n";
  const std::pair<std::string, std::string> cases[] = {
      {"", R"(^log\.csv: empty file)"},
      {"# only a comment\n", R"(^log\.csv: empty file)"},
      {h, R"(^log\.csv: no data rows)"},
      {"a.pcd,1,2,3,4\n", R"(^log\.csv:1:1: header column 'a\.pcd')"},
      {"capture,shoulder_pitch,shoulder_roll_deg,elbow_yaw_deg,elbow_roll_deg\n", R"(^log\.csv:1:2: header column 'shoulder_pitch')"},
      {"capture,shoulder_pitch_deg,shoulder_roll_deg,elbow_roll_deg,elbow_yaw_deg\n", R"(^log\.csv:1:4: )"},
      {"capture,shoulder_pitch_deg\n", R"(^log\.csv:1:1: header has 2 columns)"},
      {h + "a.pcd,1,2,3\n", R"(^log\.csv:2: 4 columns)"},
      {h + "a.pcd,1,2,3,4,5\n", R"(^log\.csv:2: 6 columns)"},
      {h + "a.pcd,1,x,3,4\n", R"(^log\.csv:2:3 \(shoulder_roll_deg\): 'x' is not a number)"},
      {h + "a.pcd,1,2,nan,4\n", R"(^log\.csv:2:4 \(elbow_yaw_deg\): 'nan' is not a finite)"},
      {h + "a.pcd,1,2,3,\n", R"(^log\.csv:2:5 \(elbow_roll_deg\): empty cell)"},
      {h + "\n# c\n,1,2,3,4\n", R"(^log\.csv:4:1 \(capture\): empty capture name)"},
      {h + "sub/a.pcd,1,2,3,4\n", R"(^log\.csv:2:1 \(capture\): .*directory part)"},
      {h + "a.pcd,1,2,3,4\nb.pcd,1,2,3,4\na.pcd,1,2,3,4\n", R"(^log\.csv:4:1 \(capture\): 'a\.pcd' is listed twice \(first on line 2\))"},
      {"capture,shoulder_pitch_rad,shoulder_roll_rad,elbow_yaw_rad,elbow_roll_rad\na.pcd,0,0,45,0\n",
       R"(^log\.csv:2:4 \(elbow_yaw_rad\): .*more than one turn)"},
  };
  for (const auto& [text, pattern] : cases) {
    const std::string msg = parseError(text);
    EXPECT_TRUE(std::regex_search(msg, std::regex(pattern))) << "text:\n" << text << "message: " << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
}

// ------------------------------------------------------------------------------- rendered capture sets

constexpr double kRadius = 0.02;
const std::array<std::uint8_t, 3> kGreen{40, 190, 70};

// A scene holding only the marker (the table stands behind the camera, out of view).
perception::Scene markerScene(const Pose& T_torso_camera, const Vec3& marker_torso) {
  perception::Scene s;
  s.name = "marker";
  s.T_torso_camera = T_torso_camera;
  perception::SceneObject table;
  table.name = "table";
  table.role = "table";
  table.shape = perception::Shape::kBox;
  table.T_torso_object.translation() = T_torso_camera * Vec3(0, 0, -1.0);  // 1 m behind the camera
  table.size_m = Vec3(0.2, 0.2, 0.05);
  s.objects.push_back(table);
  perception::SceneObject m;
  m.name = "marker";
  m.shape = perception::Shape::kSphere;
  m.T_torso_object.translation() = marker_torso;
  m.size_m = Vec3::Constant(2 * kRadius);
  m.rgb = kGreen;
  m.target = true;
  s.objects.push_back(m);
  return s;
}

struct RenderedSet {
  std::string dir, joints;
  Pose T_torso_camera;
  std::vector<Vec3> marker_torso;  // truth per capture, placed by the test
  std::vector<bool> in_view;
};

// Renders `n` captures of a marker at hand * offset for random in-limit joints of the right arm, seen by a
// camera looking at the workspace from `camera_position`; with `hidden_last`, one more capture (joints logged as
// usual) whose marker is outside the camera's field of view.
RenderedSet renderSet(const std::string& tag, const Vec3& camera_position, const Vec3& offset, int n,
                      bool hidden_last, std::uint64_t seed) {
  RenderedSet set;
  set.dir = test::makeTempDir(tag);
  set.joints = set.dir + "/joints.csv";
  set.T_torso_camera = perception::lookAtCamera(camera_position, Vec3(0.15, -0.10, 0.05));
  const kinematics::ArmModel model = kinematics::ArmModel::nao(kinematics::Side::kRight, 4);
  kinematics::ArmData data(model);
  Rng rng(seed);
  std::ofstream log(set.joints);
  log.precision(17);
  log << "capture,shoulder_pitch_rad,shoulder_roll_rad,elbow_yaw_rad,elbow_roll_rad\n";
  const Pose T_camera_torso = set.T_torso_camera.inverse();
  int made = 0;
  while (made < n + (hidden_last ? 1 : 0)) {
    JointVector qv(4);
    for (int j = 0; j < 4; ++j) qv[j] = rng.uniform(model.lowerLimits()[j], model.upperLimits()[j]);
    kinematics::forwardKinematics(model, qv, data);
    const Pose& H = data.T_torso_link[static_cast<int>(kinematics::ArmLink::kHand)];
    const Vec3 p = H.translation() + H.linear() * offset;  // the marker centre, torso frame
    const Vec3 c = T_camera_torso * p;
    const double u = 525 * c.x() / c.z() + 319.5, v = 525 * c.y() / c.z() + 239.5;
    const bool visible = c.z() > 0.55 && u > 40 && u < 600 && v > 40 && v < 440 && p.x() > 0.05;
    if (!visible) continue;
    // The extra capture: the log says the arm was here, but the marker is out of view (behind the camera).
    const bool hide = made == n;
    const Vec3 shown = hide ? Vec3(set.T_torso_camera * Vec3(0, 0, -0.5)) : p;
    Rng noise(seed * 1000 + made);
    const perception::Capture cap = perception::renderScene(markerScene(set.T_torso_camera, shown), noise);
    const std::string name = "cap" + std::to_string(made) + ".pcd";
    perception::savePcd(set.dir + "/" + name, cap.cloud);
    log << name << "," << qv[0] << "," << qv[1] << "," << qv[2] << "," << qv[3] << "\n";
    set.marker_torso.push_back(p);
    set.in_view.push_back(!hide);
    ++made;
  }
  return set;
}

TEST(CaptureMode, MarkerPlacedAtFkPlusOffsetIsFoundThereAndThePoseRecovered) {
  // Two camera poses unlike the canonical one, offsets with all three components.
  const std::pair<Vec3, Vec3> setups[] = {{Vec3(0.75, 0.25, 0.45), Vec3(0.03, -0.01, 0.02)},
                                          {Vec3(0.60, -0.55, 0.30), Vec3(0.0, 0.02, -0.03)}};
  int k = 0;
  for (const auto& [cam, offset] : setups) {
    const RenderedSet set = renderSet("calcap_fk" + std::to_string(k), cam, offset, 14, true, 17 + k);
    ++k;
    const std::string out = set.dir + "/calib.yaml";
    char off[128];
    std::snprintf(off, sizeof off, "%.17g,%.17g,%.17g", offset.x(), offset.y(), offset.z());
    const auto r = test::runApp("calibrate --captures " + q(set.dir) + " --joints " + q(set.joints) +
                                " --marker-offset " + off + " --json --out " + q(out));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    const auto& list = j["captures"]["list"];
    ASSERT_EQ(list.size(), set.marker_torso.size());
    const Pose T_camera_torso = set.T_torso_camera.inverse();
    for (std::size_t i = 0; i < list.size(); ++i) {
      const auto& c = list[i];
      // FK of the logged joints + offset is the point the test placed the marker at.
      const Vec3 torso(c["torso_m"][0].get<double>(), c["torso_m"][1].get<double>(), c["torso_m"][2].get<double>());
      EXPECT_LT((torso - set.marker_torso[i]).norm(), 1e-9) << c;
      EXPECT_EQ(c["used"].get<bool>(), bool(set.in_view[i])) << c;
      if (!set.in_view[i]) {
        EXPECT_NE(c["reason"].get<std::string>().find("not in view"), std::string::npos) << c;
        continue;
      }
      // The found centre is the true sphere centre in the camera frame.
      const Vec3 cam_pt(c["camera_m"][0].get<double>(), c["camera_m"][1].get<double>(), c["camera_m"][2].get<double>());
      EXPECT_LT((cam_pt - T_camera_torso * set.marker_torso[i]).norm(), 0.003) << c;
    }
    const calibration::Similarity L = calibration::loadCalibration(out);
    const Eigen::Quaterniond R_true(set.T_torso_camera.linear());
    EXPECT_LT(radToDeg(calibration::rotationDistance(L.rotation, R_true)), 0.3);
    EXPECT_LT((L.translation - set.T_torso_camera.translation()).norm(), 0.004);
    EXPECT_NEAR(L.scale, 1.0, 4e-3);
    // The skipped capture is in the file with its reason, and every input file name.
    const YAML::Node y = YAML::LoadFile(out);
    EXPECT_EQ(y["captures"]["skipped"].as<int>(), 1);
    const YAML::Node last = y["captures"]["list"][list.size() - 1];
    EXPECT_FALSE(last["used"].as<bool>());
    EXPECT_NE(last["reason"].as<std::string>().find("not in view"), std::string::npos);
    EXPECT_EQ(y["inputs"].size(), list.size() + 1);
    EXPECT_EQ(y["inputs"][0].as<std::string>(), set.joints);
    fs::remove_all(set.dir);
  }
}

TEST(CaptureMode, FoundCentreIsTheSphereCentreNotTheVisibleCentroid) {
  // Seeded marker positions in front of a camera: the fit is within 2 mm of the truth; the visible centroid is
  // about 2/3 r (13 mm) nearer the camera, so the test tells the two apart.
  workflow::MarkerSettings ms;
  ms.radius_m = kRadius;
  ms.hsv = perception::parseHsvRange(workflow::kDefaultMarkerHsv, "test");
  Rng rng(3);
  const Pose T = perception::lookAtCamera(Vec3(0.80, -0.10, 0.40), Vec3(0.17, -0.10, -0.02));
  for (int i = 0; i < 20; ++i) {
    const Vec3 p(rng.uniform(0.08, 0.25), rng.uniform(-0.28, 0.05), rng.uniform(0.0, 0.25));
    const perception::Capture cap = perception::renderScene(markerScene(T, p), rng);
    const auto fit = workflow::findMarker(cap.cloud, ms);
    ASSERT_TRUE(fit.ok()) << fit.message();
    const Vec3 truth = T.inverse() * p;
    EXPECT_LT((fit->center - truth).norm(), 0.002) << i;
    EXPECT_GT((fit->centroid - truth).norm(), 0.008) << i;
    EXPECT_LT(fit->rms_m, 0.004);
  }
}

// -------------------------------------------------------------------------------------- the shipped set

struct ShippedCapture {
  std::string file;
  Vec3 marker_torso;
  Pose T_torso_camera;
  bool in_view = false;
};

// The truth of calib/captures: each capture's scene YAML, read through the simulator's own scene loader.
std::vector<ShippedCapture> shippedTruth() {
  std::vector<ShippedCapture> v;
  const std::string dir = test::sourceDir() + "/calib/captures";
  const JointLog log = calibration::readJointLog(dir + "/joints.csv");
  for (const auto& e : log.entries) {
    ShippedCapture c;
    c.file = e.capture;
    const perception::Scene s = perception::loadScene(dir + "/" + fs::path(e.capture).stem().string() + ".yaml");
    c.T_torso_camera = s.T_torso_camera;
    for (const auto& o : s.objects)
      if (o.target) c.marker_torso = o.T_torso_object.translation();
    const Vec3 cam = s.T_torso_camera.inverse() * c.marker_torso;
    const double u = s.camera.fx * cam.x() / cam.z() + s.camera.cx, w = s.camera.fy * cam.y() / cam.z() + s.camera.cy;
    c.in_view = cam.z() > s.camera.min_range_m && u >= 0 && u < s.camera.width && w >= 0 && w < s.camera.height;
    v.push_back(c);
  }
  return v;
}

TEST(ShippedCaptureSet, RecoversTheSimulatorsCameraPose) {
  // Tolerances. Each marker centre comes from a sphere fit over 500-1000 points with about 1 mm of noise each
  // (fit RMS), so its own error is a few tenths of a millimetre (measured 0.04-0.32 mm); 1 mm leaves 3x margin
  // and is still far below the 13 mm by which the visible centroid misses the centre. The pose from 14 such
  // points spread over ~0.25 m is held to the issue's goals for 10-20 Kinect points, 0.1 deg and 2 mm (measured:
  // 0.010 deg, 0.24 mm), and a scale within 1e-3.
  const auto truth = shippedTruth();
  ASSERT_GE(truth.size(), 12u);
  const std::string dir = test::makeTempDir("calcap_shipped");
  const std::string src = test::sourceDir() + "/calib/captures";
  const auto r = test::runApp("calibrate --captures " + q(src) + " --joints " + q(src + "/joints.csv") +
                              " --marker-offset 0.03,0,0 --marker-radius 0.02 --json --out " + q(dir + "/calib.yaml"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const auto& list = j["captures"]["list"];
  ASSERT_EQ(list.size(), truth.size());
  int used = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const auto& c = list[i];
    EXPECT_EQ(c["file"], truth[i].file);
    EXPECT_EQ(c["used"].get<bool>(), truth[i].in_view) << c;
    const Vec3 torso(c["torso_m"][0].get<double>(), c["torso_m"][1].get<double>(), c["torso_m"][2].get<double>());
    EXPECT_LT((torso - truth[i].marker_torso).norm(), 1e-6) << c;  // the YAML holds 9 decimals
    if (!c["used"].get<bool>()) {
      EXPECT_NE(c["reason"].get<std::string>().find("not in view"), std::string::npos) << c;
      continue;
    }
    ++used;
    const Vec3 cam(c["camera_m"][0].get<double>(), c["camera_m"][1].get<double>(), c["camera_m"][2].get<double>());
    const double err = (cam - truth[i].T_torso_camera.inverse() * truth[i].marker_torso).norm();
    std::printf("%s: marker centre error %.3f mm (%d points, fit RMS %.3f mm)\n", truth[i].file.c_str(), 1e3 * err,
                c["marker_points"].get<int>(), 1e3 * c["fit_rms_m"].get<double>());
    EXPECT_LT(err, 0.001) << c;
  }
  EXPECT_GE(used, 12);
  EXPECT_LT(used, static_cast<int>(truth.size()));  // the set ships one out-of-view capture
  const Pose& T_true = truth[0].T_torso_camera;
  for (const auto& t : truth) ASSERT_TRUE(t.T_torso_camera.isApprox(T_true, 1e-12));
  for (const std::string& file : {dir + "/calib.yaml", test::sourceDir() + "/calib/calib.yaml"}) {
    const calibration::Similarity L = calibration::loadCalibration(file);
    const double rot_deg = radToDeg(calibration::rotationDistance(L.rotation, Eigen::Quaterniond(T_true.linear())));
    const double trans_mm = 1e3 * (L.translation - T_true.translation()).norm();
    std::printf("%s: rotation error %.4f deg, translation error %.3f mm, scale %.6f\n", file.c_str(), rot_deg,
                trans_mm, L.scale);
    EXPECT_LT(rot_deg, 0.1) << file;
    EXPECT_LT(trans_mm, 2.0) << file;
    EXPECT_NEAR(L.scale, 1.0, 1e-3) << file;
  }
  // The shipped calibration was made from these captures (scripts/make-calib-set.sh).
  const YAML::Node shipped = YAML::LoadFile(test::sourceDir() + "/calib/calib.yaml");
  ASSERT_TRUE(shipped["captures"]) << "calib/calib.yaml was not made by the capture mode";
  EXPECT_EQ(shipped["captures"]["list"].size(), truth.size());
  fs::remove_all(dir);
}

// ------------------------------------------------------------------------------------------ bad input

TEST(CaptureMode, BadInputExitsWith2NamingFileAndLineAndWritesNothing) {
  const RenderedSet set = renderSet("calcap_bad", Vec3(0.8, -0.1, 0.4), Vec3(0.03, 0, 0), 5, false, 5);
  const std::string out = set.dir + "/out.yaml";
  auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(set.dir + "/" + name) << text;
    return set.dir + "/" + name;
  };
  std::string good;
  {
    std::ifstream in(set.joints);
    good.assign(std::istreambuf_iterator<char>(in), {});
  }
  const std::string missing = write("missing.csv", good + "nope.pcd,0,0,0,0.5\n");
  const std::string badnum = write("badnum.csv", good.substr(0, good.find('\n') + 1) + "cap0.pcd,0,0,zero,0.5\n");
  const std::string limits = write("limits.csv", good.substr(0, good.find('\n') + 1) + "cap0.pcd,0,0,0,2.5\n");
  const std::string corrupt = write("corrupt.csv", good.substr(0, good.find('\n') + 1) + "junk.pcd,0,0,0,0.5\n");
  write("junk.pcd", "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\n");
  const std::string base = " --out " + q(out);
  const std::pair<std::string, std::string> cases[] = {
      {"calibrate --captures " + q(set.dir + "/nodir") + " --joints " + q(set.joints), R"(nodir: no such file or folder)"},
      {"calibrate --captures " + q(set.dir) + " --joints " + q(missing), R"(missing\.csv:7:1 \(capture\): 'nope\.pcd')"},
      {"calibrate --captures " + q(set.dir) + " --joints " + q(badnum), R"(badnum\.csv:2:4 \(elbow_yaw_rad\): 'zero')"},
      {"calibrate --captures " + q(set.dir) + " --joints " + q(limits), R"(limits\.csv:2:5 \(elbow_roll\): .*limits)"},
      {"calibrate --captures " + q(set.dir) + " --joints " + q(corrupt), R"(junk\.pcd)"},
      {"calibrate --captures " + q(set.dir) + " --joints " + q(set.dir + "/none.csv"), R"(none\.csv)"},
      {"calibrate --captures " + q(set.dir) + " --joints " + q(set.joints) + " --marker-offset 1,2", "--marker-offset"},
      {"calibrate --captures " + q(set.dir) + " --joints " + q(set.joints) + " --marker-offset 1,x,2", "--marker-offset"},
      {"calibrate --captures " + q(set.dir) + " --joints " + q(set.joints) + " --marker-hsv 1:2", "--marker-hsv"},
      {"calibrate --captures " + q(set.dir) + " --joints " + q(set.joints) + " --marker-radius 0", "--marker-radius"},
      {"calibrate --captures " + q(set.dir) + " --joints " + q(set.joints) + " --arm middle", "--arm"},
      {"calibrate --captures " + q(set.dir) + " --joints " + q(set.joints) + " --min-captures 2", "--min-captures"},
      {"calibrate --captures " + q(set.dir), "--joints"},
      // Too few usable captures: a colour no capture has.
      {"calibrate --captures " + q(set.dir) + " --joints " + q(set.joints) + " --marker-hsv 100:130,100:255,40:255",
       R"(only 0 of 5 captures show the marker \(need at least 4\); cap0\.pcd: marker not in view)"},
  };
  for (const auto& [args, pattern] : cases) {
    const auto r = test::runApp(args + base);
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.err;
    EXPECT_TRUE(std::regex_search(r.err, std::regex(pattern))) << args << "\n" << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(out)) << args;
  }
  fs::remove_all(set.dir);
}

TEST(CaptureMode, StopRequestEndsCleanlyWithNothingPartial) {
  const RenderedSet set = renderSet("calcap_stop", Vec3(0.8, -0.1, 0.4), Vec3(0.03, 0, 0), 4, false, 9);
  workflow::CaptureSetInput in;
  in.folder = set.dir;
  in.joints_path = set.joints;
  in.log = calibration::readJointLog(set.joints);
  in.marker_offset_hand_m = Vec3(0.03, 0, 0);
  in.marker.hsv = perception::parseHsvRange(workflow::kDefaultMarkerHsv, "test");
  const auto stopped = workflow::collectCaptures(in, [] { return true; });
  ASSERT_FALSE(stopped.ok());
  EXPECT_EQ(stopped.status(), Status::kCancelled);
  EXPECT_NE(stopped.message().find("0 of 4"), std::string::npos) << stopped.message();
  // Progress is reported once per capture and once at the end.
  std::vector<std::size_t> seen;
  const auto cs = workflow::collectCaptures(in, {}, [&](std::size_t done, std::size_t total, const std::string&) {
    EXPECT_EQ(total, 4u);
    seen.push_back(done);
  });
  ASSERT_TRUE(cs.ok()) << cs.message();
  EXPECT_EQ(cs->pairs.size(), 4u);
  EXPECT_EQ(seen, (std::vector<std::size_t>{0, 1, 2, 3, 4}));
  fs::remove_all(set.dir);
}

}  // namespace
}  // namespace naograsp
