// Out of reach: where to stand (issue #25 item 5). A can put 10-15 cm beyond the right arm's reach in several
// directions gets a move after which, with the move applied to the shape here (our own transform, from
// ALMotion.moveTo's meaning: the robot ends at (dx, dy) facing dtheta in its old frame), checkCandidates gives
// a feasible candidate that passes the stated margin (checked here with the position IK); no cheaper point of
// a grid of our own does; a can within reach needs no move; a box wider than the hand everywhere has none.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "naograsp/grasp/base_move.hpp"
#include "naograsp/kinematics/inverse.hpp"
#include "naograsp/kinematics/workspace.hpp"

namespace naograsp {
namespace {

using grasp::ObjectShape;

const kinematics::ArmModel& rightArm() {
  static const kinematics::ArmModel arm = kinematics::ArmModel::nao(kinematics::Side::kRight, 4);
  return arm;
}

/// A point of the old torso frame seen from the robot after it walked to (dx, dy) and turned to dtheta.
Vec3 seenAfterMove(const Vec3& p, double dx, double dy, double dth) {
  const double c = std::cos(dth), s = std::sin(dth), x = p.x() - dx, y = p.y() - dy;
  return Vec3(c * x + s * y, -s * x + c * y, p.z());
}
Vec3 directionAfterMove(const Vec3& v, double dth) { return seenAfterMove(v, 0.0, 0.0, dth); }

ObjectShape shapeAfterMove(const ObjectShape& shape, double dx, double dy, double dth) {
  ObjectShape s = shape;
  for (int k = 0; k < 3; ++k) s.T_torso_object.linear().col(k) = directionAfterMove(shape.T_torso_object.linear().col(k), dth);
  s.T_torso_object.translation() = seenAfterMove(shape.center(), dx, dy, dth);
  return s;
}

/// The header's cost: walking distance plus 0.1 m of lever times the turn.
double cost(double dx, double dy, double dth) { return std::hypot(dx, dy) + 0.1 * std::abs(dth); }

ObjectShape can(const Vec3& centre) {
  ObjectShape s;
  s.model = ObjectShape::Model::kCylinder;
  s.size_m = Vec3(0.045, 0.045, 0.09);  // r 22.5 mm, h 90 mm
  s.T_torso_object.translation() = centre;
  return s;
}

bool reachedByIk(const Vec3& p) {
  const auto& arm = rightArm();
  return kinematics::solvePositionIk(arm, p, arm.clampToLimits(JointVector::Zero(arm.dof()))).ok();
}

/// The 14 points `r` round `p` (axes, cube diagonals) and `p` itself reached, and p within maxReach - r of
/// the shoulder.
bool ballReached(const Vec3& p, double r) {
  if ((p - rightArm().shoulderPosition()).norm() > rightArm().maxReach() - r || !reachedByIk(p)) return false;
  const double d = r / std::sqrt(3.0);
  for (int a = 0; a < 3; ++a)
    for (double s : {-r, r})
      if (!reachedByIk(p + s * Vec3::Unit(a))) return false;
  for (int c = 0; c < 8; ++c)
    if (!reachedByIk(p + Vec3(c & 1 ? d : -d, c & 2 ? d : -d, c & 4 ? d : -d))) return false;
  return true;
}

/// The stated margin, checked here: checkCandidates accepts g; the pre-grasp and the lift reached (with
/// `waypoint_m` round them when > 0); the grasp point with 2 cm round it.
bool passesMargin(const grasp::GraspCandidate& g, double waypoint_m = 0.0) {
  if (!g.feasible || !ballReached(g.grasp_point, 0.02)) return false;
  if (waypoint_m > 0) return ballReached(g.pregrasp, waypoint_m) && ballReached(g.lift, waypoint_m);
  return reachedByIk(g.pregrasp) && reachedByIk(g.lift);
}

bool inFront(const ObjectShape& s) {
  return s.center().x() > 0 && std::abs(std::atan2(s.center().y(), s.center().x())) <= degToRad(60.0) + 1e-12;
}

std::vector<grasp::GraspCandidate> checkedCandidates(const ObjectShape& s) {
  grasp::HandReach hand;
  grasp::CandidateParams cp;
  auto c = grasp::generateCandidates(s, hand, cp);
  grasp::checkCandidates(c, s, hand, rightArm(), cp);
  return c;
}

bool feasibleWithMargin(const ObjectShape& s) {
  if (!inFront(s)) return false;
  for (const auto& g : checkedCandidates(s))
    if (passesMargin(g)) return true;
  return false;
}

struct Case {
  const char* name;
  double bearing_deg;  ///< Direction from the shoulder (0 ahead, -90 to the right).
  double beyond_m;     ///< Beyond the arm's reach, from the shoulder.
};

ObjectShape placed(const Case& c) {
  const auto& arm = rightArm();
  // On a table at torso z = -0.02 (the set-up); the axis's centre beyond_m further than the reach.
  const Vec3 s = arm.shoulderPosition();
  const double z = 0.025, b = degToRad(c.bearing_deg);
  const double r = std::sqrt(std::pow(arm.maxReach() + c.beyond_m, 2) - std::pow(s.z() - z, 2));
  return can(Vec3(s.x() + r * std::cos(b), s.y() + r * std::sin(b), z));
}

const Case kCases[] = {
    {"ahead", 0.0, 0.12},
    {"right", -90.0, 0.10},
    {"ahead-right", -45.0, 0.15},
    {"ahead-left (needs a turn)", 50.0, 0.12},
};

TEST(BaseMove, TheTransformIsWhereTheRobotEndsUp) {
  // Independent of the library: a step forward brings things closer; a left turn puts what was ahead to the right.
  const Vec3 p(0.3, 0.0, 0.1);
  EXPECT_LT((grasp::baseMoveTransform(0.1, 0.0, 0.0) * p - Vec3(0.2, 0.0, 0.1)).norm(), 1e-12);
  EXPECT_LT((grasp::baseMoveTransform(0.0, 0.0, kPi / 2) * p - Vec3(0.0, -0.3, 0.1)).norm(), 1e-12);
  // In general: the robot's new pose in the old frame is Trans(dx, dy) Rz(dtheta).
  for (double dth : {-0.7, 0.2, 0.785})
    for (const Vec3& q : {Vec3(0.2, -0.1, 0.05), Vec3(-0.1, 0.3, 0.0)}) {
      Pose T_old_new = Pose::Identity();
      T_old_new.translate(Vec3(0.06, -0.03, 0.0));
      T_old_new.rotate(Eigen::AngleAxisd(dth, Vec3::UnitZ()));
      EXPECT_LT((grasp::baseMoveTransform(0.06, -0.03, dth) * q - T_old_new.inverse() * q).norm(), 1e-12);
      EXPECT_LT((grasp::baseMoveTransform(0.06, -0.03, dth) * q - seenAfterMove(q, 0.06, -0.03, dth)).norm(), 1e-12);
    }
  grasp::BaseMove m;
  m.dx = 0.06;
  m.dy = -0.03;
  EXPECT_EQ(m.naoqi(), "ALMotion.moveTo(0.06, -0.03, 0.0)");
  m.dx = 0.1;
  m.dy = 0.0;
  m.dtheta = degToRad(-30.0);
  EXPECT_EQ(m.naoqi(), "ALMotion.moveTo(0.10, 0.00, -0.524)");
}

TEST(BaseMove, ACanOutOfReachGetsAMoveAfterWhichACandidateIsFeasibleWithMargin) {
  const auto& arm = rightArm();
  grasp::HandReach hand;
  grasp::CandidateParams cp;
  double total_ms = 0;
  int calls = 0;
  for (const Case& c : kCases) {
    SCOPED_TRACE(c.name);
    const ObjectShape shape = placed(c);
    // Really out of reach: the can's axis 10-15 cm beyond, no candidate feasible here.
    const double beyond = (shape.center() - arm.shoulderPosition()).norm() - arm.maxReach();
    ASSERT_GE(beyond, 0.10 - 1e-9);
    ASSERT_LE(beyond, 0.15 + 1e-9);
    ASSERT_GT(kinematics::distanceToReachable(arm, shape.center()).lower_bound_m, 0.05);
    for (const auto& g : checkedCandidates(shape)) ASSERT_FALSE(g.feasible) << g.reason;
    EXPECT_TRUE(grasp::needsBaseMove(shape, hand, arm, cp));

    const auto t0 = std::chrono::steady_clock::now();
    const grasp::BaseMove m = grasp::suggestBaseMove(shape, hand, arm, cp);
    total_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    ++calls;
    ASSERT_TRUE(m.found) << m.reason;
    EXPECT_TRUE(m.needed);
    EXPECT_LE(std::abs(m.dx), 0.3 + 1e-12);
    EXPECT_LE(std::abs(m.dy), 0.3 + 1e-12);
    EXPECT_LE(std::abs(m.dtheta), degToRad(45.0) + 1e-12);
    EXPECT_NEAR(m.cost, cost(m.dx, m.dy, m.dtheta), 1e-12);
    std::printf("  %-26s %s  cost %.3f  candidate %d  %d grid points\n", c.name, m.naoqi().c_str(), m.cost,
                m.candidate, m.moves_checked);

    // The move applied here: the can in front, and the candidate named feasible with margin.
    const ObjectShape after = shapeAfterMove(shape, m.dx, m.dy, m.dtheta);
    EXPECT_TRUE(inFront(after));
    const auto cands = checkedCandidates(after);
    const grasp::GraspCandidate* chosen = nullptr;
    for (const auto& g : cands)
      if (g.index == m.candidate) chosen = &g;
    ASSERT_NE(chosen, nullptr);
    EXPECT_TRUE(chosen->feasible) << chosen->reason;
    EXPECT_TRUE(passesMargin(*chosen));
    // The library's margin test says what ours says, candidate by candidate.
    for (const auto& g : cands) {
      std::string why;
      const bool lib = grasp::candidateReachableWithMargin(g, after, hand, arm, cp, {}, &why);
      EXPECT_EQ(lib, passesMargin(g)) << "candidate " << g.index << ": " << why;
      EXPECT_EQ(why.empty(), lib) << why;
    }
    // What the margin is for: the walk missing by 1 cm in any horizontal direction leaves the grasp point
    // reachable (the pre-grasp and the lift have no margin by default: see the next test).
    for (int k = 0; k < 8; ++k) {
      const double a = kPi / 4 * k;
      const ObjectShape off = shapeAfterMove(shape, m.dx + 0.01 * std::cos(a), m.dy + 0.01 * std::sin(a), m.dtheta);
      for (const auto& g : checkedCandidates(off))
        if (g.index == m.candidate) {
          EXPECT_TRUE(reachedByIk(g.grasp_point)) << "miss " << k;
        }
    }
    if (c.bearing_deg > 0) {
      EXPECT_GE(std::abs(m.dtheta), degToRad(3.0) - 1e-3) << "reaching left with the right arm";
    }
  }
  // Measured in Release at load 1.5 (10 calls each): 7.5-14.7 ms per call (ahead 7.9, right 14.7, ahead-right
  // 12.5, ahead-left 7.5); a can within reach 2.6 ms (checkCandidates of every candidate), the 0.2 m box
  // 0.03 ms, a can 1 m ahead (no move in range) 0.6 ms.
  std::printf("  suggestBaseMove: %.1f ms per call (mean of %d)\n", total_ms / calls, calls);
}

TEST(BaseMove, AWaypointMarginKeepsThePreGraspAndTheLiftInsideToo) {
  const auto& arm = rightArm();
  grasp::HandReach hand;
  grasp::CandidateParams cp;
  grasp::BaseMoveParams bp;
  bp.waypoint_margin_m = 0.01;
  const ObjectShape shape = placed(kCases[2]);
  const grasp::BaseMove m = grasp::suggestBaseMove(shape, hand, arm, cp, bp);
  ASSERT_TRUE(m.found) << m.reason;
  const grasp::BaseMove plain = grasp::suggestBaseMove(shape, hand, arm, cp);
  ASSERT_TRUE(plain.found) << plain.reason;
  EXPECT_GE(m.cost, plain.cost - 1e-12);  // a stricter test cannot find a cheaper move
  std::printf("  with a 1 cm waypoint margin: %s (cost %.3f; without: %s, %.3f)\n", m.naoqi().c_str(), m.cost,
              plain.naoqi().c_str(), plain.cost);
  bool named = false;
  for (const auto& g : checkedCandidates(shapeAfterMove(shape, m.dx, m.dy, m.dtheta)))
    if (g.index == m.candidate) {
      named = true;
      EXPECT_TRUE(passesMargin(g, 0.01));
    }
  EXPECT_TRUE(named);
}

TEST(BaseMove, NoCheaperPointOfAnotherGridWorks) {
  // A 4 cm, 9 deg grid (not the search's coarse one), theta at the 1 mrad the move is kept at.
  const auto& arm = rightArm();
  grasp::HandReach hand;
  grasp::CandidateParams cp;
  for (const Case& c : kCases) {
    SCOPED_TRACE(c.name);
    const ObjectShape shape = placed(c);
    const grasp::BaseMove m = grasp::suggestBaseMove(shape, hand, arm, cp);
    ASSERT_TRUE(m.found) << m.reason;
    int cheaper = 0;
    for (int k = -5; k <= 5; ++k)
      for (int i = -7; i <= 7; ++i)
        for (int j = -7; j <= 7; ++j) {
          const double dx = 0.04 * i, dy = 0.04 * j, dth = std::round(degToRad(9.0 * k) * 1000.0) / 1000.0;
          if (cost(dx, dy, dth) >= m.cost - 1e-9) continue;
          ++cheaper;
          EXPECT_FALSE(feasibleWithMargin(shapeAfterMove(shape, dx, dy, dth)))
              << "cheaper move (" << dx << ", " << dy << ", " << dth << ") works";
        }
    std::printf("  %-26s %d cheaper points of the 4 cm / 9 deg grid, none feasible\n", c.name, cheaper);
    EXPECT_GE(cheaper, 12);
  }
}

TEST(BaseMove, ACanWithinReachNeedsNoMove) {
  const auto& arm = rightArm();
  grasp::HandReach hand;
  grasp::CandidateParams cp;
  const ObjectShape shape = can(Vec3(0.21, -0.10, 0.025));  // a can the run plans for (grasp_candidates_test)
  const auto cands = checkedCandidates(shape);
  ASSERT_TRUE(std::any_of(cands.begin(), cands.end(), [](const auto& g) { return g.feasible; }));
  EXPECT_FALSE(grasp::needsBaseMove(shape, hand, arm, cp));
  const grasp::BaseMove m = grasp::suggestBaseMove(shape, hand, arm, cp);
  ASSERT_TRUE(m.found) << m.reason;
  EXPECT_FALSE(m.needed);
  EXPECT_EQ(m.dx, 0.0);
  EXPECT_EQ(m.dy, 0.0);
  EXPECT_EQ(m.dtheta, 0.0);
  bool named = false;
  for (const auto& g : cands)
    if (g.index == m.candidate) {
      named = true;
      EXPECT_TRUE(g.feasible);
    }
  EXPECT_TRUE(named);
}

TEST(BaseMove, AnObjectWiderThanTheHandEverywhereHasNoMove) {
  const auto& arm = rightArm();
  grasp::HandReach hand;
  grasp::CandidateParams cp;
  for (const Vec3& centre : {Vec3(0.15, -0.12, 0.05), Vec3(0.36, -0.1, 0.05)}) {
    ObjectShape box;
    box.size_m = Vec3(0.2, 0.2, 0.1);
    box.T_torso_object.translation() = centre;
    const grasp::BaseMove m = grasp::suggestBaseMove(box, hand, arm, cp);
    EXPECT_FALSE(m.found);
    EXPECT_NE(m.reason.find("200 mm"), std::string::npos) << m.reason;
  }
}

TEST(BaseMove, AnObjectNoMoveInRangeReachesIsRefusedWithTheRange) {
  const auto& arm = rightArm();
  grasp::HandReach hand;
  grasp::CandidateParams cp;
  const grasp::BaseMove m = grasp::suggestBaseMove(can(Vec3(1.0, -0.1, 0.05)), hand, arm, cp);
  EXPECT_FALSE(m.found);
  EXPECT_NE(m.reason.find("0.30 m"), std::string::npos) << m.reason;
}

TEST(BaseMove, TheSameShapeGivesTheSameMove) {
  const auto& arm = rightArm();
  grasp::HandReach hand;
  grasp::CandidateParams cp;
  for (const Case& c : kCases) {
    const ObjectShape shape = placed(c);
    const grasp::BaseMove a = grasp::suggestBaseMove(shape, hand, arm, cp);
    const grasp::BaseMove b = grasp::suggestBaseMove(shape, hand, arm, cp);
    EXPECT_EQ(a.found, b.found);
    EXPECT_EQ(a.dx, b.dx);
    EXPECT_EQ(a.dy, b.dy);
    EXPECT_EQ(a.dtheta, b.dtheta);
    EXPECT_EQ(a.candidate, b.candidate);
    EXPECT_EQ(a.naoqi(), b.naoqi());
  }
}

TEST(BaseMove, AMoveTheRunDoesNotPlanIsNotTakenAndTheSearchGoesOn) {
  // BaseMoveParams::verify stands for the run planned after the move: a move it refuses is never returned;
  // the next cheapest that passes is; when it refuses every one (up to max_verifications) there is no move,
  // and the reason names the first refused walk and why.
  const auto& arm = rightArm();
  grasp::HandReach hand;
  grasp::CandidateParams cp;
  const ObjectShape shape = placed(kCases[0]);
  const grasp::BaseMove plain = grasp::suggestBaseMove(shape, hand, arm, cp);
  ASSERT_TRUE(plain.found && plain.needed) << plain.reason;
  EXPECT_EQ(plain.verified, 0);
  std::vector<Pose> asked;
  grasp::BaseMoveParams bp;
  bp.verify = [&](const Pose& T) -> std::string {
    asked.push_back(T);
    return asked.size() <= 2 ? "the straight approach p1 -> p2 is in collision (map)" : "";
  };
  const grasp::BaseMove m = grasp::suggestBaseMove(shape, hand, arm, cp, bp);
  ASSERT_TRUE(m.found) << m.reason;
  ASSERT_GE(asked.size(), 3u);
  EXPECT_EQ(m.verified, int(asked.size()));
  // The moves refused are not the one returned, which the check accepted; none is cheaper than the move
  // found without the check (the cheapest of the grids).
  const Pose Tm = grasp::baseMoveTransform(m.dx, m.dy, m.dtheta);
  for (std::size_t k = 0; k < 2; ++k) EXPECT_GT((asked[k].matrix() - Tm.matrix()).norm(), 1e-9) << k;
  bool returned_was_accepted = false;
  for (std::size_t k = 2; k < asked.size(); ++k) returned_was_accepted |= (asked[k].matrix() - Tm.matrix()).norm() < 1e-12;
  EXPECT_TRUE(returned_was_accepted);
  EXPECT_GE(m.cost, plain.cost - 1e-12);

  bp.verify = [&](const Pose&) -> std::string { return "start configuration is in collision (map)"; };
  bp.max_verifications = 3;
  const grasp::BaseMove none = grasp::suggestBaseMove(shape, hand, arm, cp, bp);
  EXPECT_FALSE(none.found);
  EXPECT_EQ(none.verified, 3);
  EXPECT_NE(none.reason.find("after a walk of dx"), std::string::npos) << none.reason;
  EXPECT_NE(none.reason.find("start configuration is in collision (map)"), std::string::npos) << none.reason;
  EXPECT_EQ(none.reason.find("ALMotion.moveTo("), std::string::npos) << "no move to suggest: " << none.reason;
}

TEST(BaseMove, TheApproachShortcutNeverRefusesWhatCheckCandidatesAccepts) {
  // approachMayPass is a necessary condition of the approach check: over cans across the reachable region,
  // every accepted candidate passes it; and it refuses some refused ones (else it would be no shortcut).
  const auto& arm = rightArm();
  grasp::CandidateParams cp;
  int accepted = 0, pruned = 0;
  for (double x = 0.0; x <= 0.3; x += 0.05)
    for (double y = -0.35; y <= 0.1; y += 0.05)
      for (double z : {-0.05, 0.05, 0.15}) {
        for (const auto& g : checkedCandidates(can(Vec3(x, y, z)))) {
          const bool may = grasp::approachMayPass(arm, g.grasp_point, g.approach, cp.approach_cone_rad);
          if (g.feasible) {
            ++accepted;
            ASSERT_TRUE(may) << "candidate " << g.index << " at " << g.grasp_point.transpose();
          } else if (!may) {
            ++pruned;
          }
        }
      }
  EXPECT_GT(accepted, 20);
  EXPECT_GT(pruned, 100);
}

}  // namespace
}  // namespace naograsp
