// End-to-end tests of the grasp run on the shipped simulated scenes (clouds/grasp_*.pcd, with known truth)
// and the shipped calibration (calib/calib.yaml, produced by our own calibration tool), plus the command's
// bad-input handling. Truth comes from the simulator's JSON, never from the code under test.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <nlohmann/json.hpp>

#include "naograsp/calibration/similarity.hpp"
#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/rng.hpp"
#include "naograsp/core/sampling.hpp"
#include "naograsp/workflow/grasp_run.hpp"
#include "naograsp/grasp/hand_space.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "naograsp/mapping/geometry.hpp"
#include "naograsp/perception/pcd_io.hpp"
#include "test_support.hpp"

namespace naograsp {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string repo(const std::string& rel) { return test::sourceDir() + "/" + rel; }

struct Truth {
  Vec3 target_center = Vec3::Zero();
  std::vector<mapping::Box> obstacles;
};

Truth loadTruth(const std::string& path) {
  const json j = json::parse(readFile(path));
  Truth t;
  for (const auto& o : j["objects"]) {
    const auto c = o["center_torso_m"];
    const Vec3 center(c[0], c[1], c[2]);
    if (o["target"].get<bool>()) t.target_center = center;
    if (o["role"] == "obstacle") {
      mapping::Box b;
      b.T_torso_box.translation() = center;
      const auto s = o["size_m"];
      b.half_extents = 0.5 * Vec3(s[0], s[1], s[2]);
      t.obstacles.push_back(b);
    }
  }
  return t;
}

double segmentBoxDistance(const Vec3& a, const Vec3& b, const mapping::Box& box, int samples = 400) {
  double d = 1e9;
  for (int i = 0; i <= samples; ++i) d = std::min(d, mapping::distancePointBox(a + (b - a) * (double(i) / samples), box));
  return d;
}

class GraspRunTest : public ::testing::Test {
 protected:
  // The shipped config, with the time cap lifted so that only the iteration budget ends a search: results
  // then do not depend on the machine's speed (sanitizer builds are several times slower).
  static grasp::GraspConfig config() {
    auto c = grasp::loadGraspConfig(repo("grasp/grasp.yaml"));
    c.planner.time_s = 600.0;
    return c;
  }
  static Result<workflow::GraspRun> run(const std::string& scene, const grasp::GraspConfig& c) {
    return workflow::runGrasp(perception::loadPcd(repo("clouds/" + scene + ".pcd")),
                           calibration::loadCalibration(repo("calib/calib.yaml")), c);
  }
};

TEST_F(GraspRunTest, ClearSceneIsStraightAndReachesTheTrueCentre) {
  const auto c = config();
  const auto r = run("grasp_clear", c);
  ASSERT_TRUE(r.ok()) << r.message();
  const Truth truth = loadTruth(repo("clouds/grasp_clear.truth.json"));
  for (const auto& s : r->segments) EXPECT_TRUE(s.straight_free) << s.from << " -> " << s.to;
  // The hand at p2, by FK of the trajectory's joints, within 5 mm of the true object centre.
  const auto arm = kinematics::ArmModel::nao(c.side, 4);
  bool found = false;
  for (std::size_t k = 0; k < r->trajectory.size(); ++k) {
    if (r->trajectory.labels[k] != "p2") continue;
    found = true;
    const Vec3 hand = kinematics::handPosition(arm, r->trajectory.joints[k]);
    EXPECT_LT((hand - truth.target_center).norm(), 0.005) << "hand " << hand.transpose();
  }
  EXPECT_TRUE(found);
  EXPECT_TRUE(r->check.ok()) << r->check.first_problem;
}

TEST_F(GraspRunTest, ObstacleSceneDetoursAndEverySamplePassesAnIndependentCheck) {
  const auto c = config();
  const auto r = run("grasp_obstacle", c);
  ASSERT_TRUE(r.ok()) << r.message();
  const Truth truth = loadTruth(repo("clouds/grasp_obstacle.truth.json"));
  ASSERT_EQ(truth.obstacles.size(), 1u);
  const auto& first = r->segments.at(0);
  const Vec3 p0 = r->waypoints[0].position, p1 = r->waypoints[1].position;
  // Ground truth: the straight hand path p0 -> p1 passes through the obstacle (hand radius from the config).
  const double hand_r = c.collision.hand_radius_m;
  EXPECT_LT(segmentBoxDistance(p0, p1, truth.obstacles[0]), hand_r);
  EXPECT_FALSE(first.straight_free);
  EXPECT_TRUE(first.planned);
  // The planned hand path keeps the hand clear of the true obstacle box.
  for (std::size_t i = 1; i < first.hand_path.size(); ++i)
    ASSERT_GT(segmentBoxDistance(first.hand_path[i - 1], first.hand_path[i], truth.obstacles[0], 50), hand_r * 0.9)
        << "edge " << i;
  // Re-check every keyframe interval (straight and as sent) with a fresh exact checker, at a finer
  // resolution than the run used, with the margin the run guarantees (half the planning margin: the sent
  // cubic may use the rest).
  const auto arm = kinematics::ArmModel::nao(c.side, 4);
  auto check_collision = c.collision;
  check_collision.safety_margin_m *= 0.5;
  const mapping::FclArmChecker exact(arm, check_collision, r->map.get());
  const auto check = grasp::checkTrajectory(r->trajectory, r->start_joints, arm, exact, 0.005);
  EXPECT_TRUE(check.ok()) << check.first_problem;
  EXPECT_LE(check.max_velocity_ratio, c.trajectory.velocity_fraction + 1e-9);
  // The hand reaches the true centre within 1 cm (paper) and 5 mm (our aim).
  for (std::size_t k = 0; k < r->trajectory.size(); ++k) {
    if (r->trajectory.labels[k] == "p2") {
      EXPECT_LT((kinematics::handPosition(arm, r->trajectory.joints[k]) - truth.target_center).norm(), 0.005);
    }
  }
}

TEST_F(GraspRunTest, SameSeedSameTrajectoryAcrossRuns) {
  auto c = config();
  const auto a = run("grasp_obstacle", c);
  const auto b = run("grasp_obstacle", c);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a->trajectory.size(), b->trajectory.size());
  for (std::size_t k = 0; k < a->trajectory.size(); ++k) {
    ASSERT_EQ(a->trajectory.times_s[k], b->trajectory.times_s[k]);
    ASSERT_EQ((a->trajectory.joints[k] - b->trajectory.joints[k]).norm(), 0.0);
  }
}

