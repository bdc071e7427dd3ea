// Issue #13, "safe to send to a robot": every check is sampled at least at its configured resolution, a
// rejected or implausible calibration is never used silently, the defaults are the shipped configuration,
// the held object is in the collision model while carried, the trajectory starts from the current joints,
// the hand and wrist are commanded, the sent (interpolated) motion is itself checked, statuses say what
// happened, and a run's folder holds the configuration that repeats it. Truth never comes from the code
// under test: geometry from the scene's own numbers, repeated runs compared byte for byte.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "naograsp/calibration/similarity.hpp"
#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/sampling.hpp"
#include "naograsp/grasp/grasp_config.hpp"
#include "naograsp/grasp/hand_model.hpp"
#include "naograsp/workflow/grasp_run.hpp"
#include "naograsp/grasp/hand_space.hpp"
#include "naograsp/grasp/trajectory.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "naograsp/mapping/arm_collision.hpp"
#include "naograsp/perception/pcd_io.hpp"
#include "naograsp/planning/scenario.hpp"
#include "paper_scenes.hpp"
#include "test_support.hpp"

namespace naograsp {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string repo(const std::string& rel) { return test::sourceDir() + "/" + rel; }
std::string q(const std::string& s) { return "'" + s + "'"; }

// ---- 1. Sampling ------------------------------------------------------------------------------------------

TEST(EdgeSampling, PiecesNeverExceedTheResolutionAndNeverOverflow) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> log_span(-6, 1), log_res(-6, 0);
  for (int i = 0; i < 100000; ++i) {
    const double span = std::pow(10.0, log_span(rng)), res = std::pow(10.0, log_res(rng));
    const auto n = edgePieces(span, res);
    ASSERT_TRUE(n.has_value()) << span << " / " << res;
    ASSERT_GE(*n, 1);
    EXPECT_LE(span / static_cast<double>(*n), res * (1 + 1e-12)) << span << " / " << res;
    // Not oversampled either: one piece fewer would be too long.
    if (*n > 1) { EXPECT_GT(span / static_cast<double>(*n - 1), res * (1 - 1e-12)); }
  }
  // What used to overflow `static_cast<int>(ceil(span / res))` is now "no count", never a small one.
  EXPECT_FALSE(edgePieces(1.0, 1e-300).has_value());
  EXPECT_FALSE(edgePieces(1.0, 0.0).has_value());
  EXPECT_FALSE(edgePieces(1.0, -1.0).has_value());
  EXPECT_FALSE(edgePieces(std::nan(""), 0.1).has_value());
  EXPECT_FALSE(edgePieces(1.0, std::nan("")).has_value());
  EXPECT_FALSE(edgePieces(std::numeric_limits<double>::infinity(), 0.1).has_value());
  EXPECT_EQ(edgePieces(0.0, 0.1).value(), 1);
}

/// Records every joint-space motion the hand-space checker asks for.
class RecordingChecker final : public planning::StateChecker {
 public:
  explicit RecordingChecker(const kinematics::ArmModel& arm) : arm_(arm) {}
  bool isValid(const JointVector& q) const override { return arm_.withinLimits(q); }
  bool isMotionValid(const JointVector& a, const JointVector& b) const override {
    hand_steps.push_back((kinematics::handPosition(arm_, b) - kinematics::handPosition(arm_, a)).norm());
    return true;
  }
  mutable std::vector<double> hand_steps;

 private:
  kinematics::ArmModel arm_;
};

TEST(EdgeSampling, HandSpaceEdgesAreSampledAtLeastAtEveryAcceptedResolution) {
  const auto arm = kinematics::ArmModel::nao(kinematics::Side::kRight, 4);
  const auto start = grasp::defaultStartJoints(kinematics::Side::kRight);
  const grasp::HandIkMap ik(arm, start);
  std::mt19937_64 rng(3);
  // Resolutions across the whole accepted range of planner.resolution_m (validated by GraspConfig).
  std::uniform_real_distribution<double> log_res(std::log10(0.0005), std::log10(0.05));
  const Vec3 a = kinematics::handPosition(arm, start);
  const Vec3 b = a + Vec3(0.03, 0.02, 0.04);
  for (int i = 0; i < 12; ++i) {
    const double res = std::pow(10.0, log_res(rng));
    RecordingChecker rec(arm);
    const grasp::HandSpaceChecker hand(ik, rec, res, 10.0);
    JointVector sa(3), sb(3);
    sa << a.x(), a.y(), a.z();
    sb << b.x(), b.y(), b.z();
    ASSERT_TRUE(hand.isMotionValid(sa, sb)) << res;
    ASSERT_FALSE(rec.hand_steps.empty());
    double covered = 0;
    for (const double s : rec.hand_steps) {
      EXPECT_LE(s, res * (1 + 1e-6)) << "resolution " << res;
      covered += s;
    }
    EXPECT_NEAR(covered, (b - a).norm(), 1e-6) << "every piece of the edge was checked";
  }
}

