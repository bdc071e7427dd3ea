#pragma once
/// \file The grasp trajectory as a ROS trajectory_msgs/JointTrajectory, beside the NAOqi documents of
/// trajectory.hpp. NAOqi takes one time list per joint; a JointTrajectory has time points shared by every
/// joint. The time points here are the union of every joint's own key times (the arm keyframes, the wrist
/// yaw's and the hand's keys), and at each one every joint gets the position and velocity of the motion
/// sent to NAOqi (jointTracks(): the checked cubic through each joint's keys). A controller that
/// interpolates positions and velocities with cubics between points (ROS 2 joint_trajectory_controller, ROS
/// 1 joint_trajectory_controller) then executes exactly that motion, since a cubic is fixed by the values
/// and slopes at the ends of any piece of it.

#include <cstdint>
#include <string>
#include <vector>

#include "naograsp/core/types.hpp"
#include "naograsp/grasp/trajectory.hpp"

namespace naograsp::grasp {

/// One trajectory_msgs/JointTrajectoryPoint: every joint, in `RosJointTrajectory::joint_names` order.
struct RosTrajectoryPoint {
  std::int64_t time_from_start_ns = 0;  ///< Strictly increasing over the points, first > 0.
  std::vector<double> positions;        ///< rad (the hand: 1 open, 0 closed).
  std::vector<double> velocities;       ///< rad/s.
};

/// A trajectory_msgs/JointTrajectory (header stamp 0: start on receipt).
struct RosJointTrajectory {
  std::string frame_id;  ///< header.frame_id.
  std::vector<std::string> joint_names;
  std::vector<RosTrajectoryPoint> points;
};

/// The position and velocity of `track`'s sent motion at time `t_s` (s from the start): the cubic Hermite
/// through its keys; before the first key an arm joint's cubic from (0, start_value, at rest), the other
/// joints their first value; after the last key its last value, at rest.
void sampleTrack(const JointTrack& track, double t_s, double& position, double& velocity);

/// Converts `traj` (starting from the arm joints `start` at time 0): one point at every distinct key time of
/// any joint (rounded to whole nanoseconds, as time_from_start holds it; keys less than 1 ns apart share a
/// point), each with every joint's position and velocity from sampleTrack(). Joint names: the arm joints, the
/// wrist yaw, the hand (NAOqi's names, which NAO's URDF and naoqi_driver use as well).
RosJointTrajectory toRosJointTrajectory(const JointTrajectory& traj, const JointVector& start,
                                        const std::string& frame_id = "torso");

/// The message as the YAML that `ros2 topic pub TOPIC trajectory_msgs/msg/JointTrajectory "$(cat FILE)"` and
/// `ros2 topic echo` use (header, joint_names, points with positions, velocities and time_from_start {sec,
/// nanosec}). `comment` lines (may be empty) go first, each prefixed with "# ". Numbers are written in the
/// shortest form that reads back to the same double.
std::string rosJointTrajectoryYaml(const RosJointTrajectory& traj, const std::vector<std::string>& comment = {});

}  // namespace naograsp::grasp