TEST_F(GraspRunTest, JointSpacePlanningAlsoSucceedsOnTheObstacleScene) {
  auto c = config();
  c.planner.space = grasp::PlanningSpace::kJoint;
  const auto r = run("grasp_obstacle", c);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_TRUE(r->check.ok());
}

TEST_F(GraspRunTest, UnreachableTargetIsReportedWithItsDistance) {
  auto c = config();
  c.grasp_offset_m = Vec3(0.25, 0, 0);  // 25 cm beyond the can: out of the arm's reach
  const auto r = run("grasp_clear", c);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status(), Status::kUnreachable);
  EXPECT_NE(r.message().find("from its reachable set"), std::string::npos) << r.message();
  // The reported distance is a lower bound: never more than the nearest of many FK samples (within limits).
  const auto at = r.message().find("at least ");
  ASSERT_NE(at, std::string::npos) << r.message();
  const double lower = std::stod(r.message().substr(at + 9));
  EXPECT_GT(lower, 0.05);
  const auto arm = kinematics::ArmModel::nao(c.side, 4);
  const auto target = calibration::loadCalibration(repo("calib/calib.yaml"));
  (void)target;
  const auto p2 = r.message().find("(");
  ASSERT_NE(p2, std::string::npos);
  std::istringstream in(r.message().substr(p2 + 1));
  Vec3 p;
  char comma;
  in >> p.x() >> comma >> p.y() >> comma >> p.z();
  ASSERT_TRUE(in) << r.message();
  Rng rng(2);
  double nearest = 1e9;
  for (int i = 0; i < 200000; ++i) {
    JointVector q(4);
    for (int j = 0; j < 4; ++j) q[j] = rng.uniform(arm.lowerLimits()[j], arm.upperLimits()[j]);
    nearest = std::min(nearest, (kinematics::handPosition(arm, q) - p).norm());
  }
  EXPECT_LE(lower, nearest + 1e-4) << "not a lower bound";
  EXPECT_GT(lower, nearest - 0.01) << "far too loose";
}

