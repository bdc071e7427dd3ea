#pragma once
/// \file orocos-kdl's solvers on the NAO right arm (a peer: measured beside our kinematics). The KDL chain
/// is built from the URDF with urdfdom (not kdl_parser, which pulls in ROS): torso -> r_gripper, the wrist
/// yaw fixed for the 4-DOF arm, HandOffsetZ taken as 12.31 mm (see ../shared/nao/README.md). KDL types stay
/// inside src/peers/kdl_arm.cpp. Without KDL or urdfdom in the build, available() is false.

#include <memory>
#include <string>

#include "naograsp/core/types.hpp"

namespace naograsp::peers {

class KdlArm {
 public:
  /// True when this build has orocos-kdl and urdfdom.
  static bool available();
  /// The chain of `urdf_path` with `dof` (4 or 5) moving joints; null when unavailable or unreadable.
  static std::unique_ptr<KdlArm> fromUrdf(const std::string& urdf_path, int dof);
  ~KdlArm();

  int dof() const;
  /// KDL's FK of the hand point (torso frame, m).
  Vec3 handPosition(const JointVector& q) const;
  /// KDL's ChainIkSolverPos_LMA from `seed` to `target` (eps 1e-10, 500 iterations); position only
  /// (weights 1,1,1,0,0,0) or the full pose (KDL's default rotation weight 0.01). KDL's return code
  /// (>= 0: converged); `out` holds the joints.
  int solveLma(const JointVector& seed, const Pose& target, bool position_only, JointVector& out);

 private:
  KdlArm();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace naograsp::peers
