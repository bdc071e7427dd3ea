#include "naograsp/grasp/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include <nlohmann/json.hpp>

namespace naograsp::grasp {

double appendTimed(JointTrajectory& traj, const kinematics::ArmModel& arm, const JointVector& from, double t0,
                   const std::vector<JointVector>& path, double fraction, double min_dt_s,
                   const std::string& last_label) {
  const JointVector& vmax = arm.velocityLimits();
  JointVector prev = from;
  double t = t0;
  for (std::size_t i = 0; i < path.size(); ++i) {
    double dt = min_dt_s;
    for (int j = 0; j < arm.dof(); ++j) dt = std::max(dt, std::abs(path[i][j] - prev[j]) / (fraction * vmax[j]));
    t += dt;
    traj.times_s.push_back(t);
    traj.joints.push_back(path[i]);
    traj.labels.push_back(i + 1 == path.size() ? last_label : "");
    prev = path[i];
  }
  return t;
}

TrajectoryCheck checkTrajectory(const JointTrajectory& traj, const JointVector& start,
                                const kinematics::ArmModel& arm, const mapping::FclArmChecker& exact,
                                double resolution_rad) {
  TrajectoryCheck c;
  auto note = [&](const std::string& what) {
    if (c.first_problem.empty()) c.first_problem = what;
  };
  JointVector prev = start;
  double t_prev = 0.0;
  if (!exact.isFree(start)) {
    c.collision_free = false;
    note("start state in collision");
  }
  ++c.exact_checks;
  for (std::size_t k = 0; k < traj.size(); ++k) {
    const JointVector& q = traj.joints[k];
    const double t = traj.times_s[k];
    const std::string at = "keyframe " + std::to_string(k) + " (t = " + std::to_string(t) + " s)";
    if (!arm.withinLimits(q, 1e-9)) {
      c.within_limits = false;
      note(at + ": outside joint limits");
    }
    const double dt = t - t_prev;
    if (!(dt > 0)) {
      c.within_velocity = false;
      note(at + ": time does not increase");
    } else {
      for (int j = 0; j < arm.dof(); ++j) {
        const double ratio = std::abs(q[j] - prev[j]) / dt / arm.velocityLimits()[j];
        c.max_velocity_ratio = std::max(c.max_velocity_ratio, ratio);
        if (ratio > 1.0 + 1e-9) {
          c.within_velocity = false;
          note(at + ": " + arm.jointNames()[j] + " exceeds its velocity limit");
        }
      }
    }
    // Exact checks along the joint-space interpolation the robot executes between keyframes.
    const double span = (q - prev).cwiseAbs().maxCoeff();
    const int n = std::max(1, static_cast<int>(std::ceil(span / resolution_rad)));
    for (int i = 1; i <= n; ++i) {
      const JointVector s = prev + (q - prev) * (static_cast<double>(i) / n);
      ++c.exact_checks;
      const auto kind = exact.check(s);
      if (kind != mapping::CollisionKind::kNone) {
        c.collision_free = false;
        note(at + ": arm in collision (" + std::string(mapping::toString(kind)) + ") on the way to it");
        break;
      }
    }
    prev = q;
    t_prev = t;
  }
  return c;
}

std::string trajectoryToJson(const JointTrajectory& traj, const JointVector& start) {
  nlohmann::json j;
  j["names"] = traj.joint_names;
  nlohmann::json angles = nlohmann::json::array(), times = nlohmann::json::array();
  for (std::size_t jn = 0; jn < traj.joint_names.size(); ++jn) {
    nlohmann::json a = nlohmann::json::array(), t = nlohmann::json::array();
    for (std::size_t k = 0; k < traj.size(); ++k) {
      a.push_back(traj.joints[k][static_cast<Eigen::Index>(jn)]);
      t.push_back(traj.times_s[k]);
    }
    angles.push_back(a);
    times.push_back(t);
  }
  j["angleLists"] = angles;
  j["timeLists"] = times;
  j["isAbsolute"] = true;
  nlohmann::json s = nlohmann::json::array();
  for (Eigen::Index i = 0; i < start.size(); ++i) s.push_back(start[i]);
  j["start_joints_rad"] = s;
  nlohmann::json hand = nlohmann::json::array();
  for (const auto& e : traj.hand_events) hand.push_back({{"time_s", e.time_s}, {"action", e.action}, {"at", e.label}});
  j["hand"] = hand;
  nlohmann::json labels = nlohmann::json::array();
  for (std::size_t k = 0; k < traj.size(); ++k)
    if (!traj.labels[k].empty()) labels.push_back({{"label", traj.labels[k]}, {"keyframe", k}, {"time_s", traj.times_s[k]}});
  j["waypoints"] = labels;
  j["duration_s"] = traj.duration();
  return j.dump(2) + "\n";
}

std::string trajectoryToCsv(const JointTrajectory& traj, const JointVector& start) {
  std::ostringstream s;
  s << std::setprecision(10) << "time_s";
  for (const auto& n : traj.joint_names) s << "," << n;
  s << "\n0";
  for (Eigen::Index i = 0; i < start.size(); ++i) s << "," << start[i];
  s << "\n";
  for (std::size_t k = 0; k < traj.size(); ++k) {
    s << traj.times_s[k];
    for (Eigen::Index i = 0; i < traj.joints[k].size(); ++i) s << "," << traj.joints[k][i];
    s << "\n";
  }
  return s.str();
}

}  // namespace naograsp::grasp