TEST_F(GraspRunTest, StartInCollisionIsReportedBeforePlanning) {
  auto c = config();
  // Arm folded across the chest, into the torso. (Map points around the arm at capture time are left out
  // of the map, so a start state can only collide with the robot's own body.)
  c.start_joints << degToRad(0), degToRad(18), degToRad(0), degToRad(88);
  const auto r = run("grasp_clear", c);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status(), Status::kInvalidInput) << r.message();
  EXPECT_NE(r.message().find("start configuration is in collision"), std::string::npos) << r.message();
  // The grasp point is within reach, and the failure still says so with its distance to the reachable set.
  EXPECT_NE(r.message().find("is within reach: 0 m from the arm's reachable set"), std::string::npos) << r.message();
}

// A joint checker that hides the arm checker's type: a HandIkMap over it runs without the hand point
// pre-test, so it computes the IK map by its definition.
class Opaque final : public planning::StateChecker {
 public:
  explicit Opaque(const planning::StateChecker& c) : c_(c) {}
  bool isValid(const JointVector& q) const override { return c_.isValid(q); }
  bool isMotionValid(const JointVector& a, const JointVector& b) const override { return c_.isMotionValid(a, b); }

 private:
  const planning::StateChecker& c_;
};

// The hand-space edge test by its definition (hand_space.hpp), sample after sample.
bool edgeByDefinition(const grasp::HandIkMap& ik, const planning::StateChecker& joints, const Vec3& a, const Vec3& b,
                      double resolution_m, double max_jump_rad) {
  const auto n = edgePieces((b - a).norm(), resolution_m);
  if (!n) return false;
  auto prev = ik.solve(a);
  if (!prev) return false;
  for (std::int64_t i = 1; i <= *n; ++i) {
    const auto q = ik.solve(a + (b - a) * (static_cast<double>(i) / *n));
    if (!q || (*q - *prev).cwiseAbs().maxCoeff() > max_jump_rad || !joints.isMotionValid(*prev, *q)) return false;
    prev = q;
  }
  return true;
}

// The hand-space checker's verdicts (hand point pre-test, IK by bisection, joint motions without their
// ends) and its IK map equal their definitions on edges around the obstacle scene's path, with and without
// the held object.
TEST_F(GraspRunTest, HandSpaceEdgesAndIkEqualTheirDefinitionsOnTheObstacleMap) {
  const auto c = config();
  const auto r = run("grasp_obstacle", c);
  ASSERT_TRUE(r.ok()) << r.message();
  const auto arm = kinematics::ArmModel::nao(c.side, 4);
  const mapping::ArmStateChecker free_joints(arm, c.collision, r->map, mapping::CheckMode::kFastThenExact);
  const mapping::ArmStateChecker carry_joints(free_joints, r->held);
  Rng rng(5);
  int valid = 0, invalid = 0, blocked = 0;
  for (const mapping::ArmStateChecker* joints : {&free_joints, &carry_joints}) {
    const Opaque opaque(*joints);
    const grasp::HandIkMap ik(arm, c.start_joints, joints), ref_ik(arm, c.start_joints, &opaque);
    const grasp::HandSpaceChecker hand(ik, *joints, c.planner.resolution_m, c.planner.max_joint_jump_rad);
    for (int k = 0; k < 150; ++k) {
      const std::size_t w = static_cast<std::size_t>(rng.uniformInt(0, 3));
      const Vec3 p = r->waypoints[w].position, q = r->waypoints[w + 1].position;
      const Vec3 a = p + (q - p) * rng.uniform01() + Vec3(rng.uniform(-0.03, 0.03), rng.uniform(-0.03, 0.03), rng.uniform(-0.03, 0.03));
      const Vec3 b = a + Vec3(rng.uniform(-0.04, 0.04), rng.uniform(-0.04, 0.04), rng.uniform(-0.04, 0.04));
      for (const Vec3& x : {a, b}) {
        const auto qf = ik.solve(x), qr = ref_ik.solve(x);
        ASSERT_EQ(qf.has_value(), qr.has_value()) << x.transpose();
        if (qf) ASSERT_EQ((*qf - *qr).norm(), 0.0) << x.transpose();
        blocked += ik.handBlocked(x);
      }
      JointVector sa(3), sb(3);
      sa << a.x(), a.y(), a.z();
      sb << b.x(), b.y(), b.z();
      const bool e = hand.isMotionValid(sa, sb);
      ASSERT_EQ(e, edgeByDefinition(ref_ik, opaque, a, b, c.planner.resolution_m, c.planner.max_joint_jump_rad))
          << a.transpose() << " -> " << b.transpose();
      (e ? valid : invalid) += 1;
    }
  }
  EXPECT_GT(valid, 30);
  EXPECT_GT(invalid, 30);
  EXPECT_GT(blocked, 5) << "the pre-test must be exercised";
}

