#pragma once
/// \file A small validity checker for the NAO right arm in joint space (robot scenarios,
/// `robot: nao_right_arm`): the upper arm, forearm and hand as capsules on the FK link frames, tested
/// against the torso box and the scenario's boxes and spheres (torso frame). Motions are checked at
/// discrete joint steps of the scenario's check_resolution (rad, max-norm). The mapping module provides the
/// real arm collision model against the occupancy map; this one is for the planning benchmark only.

#include <array>
#include <vector>

#include "naograsp/kinematics/arm_model.hpp"
#include "naograsp/planning/scenario.hpp"
#include "naograsp/planning/state_checker.hpp"

namespace naograsp::app {

/// Arm capsules vs boxes/spheres. Thread-safe (FK workspace on the stack per call).
class ArmScenarioChecker : public planning::StateChecker {
 public:
  /// `scenario.robot` must be nao_right_arm; its dim (4 or 5) is the number of joints.
  explicit ArmScenarioChecker(const planning::Scenario& scenario);
  bool isValid(const JointVector& q) const override;
  bool isMotionValid(const JointVector& a, const JointVector& b) const override;

  /// Capsule axes (shoulder, elbow, wrist, hand points; torso frame, m) for configuration q.
  std::array<Vec3, 4> linkPoints(const JointVector& q) const;
  /// The model used.
  const kinematics::ArmModel& model() const { return model_; }

 private:
  kinematics::ArmModel model_;
  planning::PlanProblem problem_;
  std::vector<planning::Obstacle> obstacles_;
  Vec3 torso_min_, torso_max_;
  double radius_;
  double resolution_;
};

/// Distance between segment [a, b] and the closed box [lo, hi] (0 if they meet); exact up to 1e-9 m
/// (golden-section search on the convex distance along the segment).
double segmentBoxDistance(const Vec3& a, const Vec3& b, const Vec3& lo, const Vec3& hi);

}  // namespace naograsp::app