TEST(EdgeSampling, EverySteppingKeyRejectsResolutionsThatWouldSkipChecks) {
  // Each key set to 1e-300 must be refused naming the key (it used to cut the checks to the edge ends).
  const std::string base = readFile(repo("grasp/grasp.yaml"));
  const std::string dir = test::makeTempDir("tiny_res");
  fs::copy_file(repo("grasp/collision.yaml"), dir + "/collision.yaml");
  const std::pair<const char*, const char*> keys[] = {{"  resolution_m: 0.004", "planner.resolution_m"},
                                                      {"  step_m: 0.02", "planner.step_m"},
                                                      {"  resolution_rad: 0.01", "check.resolution_rad"},
                                                      {"  keyframe_spacing_m: 0.01", "trajectory.keyframe_spacing_m"}};
  for (const auto& [line, key] : keys) {
    std::string text = base;
    const auto at = text.find(line);
    ASSERT_NE(at, std::string::npos) << line;
    const std::string k = std::string(line).substr(0, std::string(line).find(':') + 1);
    text.replace(at, std::strlen(line), k + " 1e-300");
    writeFileAtomic(dir + "/grasp.yaml", text);
    try {
      grasp::loadGraspConfig(dir + "/grasp.yaml");
      ADD_FAILURE() << key << " = 1e-300 was accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("1e-300"), std::string::npos) << e.what();
    }
  }
  // The collision model's motion resolution, and the perception leaf.
  writeFileAtomic(dir + "/collision.yaml", "motion_resolution_rad: 1e-300\n");
  writeFileAtomic(dir + "/grasp.yaml", base);
  EXPECT_THROW(grasp::loadGraspConfig(dir + "/grasp.yaml"), ConfigError);
  perception::PerceptionConfig pc;
  pc.voxel.leaf_size_m = 1e-300;
  EXPECT_THROW(pc.validate("p.yaml"), ConfigError);
}

