#pragma once
/// \file Basic value types shared by every module: joint vectors, 3-D vectors, poses, angle helpers.
/// Units are SI (metres, radians) everywhere; frames follow ROS REP-103 (torso: x forward, y left, z up;
/// camera optical frame: x right, y down, z forward).

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace naograsp {

/// Joint angles (rad). Fixed capacity of 7 so that hot loops never allocate.
using JointVector = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, 7, 1>;
/// A point or direction in R^3 (m).
using Vec3 = Eigen::Vector3d;
/// A 3x3 rotation matrix.
using Mat3 = Eigen::Matrix3d;
/// A rigid transform; `T_a_b` maps coordinates in frame b to frame a.
using Pose = Eigen::Isometry3d;

/// Pi, as a constant usable in constexpr contexts.
inline constexpr double kPi = 3.14159265358979323846;

/// Degrees to radians.
constexpr double degToRad(double deg) { return deg * kPi / 180.0; }
/// Radians to degrees.
constexpr double radToDeg(double rad) { return rad * 180.0 / kPi; }

/// Wraps an angle to (-pi, pi].
double wrapAngle(double a);

/// Rotation from roll-pitch-yaw (rad), R = Rz(yaw) Ry(pitch) Rx(roll), as in ROS.
Mat3 rotationFromRpy(double roll, double pitch, double yaw);
/// Roll-pitch-yaw (rad) of a rotation, inverse of rotationFromRpy (pitch in [-pi/2, pi/2]).
Vec3 rpyFromRotation(const Mat3& R);

/// True when every coefficient is finite (no NaN, no Inf).
template <class Derived>
bool allFinite(const Eigen::MatrixBase<Derived>& m) {
  return m.allFinite();
}

}  // namespace naograsp
