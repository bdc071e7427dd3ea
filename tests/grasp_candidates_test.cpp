// Grasp candidates (issue #25 item 2-3): the shape fit chooses the model the points support, candidates
// close across the object's true extent, the width and approach checks give their measured cause.
// Truth comes from synthetic shapes made here and from the bundled scene's YAML, not from the code under test.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>

#include "naograsp/calibration/similarity.hpp"
#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/rng.hpp"
#include "naograsp/grasp/trajectory.hpp"
#include "naograsp/perception/simulate.hpp"
#include "naograsp/grasp/grasp_candidates.hpp"
#include "naograsp/grasp/grasp_config.hpp"
#include "naograsp/grasp/hand_model.hpp"
#include "naograsp/kinematics/dynamics.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "naograsp/kinematics/inverse.hpp"
#include "naograsp/mapping/arm_collision.hpp"
#include "naograsp/perception/pcd_io.hpp"
#include "naograsp/workflow/grasp_run.hpp"
#include "sent_motion_truth.hpp"
#include "test_support.hpp"

namespace naograsp {
namespace {

std::string repo(const std::string& rel) { return test::sourceDir() + "/" + rel; }

/// Points on the camera-facing half of an upright cylinder's side and its top, with noise.
std::vector<Vec3> cylinderPoints(const Vec3& c, double r, double h, const Vec3& view, std::mt19937_64& rng) {
  std::normal_distribution<double> noise(0, 0.001);
  std::vector<Vec3> pts;
  const double a0 = std::atan2(view.y(), view.x());
  for (int i = 0; i < 60; ++i)
    for (int k = 0; k < 20; ++k) {
      const double a = a0 - M_PI / 2 + M_PI * i / 59.0;
      pts.push_back(c + Vec3(r * std::cos(a) + noise(rng), r * std::sin(a) + noise(rng), -h / 2 + h * k / 19.0));
    }
  return pts;
}

mapping::Box uprightBox(const Vec3& c, const Vec3& size, double yaw) {
  mapping::Box b;
  b.T_torso_box.linear() = Eigen::AngleAxisd(yaw, Vec3::UnitZ()).toRotationMatrix();
  b.T_torso_box.translation() = c;
  b.half_extents = 0.5 * size;
  return b;
}

TEST(ObjectShape, ACylinderIsFoundFromItsVisibleHalfAndABoxStaysABox) {
  std::mt19937_64 rng(5);
  const Vec3 c(0.17, -0.1, 0.025);
  const auto pts = cylinderPoints(c, 0.0225, 0.09, Vec3(1, 0, 0), rng);
  const auto shape = grasp::fitObjectShape(pts, uprightBox(c, Vec3(0.05, 0.048, 0.09), 0.0), Vec3::UnitZ());
  EXPECT_EQ(shape.model, grasp::ObjectShape::Model::kCylinder) << shape.reason;
  EXPECT_NEAR(shape.radius(), 0.0225, 0.002) << shape.reason;
  EXPECT_NEAR((shape.center() - c).head<2>().norm(), 0.0, 0.002);
  // A box's two visible faces.
  std::vector<Vec3> box_pts;
  const mapping::Box b = uprightBox(c, Vec3(0.06, 0.10, 0.12), 0.3);
  for (int i = 0; i < 40; ++i)
    for (int k = 0; k < 20; ++k) {
      const double z = -0.06 + 0.12 * k / 19.0;
      box_pts.push_back(b.T_torso_box * Vec3(0.03, -0.05 + 0.10 * i / 39.0, z));
      box_pts.push_back(b.T_torso_box * Vec3(-0.03 + 0.06 * i / 39.0, -0.05, z));
    }
  const auto bs = grasp::fitObjectShape(box_pts, b, Vec3::UnitZ());
  EXPECT_EQ(bs.model, grasp::ObjectShape::Model::kBox) << bs.reason;
  EXPECT_NEAR(grasp::narrowestWidth(bs), 0.06, 1e-9);
}

TEST(ObjectShape, TheBundledCanIsACylinderOfItsTrueRadius) {
  const auto c = grasp::loadGraspConfig(repo("grasp/grasp.yaml"));
  const auto cloud = perception::loadPcd(repo("clouds/grasp_clear.pcd"));
  const auto T = calibration::loadCalibration(repo("calib/calib.yaml"));
  const auto t = workflow::perceiveTarget(cloud, T, c.perception);
  ASSERT_TRUE(t.ok());
  std::vector<Vec3> pts;
  for (int i : t->perception.target.indices) pts.push_back(T.apply(cloud.xyz[std::size_t(i)].vec()));
  const auto shape = grasp::fitObjectShape(pts, t->box_torso, t->table.normal);
  EXPECT_EQ(shape.model, grasp::ObjectShape::Model::kCylinder) << shape.reason;
  EXPECT_NEAR(shape.radius(), 0.0175, 0.004) << shape.reason;  // clouds/grasp_clear.yaml: radius_m 0.0175
}

TEST(GraspCandidates, EveryCandidateClosesAcrossTheObjectsTrueExtent) {
  grasp::ObjectShape box;
  box.T_torso_object.linear() = Eigen::AngleAxisd(0.4, Vec3::UnitZ()).toRotationMatrix();
  box.T_torso_object.translation() = Vec3(0.17, -0.1, 0.03);
  box.size_m = Vec3(0.04, 0.09, 0.10);
  grasp::CandidateParams p;
  const grasp::HandReach hand;
  const auto cands = grasp::generateCandidates(box, hand, p);
  ASSERT_EQ(cands.size(), std::size_t(2 + (p.oblique ? 2 : 1) * p.azimuths * p.heights));
  const Mat3 R = box.T_torso_object.linear();
  for (const auto& g : cands) {
    EXPECT_NEAR(g.approach.norm(), 1.0, 1e-12);
    EXPECT_NEAR(g.closing_axis.norm(), 1.0, 1e-12);
    EXPECT_NEAR(g.approach.dot(g.closing_axis), 0.0, 1e-12);
    EXPECT_NEAR(g.closing_axis.z(), 0.0, 1e-12);  // closing horizontally
    // The approach's elevation by kind: straight down, level, 45 deg down.
    const double down = -g.approach.dot(box.up());
    if (g.kind == grasp::GraspCandidate::Kind::kTop) {
      EXPECT_NEAR(down, 1.0, 1e-12);
    } else if (g.kind == grasp::GraspCandidate::Kind::kSide) {
      EXPECT_NEAR(down, 0.0, 1e-12);
    } else {
      EXPECT_NEAR(down, std::sqrt(0.5), 1e-12);
    }
    // The box's width along the closing axis from its corners (independent of widthAcross).
    double lo = 1e9, hi = -1e9;
    for (int k = 0; k < 4; ++k) {
      const Vec3 corner = R * Vec3((k & 1 ? 0.5 : -0.5) * box.size_m.x(), (k & 2 ? 0.5 : -0.5) * box.size_m.y(), 0);
      lo = std::min(lo, corner.dot(g.closing_axis));
      hi = std::max(hi, corner.dot(g.closing_axis));
    }
    EXPECT_NEAR(g.width_m, hi - lo, 1e-9);
    EXPECT_LT((g.pregrasp - (g.grasp_point - p.approach_distance_m * g.approach)).norm(), 1e-12);
    EXPECT_NEAR((g.lift - g.grasp_point).z(), p.lift_height_m, 1e-12);
    // The fingers close on the object; the palm (the hand point) stays outside it, on the approach side.
    EXPECT_GT(g.contact_point.z(), box.center().z() - 0.5 * box.size_m.z());
    EXPECT_LT(g.contact_point.z(), box.center().z() + 0.5 * box.size_m.z());
    const Vec3 local = R.transpose() * (g.grasp_point - box.center());
    const bool outside = std::abs(local.x()) > 0.5 * box.size_m.x() || std::abs(local.y()) > 0.5 * box.size_m.y() ||
                         std::abs(local.z()) > 0.5 * box.size_m.z();
    EXPECT_TRUE(outside) << local.transpose();
    EXPECT_GT((g.contact_point - g.grasp_point).dot(g.approach), 0.0);
  }
}

// The table as a known solid: no candidate the check accepts has the arm in the table on its final approach,
// at the grasp or at the lift, decided by FCL on the arm's capsules (not by the check's own sampling); and
// low grasps whose forearm dips into it are refused with the table named.
// The table of the candidate tests (top at z = -0.02, near edge at x = 0.08) and candidate parameters against
// it: the arm's capsules (the hand's shrunk to the wrist) and the open hand's boxes, as the run has them.
mapping::Box testTable() {
  mapping::Box table;
  table.T_torso_box.translation() = Vec3(0.25, -0.10, -0.035);
  table.half_extents = Vec3(0.17, 0.35, 0.015);
  return table;
}
grasp::CandidateParams tableParams(const mapping::Box& table) {
  grasp::CandidateParams p;
  p.bottom_clearance_m = 0.0285;
  p.known_solids = {table};
  p.arm_geometry = mapping::defaultArmCollisionConfig(kinematics::Side::kRight);
  p.arm_geometry->hand_radius_m = 0.015;
  for (const auto& b : grasp::boundingBoxes(grasp::HandModel::nao(kinematics::Side::kRight).approachSolids()))
    p.open_hand_boxes.push_back(b);
  return p;
}

TEST(GraspCandidates, AcceptedCandidatesKeepTheArmOutOfTheTableByFcl) {
  const auto arm = kinematics::ArmModel::nao(kinematics::Side::kRight, 4);
  const grasp::HandReach nao = grasp::handReach(grasp::HandModel::nao(kinematics::Side::kRight));
  const mapping::Box table = testTable();
  // The open hand's boxes too (grown by the margin, as the run's checkers grow them); FCL gets the same boxes
  // as hand solids. At the grasp and the lift the hand is closed: FCL with the closed hand's boxes there.
  grasp::CandidateParams p = tableParams(table);
  const auto hand_model = grasp::HandModel::nao(kinematics::Side::kRight);
  mapping::ArmCollisionConfig fcl_config = *p.arm_geometry;
  fcl_config.self_collision = false;
  fcl_config.static_boxes = {table};
  for (const auto& b : p.open_hand_boxes) fcl_config.hand_solids.push_back({true, b.T_torso_box, b.half_extents});
  const mapping::FclArmChecker fcl(arm, fcl_config, nullptr);
  auto closedChecker = [&](double width) {
    mapping::ArmCollisionConfig c = fcl_config;
    c.hand_solids.clear();
    for (const auto& b : grasp::boundingBoxes(*hand_model.carrySolids(width)))
      c.hand_solids.push_back({true, b.T_torso_box, b.half_extents});
    return mapping::FclArmChecker(arm, c, nullptr);
  };
  int accepted = 0, table_refusals = 0, hand_refusals = 0;
  for (const Vec3& at : {Vec3(0.23, -0.12, 0.025), Vec3(0.20, -0.05, 0.015), Vec3(0.15, -0.20, 0.025)}) {
    grasp::ObjectShape can;
    can.model = grasp::ObjectShape::Model::kCylinder;
    can.T_torso_object.translation() = at;
    can.size_m = Vec3(0.035, 0.035, 2 * (at.z() + 0.02));
    auto cands = grasp::generateCandidates(can, nao, p);
    grasp::checkCandidates(cands, can, nao, arm, p);
    for (const auto& g : cands) {
      table_refusals += g.reason.find("the arm meets a known solid (the table)") != std::string::npos;
      hand_refusals += g.reason.find("hand's digits or palm") != std::string::npos;
      if (!g.feasible) continue;
      ++accepted;
      const auto chain =
          grasp::approachChain(arm, g.pregrasp, g.grasp_point, g.approach_joints, 0.002, 0.2, g.hold_elbow_yaw);
      ASSERT_FALSE(chain.empty());
      for (const auto& q : chain) EXPECT_EQ(fcl.check(q), mapping::CollisionKind::kNone) << g.index;
      const auto q_lift = kinematics::solvePositionIk(arm, g.lift, g.approach_joints);
      ASSERT_TRUE(q_lift.ok());
      const auto closed = closedChecker(g.width_m);
      EXPECT_EQ(closed.check(g.approach_joints), mapping::CollisionKind::kNone) << g.index;
      EXPECT_EQ(closed.check(*q_lift), mapping::CollisionKind::kNone) << g.index;
    }
  }
  EXPECT_GT(accepted, 0);
  EXPECT_GT(table_refusals, 0);
  EXPECT_GT(hand_refusals, 0);
}

// Near the torso the arm cannot fold back far enough for a pre-grasp with the fingertips short of the object;
// one with the open digits either side of it (the fingertips past its near surface) is taken instead, but only
// where FCL finds the open hand's boxes, grown by the margin, clear of the object's box and of the table there
// (the far phase's rule), and the arm clear of the table along the approach. Every candidate feasible without
// such pre-grasps stays feasible with them.
TEST(GraspCandidates, AStraddlingPreGraspIsTakenOnlyWithTheOpenHandClearOfTheObjectsBox) {
  const auto arm = kinematics::ArmModel::nao(kinematics::Side::kRight, 4);
  const auto hand_model = grasp::HandModel::nao(kinematics::Side::kRight);
  const grasp::HandReach nao = grasp::handReach(hand_model);
  const mapping::Box table = testTable();
  grasp::CandidateParams p = tableParams(table);
  // The shipped run's candidate grid and fingertip rule.
  const auto shipped = grasp::loadGraspConfig(repo("grasp/grasp.yaml"));
  p.azimuths = shipped.grasp.azimuths;
  p.heights = shipped.grasp.heights;
  p.approach_cone_rad = shipped.grasp.approach_cone_rad;
  p.tip_clearance_m = hand_model.approachSolids().phalanges[0].radius + p.arm_geometry->safety_margin_m + 0.002;
  grasp::CandidateParams strict = p;
  strict.straddling_pregrasp = false;
  int straddling = 0, feasible = 0;
  for (double x : {0.16, 0.18, 0.20, 0.22, 0.24})
    for (double y : {-0.08, -0.05, -0.02, 0.01}) {
      grasp::ObjectShape box;
      box.model = grasp::ObjectShape::Model::kBox;
      box.size_m = Vec3(0.031, 0.030, 0.128);
      box.T_torso_object = uprightBox(Vec3(x, y, -0.02 + 0.064), box.size_m, -0.05).T_torso_box;
      auto with = grasp::generateCandidates(box, nao, p);
      auto without = with;
      grasp::checkCandidates(with, box, nao, arm, p);
      grasp::checkCandidates(without, box, nao, arm, strict);
      mapping::ArmCollisionConfig fcl_config = *p.arm_geometry;
      fcl_config.self_collision = false;
      fcl_config.static_boxes = {table, {box.T_torso_object, 0.5 * box.size_m}};
      for (const auto& b : p.open_hand_boxes) fcl_config.hand_solids.push_back({true, b.T_torso_box, b.half_extents});
      const mapping::FclArmChecker far(arm, fcl_config, nullptr);
      fcl_config.static_boxes = {table};
      fcl_config.hand_solids.clear();
      const mapping::FclArmChecker arm_only(arm, fcl_config, nullptr);
      ASSERT_EQ(with.size(), without.size());
      for (std::size_t i = 0; i < with.size(); ++i) {
        const auto& g = with[i];
        if (without[i].feasible) { EXPECT_TRUE(g.feasible) << g.index << ": " << g.reason; }
        if (!g.feasible) continue;
        ++feasible;
        if (without[i].feasible) continue;
        // Fingertips past the object's near surface at the pre-grasp: the case the strict rule refused.
        const double d_min = nao.finger_length_m - g.surface_distance_m + p.tip_clearance_m;
        if (g.from_above || (g.pregrasp - g.grasp_point).norm() >= d_min - 1e-9) continue;
        ++straddling;
        const auto chain =
            grasp::approachChain(arm, g.pregrasp, g.grasp_point, g.approach_joints, 0.002, 0.2, g.hold_elbow_yaw);
        ASSERT_FALSE(chain.empty());
        EXPECT_EQ(far.check(chain.front()), mapping::CollisionKind::kNone) << g.index;
        for (const auto& q : chain) EXPECT_EQ(arm_only.check(q), mapping::CollisionKind::kNone) << g.index;
      }
    }
  EXPECT_GT(feasible, 0);
  EXPECT_GT(straddling, 0) << "near the torso some candidate should need a straddling pre-grasp";
}

TEST(GraspCandidates, APayloadTheArmCannotHoldAtTheGraspOrTheLiftIsRefusedThere) {
  // The static torque of the payload (kinematics::gravityTorques, itself checked against KDL's RNE in
  // dynamics_test) against the URDF efforts: with a light can every accepted candidate is within them at
  // the grasp and the lift; a heavier can loses exactly the candidates that exceed them, each refused with
  // the joint and its figures; far too heavy, none is left.
  const auto arm = kinematics::ArmModel::nao(kinematics::Side::kRight, 4);
  const grasp::HandReach nao = grasp::handReach(grasp::HandModel::nao(kinematics::Side::kRight));
  const JointVector effort = kinematics::effortLimits(arm);
  grasp::ObjectShape can;
  can.model = grasp::ObjectShape::Model::kCylinder;
  can.T_torso_object.translation() = Vec3(0.19, -0.10, 0.025);
  can.size_m = Vec3(0.035, 0.035, 0.09);
  auto exceeds = [&](const JointVector& q, double kg) {
    const JointVector tau = kinematics::gravityTorques(arm, q, kg);
    for (int j = 0; j < arm.dof(); ++j)
      if (std::abs(tau[j]) > effort[j]) return true;
    return false;
  };
  std::map<double, int> accepted, cut;
  for (double kg : {0.05, 0.5, 0.7, 3.0}) {
    grasp::CandidateParams p;
    p.payload_kg = kg;
    auto cands = grasp::generateCandidates(can, nao, p);
    grasp::checkCandidates(cands, can, nao, arm, p);
    grasp::CandidateParams unweighed = p;
    unweighed.payload_kg = -1;
    auto plain = grasp::generateCandidates(can, nao, unweighed);
    grasp::checkCandidates(plain, can, nao, arm, unweighed);
    ASSERT_EQ(plain.size(), cands.size());
    for (std::size_t i = 0; i < cands.size(); ++i) {
      const auto& g = cands[i];
      const auto q_lift = kinematics::solvePositionIk(arm, g.lift, g.approach_joints);
      if (g.feasible) {
        ++accepted[kg];
        EXPECT_TRUE(plain[i].feasible) << g.index;
        ASSERT_TRUE(q_lift.ok());
        EXPECT_FALSE(exceeds(g.approach_joints, kg) || exceeds(*q_lift, kg)) << g.index;
      } else if (plain[i].feasible) {
        // Lost to the payload alone (at its generated depth or the deeper retry's, whose pose is plain's).
        ++cut[kg];
        const auto& h = plain[i];
        const auto h_lift = kinematics::solvePositionIk(arm, h.lift, h.approach_joints);
        ASSERT_TRUE(h_lift.ok());
        EXPECT_TRUE(exceeds(h.approach_joints, kg) || exceeds(*h_lift, kg)) << g.index << ": " << g.reason;
      }
      if (g.reason.find("payload") != std::string::npos) {
        EXPECT_NE(g.reason.find(" N m at R"), std::string::npos) << g.reason;
        EXPECT_NE(g.reason.find("URDF effort"), std::string::npos) << g.reason;
        EXPECT_TRUE(exceeds(g.approach_joints, kg) || (q_lift.ok() && exceeds(*q_lift, kg))) << g.reason;
      }
    }
    std::printf("  payload %.2f kg: %d accepted, %d lost to the payload\n", kg, accepted[kg], cut[kg]);
  }
  EXPECT_GT(accepted[0.05], 0);
  EXPECT_EQ(cut[0.05], 0);
  EXPECT_GT(cut[0.5] + cut[0.7], 0);
  EXPECT_EQ(accepted[3.0], 0);
}

TEST(GraspCandidates, RefusalsNameTheMeasuredCauseAndFeasibleOnesCarryTheirJoints) {
  const auto arm = kinematics::ArmModel::nao(kinematics::Side::kRight, 4);
  grasp::HandReach hand;
  hand.max_width_m = 0.062;
  grasp::CandidateParams p;
  // Every candidate of `shape` refused for its width, the hand's opening named.
  auto expectAllTooWide = [&](const grasp::ObjectShape& shape, const grasp::HandReach& h, const std::string& opens) {
    auto all = grasp::generateCandidates(shape, h, p);
    grasp::checkCandidates(all, shape, h, arm, p);
    for (const auto& g : all) {
      EXPECT_FALSE(g.feasible);
      EXPECT_NE(g.reason.find("the hand opens " + opens), std::string::npos) << g.reason;
    }
  };
  // A flat object 205 x 178 mm: no candidate fits the hand.
  grasp::ObjectShape flat;
  flat.T_torso_object.translation() = Vec3(0.17, -0.1, 0.0);
  flat.size_m = Vec3(0.205, 0.178, 0.04);
  expectAllTooWide(flat, hand, "62 mm");
  std::vector<grasp::GraspCandidate> cands;
  // A can within reach: some candidates are feasible, each with joints reaching the grasp point with the
  // forearm within the cone of its approach.
  grasp::ObjectShape can;
  can.model = grasp::ObjectShape::Model::kCylinder;
  can.T_torso_object.translation() = Vec3(0.23, -0.12, 0.025);  // the bundled scenes' can
  can.size_m = Vec3(0.035, 0.035, 0.09);
  const grasp::HandReach nao = grasp::handReach(grasp::HandModel::nao(kinematics::Side::kRight));
  p.bottom_clearance_m = 0.0285;  // the grasp run's: the open hand's solids (18.5 mm + 5 mm margin) clear the table
  cands = grasp::generateCandidates(can, nao, p);
  grasp::checkCandidates(cands, can, nao, arm, p);
  int feasible = 0;
  kinematics::ArmData data(arm);
  for (const auto& g : cands) {
    if (!g.feasible) {
      EXPECT_FALSE(g.reason.empty());
      continue;
    }
    ++feasible;
    ASSERT_EQ(g.approach_joints.size(), 4);
    EXPECT_TRUE(arm.withinLimits(g.approach_joints, 1e-9));
    kinematics::forwardKinematics(arm, g.approach_joints, data);
    const Pose& T = data.T_torso_link[int(kinematics::ArmLink::kHand)];
    EXPECT_LT((T.translation() - g.grasp_point).norm(), 1e-6);
    // The forearm (hand x) along the approach, the hand's closing axis (z, the wrist held at 0) along the
    // candidate's: the larger of the two angles.
    const double along = std::acos(std::clamp(T.linear().col(0).dot(g.approach), -1.0, 1.0));
    const double across = std::acos(std::clamp(std::abs(T.linear().col(2).dot(g.closing_axis)), 0.0, 1.0));
    const double angle = std::max(along, across);
    EXPECT_NEAR(angle, g.approach_error_rad, 1e-9);
    EXPECT_LE(angle, p.approach_cone_rad + 1e-12);
    // The open hand (URDF digits and palm) clear of the can all along the approach the run will make, and the
    // object's axis where the hand holds an object of its width (graspCenter, its offset along the hand's z).
    const auto chain = grasp::approachChain(arm, g.pregrasp, g.grasp_point, g.approach_joints);
    ASSERT_FALSE(chain.empty());
    EXPECT_GE(grasp::chainClearance(arm, chain, *nao.open_solids, can), p.open_hand_clearance_m);
    // In the hand frame the object's axis point is on the hand's x-z plane at graspCenter's offset along z
    // (the thumb and fingers are not symmetric about the hand's x axis).
    const Vec3 local = T.inverse() * g.contact_point;
    EXPECT_NEAR(local.z(), nao.graspCenter(g.width_m).z(), 0.001) << g.index;
    EXPECT_NEAR(local.y(), 0.0, 0.001) << g.index;
  }
  EXPECT_GT(feasible, 0);
  // A can 45 mm across is within the usable opening (54.7 mm, tip to tip) but the open fingers, straight along
  // the approach 9.3 mm above the hand's axis, would run into it at the grasp centre: a candidate that fits
  // does so only with its hand point farther out, and keeps the clearance all along its approach.
  grasp::ObjectShape wide = can;
  wide.size_m = Vec3(0.045, 0.045, 0.09);
  auto wide_cands = grasp::generateCandidates(wide, nao, p);
  grasp::checkCandidates(wide_cands, wide, nao, arm, p);
  int open_hand_refusals = 0;
  for (const auto& g : wide_cands) {
    open_hand_refusals += g.reason.find("the open hand does not fit round the object") != std::string::npos;
    if (!g.feasible) continue;
    EXPECT_GT(g.deeper_m, 0.0) << grasp::toString(g.kind) << " #" << g.index;
    const auto chain = grasp::approachChain(arm, g.pregrasp, g.grasp_point, g.approach_joints);
    ASSERT_FALSE(chain.empty());
    EXPECT_GE(grasp::chainClearance(arm, chain, *nao.open_solids, wide), p.open_hand_clearance_m);
  }
  EXPECT_GT(open_hand_refusals, 0);
  // Above the usable opening nothing fits, for the width.
  grasp::ObjectShape too_wide = can;
  too_wide.size_m = Vec3(0.056, 0.056, 0.09);
  expectAllTooWide(too_wide, nao, "55 mm");
  // Ranked: feasible first, scores not increasing.
  const auto ranked = grasp::rankCandidates(cands, can);
  for (std::size_t i = 1; i < ranked.size(); ++i) {
    if (ranked[i].feasible) {
      EXPECT_TRUE(ranked[i - 1].feasible);
      EXPECT_GE(ranked[i - 1].score, ranked[i].score);
    }
  }
}


// ---- The whole run with candidates (issue #25 items 0, 3, 4, 5): on a scene rendered here, measured against
// the simulator's true can, not against the model the planner used.

namespace {
namespace fs = std::filesystem;

/// The bundled clear scene with the can moved to `center` (torso frame), rendered with seed 11.
perception::Cloud canScene(const Vec3& center, const std::string& dir) {
  std::string text = readFile(repo("clouds/grasp_clear.yaml"));
  const std::string from = "center_m: [0.23, -0.12, 0.025]";
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos);
  std::ostringstream to;
  to << "center_m: [" << center.x() << ", " << center.y() << ", " << center.z() << "]";
  text.replace(at, from.size(), to.str());
  writeFileAtomic(dir + "/scene.yaml", text);
  Rng rng(11);
  return perception::renderScene(perception::loadScene(dir + "/scene.yaml"), rng).cloud;
}

grasp::GraspConfig candidateConfig() {
  auto c = grasp::loadGraspConfig(repo("grasp/grasp.yaml"));
  c.planner.time_s = 600.0;
  c.grasp.mode = grasp::GraspMode::kCandidates;
  c.place_on_table = true;
  return c;
}

double axisClearance(const workflow::GraspRun& run, const kinematics::ArmModel& arm, const mapping::Box& box,
                     double t0, double t1, int first, int last) {
  return test::sentAxisClearance(run, arm, box, t0, t1, first, last);
}

double labelTime(const workflow::GraspRun& run, const std::string& label) {
  for (std::size_t k = 0; k < run.trajectory.size(); ++k)
    if (run.trajectory.labels[k] == label) return run.trajectory.times_s[k];
  return -1;
}

}  // namespace

TEST(GraspCandidatesRun, TheChosenGraspFitsTheHandAndTheArmStaysOutOfTheTrueCan) {
  const std::string dir = test::makeTempDir("cands");
  const Vec3 can_center(0.23, -0.14, 0.025);  // the can of clouds/grasp_clear.yaml (r 17.5 mm, 90 mm tall) moved
  const auto cloud = canScene(can_center, dir);
  const auto T = calibration::loadCalibration(repo("calib/calib.yaml"));
  const auto c = candidateConfig();
  const auto r = workflow::runGrasp(cloud, T, c);
  ASSERT_TRUE(r.ok()) << r.message();
  ASSERT_GE(r->chosen, 0);
  const auto& k = r->candidates[std::size_t(r->chosen)];
  const auto hand = grasp::HandModel::nao(c.side);
  EXPECT_NEAR(k.width_m, 0.035, 0.003);  // the true diameter
  EXPECT_LT(k.width_m, hand.maxUsableOpening());
  EXPECT_EQ(r->shape.model, grasp::ObjectShape::Model::kCylinder) << r->shape.reason;
  mapping::Box can;
  can.T_torso_box.translation() = can_center;
  can.half_extents = Vec3(0.0175, 0.0175, 0.045);
  const auto arm = kinematics::ArmModel::nao(c.side, 4);
  const double t1 = labelTime(*r, "p1"), t2 = labelTime(*r, "p2"), t4 = labelTime(*r, "p4");
  // The open hand's digits and palm (URDF solids) never enter the true can before the fingers close.
  EXPECT_GE(test::sentOpenHandClearance(*r, arm, test::trueCylinder(can_center, 0.0175, 0.09), 0.0, t2), 0.0);
  ASSERT_GT(t1, 0);
  ASSERT_GT(t2, t1);
  // Up to the pre-grasp the arm's axis and the open fingers' line never enter the true can; until the fingers
  // close, the upper arm and forearm keep 5 mm from it (the hand's own solids: sentOpenHandClearance below).
  EXPECT_GT(axisClearance(*r, arm, can, 0.0, t1, 0, 3), 0.0);
  EXPECT_GT(axisClearance(*r, arm, can, 0.0, t2, 0, 1), 0.005);
  // The release puts the can's bottom on the table: the hand ends as high above the table as at the grasp
  // plus the place clearance (both points over the same flat table).
  kinematics::ArmData data(arm);
  Vec3 h2 = Vec3::Zero(), h4 = Vec3::Zero();
  for (std::size_t i = 0; i < r->trajectory.size(); ++i) {
    if (r->trajectory.labels[i] == "p2") h2 = kinematics::handPosition(arm, r->trajectory.joints[i]);
    if (r->trajectory.labels[i] == "p4") h4 = kinematics::handPosition(arm, r->trajectory.joints[i]);
  }
  ASSERT_GT(t4, t2);
  EXPECT_GE(h4.z() - h2.z(), 0.0);
  EXPECT_LE(h4.z() - h2.z(), 0.015);
  // The payload's torques were checked and are below the URDF effort.
  ASSERT_TRUE(r->torque_checked);
  EXPECT_FALSE(r->torque.any_exceeds_effort);
  // The paper's centre grasp on the same scene drives the hand into the can: the old rule this replaces.
  auto centre = c;
  centre.grasp.mode = grasp::GraspMode::kCentre;
  centre.place_on_table = false;
  const auto rc = workflow::runGrasp(cloud, T, centre);
  if (rc.ok()) { EXPECT_LT(axisClearance(*rc, arm, can, 0.0, labelTime(*rc, "p2"), 2, 3), 0.0); }
  fs::remove_all(dir);
}

TEST(GraspCandidatesRun, RefusalsSayWhatWouldMakeAGraspExist) {
  const auto T = calibration::loadCalibration(repo("calib/calib.yaml"));
  auto c = candidateConfig();
  // The can 5 cm nearer the body (where the bundled scenes had it) is too near for the 4-DOF arm's
  // approaches: the run says where to stand.
  const std::string near_dir = test::makeTempDir("near");
  const auto near = workflow::runGrasp(canScene(Vec3(0.17, -0.10, 0.025), near_dir), T, c);
  fs::remove_all(near_dir);
  ASSERT_FALSE(near.ok());
  EXPECT_EQ(near.status(), Status::kUnreachable);
  EXPECT_NE(near.message().find("ALMotion.moveTo("), std::string::npos) << near.message();
  EXPECT_NE(near.message().find("capture again"), std::string::npos) << near.message();
  {
    // The walk as suggested, then a capture of the can where the robot then sees it: it plans.
    double dx = 0, dy = 0, dth = 0;
    const auto at = near.message().find("ALMotion.moveTo(");
    ASSERT_EQ(std::sscanf(near.message().c_str() + at, "ALMotion.moveTo(%lf, %lf, %lf)", &dx, &dy, &dth), 3);
    const double co = std::cos(dth), si = std::sin(dth), x = 0.17 - dx, y = -0.10 - dy;
    const std::string after_dir = test::makeTempDir("after_walk");
    const auto after = workflow::runGrasp(canScene(Vec3(co * x + si * y, -si * x + co * y, 0.025), after_dir), T, c);
    fs::remove_all(after_dir);
    EXPECT_TRUE(after.ok()) << near.message() << " -> " << after.message();
  }
  // Too heavy: the torque at the shoulder above the URDF effort.
  const std::string dir = test::makeTempDir("heavy");
  const auto cloud = canScene(Vec3(0.23, -0.14, 0.025), dir);
  c.grasp.payload_kg = 0.6;
  const auto heavy = workflow::runGrasp(cloud, T, c);
  ASSERT_FALSE(heavy.ok());
  EXPECT_EQ(heavy.status(), Status::kInvalidInput);
  EXPECT_NE(heavy.message().find("payload 0.6 kg needs"), std::string::npos) << heavy.message();
  EXPECT_NE(heavy.message().find("RShoulderPitch, limit 1.329 N m"), std::string::npos) << heavy.message();
  fs::remove_all(dir);
}

}  // namespace
}  // namespace naograsp


