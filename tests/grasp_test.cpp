// End-to-end tests of the grasp run on the simulated scenes (the paper's centre grasp on paper_scenes.hpp's, the CLI on clouds/grasp_*.pcd, with known truth)
// and the shipped calibration (calib/calib.yaml, produced by our own calibration tool), plus the command's
// bad-input handling. Truth comes from the simulator's JSON, never from the code under test.
#include <gtest/gtest.h>

#include <filesystem>
#include <array>
#include <map>
#include <fstream>
#include <sstream>
#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "naograsp/core/parallel.hpp"
#include "naograsp/calibration/similarity.hpp"
#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/rng.hpp"
#include "naograsp/core/sampling.hpp"
#include "naograsp/workflow/grasp_run.hpp"
#include "naograsp/grasp/hand_space.hpp"
#include "naograsp/grasp/ros_trajectory.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "naograsp/mapping/geometry.hpp"
#include "naograsp/perception/pcd_io.hpp"
#include "paper_scenes.hpp"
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

/// The truth of test::paperGraspScene (the can and the block as placed there).
Truth paperTruth(const std::string& scene) {
  Truth t;
  t.target_center = test::paperCanCenter();
  if (scene == "grasp_obstacle") {
    mapping::Box b;
    b.T_torso_box.translation() = Vec3(0.155, -0.16, 0.03);
    b.half_extents = Vec3(0.02, 0.015, 0.05);
    t.obstacles.push_back(b);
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
  // The shipped config with the paper's centre grasp (`--grasp centre`, kept for the comparison: the hand
  // point at the object's centre, approach from above, released at place_m): these tests pin that mode's
  // guarantees. The shipped default (candidates) is tested in grasp_candidates_test.cpp and below. The time
  // cap is lifted so that only the iteration budget ends a search: results then do not depend on the
  // machine's speed (sanitizer builds are several times slower).
  static grasp::GraspConfig config() {
    auto c = grasp::loadGraspConfig(repo("grasp/grasp.yaml"));
    c.grasp.mode = grasp::GraspMode::kCentre;
    c.place_on_table = false;
    c.planner.time_s = 600.0;
    return c;
  }
  static Result<workflow::GraspRun> run(const std::string& scene, const grasp::GraspConfig& c) {
    return workflow::runGrasp(test::paperGraspScene(scene),
                           calibration::loadCalibration(repo("calib/calib.yaml")), c);
  }
};

TEST_F(GraspRunTest, ClearSceneIsStraightAndReachesTheTrueCentre) {
  const auto c = config();
  const auto r = run("grasp_clear", c);
  ASSERT_TRUE(r.ok()) << r.message();
  const Truth truth = paperTruth("grasp_clear");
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

// The hand as NAOqi moves it (interpolated between its keys with zero tangents, like angleInterpolation):
// fully open from the end of its opening until the arm is at p2, fully closed from the end of closing until
// the arm is at p4, and open again at the end. (It used to start closing during the approach and opening
// while still carrying the object.)
TEST_F(GraspRunTest, TheHandIsOpenUntilP2AndClosedUntilP4AsItIsInterpolated) {
  for (const std::string scene : {"grasp_clear", "grasp_obstacle"}) {
    SCOPED_TRACE(scene);
    const auto c = config();
    const auto r = run(scene, c);
    ASSERT_TRUE(r.ok()) << r.message();
    const auto& tr = r->trajectory;
    auto lastTime = [&](const std::string& label) {
      double t = -1.0;
      for (std::size_t k = 0; k < tr.size(); ++k)
        if (tr.labels[k] == label) t = tr.times_s[k];
      return t;
    };
    const double t_p2 = lastTime("p2"), t_closed = lastTime("p2_closed"), t_p4 = lastTime("p4"), t_end = lastTime("p4_open");
    ASSERT_GT(t_p2, 0.0);
    ASSERT_GT(t_closed, t_p2);
    ASSERT_GT(t_p4, t_closed);
    ASSERT_GT(t_end, t_p4);
    const auto& keys = tr.hand_keys;
    ASSERT_GE(keys.size(), 2u);
    auto hand = [&](double t) {
      if (t <= keys.front().time_s) return keys.front().value;
      for (std::size_t i = 1; i < keys.size(); ++i) {
        if (t > keys[i].time_s) continue;
        const double u = (t - keys[i - 1].time_s) / (keys[i].time_s - keys[i - 1].time_s);
        return keys[i - 1].value + (keys[i].value - keys[i - 1].value) * u * u * (3.0 - 2.0 * u);
      }
      return keys.back().value;
    };
    const double opened = keys.front().time_s;
    ASSERT_LE(opened, t_p2) << "the arm waits for the hand to open";
    for (int i = 0; i <= 400; ++i) {
      const double t1 = opened + (t_p2 - opened) * i / 400.0;
      EXPECT_NEAR(hand(t1), 1.0, 1e-12) << "approach, t = " << t1;
      const double t2 = t_closed + (t_p4 - t_closed) * i / 400.0;
      EXPECT_NEAR(hand(t2), 0.0, 1e-12) << "carrying, t = " << t2;
    }
    EXPECT_NEAR(hand(t_end), 1.0, 1e-12);
    EXPECT_LT(hand(0.5 * (t_p2 + t_closed)), 1.0);
  }
}

TEST_F(GraspRunTest, ObstacleSceneDetoursAndEverySamplePassesAnIndependentCheck) {
  const auto c = config();
  const auto r = run("grasp_obstacle", c);
  ASSERT_TRUE(r.ok()) << r.message();
  const Truth truth = paperTruth("grasp_obstacle");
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

// The final check decides its states on several threads: its verdict, first problem and counts must be the
// serial loop's, on a checked run and on the same motion with a keyframe folded into the torso.
TEST_F(GraspRunTest, TheIndependentCheckSaysTheSameOnOneThreadAndOnSeveral) {
  const auto c = config();
  const auto r = run("grasp_obstacle", c);
  ASSERT_TRUE(r.ok()) << r.message();
  const auto arm = kinematics::ArmModel::nao(c.side, 4);
  const mapping::FclArmChecker exact(arm, c.collision, r->map.get());
  grasp::JointTrajectory bad = r->trajectory;
  JointVector inside(4);
  inside << degToRad(0), degToRad(18), degToRad(0), degToRad(88);  // arm folded across the chest
  bad.joints[bad.size() / 2] = inside;
  const int before = innerThreads();
  for (const grasp::JointTrajectory* t : {&r->trajectory, static_cast<const grasp::JointTrajectory*>(&bad)}) {
    setInnerThreads(1);
    const auto one = grasp::checkTrajectory(*t, r->start_joints, arm, exact, 0.005);
    setInnerThreads(4);
    const auto many = grasp::checkTrajectory(*t, r->start_joints, arm, exact, 0.005);
    EXPECT_EQ(one.collision_free, many.collision_free);
    EXPECT_EQ(one.within_limits, many.within_limits);
    EXPECT_EQ(one.within_velocity, many.within_velocity);
    EXPECT_EQ(one.first_problem, many.first_problem);
    EXPECT_EQ(one.exact_checks, many.exact_checks);
    EXPECT_EQ(one.max_check_spacing_rad, many.max_check_spacing_rad);
    EXPECT_EQ(one.max_sent_velocity_ratio, many.max_sent_velocity_ratio);
    EXPECT_GT(one.exact_checks, 100u);
    if (t == &bad) {
      EXPECT_FALSE(many.collision_free) << "the folded keyframe hits the torso";
    }
  }
  setInnerThreads(before);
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

TEST_F(GraspRunTest, AStartWithinTheSafetyMarginOnlyIsToldSo) {
  // The forearm lowered towards the table, the shoulder pitch swept: a refusal that names the table says
  // "without the ... safety margin" exactly where FCL (the run's own perceived table box, no margin) finds
  // the arm clear of it. Both kinds occur.
  auto c = config();
  const auto cloud = test::paperGraspScene("grasp_clear");
  const auto T = calibration::loadCalibration(repo("calib/calib.yaml"));
  const auto target = workflow::perceiveTarget(cloud, T, c.perception);
  ASSERT_TRUE(target.ok()) << target.message();
  const auto arm = kinematics::ArmModel::nao(c.side, 4);
  mapping::ArmCollisionConfig bare = c.collision;
  bare.safety_margin_m = 0.0;
  bare.static_boxes.push_back(target->table.box);
  const mapping::FclArmChecker exact(arm, bare, nullptr);
  int margin_only = 0, inside = 0;
  for (double pitch = 55.0; pitch <= 75.0; pitch += 1.0) {
    c.start_joints << degToRad(pitch), degToRad(-20), 0.0, degToRad(10);
    const auto r = workflow::runGrasp(cloud, T, c);
    if (r.ok() || r.message().find("start configuration is in collision (start_joints_deg: the table") == std::string::npos)
      continue;
    const bool says = r.message().find("mm safety margin: move the arm a little away") != std::string::npos;
    const bool clear = exact.check(c.start_joints) == mapping::CollisionKind::kNone;
    EXPECT_EQ(says, clear) << pitch << " deg: " << r.message();
    ++(clear ? margin_only : inside);
  }
  EXPECT_GT(margin_only, 0);
  EXPECT_GT(inside, 0);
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
        if (qf) { ASSERT_EQ((*qf - *qr).norm(), 0.0) << x.transpose(); }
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

// The hand checker's memory of valid joint motions: after an edge check says valid, every joint motion
// between the reference solutions of consecutive samples is known, and each known motion is valid for a
// fresh FCL-only checker; motions never checked (reversed ones included) are not known.
TEST_F(GraspRunTest, KnownValidJointMotionsAreTheCheckedEdgesOwnAndValid) {
  const auto c = config();
  const auto r = run("grasp_obstacle", c);
  ASSERT_TRUE(r.ok()) << r.message();
  const auto arm = kinematics::ArmModel::nao(c.side, 4);
  const mapping::ArmStateChecker joints(arm, c.collision, r->map, mapping::CheckMode::kFastThenExact);
  const mapping::ArmStateChecker exact(arm, c.collision, r->map, mapping::CheckMode::kExact);
  const grasp::HandIkMap ik(arm, c.start_joints, &joints);
  const grasp::HandSpaceChecker hand(ik, joints, c.planner.resolution_m, c.planner.max_joint_jump_rad);
  Rng rng(9);
  int edges = 0, known = 0;
  for (int k = 0; k < 80; ++k) {
    const Vec3 p = r->waypoints[1].position, q = r->waypoints[2].position;
    const Vec3 a = p + (q - p) * rng.uniform01() + Vec3(rng.uniform(-0.03, 0.03), rng.uniform(-0.03, 0.03), 0.0);
    const Vec3 b = a + Vec3(rng.uniform(-0.03, 0.03), rng.uniform(-0.03, 0.03), rng.uniform(-0.03, 0.03));
    JointVector sa(3), sb(3);
    sa << a.x(), a.y(), a.z();
    sb << b.x(), b.y(), b.z();
    const auto n = edgePieces((b - a).norm(), c.planner.resolution_m);
    ASSERT_TRUE(n.has_value());
    const auto q0 = ik.solve(a), q1 = ik.solve(a + (b - a) * (1.0 / *n));
    if (q0 && q1) { EXPECT_FALSE(hand.knownValidMotion(*q0, *q1)) << "not checked yet"; }
    if (!hand.isMotionValid(sa, sb)) continue;
    ++edges;
    for (std::int64_t i = 1; i <= *n; ++i) {
      const auto x = ik.solve(a + (b - a) * (static_cast<double>(i - 1) / *n));
      const auto y = ik.solve(a + (b - a) * (static_cast<double>(i) / *n));
      ASSERT_TRUE(x && y);
      ASSERT_TRUE(hand.knownValidMotion(*x, *y)) << "edge " << k << " step " << i;
      ASSERT_TRUE(exact.isMotionValid(*x, *y)) << "edge " << k << " step " << i;
      if ((*x - *y).norm() > 0) { EXPECT_FALSE(hand.knownValidMotion(*y, *x)) << "reversed motions are not known"; }
      ++known;
    }
  }
  EXPECT_GT(edges, 10);
  EXPECT_GT(known, 50);
}

// The planned (shortcut) hand paths of the obstacle run: every edge, as it stands, passes the hand-space
// edge test by its definition over an FCL-only joint checker (the arm alone up to p2, with the held
// object after), and the planner's post-processing made each path no longer than its first path.
TEST_F(GraspRunTest, EveryEdgeOfThePlannedHandPathsPassesTheEdgeDefinitionWithFcl) {
  const auto c = config();
  const auto r = run("grasp_obstacle", c);
  ASSERT_TRUE(r.ok()) << r.message();
  const auto arm = kinematics::ArmModel::nao(c.side, 4);
  const mapping::ArmStateChecker free_joints(arm, c.collision, r->map, mapping::CheckMode::kExact);
  const mapping::ArmStateChecker carry_joints(free_joints, r->held);
  int planned = 0, edges = 0;
  bool carrying = false;
  for (const auto& seg : r->segments) {
    if (seg.from == "p2") carrying = true;
    if (!seg.planned) continue;
    ++planned;
    const mapping::ArmStateChecker& joints = carrying ? carry_joints : free_joints;
    const Opaque opaque(joints);
    const grasp::HandIkMap ref_ik(arm, c.start_joints, &opaque);
    ASSERT_GE(seg.hand_path.size(), 2u);
    for (std::size_t i = 1; i < seg.hand_path.size(); ++i, ++edges)
      ASSERT_TRUE(edgeByDefinition(ref_ik, opaque, seg.hand_path[i - 1], seg.hand_path[i], c.planner.resolution_m,
                                   c.planner.max_joint_jump_rad))
          << seg.from << " -> " << seg.to << " edge " << i;
    EXPECT_LE(seg.plan.cost, seg.plan.first_solution_cost + 1e-12) << seg.from << " -> " << seg.to;
  }
  EXPECT_GE(planned, 1) << "the obstacle scene must need a planned segment";
  EXPECT_GE(edges, 2);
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

// ---- the ROS JointTrajectory ----------------------------------------------------------------------------

/// A trajectory shaped like a grasp run's: random in-limit arm keyframes timed under the velocity limits, the
/// wrist's own first key between two arm keyframes, hand keys at times of their own (open, closed, open).
grasp::JointTrajectory rosFixture(std::uint64_t seed, JointVector& start) {
  const auto arm = kinematics::ArmModel::nao(kinematics::Side::kRight, 4);
  Rng rng(seed);
  auto randomQ = [&] {
    JointVector q(4);
    for (int j = 0; j < 4; ++j) q[j] = rng.uniform(arm.lowerLimits()[j] * 0.8, arm.upperLimits()[j] * 0.8);
    return q;
  };
  start = randomQ();
  grasp::JointTrajectory t;
  t.joint_names = arm.jointNames();
  std::vector<JointVector> path;
  for (int i = 0; i < 7; ++i) path.push_back(i == 3 ? path.back() : randomQ());  // one stop (a repeated key)
  const double end = grasp::appendTimed(t, arm, start, 0.0, path, 0.6, 0.05, "p4");
  t.carrying.assign(t.size(), 0);
  t.wrist_name = "RWristYaw";
  t.wrist_yaw_rad = 0.25;
  t.wrist_first_s = 0.5 * (t.times_s[0] + t.times_s[1]);
  t.hand_name = "RHand";
  t.hand_keys = {{0.37 * t.times_s[0], 1.0}, {0.5 * (t.times_s[2] + t.times_s[3]), 0.0}, {end + 0.4, 1.0}};
  return t;
}

/// The cubic Hermite through (t0, p0, v0) and (t1, p1, v1) at t: what a ROS controller interpolating
/// positions and velocities executes between two points.
double hermite(double t0, double p0, double v0, double t1, double p1, double v1, double t) {
  const double h = t1 - t0, u = (t - t0) / h;
  return (2 * u * u * u - 3 * u * u + 1) * p0 + (u * u * u - 2 * u * u + u) * h * v0 + (-2 * u * u * u + 3 * u * u) * p1 +
         (u * u * u - u * u) * h * v1;
}

TEST(RosJointTrajectory, SharedTimePointsKeepEveryJointsKeysAndTheSentMotion) {
  for (std::uint64_t seed : {1u, 2u, 3u, 4u, 5u}) {
    JointVector start;
    const grasp::JointTrajectory t = rosFixture(seed, start);
    const auto ros = grasp::toRosJointTrajectory(t, start, "torso");
    // Joints: the four arm joints, the wrist yaw and the hand.
    std::vector<std::string> names = t.joint_names;
    names.push_back("RWristYaw");
    names.push_back("RHand");
    ASSERT_EQ(ros.joint_names, names);
    EXPECT_EQ(ros.frame_id, "torso");
    // The time points: every key time of every joint (arm keyframes, the wrist's two, the hand's three), in
    // strictly increasing whole nanoseconds.
    std::vector<double> keys = t.times_s;
    keys.push_back(t.wrist_first_s);
    for (const auto& h : t.hand_keys) keys.push_back(h.time_s);
    std::sort(keys.begin(), keys.end());
    ASSERT_EQ(ros.points.size(), keys.size()) << "seed " << seed;
    std::int64_t prev = 0;
    for (std::size_t k = 0; k < ros.points.size(); ++k) {
      const auto& p = ros.points[k];
      ASSERT_GT(p.time_from_start_ns, prev) << "seed " << seed << " point " << k;
      prev = p.time_from_start_ns;
      ASSERT_NEAR(p.time_from_start_ns * 1e-9, keys[k], 0.6e-9);
      ASSERT_EQ(p.positions.size(), 6u);
      ASSERT_EQ(p.velocities.size(), 6u);
    }
    auto pointAt = [&](double time_s) -> const grasp::RosTrajectoryPoint& {
      for (const auto& p : ros.points)
        if (std::abs(p.time_from_start_ns * 1e-9 - time_s) < 0.6e-9) return p;
      ADD_FAILURE() << "no point at t = " << time_s;
      return ros.points.front();
    };
    // Each joint at its own key times has its key value: the arm joints at every keyframe, the wrist, the hand.
    for (std::size_t k = 0; k < t.size(); ++k)
      for (int j = 0; j < 4; ++j) ASSERT_NEAR(pointAt(t.times_s[k]).positions[j], t.joints[k][j], 1e-12);
    EXPECT_NEAR(pointAt(t.wrist_first_s).positions[4], 0.25, 1e-12);
    EXPECT_NEAR(ros.points.back().positions[4], 0.25, 1e-12);
    for (const auto& h : t.hand_keys) EXPECT_NEAR(pointAt(h.time_s).positions[5], h.value, 1e-12);
    // At rest at the end.
    for (int j = 0; j < 6; ++j) EXPECT_EQ(ros.points.back().velocities[j], 0.0);
    // The arm joints at every point, the hand keys excepted too: the motion sent to NAOqi (interpolate()),
    // positions and velocities.
    const auto tangents = grasp::sentTangents(t, start);
    JointVector q, dq;
    for (const auto& p : ros.points) {
      grasp::interpolate(t, start, tangents, p.time_from_start_ns * 1e-9, q, dq);
      for (int j = 0; j < 4; ++j) {
        ASSERT_NEAR(p.positions[j], q[j], 1e-8);
        ASSERT_NEAR(p.velocities[j], dq[j], 1e-6);
      }
    }
    // A controller's cubic through consecutive points (and from the start at rest to the first) reproduces the
    // sent motion between them, and its velocities agree with the positions' finite differences.
    Rng rng(seed + 100);
    for (std::size_t k = 0; k < ros.points.size(); ++k) {
      const double t0 = k == 0 ? 0.0 : ros.points[k - 1].time_from_start_ns * 1e-9;
      const double t1 = ros.points[k].time_from_start_ns * 1e-9;
      for (int s = 0; s < 5; ++s) {
        const double tt = rng.uniform(t0, t1);
        grasp::interpolate(t, start, tangents, tt, q, dq);
        for (int j = 0; j < 4; ++j) {
          const double p0 = k == 0 ? start[j] : ros.points[k - 1].positions[j];
          const double v0 = k == 0 ? 0.0 : ros.points[k - 1].velocities[j];
          const double got = hermite(t0, p0, v0, t1, ros.points[k].positions[j], ros.points[k].velocities[j], tt);
          ASSERT_NEAR(got, q[j], 1e-7) << "seed " << seed << " between points " << k << " joint " << j;
        }
      }
      if (k > 0) {
        // Central difference of the controller's cubic at the end of the piece.
        const double e = 1e-6 * (t1 - t0);
        for (int j = 0; j < 6; ++j) {
          const auto& a = ros.points[k - 1];
          const auto& b = ros.points[k];
          const double fd = (hermite(t0, a.positions[j], a.velocities[j], t1, b.positions[j], b.velocities[j], t1) -
                             hermite(t0, a.positions[j], a.velocities[j], t1, b.positions[j], b.velocities[j], t1 - e)) / e;
          ASSERT_NEAR(fd, b.velocities[j], 1e-4 * (1.0 + std::abs(b.velocities[j])));
        }
      }
      // The hand never leaves [0, 1] between its points.
      for (int s = 1; s < 10; ++s) {
        const auto& a = k == 0 ? ros.points[0] : ros.points[k - 1];
        const double tt = t0 + (t1 - t0) * s / 10.0;
        const double h = hermite(t0, a.positions[5], k == 0 ? 0.0 : a.velocities[5], t1, ros.points[k].positions[5],
                                 ros.points[k].velocities[5], tt);
        ASSERT_GE(h, -1e-12);
        ASSERT_LE(h, 1.0 + 1e-12);
      }
    }
  }
}

TEST(RosJointTrajectory, YamlIsTheMessageAndReadsBackExactly) {
  JointVector start;
  const grasp::JointTrajectory t = rosFixture(7, start);
  const auto ros = grasp::toRosJointTrajectory(t, start, "base_link");
  const std::string text = grasp::rosJointTrajectoryYaml(ros, {"first comment", "second"});
  EXPECT_EQ(text.rfind("# first comment\n# second\n", 0), 0u) << text.substr(0, 80);
  const YAML::Node doc = YAML::Load(text);
  // Exactly the fields of trajectory_msgs/msg/JointTrajectory.
  std::vector<std::string> keys;
  for (const auto& kv : doc) keys.push_back(kv.first.as<std::string>());
  EXPECT_EQ(keys, (std::vector<std::string>{"header", "joint_names", "points"}));
  EXPECT_EQ(doc["header"]["frame_id"].as<std::string>(), "base_link");
  EXPECT_EQ(doc["header"]["stamp"]["sec"].as<int>(), 0);
  EXPECT_EQ(doc["joint_names"].as<std::vector<std::string>>(), ros.joint_names);
  ASSERT_EQ(doc["points"].size(), ros.points.size());
  for (std::size_t k = 0; k < ros.points.size(); ++k) {
    const YAML::Node p = doc["points"][k];
    EXPECT_EQ(p["positions"].as<std::vector<double>>(), ros.points[k].positions) << k;  // exact
    EXPECT_EQ(p["velocities"].as<std::vector<double>>(), ros.points[k].velocities) << k;
    const auto sec = p["time_from_start"]["sec"].as<std::int64_t>();
    const auto nsec = p["time_from_start"]["nanosec"].as<std::int64_t>();
    ASSERT_GE(nsec, 0);
    ASSERT_LT(nsec, 1000000000);
    EXPECT_EQ(sec * 1000000000 + nsec, ros.points[k].time_from_start_ns);
  }
}

// ---- the command ---------------------------------------------------------------------------------
std::string q(const std::string& s) { return "'" + s + "'"; }

TEST(GraspCli, WritesEveryOutputAndTheReportSaysTheChecksPassed) {
  const std::string out = test::makeTempDir("grasp_cli");
  const auto r = test::runApp("grasp " + q(repo("clouds/grasp_obstacle.pcd")) + " --calib " + q(repo("calib/calib.yaml")) +
                              " --config " + q(repo("grasp/grasp.yaml")) + " --out " + q(out) + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* f : {"trajectory.json", "trajectory.csv", "joint_trajectory.yaml", "report.json", "scene.png", "scene.ply"})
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
  // The ROS JointTrajectory beside it: the same joints, and at each joint's own NAOqi key times its NAOqi
  // angle; times strictly increasing.
  const YAML::Node ros = YAML::LoadFile(out + "/joint_trajectory.yaml");
  ASSERT_EQ(ros["joint_names"].size(), 6u);
  for (std::size_t j = 0; j < 6; ++j) EXPECT_EQ(ros["joint_names"][j].as<std::string>(), traj["names"][j].get<std::string>());
  std::vector<double> ros_times;
  for (const auto& p : ros["points"])
    ros_times.push_back(p["time_from_start"]["sec"].as<double>() + 1e-9 * p["time_from_start"]["nanosec"].as<double>());
  for (std::size_t k = 1; k < ros_times.size(); ++k) ASSERT_GT(ros_times[k], ros_times[k - 1]);
  for (std::size_t j = 0; j < 6; ++j)
    for (std::size_t i = 0; i < traj["timeLists"][j].size(); ++i) {
      const double tk = traj["timeLists"][j][i].get<double>();
      std::size_t k = 0;
      while (k < ros_times.size() && std::abs(ros_times[k] - tk) > 1e-6) ++k;
      ASSERT_LT(k, ros_times.size()) << "no point at " << tk << " s (" << traj["names"][j] << ")";
      EXPECT_NEAR(ros["points"][k]["positions"][j].as<double>(), traj["angleLists"][j][i].get<double>(), 1e-9);
    }
  // stdout is the same report as the file.
  EXPECT_EQ(json::parse(r.out)["trajectory"], report["trajectory"]);
  // scene.ply: a well-formed coloured PLY whose obstacle voxels (brown) are the true obstacle, not the
  // table (grey), with the target (red), the arm (green) and edges between existing vertices.
  std::istringstream ply(readFile(out + "/scene.ply"));
  std::string line;
  std::size_t n_vert = 0, n_edge = 0;
  while (std::getline(ply, line) && line != "end_header") {
    std::istringstream ls(line);
    std::string a, b;
    std::size_t n = 0;
    if (ls >> a >> b >> n && a == "element") (b == "vertex" ? n_vert : n_edge) = n;
  }
  ASSERT_GT(n_vert, 100u);
  ASSERT_GT(n_edge, 10u);
  const Truth truth = loadTruth(repo("clouds/grasp_obstacle.truth.json"));
  std::map<std::array<int, 3>, int> colours;
  int brown_on_obstacle = 0, brown = 0;
  for (std::size_t k = 0; k < n_vert; ++k) {
    Vec3 p;
    std::array<int, 3> c{};
    ASSERT_TRUE(ply >> p.x() >> p.y() >> p.z() >> c[0] >> c[1] >> c[2]) << "vertex " << k;
    ++colours[c];
    if (c == std::array<int, 3>{150, 90, 50}) {
      ++brown;
      brown_on_obstacle += mapping::distancePointBox(p, truth.obstacles.at(0)) < 0.02;
    }
  }
  for (std::size_t k = 0; k < n_edge; ++k) {
    std::size_t a = 0, b = 0;
    ASSERT_TRUE(ply >> a >> b) << "edge " << k;
    ASSERT_LT(a, n_vert);
    ASSERT_LT(b, n_vert);
  }
  using Rgb = std::array<int, 3>;
  const Rgb grey{160, 160, 160}, red{220, 30, 30}, green{90, 170, 90};
  EXPECT_GT(colours[grey], 100) << "table voxels";
  EXPECT_GE(brown, 10) << "obstacle voxels";
  EXPECT_GE(brown_on_obstacle, 0.9 * brown) << "brown voxels away from the true obstacle";
  EXPECT_GE(colours[red], 9) << "target box corners and centre";
  EXPECT_GE(colours[green], 8) << "arm poses";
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
