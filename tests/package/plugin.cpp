// A shared library built on naograsp, as a Python module or a ROS/MoveIt plugin would be: it links the
// static module libraries into a .so, which needs them compiled as position-independent code.
// naograsp_plugin_round_trip: FK of a fixed in-limits configuration, position IK back from it seeded with
// that configuration; returns the hand-point miss (m), or -1 if the IK failed.
#include "naograsp/kinematics/arm_model.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "naograsp/kinematics/inverse.hpp"

extern "C" __attribute__((visibility("default"))) double naograsp_plugin_round_trip() {
  using namespace naograsp;
  const auto arm = kinematics::ArmModel::nao(kinematics::Side::kRight, 4);
  JointVector q(4);
  q << 0.3, -0.4, 0.5, 0.6;
  const Vec3 p = kinematics::handPosition(arm, q);
  const auto r = kinematics::solvePositionIk(arm, p, q);
  if (!r.ok()) return -1.0;
  return (kinematics::handPosition(arm, *r) - p).norm();
}
