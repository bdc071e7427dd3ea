#pragma once
/// \file The calibration as a ROS static transform (tf2): parent frame, child frame, translation and unit
/// quaternion, as tf2_ros's static_transform_publisher and a tf2_msgs/TFMessage on /tf_static take them.
/// A tf is rigid: the similarity's scale cannot go into it. The transform keeps R and t (exact at the camera's
/// origin) and says, when the scale differs from 1 by more than kRigidScaleTolerance, how far that moves the
/// points (|scale - 1| per metre of range).

#include <Eigen/Geometry>

#include <string>

#include "naograsp/calibration/similarity.hpp"
#include "naograsp/core/types.hpp"

namespace naograsp::calibration {

/// Largest |scale - 1| a rigid transform drops without a warning: 1 mm per metre of range.
inline constexpr double kRigidScaleTolerance = 1e-3;

/// Default frame names: NAO's torso link, and the optical frame of the Kinect's colour camera (x right,
/// y down, z forward), in which registered Kinect clouds (openni/freenect drivers) and our captures are.
inline constexpr const char* kDefaultTfParent = "torso";
inline constexpr const char* kDefaultTfChild = "camera_rgb_optical_frame";

/// A static transform T_parent_child: p_parent = rotation * p_child + translation_m.
struct StaticTransform {
  std::string parent_frame;
  std::string child_frame;
  Vec3 translation_m = Vec3::Zero();
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();  ///< Unit, w >= 0.
  double scale = 1.0;       ///< The similarity's scale, which the transform does not carry.
  std::string warning;      ///< Empty, or why the transform is not the calibration (the dropped scale).
};

/// Throws ConfigError "<what>: '<name>' is not a ROS frame id (...)" unless `name` is one: letters, digits,
/// '_' and '/', starting with a letter, no empty part between '/' (tf2 refuses a leading '/'), at most 256
/// characters.
void checkFrameId(const std::string& name, const std::string& what);

/// The rigid part of `T_parent_child` (rotation normalised, with w >= 0) between the two named frames, with
/// the warning when the scale differs from 1 by more than kRigidScaleTolerance; `scale_std_dev` (> 0 when
/// the calibration estimated it) says there how many standard deviations that is. The names are checked.
StaticTransform staticTransformOf(const Similarity& T_parent_child, const std::string& parent_frame,
                                  const std::string& child_frame, double scale_std_dev = 0.0);

/// static_transform_publisher's positional arguments: "x y z qx qy qz qw parent child".
std::string staticTransformArgs(const StaticTransform& tf);

/// The transform as a tf2_msgs/TFMessage YAML document (one geometry_msgs/TransformStamped, stamp 0), as
/// `ros2 topic pub --once --qos-durability transient_local /tf_static tf2_msgs/msg/TFMessage "$(cat FILE)"`
/// takes it, headed by comment lines: what it is, the static_transform_publisher commands (ROS 2 and ROS 1)
/// and the warning, if any. Numbers are written in the shortest form that reads back to the same double.
std::string staticTransformYaml(const StaticTransform& tf, const std::string& source);

}  // namespace naograsp::calibration