TEST_F(GraspRunTest, TinyBudgetGivesNoPathStatus) {
  auto c = config();
  c.planner.iterations = 1;
  const auto r = run("grasp_obstacle", c);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status(), Status::kTimeout) << r.message();
}

TEST(GraspTrajectory, IndependentCheckRejectsTooFastAndColliding) {
  const auto arm = kinematics::ArmModel::nao(kinematics::Side::kRight, 4);
  const auto cfg = grasp::defaultGraspConfig();
  const mapping::FclArmChecker exact(arm, cfg.collision, nullptr);
  grasp::JointTrajectory t;
  t.joint_names = arm.jointNames();
  const JointVector q0 = cfg.start_joints;
  JointVector q1 = q0;
  q1[0] += 0.5;
  grasp::appendTimed(t, arm, q0, 0.0, {q1}, 0.5, 0.01, "p1");
  auto ok = grasp::checkTrajectory(t, q0, arm, exact, 0.01);
  EXPECT_TRUE(ok.within_velocity);
  EXPECT_NEAR(ok.max_velocity_ratio, 0.5, 1e-9);
  t.times_s[0] /= 4.0;  // four times faster than planned: twice the limit
  EXPECT_FALSE(grasp::checkTrajectory(t, q0, arm, exact, 0.01).within_velocity);
  // A keyframe with the hand inside the torso.
  grasp::JointTrajectory bad;
  bad.joint_names = arm.jointNames();
  JointVector inside(4);
  inside << degToRad(0), degToRad(18), degToRad(0), degToRad(88);  // arm folded across the chest
  grasp::appendTimed(bad, arm, q0, 0.0, {inside}, 0.5, 0.01, "x");
  const auto c = grasp::checkTrajectory(bad, q0, arm, exact, 0.01);
  EXPECT_FALSE(c.collision_free) << "folded pose should hit the torso";
}

// ---- the command ---------------------------------------------------------------------------------
std::string q(const std::string& s) { return "'" + s + "'"; }

TEST(GraspCli, WritesEveryOutputAndTheReportSaysTheChecksPassed) {
  const std::string out = test::makeTempDir("grasp_cli");
  const auto r = test::runApp("grasp " + q(repo("clouds/grasp_obstacle.pcd")) + " --calib " + q(repo("calib/calib.yaml")) +
                              " --config " + q(repo("grasp/grasp.yaml")) + " --out " + q(out) + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* f : {"trajectory.json", "trajectory.csv", "report.json", "scene.png", "scene.ply"})
    EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
  const json report = json::parse(readFile(out + "/report.json"));
  EXPECT_TRUE(report["checks"]["passed"].get<bool>());
  EXPECT_FALSE(report["segments"][0]["straight_free"].get<bool>());
  const json traj = json::parse(readFile(out + "/trajectory.json"));
  // Four arm joints, the wrist yaw and the hand, each with its own keyframes.
  ASSERT_EQ(traj["names"].size(), 6u);
  ASSERT_EQ(traj["angleLists"].size(), 6u);
  for (std::size_t j = 0; j < 6; ++j) ASSERT_EQ(traj["angleLists"][j].size(), traj["timeLists"][j].size());
  EXPECT_EQ(traj["hand"].size(), 3u);  // open before the approach, close at p2, open at p4
  // stdout is the same report as the file.
  EXPECT_EQ(json::parse(r.out)["trajectory"], report["trajectory"]);
  fs::remove_all(out);
}

