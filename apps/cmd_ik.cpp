// naograsp ik: inverse kinematics of a NAO arm for a hand point (position-only, nearest to a seed) or a full
// hand pose (analytical, every solution), with a numerical cross-check on request.
#include <cmath>
#include <cstdio>
#include <iostream>

#include "app_common.hpp"
#include "naograsp/core/error.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "naograsp/kinematics/inverse.hpp"

namespace naograsp::app {

namespace {

struct IkArgs {
  std::string arm = "right";
  std::vector<double> mm;
  std::vector<double> rpy_deg;
  std::vector<double> seed_deg;
  int dof = 0;
  bool json = false;
  bool numerical = false;
};

/// A number for a one-line message: "%g" (std::to_string prints 1e300 as 301 digits).
std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

nlohmann::json solutionJson(const kinematics::IkSolution& s) {
  nlohmann::json j;
  j["joints_rad"] = toJson(Eigen::VectorXd(s.q));
  j["within_limits"] = s.within_limits;
  j["singular"] = s.singular;
  j["position_error_m"] = s.position_error_m;
  j["rotation_error_rad"] = s.rotation_error_rad;
  return j;
}

void printSolutionText(const kinematics::ArmModel& model, const kinematics::IkSolution& s, int index) {
  std::printf("solution %d:", index + 1);
  for (int i = 0; i < model.dof(); ++i) std::printf(" %s %.4f", model.jointNames()[i].c_str(), radToDeg(s.q[i]));
  std::printf(" deg | position error %.3g m%s%s\n", s.position_error_m, s.within_limits ? "" : " | OUTSIDE LIMITS",
              s.singular ? " | singular" : "");
}

/// What `naograsp ik` was asked: the arm model (side, dof), the seed and the target.
struct IkRequest {
  kinematics::ArmModel model;
  JointVector seed;
  Vec3 target = Vec3::Zero();
};

IkRequest parseRequest(const IkArgs& a) {
  using namespace naograsp::kinematics;
  Side side;
  try {
    side = parseSide(a.arm, "option --arm");
  } catch (const ConfigError&) {
    badOption("--arm", "unknown arm '" + a.arm + "' (must be right or left)");
  }
  if (a.mm.size() != 3) badOption("--mm", "got " + std::to_string(a.mm.size()) + " values (expected x y z)");
  requireFinite("--mm", a.mm);
  for (double v : a.mm)
    if (std::abs(v) > 1e5) badOption("--mm", "value " + num(v) + " is out of range (|v| <= 1e5 mm)");
  if (!a.rpy_deg.empty()) {
    if (a.rpy_deg.size() != 3)
      badOption("--rpy-deg", "got " + std::to_string(a.rpy_deg.size()) + " values (expected roll pitch yaw)");
    requireFinite("--rpy-deg", a.rpy_deg);
    for (double v : a.rpy_deg)
      if (std::abs(v) > 360.0) badOption("--rpy-deg", "value " + num(v) + " is out of range [-360, 360]");
  }
  int dof = a.dof;
  if (dof != 0 && dof != 4 && dof != 5) badOption("--dof", std::to_string(dof) + " (must be 4 or 5)");
  if (!a.seed_deg.empty()) {
    if (a.seed_deg.size() != 4 && a.seed_deg.size() != 5)
      badOption("--seed-deg", "got " + std::to_string(a.seed_deg.size()) + " joint angles (expected 4 or 5)");
    requireFinite("--seed-deg", a.seed_deg);
    if (dof != 0 && dof != static_cast<int>(a.seed_deg.size()))
      badOption("--seed-deg", "has " + std::to_string(a.seed_deg.size()) + " values but --dof is " +
                                  std::to_string(dof));
    dof = static_cast<int>(a.seed_deg.size());
  }
  if (dof == 0) dof = 4;
  const ArmModel model = ArmModel::nao(side, dof);
  JointVector seed = (model.lowerLimits() + model.upperLimits()) / 2;
  if (!a.seed_deg.empty()) {
    for (int i = 0; i < dof; ++i) {
      seed[i] = degToRad(a.seed_deg[i]);
      if (seed[i] < model.lowerLimits()[i] - 1e-12 || seed[i] > model.upperLimits()[i] + 1e-12)
        badOption("--seed-deg", "value " + std::to_string(i + 1) + " (" + model.jointNames()[i] + " = " +
                                    num(a.seed_deg[i]) + " deg) is outside the joint limits");
    }
  }
  const Vec3 target = Vec3(a.mm[0], a.mm[1], a.mm[2]) / 1000.0;
  return {model, seed, target};
}

/// The solutions and the report.
struct IkAnswer {
  nlohmann::json j;
  std::vector<kinematics::IkSolution> sols;
  Status status = Status::kOk;
  std::string message;
};

IkAnswer solveRequest(const IkArgs& a, const IkRequest& req) {
  using namespace naograsp::kinematics;
  const ArmModel& model = req.model;
  const JointVector& seed = req.seed;
  const Vec3& target = req.target;
  const int dof = model.dof();
  const Side side = model.side();
  IkAnswer ans;
  auto& j = ans.j;
  auto& sols = ans.sols;
  auto& status = ans.status;
  auto& message = ans.message;
  j["arm"] = toString(side);
  j["dof"] = dof;
  j["joint_names"] = model.jointNames();
  j["target_position_m"] = toJson(target);
  if (!a.rpy_deg.empty()) {
    Pose T = Pose::Identity();
    T.linear() = rotationFromRpy(degToRad(a.rpy_deg[0]), degToRad(a.rpy_deg[1]), degToRad(a.rpy_deg[2]));
    T.translation() = target;
    j["mode"] = "pose";
    j["target_rotation"] = toJsonRowMajor(T.linear());
    const PoseIkResult r = solvePoseIk(model, T);
    status = r.status;
    message = r.message;
    for (int i = 0; i < r.count; ++i) sols.push_back(r.solutions[i]);
    if (a.numerical) {
      NumericalIkOptions o;
      o.position_only = false;
      Rng rng(1);
      const auto n = solveNumericalIk(model, T, seed, o, &rng);
      j["numerical"]["status"] = toString(n.status());
      if (n.ok()) j["numerical"]["joints_rad"] = toJson(Eigen::VectorXd(n->q));
    }
  } else {
    j["mode"] = "position";
    const auto r = solvePositionIk(model, target, seed);
    status = r.status();
    message = r.message();
    if (r.ok()) {
      // The chosen solution first, then the other branches at the same elbow yaw.
      std::array<JointVector, 4> branches;
      const int nb = positionIkAtElbowYaw(model, target, r.value()[2], dof == 5 ? r.value()[4] : 0.0, branches);
      auto make = [&](const JointVector& q) {
        IkSolution s;
        s.q = q;
        s.within_limits = model.withinLimits(q, 1e-9);
        s.position_error_m = (handPosition(model, q) - target).norm();
        return s;
      };
      sols.push_back(make(r.value()));
      for (int i = 0; i < nb; ++i)
        if ((branches[i] - r.value()).norm() > 1e-9) sols.push_back(make(branches[i]));
      j["elbow_swivel_rad"] = elbowSwivelAngle(model, r.value());
    }
    if (a.numerical) {
      Rng rng(1);
      const auto n = solveNumericalIk(model, target, seed, NumericalIkOptions{}, &rng);
      j["numerical"]["status"] = toString(n.status());
      if (n.ok()) j["numerical"]["joints_rad"] = toJson(Eigen::VectorXd(n->q));
    }
  }
  j["status"] = toString(status);
  if (!message.empty()) j["message"] = message;
  j["solutions"] = nlohmann::json::array();
  for (const auto& s : sols) j["solutions"].push_back(solutionJson(s));
  if (status == Status::kOk && !sols.empty()) j["joints_rad"] = j["solutions"][0]["joints_rad"];
  return ans;
}

int runIk(const IkArgs& a) {
  const IkRequest req = parseRequest(a);
  IkAnswer ans = solveRequest(a, req);
  const kinematics::ArmModel& model = req.model;
  const auto& j = ans.j;
  const auto& sols = ans.sols;
  const Status status = ans.status;
  const std::string& message = ans.message;
  if (a.json) {
    printJson(j);
    if (status != Status::kOk) {
      std::cerr << "naograsp ik: " << toString(status) << ": " << message << "\n";
      return static_cast<int>(kExitBadInput);
    }
    return 0;
  }
  if (status != Status::kOk) {
    for (std::size_t i = 0; i < sols.size(); ++i) printSolutionText(model, sols[i], static_cast<int>(i));
    throw CommandError(kExitBadInput, std::string(toString(status)) + ": " + message);
  }
  for (std::size_t i = 0; i < sols.size(); ++i) printSolutionText(model, sols[i], static_cast<int>(i));
  return 0;
}

}  // namespace

void register_ik(CLI::App& root) {
  auto args = std::make_shared<IkArgs>();
  CLI::App* sub = root.add_subcommand(
      "ik", "Inverse kinematics: joint angles of a NAO arm for a hand point (mm) and optional orientation (deg)");
  sub->add_option("--arm", args->arm, "right or left")->capture_default_str();
  sub->add_option("--mm", args->mm, "hand point x y z in the torso frame (mm)")->required()->allow_extra_args();
  sub->add_option("--rpy-deg", args->rpy_deg, "hand orientation roll pitch yaw (deg): solve the full pose")
      ->allow_extra_args();
  sub->add_option("--seed-deg", args->seed_deg, "seed joint angles (deg) for position-only IK (4 or 5 values)")
      ->allow_extra_args();
  sub->add_option("--dof", args->dof, "4 (paper) or 5 (with wrist yaw); default: from --seed-deg, else 4");
  sub->add_flag("--numerical", args->numerical, "also solve with the numerical (Levenberg-Marquardt) IK");
  sub->add_flag("--json", args->json, "print one JSON object (SI units)");
  describeCommand(sub,
                  {{"naograsp ik --mm 150 -100 80", "joint angles that put the right hand at this torso-frame point"},
                   {"naograsp ik --mm 150 -100 80 --numerical --json", "also the numerical IK's answer, as JSON"}},
                  {kExitOk, kExitFailure, kExitBadInput});
  setCommand(sub, "ik", [args]() { return runIk(*args); });
}

}  // namespace naograsp::app
