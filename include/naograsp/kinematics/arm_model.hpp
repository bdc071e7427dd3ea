#pragma once
/// \file The NAO arm model (immutable: dimensions, D-H rows, joint names, limits) and its mutable workspace
/// ArmData (link frames and Jacobian), after Pinocchio's Model/Data split.
/// Frames: torso frame per REP-103 (x forward, y left, z up); SI units (m, rad).

#include <array>
#include <string>
#include <vector>

#include "naograsp/core/enum_names.hpp"
#include "naograsp/core/types.hpp"

namespace naograsp::kinematics {

/// Which arm.
enum class Side { kRight, kLeft };
inline constexpr EnumName<Side> kSideNames[] = {{Side::kRight, "right"}, {Side::kLeft, "left"}, {Side::kRight, "r"},
                                                {Side::kLeft, "l"}};
constexpr const auto& enumNames(Side) { return kSideNames; }

/// "right" or "left".
const char* toString(Side side);
/// Parses "right"/"left" (also "r"/"l", case-insensitive). Throws ConfigError naming `what` otherwise.
Side parseSide(const std::string& text, const std::string& what = "arm");

/// Link lengths of the NAO H25 V3.3-V6 arm (m), Aldebaran's documented values.
struct ArmDimensions {
  double shoulder_offset_y_m = 0.098;   ///< Torso origin to shoulder, lateral.
  double shoulder_offset_z_m = 0.100;   ///< Torso origin to shoulder, up.
  double elbow_offset_y_m = 0.015;      ///< Lateral (inward for the right arm: -y) elbow offset.
  double upper_arm_length_m = 0.105;    ///< Shoulder to elbow along x.
  double lower_arm_length_m = 0.05595;  ///< Elbow to wrist along x.
  double hand_offset_x_m = 0.05775;     ///< Wrist to hand point along x.
  double hand_offset_z_m = 0.01231;     ///< Hand point below the forearm axis (the URDF's right arm has a typo).
};

/// One modified (Craig) D-H row: T = RotX(alpha) TransX(a) RotZ(theta + theta_offset) TransZ(d).
struct DhRow {
  double a_m = 0.0;
  double alpha_rad = 0.0;
  double d_m = 0.0;
  double theta_offset_rad = 0.0;
  double cos_alpha = 1.0;  ///< cos(alpha_rad), cached for the FK hot loop.
  double sin_alpha = 0.0;  ///< sin(alpha_rad), cached.
};

/// Indices of the link frames kept in ArmData::T_torso_link.
enum class ArmLink : int {
  kShoulder = 0,  ///< At the shoulder joint centre, after shoulder pitch and roll (x along the upper arm).
  kElbow = 1,     ///< At the elbow centre, after elbow yaw and roll (x along the forearm).
  kWrist = 2,     ///< At the wrist centre, after wrist yaw (= elbow orientation for the 4-DOF arm).
  kHand = 3,      ///< The hand point (HandOffsetX ahead, HandOffsetZ below the wrist), hand orientation.
};
/// Number of link frames.
inline constexpr int kNumArmLinks = 4;

/// Immutable kinematic model of one NAO arm with 4 (paper: shoulder pitch, shoulder roll, elbow yaw, elbow
/// roll) or 5 (plus wrist yaw) joints. Link frames follow the URDF convention: at q = 0 every link frame is
/// parallel to the torso frame, x along the arm.
class ArmModel {
 public:
  /// The NAO arm. `dof` must be 4 or 5 (throws ConfigError otherwise).
  static ArmModel nao(Side side, int dof = 4);

  Side side() const { return side_; }
  /// Number of joints (4 or 5).
  int dof() const { return dof_; }
  const ArmDimensions& dimensions() const { return dims_; }
  /// Joint names as NAOqi spells them ("RShoulderPitch", ..., "LWristYaw"), dof() entries.
  const std::vector<std::string>& jointNames() const { return joint_names_; }
  /// Lower / upper joint limits (rad), dof() entries.
  const JointVector& lowerLimits() const { return lower_; }
  const JointVector& upperLimits() const { return upper_; }
  /// Maximum joint speeds (rad/s), dof() entries.
  const JointVector& velocityLimits() const { return velocity_; }

  /// True if q has dof() finite entries, each within [lower - tol, upper + tol].
  bool withinLimits(const JointVector& q, double tol_rad = 1e-12) const;
  /// q with each entry clamped into its limits (q must have dof() entries).
  JointVector clampToLimits(const JointVector& q) const;

  /// Torso to the D-H base frame (the shoulder centre), a pure translation.
  const Pose& T_torso_base() const { return T_torso_base_; }
  /// D-H rows of the joints (dof() of them).
  const std::vector<DhRow>& dhRows() const { return dh_; }
  /// Last D-H frame to the hand frame (fixed).
  const Pose& T_last_hand() const { return T_last_hand_; }
  /// Shoulder centre in the torso frame (m).
  Vec3 shoulderPosition() const { return T_torso_base_.translation(); }
  /// Elbow centre in the shoulder link frame: (UpperArmLength, -+ElbowOffsetY, 0).
  Vec3 elbowOffset() const;
  /// Hand point in the elbow link frame with wrist yaw 0: (LowerArmLength + HandOffsetX, 0, -HandOffsetZ).
  Vec3 handOffsetFromElbow() const;
  /// Hand point in the wrist link frame: (HandOffsetX, 0, -HandOffsetZ).
  Vec3 handOffsetFromWrist() const;
  /// Largest shoulder-to-hand distance over all configurations (m), for bounds.
  double maxReach() const;

  /// Constant rotations that turn D-H frame i (after joint i) into the URDF-convention link frames.
  const std::array<Mat3, kNumArmLinks>& dhToLinkRotations() const { return dh_to_link_; }

 private:
  ArmModel() = default;
  Side side_ = Side::kRight;
  int dof_ = 4;
  ArmDimensions dims_;
  std::vector<std::string> joint_names_;
  JointVector lower_, upper_, velocity_;
  Pose T_torso_base_ = Pose::Identity();
  std::vector<DhRow> dh_;
  Pose T_last_hand_ = Pose::Identity();
  std::array<Mat3, kNumArmLinks> dh_to_link_{};
};

/// 6xN geometric Jacobian: rows 0-2 linear velocity of the hand point, rows 3-5 angular velocity, torso frame.
using ArmJacobian = Eigen::Matrix<double, 6, Eigen::Dynamic, Eigen::ColMajor, 6, 7>;

/// Mutable workspace for the kinematics algorithms, sized from a model (no allocation in the hot loops).
struct ArmData {
  /// Sizes the Jacobian from `model`; frames start as identity.
  explicit ArmData(const ArmModel& model);
  /// Link frames (index by ArmLink) in the torso frame: T_torso_link[i] maps link i coordinates to torso.
  std::array<Pose, kNumArmLinks> T_torso_link;
  /// D-H frame after each joint (dof() used; index 0 = after shoulder pitch), torso frame.
  std::array<Pose, 5> T_torso_dh;
  /// Jacobian of the hand point (filled by computeJacobian only).
  ArmJacobian jacobian;
};

}  // namespace naograsp::kinematics