TEST(GraspCli, BadInputsExitWithTwoOrThreeAndWriteNothing) {
  const std::string out = test::makeTempDir("grasp_bad");
  const std::string pcd = q(repo("clouds/grasp_clear.pcd")), calib = q(repo("calib/calib.yaml"));
  const std::string dir = test::makeTempDir("grasp_inputs");
  writeFileAtomic(dir + "/bad_calib.yaml", "T_torso_camera: {scale: 1.0}\n");
  writeFileAtomic(dir + "/bad_config.yaml", "planner: {iterations: 1}\nstart_joints_deg: [20, -60, 0]\n");
  writeFileAtomic(dir + "/unknown.yaml", "lift_hieght_m: 0.1\n");
  {
    // The shipped config with a one-iteration planner budget.
    std::string text = readFile(repo("grasp/grasp.yaml"));
    const auto at = text.find("iterations: 3000");
    ASSERT_NE(at, std::string::npos);
    text.replace(at, 16, "iterations: 1");
    const auto cc = text.find("collision_config: collision.yaml");
    ASSERT_NE(cc, std::string::npos);
    text.replace(cc, 32, "collision_config: " + repo("grasp/collision.yaml"));
    writeFileAtomic(dir + "/no_path.yaml", text);
  }
  writeFileAtomic(dir + "/green.yaml", "target_hsv: \"50:70,100:255,50:255\"\n");
  struct Case {
    std::string args, needle;
    int code;
  } cases[] = {
      {"grasp " + q(dir + "/missing.pcd") + " --calib " + calib, "missing.pcd", 2},
      {"grasp " + pcd + " --calib " + q(dir + "/bad_calib.yaml"), "translation_m", 2},
      {"grasp " + pcd + " --calib " + calib + " --config " + q(dir + "/bad_config.yaml"), "start_joints_deg", 2},
      {"grasp " + pcd + " --calib " + calib + " --config " + q(dir + "/unknown.yaml"), "lift_hieght_m", 2},
      {"grasp " + pcd + " --calib " + calib + " --config " + q(dir + "/green.yaml"), "perception", 2},
      {"grasp " + pcd + " --calib " + calib + " --joints-deg 20 -60 0 nan", "--joints-deg", 2},
      {"grasp " + pcd + " --calib " + calib + " --joints-deg 200 -60 0 50", "limits", 2},
      {"grasp " + q(repo("clouds/grasp_obstacle.pcd")) + " --calib " + calib + " --config " + q(dir + "/no_path.yaml"),
       "no collision-free path", 3},
  };
  for (const auto& c : cases) {
    const auto r = test::runApp(c.args + " --out " + q(out + "/o"));
    EXPECT_EQ(r.exit_code, c.code) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.needle), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line: " << r.err;
    EXPECT_FALSE(fs::exists(out + "/o")) << "nothing may be written: " << c.args;
  }
  fs::remove_all(out);
  fs::remove_all(dir);
}

// The bound behind planner.max_joint_jump_rad's lower limit: for any joint change dq the hand point moves
// at most (2 maxReach + 2 |elbow-to-hand|) max|dq|; random states and changes up to 0.3 rad never exceed it,
// and the smallest accepted limit is that bound applied to half the resolution.
TEST(GraspConfig, HandMotionPerJointJumpBoundHoldsAndSetsTheSmallestJumpLimit) {
  const auto arm = kinematics::ArmModel::nao(kinematics::Side::kRight, 4);
  const double lever_sum = 2.0 * arm.maxReach() + 2.0 * arm.handOffsetFromElbow().norm();
  Rng rng(31);
  double worst = 0.0;
  for (int k = 0; k < 20000; ++k) {
    JointVector q(4), dq(4);
    for (int i = 0; i < 4; ++i) {
      q[i] = rng.uniform(arm.lowerLimits()[i], arm.upperLimits()[i]);
      dq[i] = rng.uniform(-0.3, 0.3) * (k % 3 == 0 ? 1e-3 : 1.0);
    }
    const double moved = (kinematics::handPosition(arm, q + dq) - kinematics::handPosition(arm, q)).norm();
    worst = std::max(worst, moved / dq.cwiseAbs().maxCoeff());
  }
  EXPECT_LE(worst, lever_sum);
  EXPECT_GT(worst, 0.5 * lever_sum) << "the bound is not far from tight";
  grasp::GraspConfig c = grasp::defaultGraspConfig(kinematics::Side::kRight);
  const double min_jump = c.planner.resolution_m / (2.0 * lever_sum);
  c.planner.max_joint_jump_rad = std::max(0.001, min_jump * 1.001);
  EXPECT_NO_THROW(c.validate("g.yaml"));
  c.planner.max_joint_jump_rad = min_jump * 0.999;
  if (c.planner.max_joint_jump_rad >= 0.001) {
    EXPECT_THROW(c.validate("g.yaml"), ConfigError);
  }
  c.planner.resolution_m = 0.05;  // a coarse resolution needs a larger limit
  c.planner.max_joint_jump_rad = 0.01;
  EXPECT_THROW(c.validate("g.yaml"), ConfigError);
}

}  // namespace
}  // namespace naograsp