namespace naograsp {
namespace {

// The shipped default (grasp/grasp.yaml: candidates, the object put down on the table) on both bundled
// scenes, measured against the simulator's truth files: the true can's and block's boxes (axis-aligned in
// the torso frame, as the scenes place them), not the solids the planner used.
TEST(GraspCandidatesRun, TheShippedDefaultGraspsTheBundledCanAndKeepsClearOfTheTrueSolids) {
  const auto T = calibration::loadCalibration(repo("calib/calib.yaml"));
  for (const std::string scene : {"grasp_clear", "grasp_obstacle"}) {
    SCOPED_TRACE(scene);
    auto c = grasp::loadGraspConfig(repo("grasp/grasp.yaml"));
    EXPECT_EQ(c.grasp.mode, grasp::GraspMode::kCandidates);
    EXPECT_TRUE(c.place_on_table);
    c.planner.time_s = 600.0;
    const auto r = workflow::runGrasp(perception::loadPcd(repo("clouds/" + scene + ".pcd")), T, c);
    ASSERT_TRUE(r.ok()) << r.message();
    ASSERT_TRUE(r->check.ok()) << r->check.first_problem;
    ASSERT_GE(r->chosen, 0);
    const auto truth = nlohmann::json::parse(readFile(repo("clouds/" + scene + ".truth.json")));
    mapping::Box can;
    std::vector<mapping::Box> obstacles;
    bool found = false;
    for (const auto& o : truth["objects"]) {
      mapping::Box b;
      const auto& bt = o["box_torso"];
      b.T_torso_box.translation() = Vec3(bt["center_m"][0], bt["center_m"][1], bt["center_m"][2]);
      b.half_extents = 0.5 * Vec3(bt["size_m"][0], bt["size_m"][1], bt["size_m"][2]);
      if (o["target"].get<bool>()) {
        can = b;
        found = true;
      } else if (o["role"] == "obstacle") {
        obstacles.push_back(b);
      }
    }
    ASSERT_TRUE(found);
    EXPECT_EQ(obstacles.size(), scene == "grasp_obstacle" ? 1u : 0u);
    const auto& k = r->candidates[std::size_t(r->chosen)];
    // The fingers close on the true can: across its diameter, at its axis, between its bottom and top.
    EXPECT_NEAR(k.width_m, 2 * can.half_extents.x(), 0.003);
    // The open hand's digits and palm (URDF solids) never enter the true can before the fingers close.
    EXPECT_GE(test::sentOpenHandClearance(*r, kinematics::ArmModel::nao(c.side, 4),
                                          test::trueCylinder(can.T_torso_box.translation(), can.half_extents.x(),
                                                             2 * can.half_extents.z()),
                                          0.0, labelTime(*r, "p2")),
              0.0);
    const Vec3 axis = can.T_torso_box.translation();
    EXPECT_LT(std::hypot(k.contact_point.x() - axis.x(), k.contact_point.y() - axis.y()), 0.005);
    EXPECT_GT(k.contact_point.z(), axis.z() - can.half_extents.z());
    EXPECT_LT(k.contact_point.z(), axis.z() + can.half_extents.z());
    const auto arm = kinematics::ArmModel::nao(c.side, 4);
    const double t1 = labelTime(*r, "p1"), t2 = labelTime(*r, "p2"), end = r->trajectory.duration();
    ASSERT_GT(t2, t1);
    ASSERT_GT(t1, 0.0);
    // Until the pre-grasp the arm's axis and the open fingers' line never enter the true can; until the
    // fingers close, the upper arm and forearm keep 5 mm from it.
    EXPECT_GT(axisClearance(*r, arm, can, 0.0, t1, 0, 3), 0.0);
    EXPECT_GT(axisClearance(*r, arm, can, 0.0, t2, 0, 1), 0.005);
    // The arm's axis (to the open fingertips before the grasp, to the hand point after) never enters the
    // true block, and keeps more than the forearm's radius from it.
    for (const auto& b : obstacles) {
      EXPECT_GT(axisClearance(*r, arm, b, 0.0, t2, 0, 3), c.collision.forearm_radius_m);
      EXPECT_GT(axisClearance(*r, arm, b, t2, end, 0, 2), c.collision.forearm_radius_m);
    }
    // The hand at p2 is at the chosen grasp point (FK of the sent joints).
    for (std::size_t i = 0; i < r->trajectory.size(); ++i) {
      if (r->trajectory.labels[i] == "p2") {
        EXPECT_LT((kinematics::handPosition(arm, r->trajectory.joints[i]) - k.grasp_point).norm(), 0.002);
      }
    }
  }
}

}  // namespace
}  // namespace naograsp
