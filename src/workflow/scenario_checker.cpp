#include "naograsp/workflow/scenario_checker.hpp"

#include "naograsp/core/validate.hpp"

namespace naograsp::workflow {

namespace {

/// ArmStateChecker inside the scenario's bounds (which may be tighter than the joint limits).
class BoundedArmChecker final : public StateChecker {
 public:
  BoundedArmChecker(const planning::Scenario& s, const mapping::ArmCollisionConfig& config)
      : low_(s.problem.low),
        high_(s.problem.high),
        arm_(kinematics::ArmModel::nao(kinematics::Side::kRight, s.dim()), config, nullptr,
             mapping::CheckMode::kFastThenExact) {}
  bool isValid(const JointVector& q) const override { return inside(q) && arm_.isValid(q); }
  bool isMotionValid(const JointVector& a, const JointVector& b) const override {
    return inside(a) && inside(b) && arm_.isMotionValid(a, b);  // the bounds are a box: convex
  }
  bool isMotionValidBetweenValid(const JointVector& a, const JointVector& b) const override {
    return inside(a) && inside(b) && arm_.isMotionValidBetweenValid(a, b);
  }
  void setCancel(CancelFn cancel) override { arm_.setCancel(std::move(cancel)); }

 private:
  bool inside(const JointVector& q) const {
    if (q.size() != low_.size()) return false;
    for (Eigen::Index i = 0; i < q.size(); ++i)
      if (!(q[i] >= low_[i] && q[i] <= high_[i])) return false;
    return true;
  }
  JointVector low_, high_;
  mapping::ArmStateChecker arm_;
};

}  // namespace

mapping::ArmCollisionConfig scenarioArmConfig(const planning::Scenario& s) {
  if (s.robot != "nao_right_arm")
    throw ConfigError(s.source + ": robot = '" + s.robot + "' (the arm checker knows nao_right_arm)");
  const auto model = kinematics::ArmModel::nao(kinematics::Side::kRight, s.dim());
  for (int i = 0; i < s.dim(); ++i)
    if (s.problem.low[i] < model.lowerLimits()[i] - 1e-9 || s.problem.high[i] > model.upperLimits()[i] + 1e-9)
      throw ConfigError(s.source + ": bounds axis " + std::to_string(i) + " exceeds the joint limits of " +
                        model.jointNames()[i]);
  const double res = s.check_resolution > 0 ? s.check_resolution : 0.02;
  checkField(s.source, "check_resolution", inRange(res, 0.001, 0.2), res,
             "robot scenarios: must be in [0.001, 0.2] rad, the joint step between checked states");
  mapping::ArmCollisionConfig c = mapping::defaultArmCollisionConfig(kinematics::Side::kRight);
  c.upper_arm_radius_m = c.forearm_radius_m = c.hand_radius_m = s.link_radius_m;
  c.hand_extension_m = 0.0;
  c.safety_margin_m = 0.0;
  c.motion_resolution_rad = res;
  c.has_head = c.has_other_shoulder = false;
  c.torso.T_torso_box = Pose::Identity();
  c.torso.T_torso_box.translation() = 0.5 * (s.torso_min.head<3>() + s.torso_max.head<3>());
  c.torso.half_extents = 0.5 * (s.torso_max.head<3>() - s.torso_min.head<3>());
  for (const auto& o : s.obstacles) {
    if (o.kind == planning::Obstacle::Kind::kBox) {
      mapping::Box b;
      b.T_torso_box.translation() = 0.5 * (o.min.head<3>() + o.max.head<3>());
      b.half_extents = 0.5 * (o.max.head<3>() - o.min.head<3>());
      c.static_boxes.push_back(b);
    } else if (o.kind == planning::Obstacle::Kind::kSphere) {
      c.static_spheres.push_back({Vec3(o.center.head<3>()), o.radius});
    } else {
      throw ConfigError(s.source + ": robot scenarios take box and sphere obstacles only");
    }
  }
  c.validate(s.source);
  return c;
}

std::unique_ptr<StateChecker> makeScenarioChecker(const planning::Scenario& s) {
  if (s.robot.empty()) return std::make_unique<planning::ScenarioChecker>(s);
  return std::make_unique<BoundedArmChecker>(s, scenarioArmConfig(s));
}

}  // namespace naograsp::workflow
