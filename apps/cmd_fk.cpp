// naograsp fk: forward kinematics of a NAO arm (hand pose and link frames in the torso frame).
#include <cmath>
#include <cstdio>
#include <iostream>

#include "app_common.hpp"
#include "naograsp/core/validate.hpp"
#include "naograsp/core/error.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "naograsp/kinematics/inverse.hpp"

namespace naograsp::app {

namespace {

struct FkArgs {
  std::string arm = "right";
  std::vector<double> deg;
  bool json = false;
  bool no_limits = false;
};

}  // namespace

void register_fk(CLI::App& root) {
  auto args = std::make_shared<FkArgs>();
  CLI::App* sub = root.add_subcommand("fk", "Forward kinematics: hand pose of a NAO arm from joint angles (deg)");
  sub->add_option("--arm", args->arm, "right or left")->capture_default_str();
  sub->add_option("--deg", args->deg,
                  "joint angles in degrees: ShoulderPitch ShoulderRoll ElbowYaw ElbowRoll [WristYaw]")
      ->required()
      ->allow_extra_args();
  sub->add_flag("--json", args->json, "print one JSON object (SI units)");
  sub->add_flag("--no-limits", args->no_limits, "accept joint angles outside the joint limits");
  describeCommand(sub,
                  {{"naograsp fk --deg 0 -20 0 30", "hand pose of the right arm (4-DOF) in the torso frame, as text"},
                   {"naograsp fk --arm left --deg 10 20 -30 -40 5 --json", "the left arm with the wrist yaw, as JSON"}},
                  {kExitOk, kExitFailure, kExitBadInput});
  setCommand(sub, "fk", [args]() {
    using namespace naograsp::kinematics;
    Side side;
    try {
      side = parseSide(args->arm, "option --arm");
    } catch (const ConfigError& e) {
      badOption("--arm", "unknown arm '" + args->arm + "' (must be right or left)");
    }
    if (args->deg.size() != 4 && args->deg.size() != 5)
      badOption("--deg", "got " + std::to_string(args->deg.size()) + " joint angles (expected 4 or 5)");
    requireFinite("--deg", args->deg);
    // Even without limits an angle is an angle: beyond ten turns (1e308 overflows to inf in radians and
    // prints NaN) it is a typing error, not a pose.
    for (std::size_t i = 0; i < args->deg.size(); ++i)
      if (std::abs(args->deg[i]) > 3600.0)
        badOption("--deg", "value " + std::to_string(i + 1) + " = " + fmtNumber(args->deg[i]) +
                               " deg is out of range (|angle| <= 3600 deg, also with --no-limits)");
    const ArmModel model = ArmModel::nao(side, static_cast<int>(args->deg.size()));
    JointVector q(model.dof());
    for (int i = 0; i < model.dof(); ++i) q[i] = degToRad(args->deg[i]);
    if (!args->no_limits) {
      for (int i = 0; i < model.dof(); ++i) {
        if (q[i] < model.lowerLimits()[i] - 1e-12 || q[i] > model.upperLimits()[i] + 1e-12) {
          char buf[200];
          std::snprintf(buf, sizeof buf, "value %d (%s = %g deg) outside [%.2f, %.2f] deg (use --no-limits to allow)",
                        i + 1, model.jointNames()[i].c_str(), args->deg[i], radToDeg(model.lowerLimits()[i]),
                        radToDeg(model.upperLimits()[i]));
          badOption("--deg", buf);
        }
      }
    }
    ArmData data(model);
    forwardKinematics(model, q, data);
    const Pose& H = data.T_torso_link[static_cast<int>(ArmLink::kHand)];
    const Vec3 rpy = rpyFromRotation(H.linear());
    if (args->json) {
      nlohmann::json j;
      j["status"] = "ok";
      j["arm"] = toString(side);
      j["dof"] = model.dof();
      j["joint_names"] = model.jointNames();
      j["joints_rad"] = toJson(Eigen::VectorXd(q));
      j["within_limits"] = model.withinLimits(q, 1e-12);
      j["position_m"] = toJson(Vec3(H.translation()));
      j["rotation"] = toJsonRowMajor(H.linear());
      j["rpy_rad"] = toJson(rpy);
      j["elbow_swivel_rad"] = elbowSwivelAngle(model, q);
      const char* names[kNumArmLinks] = {"shoulder", "elbow", "wrist", "hand"};
      for (int l = 0; l < kNumArmLinks; ++l) {
        j["links"][names[l]]["position_m"] = toJson(Vec3(data.T_torso_link[l].translation()));
        j["links"][names[l]]["rotation"] = toJsonRowMajor(data.T_torso_link[l].linear());
      }
      printJson(j);
    } else {
      const Vec3 p = H.translation() * 1000.0;
      std::printf("arm %s, %d-DOF%s\n", toString(side), model.dof(),
                  model.withinLimits(q, 1e-12) ? "" : " (outside joint limits)");
      std::printf("hand position (mm, torso frame): %.2f %.2f %.2f\n", p.x(), p.y(), p.z());
      std::printf("hand rpy (deg): %.2f %.2f %.2f\n", radToDeg(rpy.x()), radToDeg(rpy.y()), radToDeg(rpy.z()));
    }
    return 0;
  });
}

}  // namespace naograsp::app
