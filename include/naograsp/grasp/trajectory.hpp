#pragma once
/// \file A timed joint trajectory for NAOqi's ALMotion.angleInterpolation (names, per-joint angle lists and
/// absolute time lists) with hand open/close events, its time parameterisation under joint velocity limits,
/// and an independent validation (limits, velocities, exact collision checks between keyframes).

#include <string>
#include <vector>

#include "naograsp/core/types.hpp"
#include "naograsp/kinematics/arm_model.hpp"
#include "naograsp/mapping/arm_collision.hpp"

namespace naograsp::grasp {

/// A hand event: at `time_s` the hand `action` ("open" or "close") starts.
struct HandEvent {
  double time_s = 0.0;
  std::string action;
  std::string label;  ///< Waypoint it belongs to ("p2", "p4").
};

/// Keyframes: times (s, strictly increasing, first > 0 as angleInterpolation requires) and joints.
struct JointTrajectory {
  std::vector<std::string> joint_names;
  std::vector<double> times_s;
  std::vector<JointVector> joints;
  std::vector<std::string> labels;  ///< Per keyframe: "" or the waypoint reached there ("p1", ...).
  std::vector<HandEvent> hand_events;

  std::size_t size() const { return times_s.size(); }
  double duration() const { return times_s.empty() ? 0.0 : times_s.back(); }
};

/// Appends `path` (joint keyframes after `from`, which is the current state at `t0`) timed so that every
/// joint moves at most `fraction` of its velocity limit on each (linearly interpolated) keyframe interval,
/// and no interval is shorter than `min_dt_s`. Returns the time of the last keyframe.
double appendTimed(JointTrajectory& traj, const kinematics::ArmModel& arm, const JointVector& from, double t0,
                   const std::vector<JointVector>& path, double fraction, double min_dt_s,
                   const std::string& last_label);

/// What the independent check found.
struct TrajectoryCheck {
  bool within_limits = true;
  bool within_velocity = true;
  bool collision_free = true;
  double max_velocity_ratio = 0.0;  ///< Largest |dq/dt| / limit over all joints and intervals.
  std::size_t exact_checks = 0;     ///< FCL state checks run.
  std::string first_problem;        ///< Empty when everything passed.
  bool ok() const { return within_limits && within_velocity && collision_free; }
};

/// Re-checks every keyframe and interval: joint limits, velocity limits (linear interpolation), and the
/// exact FCL arm checker at `resolution_rad` along each interval (states interpolated in joint space).
/// `start` is the state before the first keyframe (time 0).
TrajectoryCheck checkTrajectory(const JointTrajectory& traj, const JointVector& start,
                                const kinematics::ArmModel& arm, const mapping::FclArmChecker& exact,
                                double resolution_rad);

/// The trajectory as the JSON document NAOqi's angleInterpolation(names, angleLists, timeLists, True)
/// takes, plus "hand" events and "start_joints_rad".
std::string trajectoryToJson(const JointTrajectory& traj, const JointVector& start);
/// CSV: time_s, then one column per joint (rad); a first row at t = 0 with the start state.
std::string trajectoryToCsv(const JointTrajectory& traj, const JointVector& start);

}  // namespace naograsp::grasp