TEST(EdgeSampling, ScenarioWithATinyCheckResolutionIsRefusedByPlan) {
  std::string text = readFile(repo("tests/data/scenarios/nao_right_arm_box.yaml"));
  std::stringstream in(text), out;
  for (std::string line; std::getline(in, line);)
    if (line.rfind("check_resolution", 0) != 0) out << line << "\n";
  out << "check_resolution: 1e-300\n";
  const std::string dir = test::makeTempDir("tiny_scenario");
  writeFileAtomic(dir + "/s.yaml", out.str());
  const auto r = test::runApp("plan --scenario " + q(dir + "/s.yaml") + " --out " + q(dir + "/o"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("check_resolution"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/o/result.json"));
}

TEST(EdgeSampling, TheIndependentCheckSamplesAtItsResolutionOnTheRealRun) {
  auto c = grasp::loadGraspConfig(repo("grasp/grasp.yaml"));
  c.planner.time_s = 600;
  for (const double res : {0.001, 0.0037, 0.01, 0.1}) {
    c.check.resolution_rad = res;
    const auto r = workflow::runGrasp(perception::loadPcd(repo("clouds/grasp_clear.pcd")),
                                   calibration::loadCalibration(repo("calib/calib.yaml")), c);
    ASSERT_TRUE(r.ok()) << r.message();
    EXPECT_LE(r->check.max_check_spacing_rad, res * (1 + 1e-9)) << res;
    EXPECT_GT(r->check.exact_checks, 10u);
  }
}

// ---- 2. Calibration -------------------------------------------------------------------------------------

class CalibrationUse : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = test::makeTempDir("calib_use");
    good = dir + "/calib.yaml";
    fs::copy_file(repo("calib/calib.yaml"), good);
    original = readFile(good);
  }
  std::string dir, good, original;
};

TEST_F(CalibrationUse, AFailedCalibrationLeavesOutUntouchedAndGoesOnlyWhereAskedFor) {
  // Pairs whose camera side is scaled by 1000: a perfect fit with an absurd scale.
  std::ostringstream csv;
  csv << "kx,ky,kz,rx,ry,rz\n";
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  for (int i = 0; i < 12; ++i) {
    const Vec3 p(u(rng), u(rng), 0.8 + u(rng));
    csv << p.x() / 1000 << "," << p.y() / 1000 << "," << p.z() / 1000 << "," << p.x() << "," << p.y() << "," << p.z() << "\n";
  }
  writeFileAtomic(dir + "/bad.csv", csv.str());
  const auto r = test::runApp("calibrate --pairs " + q(dir + "/bad.csv") + " --pre-rotation identity --out " + q(good));
  EXPECT_EQ(r.exit_code, 2) << r.err << r.out;
  EXPECT_NE(r.err.find("scale"), std::string::npos) << r.err;
  EXPECT_EQ(readFile(good), original) << "a failed run replaced the good calibration";
  const auto r2 = test::runApp("calibrate --pairs " + q(dir + "/bad.csv") + " --pre-rotation identity --out " + q(good) +
                               " --rejected-out " + q(dir + "/rejected.yaml"));
  EXPECT_EQ(r2.exit_code, 2);
  EXPECT_EQ(readFile(good), original);
  ASSERT_TRUE(fs::exists(dir + "/rejected.yaml"));
  EXPECT_NE(readFile(dir + "/rejected.yaml").find("accepted: false"), std::string::npos);
}

TEST_F(CalibrationUse, ConsumersRefuseRejectedOrImplausibleCalibrationsUnlessOverridden) {
  std::string rejected = original;
  const auto at = rejected.find("accepted: true");
  ASSERT_NE(at, std::string::npos);
  rejected.replace(at, 14, "accepted: false");
  writeFileAtomic(dir + "/rejected.yaml", rejected);
  std::string scaled = original;
  const auto s = scaled.find("scale: ");
  scaled.replace(s, scaled.find('\n', s) - s, "scale: 1000");
  writeFileAtomic(dir + "/scaled.yaml", scaled);
  const std::string capture = q(repo("clouds/grasp_clear.pcd"));
  for (const std::string bad : {"rejected.yaml", "scaled.yaml"}) {
    const std::string calib = q(dir + "/" + bad);
    const std::string uses[] = {"grasp " + capture + " --calib " + calib + " --out " + q(dir + "/g_" + bad),
                                "cloud " + capture + " --calib " + calib + " --json --out " + q(dir + "/c_" + bad),
                                "map " + capture + " --calib " + calib + " --out " + q(dir + "/m_" + bad + ".bt")};
    for (const auto& use : uses) {
      const auto r = test::runApp(use);
      EXPECT_EQ(r.exit_code, 2) << use << "\n" << r.err;
      EXPECT_NE(r.err.find(bad), std::string::npos) << r.err;
      EXPECT_NE(r.err.find("--allow-rejected-calib"), std::string::npos) << r.err;
    }
    EXPECT_FALSE(fs::exists(dir + "/g_" + bad + "/trajectory.json"));
    EXPECT_FALSE(fs::exists(dir + "/m_" + bad + ".bt"));
  }
  // With the override the grasp runs and says so.
  const auto r = test::runApp("grasp " + capture + " --calib " + q(dir + "/rejected.yaml") +
                              " --allow-rejected-calib --out " + q(dir + "/g_override"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json rep = json::parse(readFile(dir + "/g_override/report.json"));
  EXPECT_TRUE(rep["calibration"]["override_used"].get<bool>());
  EXPECT_FALSE(rep["calibration"]["accepted"].get<bool>());
  EXPECT_NE(r.err.find("warning"), std::string::npos);
}

// ---- 3. Defaults ----------------------------------------------------------------------------------------

TEST(GraspDefaults, TheBuiltInDefaultsAreTheShippedConfiguration) {
  auto shipped = grasp::loadGraspConfig(repo("grasp/grasp.yaml"));
  const auto defaults = grasp::defaultGraspConfig();
  const auto a = grasp::toYaml(shipped), b = grasp::toYaml(defaults);
  EXPECT_EQ(a.main, b.main);
  EXPECT_EQ(a.perception, b.perception);
  EXPECT_EQ(a.map, b.map);
  EXPECT_EQ(a.collision, b.collision);
}

TEST(GraspDefaults, GraspWithoutConfigRunsOnTheBundledObstacleScene) {
  const std::string dir = test::makeTempDir("defaults");
  const auto r = test::runApp("grasp " + q(repo("clouds/grasp_obstacle.pcd")) + " --calib " + q(repo("calib/calib.yaml")) +
                              " --out " + q(dir + "/o"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir + "/o/trajectory.json"));
}

// ---- 4. The held object -------------------------------------------------------------------------------

TEST(HeldObject, TheObjectCollidesWhereTheArmAloneDoesNotAndFastNeverSaysFreeWhenExactCollides) {
  const auto arm = kinematics::ArmModel::nao(kinematics::Side::kRight, 4);
  auto cfg = mapping::defaultArmCollisionConfig(kinematics::Side::kRight);
  const JointVector q = grasp::defaultStartJoints(kinematics::Side::kRight);
  kinematics::ArmData data(arm);
  kinematics::forwardKinematics(arm, q, data);
  const Pose T_hand = data.T_torso_link[static_cast<int>(kinematics::ArmLink::kHand)];
  // A static box 6 cm below the hand point: clear of the arm, inside a held 10 cm cube around the hand.
  mapping::Box obstacle;
  obstacle.T_torso_box.translation() = T_hand.translation() - Vec3(0, 0, 0.06);
  obstacle.half_extents = Vec3(0.05, 0.05, 0.005);
  cfg.static_boxes.push_back(obstacle);
  const mapping::ArmStateChecker alone(arm, cfg, nullptr);
  ASSERT_TRUE(alone.isValid(q)) << mapping::toString(alone.explain(q));
  mapping::HeldObject held;
  held.attached = true;
  held.half_extents = Vec3(0.05, 0.05, 0.05);
  const mapping::ArmStateChecker holding(alone, held);
  EXPECT_FALSE(holding.isValid(q));
  EXPECT_EQ(holding.explain(q), mapping::CollisionKind::kStaticBox);
  // The fast checker's cover of the held box is conservative on random states.
  mapping::ArmCollisionConfig with = cfg;
  with.held = held;
  const mapping::FastArmChecker fast(arm, with, nullptr);
  const mapping::FclArmChecker exact(arm, with, nullptr);
  std::mt19937_64 rng(5);
  int exact_hits = 0;
  for (int i = 0; i < 3000; ++i) {
    JointVector s(4);
    for (int j = 0; j < 4; ++j)
      s[j] = std::uniform_real_distribution<double>(arm.lowerLimits()[j], arm.upperLimits()[j])(rng);
    const bool exact_free = exact.isFree(s);
    exact_hits += !exact_free;
    if (!exact_free) { ASSERT_NE(fast.classify(s), mapping::FastVerdict::kFree) << s.transpose(); }
  }
  EXPECT_GT(exact_hits, 100);
}

TEST(HeldObject, TheGraspRunCarriesTheObjectFromGraspToRelease) {
  auto c = grasp::loadGraspConfig(repo("grasp/grasp.yaml"));
  c.grasp.mode = grasp::GraspMode::kCentre;  // the paper's grasp: the perceived box is what is held
  c.place_on_table = false;
  c.planner.time_s = 600;
  const auto r = workflow::runGrasp(test::paperGraspScene("grasp_obstacle"),
                                 calibration::loadCalibration(repo("calib/calib.yaml")), c);
  ASSERT_TRUE(r.ok()) << r.message();
  ASSERT_TRUE(r->held.attached);
  // The held box at p2 is the perceived target box (torso frame) without its bottom layer (2 x the table
  // band, which touches the table when the fingers close), carried rigidly with the hand.
  const auto arm = kinematics::ArmModel::nao(c.side, 4);
  kinematics::ArmData data(arm);
  bool carried = false, released = false;
  for (std::size_t k = 0; k < r->trajectory.size(); ++k) {
    if (r->trajectory.labels[k] == "p2") {
      kinematics::forwardKinematics(arm, r->trajectory.joints[k], data);
      const auto box = mapping::heldBox(r->held, data.T_torso_link[static_cast<int>(kinematics::ArmLink::kHand)]);
      const Vec3 shift = box.T_torso_box.translation() - r->target_box_torso.T_torso_box.translation();
      EXPECT_NEAR(shift.norm(), workflow::kTableBandM, 1e-9);
      EXPECT_GT(shift.dot(r->table.normal), 0.99 * workflow::kTableBandM) << "the bottom is cut, not the top";
      EXPECT_NEAR((box.half_extents - r->target_box_torso.half_extents).norm(), workflow::kTableBandM, 1e-9);
    }
    if (r->trajectory.carrying[k]) carried = true;
    if (carried && r->trajectory.labels[k] == "p4_open") released = true;
  }
  EXPECT_TRUE(carried);
  EXPECT_TRUE(released);
  // Re-check the carried keyframes with a fresh exact checker holding the object.
  mapping::ArmCollisionConfig cc = c.collision;
  cc.safety_margin_m *= 0.5;
  const mapping::FclArmChecker plain(arm, cc, r->map.get());
  cc.held = r->held;
  const mapping::FclArmChecker holding(arm, cc, r->map.get());
  const auto check = grasp::checkTrajectory(r->trajectory, r->start_joints, arm, plain, 0.005, &holding);
  EXPECT_TRUE(check.ok()) << check.first_problem;
}

// ---- 5, 6. Current joints, hand and wrist -------------------------------------------------------------

TEST(RobotOutput, TheTrajectoryStartsFromTheCurrentJointsAndCommandsHandAndWrist) {
  const std::string dir = test::makeTempDir("current");
  const auto r = test::runApp("grasp " + q(repo("clouds/grasp_obstacle.pcd")) + " --calib " + q(repo("calib/calib.yaml")) +
                              " --joints-deg 0 -76 0 30 10 --out " + q(dir + "/o"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json traj = json::parse(readFile(dir + "/o/trajectory.json"));
  const auto names = traj["names"].get<std::vector<std::string>>();
  ASSERT_EQ(names.size(), 6u);
  EXPECT_EQ(names[4], "RWristYaw");
  EXPECT_EQ(names[5], "RHand");
  // First CSV row: the given current joints (not the capture-time pose).
  std::stringstream csv(readFile(dir + "/o/trajectory.csv"));
  std::string header, first;
  std::getline(csv, header);
  std::getline(csv, first);
  EXPECT_EQ(header, "time_s,RShoulderPitch,RShoulderRoll,RElbowYaw,RElbowRoll,RWristYaw,RHand");
  std::vector<double> v;
  std::stringstream fs_(first);
  for (std::string cell; std::getline(fs_, cell, ',');) v.push_back(std::stod(cell));
  ASSERT_EQ(v.size(), 7u);
  EXPECT_NEAR(v[1], 0.0, 1e-9);
  EXPECT_NEAR(v[2], degToRad(-76.0), 1e-9);
  EXPECT_NEAR(v[4], degToRad(30.0), 1e-9);
  // The first interval obeys the velocity limits from the current joints.
  const auto times = traj["timeLists"][0].get<std::vector<double>>();
  const auto arm = kinematics::ArmModel::nao(kinematics::Side::kRight, 4);
  for (int j = 0; j < 4; ++j) {
    const double a0 = traj["angleLists"][j][0].get<double>();
    EXPECT_LE(std::abs(a0 - v[1 + j]) / times[0], arm.velocityLimits()[j] * (1 + 1e-9));
  }
  // Hand: open before the approach p1 -> p2 starts, closed at p2, open again at p4.
  const json rep = json::parse(readFile(dir + "/o/report.json"));
  EXPECT_FALSE(rep["current_joints"]["assumed"].get<bool>());
  EXPECT_EQ(rep["segments"][0]["from"], "current");
  double t_p1 = -1, t_p2 = -1, t_closed = -1, t_p4 = -1;
  for (const auto& w : traj["waypoints"]) {
    const double t = w["time_s"].get<double>();
    if (w["label"] == "p1") t_p1 = t;
    if (w["label"] == "p2") t_p2 = t;
    if (w["label"] == "p2_closed") t_closed = t;
    if (w["label"] == "p4") t_p4 = t;
  }
  ASSERT_GT(t_p1, 0);
  const auto hand_t = traj["timeLists"][5].get<std::vector<double>>();
  const auto hand_v = traj["angleLists"][5].get<std::vector<double>>();
  // Keys: open, still open on arrival at p2, closed when the arm leaves p2, still closed on arrival at p4,
  // open (angleInterpolation moves between keys: without the hold keys the hand would move all the way).
  ASSERT_EQ(hand_t.size(), 5u);
  EXPECT_EQ(hand_v, (std::vector<double>{1.0, 1.0, 0.0, 0.0, 1.0}));
  EXPECT_LE(hand_t[0], t_p2 - 1e-9);  // open before the arm arrives at the object
  EXPECT_NEAR(hand_t[1], t_p2, 1e-9);  // closing starts at p2 ...
  EXPECT_NEAR(hand_t[2], t_closed, 1e-9);
  EXPECT_NEAR(hand_t[3], t_p4, 1e-9);  // opening starts at p4
  EXPECT_GT(hand_t[4], t_p4);
  // Wrist held at the 4-DOF model's value for the whole run.
  for (const auto& w : traj["angleLists"][4]) EXPECT_EQ(w.get<double>(), 0.0);
}

TEST(RobotOutput, WithoutCurrentJointsTheReportSaysWhichWereAssumed) {
  const std::string dir = test::makeTempDir("assumed");
  const auto r = test::runApp("grasp " + q(repo("clouds/grasp_clear.pcd")) + " --calib " + q(repo("calib/calib.yaml")) +
                              " --out " + q(dir + "/o"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json rep = json::parse(readFile(dir + "/o/report.json"));
  EXPECT_TRUE(rep["current_joints"]["assumed"].get<bool>());
  EXPECT_NE(rep["current_joints"]["source"].get<std::string>().find("start_joints_deg"), std::string::npos);
  const auto cfg = grasp::defaultGraspConfig();
  for (int i = 0; i < 4; ++i)
    EXPECT_NEAR(rep["current_joints"]["arm_deg"][i].get<double>(), radToDeg(cfg.start_joints[i]), 1e-9);
}

// ---- 7. The sent motion --------------------------------------------------------------------------------

TEST(SentMotion, MonotoneBetweenKeyframesAndAtMostOneAndAHalfTimesTheStraightSpeed) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1), dt(0.05, 0.5);
  for (int trial = 0; trial < 200; ++trial) {
    grasp::JointTrajectory traj;
    const int n = 2 + trial % 12;
    JointVector start = JointVector::Zero(4);
    double t = 0;
    JointVector q = start;
    for (int k = 0; k < n; ++k) {
      t += dt(rng);
      // Some keyframes repeat the previous one (a hold), as at p2 while the hand closes.
      if (k % 4 != 3)
        for (int j = 0; j < 4; ++j) q[j] += 0.3 * u(rng);
      traj.times_s.push_back(t);
      traj.joints.push_back(q);
      traj.labels.push_back("");
    }
    const auto m = grasp::sentTangents(traj, start);
    JointVector qs, dqs;
    for (int k = 0; k < n; ++k) {
      const JointVector& a = k == 0 ? start : traj.joints[k - 1];
      const JointVector& b = traj.joints[k];
      const double t0 = k == 0 ? 0.0 : traj.times_s[k - 1], h = traj.times_s[k] - t0;
      for (int i = 0; i <= 50; ++i) {
        grasp::interpolate(traj, start, m, t0 + h * i / 50.0, qs, dqs);
        for (int j = 0; j < 4; ++j) {
          const double lo = std::min(a[j], b[j]), hi = std::max(a[j], b[j]);
          ASSERT_GE(qs[j], lo - 1e-12) << "overshoot, trial " << trial;
          ASSERT_LE(qs[j], hi + 1e-12) << "overshoot, trial " << trial;
          ASSERT_LE(std::abs(dqs[j]), 1.5 * std::abs(b[j] - a[j]) / h + 1e-9) << "trial " << trial;
        }
      }
      // It passes through the keyframes.
      grasp::interpolate(traj, start, m, traj.times_s[k], qs, dqs);
      ASSERT_LT((qs - b).cwiseAbs().maxCoeff(), 1e-12);
    }
  }
}

TEST(SentMotion, TheRunsSentMotionIsWithinTheVelocityLimitsAndTheBezierKeysReproduceIt) {
  const std::string dir = test::makeTempDir("sent");
  const auto r = test::runApp("grasp " + q(repo("clouds/grasp_obstacle.pcd")) + " --calib " + q(repo("calib/calib.yaml")) +
                              " --out " + q(dir + "/o"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json rep = json::parse(readFile(dir + "/o/report.json"));
  EXPECT_TRUE(rep["checks"]["sent_motion_checked"].get<bool>());
  EXPECT_LE(rep["checks"]["max_sent_velocity_ratio"].get<double>(), 1.0);
  // Evaluate the Bezier control points as NAOqi does (cubic Bezier in time and angle) and compare with
  // the straight keyframes: it passes through every key and stays between neighbours.
  const json traj = json::parse(readFile(dir + "/o/trajectory.json"));
  const auto& cps = traj["bezier"]["controlPoints"];
  const auto& times = traj["bezier"]["times"];
  for (std::size_t j = 0; j < 4; ++j) {
    for (std::size_t k = 1; k < times[j].size(); ++k) {
      const double t0 = times[j][k - 1], t1 = times[j][k];
      const double a0 = cps[j][k - 1][0], a1 = cps[j][k][0];
      const double c0t = t0 + cps[j][k - 1][2][1].get<double>(), c0a = a0 + cps[j][k - 1][2][2].get<double>();
      const double c1t = t1 + cps[j][k][1][1].get<double>(), c1a = a1 + cps[j][k][1][2].get<double>();
      EXPECT_NEAR(c0t, t0 + (t1 - t0) / 3, 1e-9);
      EXPECT_NEAR(c1t, t1 - (t1 - t0) / 3, 1e-9);
      for (int i = 0; i <= 20; ++i) {
        const double s = i / 20.0, w0 = (1 - s) * (1 - s) * (1 - s), w1 = 3 * s * (1 - s) * (1 - s),
                     w2 = 3 * s * s * (1 - s), w3 = s * s * s;
        const double ang = w0 * a0 + w1 * c0a + w2 * c1a + w3 * a1;
        EXPECT_GE(ang, std::min(a0, a1) - 1e-9);
        EXPECT_LE(ang, std::max(a0, a1) + 1e-9);
      }
    }
  }
}

// ---- 8. Statuses ----------------------------------------------------------------------------------------

TEST(GraspStatus, PerceptionFailuresKeepTheirOwnStatus) {
  // A cloud with no plane at all: perception says why, and the run passes its status on.
  perception::Cloud cloud;
  for (int i = 0; i < 2000; ++i) {
    perception::Xyz p{float(0.001 * (i % 7)), float(0.3 * std::sin(i)), float(1.0 + 0.5 * std::cos(i * 1.3))};
    cloud.xyz.push_back(p);
    cloud.rgba.push_back(0xFFC81414u);
  }
  cloud.width = static_cast<std::uint32_t>(cloud.xyz.size());
  cloud.height = 1;
  const auto c = grasp::defaultGraspConfig();
  const auto direct = perception::runPipeline(cloud, c.perception);
  ASSERT_FALSE(direct.ok());
  const auto r = workflow::runGrasp(cloud, calibration::loadCalibration(repo("calib/calib.yaml")), c);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status(), direct.status());
  EXPECT_NE(r.message().find(direct.message()), std::string::npos);
}

TEST(GraspStatus, ConfigErrorsExitTwoAndNoPathExitsThree) {
  const std::string dir = test::makeTempDir("status");
  fs::copy_file(repo("grasp/collision.yaml"), dir + "/collision.yaml");
  std::string text = readFile(repo("grasp/grasp.yaml"));
  text.replace(text.find("  iterations: 3000"), 18, "  iterations: 1");
  writeFileAtomic(dir + "/one.yaml", text);
  const auto r = test::runApp("grasp " + q(repo("clouds/grasp_obstacle.pcd")) + " --calib " + q(repo("calib/calib.yaml")) +
                              " --config " + q(dir + "/one.yaml") + " --out " + q(dir + "/o"));
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("no collision-free"), std::string::npos) << r.err;
  const auto bad = test::runApp("grasp " + q(repo("clouds/grasp_obstacle.pcd")) + " --calib " + q(repo("calib/calib.yaml")) +
                                " --joints-deg 500 0 0 30 --out " + q(dir + "/o"));
  EXPECT_EQ(bad.exit_code, 2) << bad.err;
  EXPECT_NE(bad.err.find("--joints-deg"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(dir + "/o"));
}

// ---- 9, 10. The effective configuration ---------------------------------------------------------------

TEST(EffectiveConfig, TheRunFolderRepeatsTheRunExactly) {
  const std::string dir = test::makeTempDir("repeat");
  const std::string common = "grasp " + q(repo("clouds/grasp_obstacle.pcd")) + " --calib " + q(repo("calib/calib.yaml"));
  const auto a = test::runApp(common + " --config " + q(repo("grasp/grasp.yaml")) + " --seed 4 --out " + q(dir + "/a"));
  ASSERT_EQ(a.exit_code, 0) << a.err;
  ASSERT_TRUE(fs::exists(dir + "/a/config.yaml"));
  const auto b = test::runApp(common + " --config " + q(dir + "/a/config.yaml") + " --out " + q(dir + "/b"));
  ASSERT_EQ(b.exit_code, 0) << b.err;
  EXPECT_EQ(readFile(dir + "/a/trajectory.json"), readFile(dir + "/b/trajectory.json"));
  EXPECT_EQ(readFile(dir + "/a/config.yaml"), readFile(dir + "/b/config.yaml"));
  EXPECT_NE(readFile(dir + "/a/config.yaml").find("seed: 4"), std::string::npos);
}

TEST(EffectiveConfig, TheExclusionMarginIsOneSetting) {
  const std::string dir = test::makeTempDir("margin");
  writeFileAtomic(dir + "/map.yaml", "exclude_margin_m: 0.03\n");
  writeFileAtomic(dir + "/a.yaml", "map_config: map.yaml\n");
  EXPECT_DOUBLE_EQ(grasp::loadGraspConfig(dir + "/a.yaml").map.exclude_margin_m, 0.03);
  writeFileAtomic(dir + "/b.yaml", "map_config: map.yaml\nexclude_margin_m: 0.01\n");
  EXPECT_DOUBLE_EQ(grasp::loadGraspConfig(dir + "/b.yaml").map.exclude_margin_m, 0.01);
}

}  // namespace
}  // namespace naograsp

namespace naograsp {
namespace {

// The hand's own solids (ArmCollisionConfig::hand_solids, issue #25): NAO's open thumb reaches about 50 mm from
// the wrist-hand axis, outside the 28 mm hand capsule. A small static box beside the open thumb tip at the start pose
// is missed by the capsules and found with the hand model's solids; the fast checker stays conservative; and
// every state the exact checker calls free has the thumb's capsule (sampled every mm, an independent measure)
// outside the box grown by nothing less than zero.
TEST(HandSolids, TheOpenThumbOutsideTheCapsuleIsSeenAndTheFastCoverStaysConservative) {
  const auto arm = kinematics::ArmModel::nao(kinematics::Side::kRight, 4);
  auto cfg = mapping::defaultArmCollisionConfig(kinematics::Side::kRight);
  const JointVector q = grasp::defaultStartJoints(kinematics::Side::kRight);
  kinematics::ArmData data(arm);
  kinematics::forwardKinematics(arm, q, data);
  const Pose T_hand = data.T_torso_link[static_cast<int>(kinematics::ArmLink::kHand)];
  const auto open = grasp::HandModel::nao(kinematics::Side::kRight).approachSolids();
  const mapping::Capsule thumb_tip = grasp::placed(open, T_hand).phalanges[std::size_t(grasp::phalanxIndex(grasp::Digit::kThumb, 1))];
  // A 4 mm cube 5 mm beyond the thumb tip, away from the hand capsule's axis.
  const auto caps = mapping::armCapsules(arm, cfg, q);
  const Vec3 foot = caps[2].a + (caps[2].b - caps[2].a) * std::clamp((thumb_tip.b - caps[2].a).dot(caps[2].b - caps[2].a) /
                                                                        (caps[2].b - caps[2].a).squaredNorm(), 0.0, 1.0);
  mapping::Box plate;
  plate.T_torso_box.translation() = thumb_tip.b + (thumb_tip.b - foot).normalized() * 0.005;
  plate.half_extents = Vec3(0.002, 0.002, 0.002);
  cfg.static_boxes.push_back(plate);
  ASSERT_GT(mapping::distancePointSegment(thumb_tip.b, caps[2].a, caps[2].b), caps[2].radius)
      << "the thumb tip is inside the hand capsule: the test would not show anything";
  const mapping::FclArmChecker alone(arm, cfg, nullptr);
  EXPECT_TRUE(alone.isFree(q)) << mapping::toString(alone.check(q));
  auto with = cfg;
  for (const auto& b : grasp::boundingBoxes(open)) with.hand_solids.push_back({true, b.T_torso_box, b.half_extents});
  const mapping::FclArmChecker exact(arm, with, nullptr);
  EXPECT_EQ(exact.check(q), mapping::CollisionKind::kStaticBox);
  // Random states: the fast cover never says free where FCL finds a hand solid's contact, and where FCL says
  // free the thumb's and fingers' capsules are clear of the plate (their boxes hold them, grown by the margin).
  with.static_boxes.back().half_extents = Vec3(0.04, 0.04, 0.01);
  with.static_boxes.back().T_torso_box.translation() = T_hand.translation() - Vec3(0, 0, 0.05);
  const mapping::FastArmChecker fast(arm, with, nullptr);
  const mapping::FclArmChecker exact2(arm, with, nullptr);
  const mapping::Box& box = with.static_boxes.back();
  std::mt19937_64 rng(7);
  int hits = 0, free_checked = 0;
  for (int i = 0; i < 3000; ++i) {
    JointVector s(4);
    for (int j = 0; j < 4; ++j)
      s[j] = std::uniform_real_distribution<double>(arm.lowerLimits()[j], arm.upperLimits()[j])(rng);
    const bool free = exact2.isFree(s);
    hits += !free;
    if (!free) {
      ASSERT_NE(fast.classify(s), mapping::FastVerdict::kFree) << s.transpose();
      continue;
    }
    ++free_checked;
    kinematics::forwardKinematics(arm, s, data);
    const auto solids = grasp::placed(open, data.T_torso_link[static_cast<int>(kinematics::ArmLink::kHand)]);
    for (const auto& c : solids.phalanges)
      for (int k = 0; k <= 20; ++k)
        ASSERT_GT(mapping::distancePointBox(c.a + (c.b - c.a) * (k / 20.0), box), c.radius - 1e-9) << s.transpose();
  }
  EXPECT_GT(hits, 100);
  EXPECT_GT(free_checked, 100);
}

}  // namespace
}  // namespace naograsp
