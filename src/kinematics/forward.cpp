#include "naograsp/kinematics/forward.hpp"

#include <cassert>
#include <cmath>

namespace naograsp::kinematics {

namespace {

// One modified D-H step, T = T * RotX(alpha) TransX(a) RotZ(theta) TransZ(d), written out so that FK costs a
// few dozen multiply-adds per joint instead of generic 4x4 products.
inline void dhStep(Mat3& R, Vec3& p, const DhRow& row, double theta) {
  const double ca = row.cos_alpha, sa = row.sin_alpha;
  const double ct = std::cos(theta), st = std::sin(theta);
  // A = RotX(alpha) * RotZ(theta); translation = RotX(alpha) * (a, 0, 0) + A * (0, 0, d).
  Mat3 A;
  A << ct, -st, 0.0, ca * st, ca * ct, -sa, sa * st, sa * ct, ca;
  const Vec3 t(row.a_m, -sa * row.d_m, ca * row.d_m);
  p += R * t;
  R = R * A;
}

}  // namespace

void forwardKinematics(const ArmModel& model, const JointVector& q, ArmData& data) {
  assert(q.size() == model.dof());
  const int n = model.dof();
  Mat3 R = model.T_torso_base().linear();
  Vec3 p = model.T_torso_base().translation();
  const auto& rows = model.dhRows();
  for (int i = 0; i < n; ++i) {
    dhStep(R, p, rows[i], q[i] + rows[i].theta_offset_rad);
    data.T_torso_dh[i].linear() = R;
    data.T_torso_dh[i].translation() = p;
  }
  const auto& align = model.dhToLinkRotations();
  Pose& shoulder = data.T_torso_link[static_cast<int>(ArmLink::kShoulder)];
  shoulder.linear() = data.T_torso_dh[1].linear() * align[0];
  shoulder.translation() = data.T_torso_dh[1].translation();
  Pose& elbow = data.T_torso_link[static_cast<int>(ArmLink::kElbow)];
  elbow.linear() = data.T_torso_dh[3].linear() * align[1];
  elbow.translation() = data.T_torso_dh[3].translation();
  Pose& wrist = data.T_torso_link[static_cast<int>(ArmLink::kWrist)];
  wrist.linear() = data.T_torso_dh[n - 1].linear() * align[2];
  wrist.translation() = elbow.translation() + elbow.linear().col(0) * model.dimensions().lower_arm_length_m;
  Pose& hand = data.T_torso_link[static_cast<int>(ArmLink::kHand)];
  hand = data.T_torso_dh[n - 1] * model.T_last_hand();
}

void computeJacobian(const ArmModel& model, const JointVector& q, ArmData& data) {
  forwardKinematics(model, q, data);
  const Vec3 p = data.T_torso_link[static_cast<int>(ArmLink::kHand)].translation();
  for (int i = 0; i < model.dof(); ++i) {
    const Vec3 z = data.T_torso_dh[i].linear().col(2);
    data.jacobian.block<3, 1>(0, i) = z.cross(p - data.T_torso_dh[i].translation());
    data.jacobian.block<3, 1>(3, i) = z;
  }
}

ArmJacobian computeJacobian(const ArmModel& model, const JointVector& q) {
  ArmData data(model);
  computeJacobian(model, q, data);
  return data.jacobian;
}

Pose handPose(const ArmModel& model, const JointVector& q) {
  ArmData data(model);
  forwardKinematics(model, q, data);
  return data.T_torso_link[static_cast<int>(ArmLink::kHand)];
}

Vec3 handPosition(const ArmModel& model, const JointVector& q) { return handPose(model, q).translation(); }

}  // namespace naograsp::kinematics
