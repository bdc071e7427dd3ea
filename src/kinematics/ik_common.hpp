#pragma once
// Private to the kinematics module: what the pose, position and numerical IK share (small rotations, the
// shoulder's closed form, the hand point of the URDF chain, the weighted joint distance, the limit slack).
#include <cstdio>
#include <string>

#include "ik_fast_math.hpp"
#include "naograsp/kinematics/arm_model.hpp"

namespace naograsp::kinematics::ik {

constexpr double kLimitSlack = 1e-10;  // margin (about rad) accepted as within the limits; clamped afterwards


// The IK works in the URDF form of the chain, which the D-H rows reproduce exactly (checked in the tests):
// T_torso_hand = T(S) Ry(q1) Rz(q2) T(e) Rx(q3) Rz(q4) T(L,0,0) Rx(q5) T(hw).

inline Mat3 rotY(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 R;
  R << c, 0, s, 0, 1, 0, -s, 0, c;
  return R;
}
inline Mat3 rotZ(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 R;
  R << c, -s, 0, s, c, 0, 0, 0, 1;
  return R;
}

// Wraps to (-pi, pi] for angles within a few turns (cheaper than std::remainder, which dominated profiles).
inline double wrapPi(double a) {
  while (a > kPi) a -= 2.0 * kPi;
  while (a <= -kPi) a += 2.0 * kPi;
  return a;
}

// asin/acos of values that may exceed [-1, 1] by rounding; returns false if clearly outside.
inline bool clampUnit(double& x, double slack = 1e-12) {
  if (x > 1.0 + slack || x < -1.0 - slack) return false;
  x = std::clamp(x, -1.0, 1.0);
  return true;
}

// Rotation angle between two rotation matrices, accurate near zero (||R1 - R2||_F = 2 sqrt(2) sin(theta/2)).
inline double rotationDistance(const Mat3& a, const Mat3& b) {
  const double f = (a - b).norm() / (2.0 * std::sqrt(2.0));
  return 2.0 * std::asin(std::min(1.0, f));
}

inline std::string describeLimit(const ArmModel& model, const JointVector& q) {
  for (int i = 0; i < model.dof(); ++i) {
    if (q[i] < model.lowerLimits()[i] - 1e-9 || q[i] > model.upperLimits()[i] + 1e-9) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "%s = %.2f deg outside [%.2f, %.2f]", model.jointNames()[i].c_str(),
                    radToDeg(q[i]), radToDeg(model.lowerLimits()[i]), radToDeg(model.upperLimits()[i]));
      return buf;
    }
  }
  return "";
}

// Shoulder roll and pitch that rotate the vector v (in the shoulder link frame) onto d (torso frame, from the
// shoulder): Ry(q1) Rz(q2) v = d. Writes up to 2 (q1, q2) pairs; returns how many.
inline int solveShoulder(const Vec3& v, const Vec3& d, double q1[2], double q2[2]) {
  const double rho = std::hypot(v.x(), v.y());
  if (rho < 1e-12) return 0;
  double sy = d.y() / rho;
  if (!clampUnit(sy, 1e-9)) return 0;
  const double psi = std::atan2(v.y(), v.x());
  const double base = std::asin(sy);
  const double cand[2] = {base - psi, kPi - base - psi};
  int n = 0;
  for (int k = 0; k < 2; ++k) {
    if (k == 1 && std::abs(std::cos(base)) < 1e-15) break;  // double root
    const double c2 = std::cos(cand[k]), s2 = std::sin(cand[k]);
    const double a = v.x() * c2 - v.y() * s2;
    const double c = v.z();
    if (std::hypot(a, c) < 1e-12) continue;  // v along the pitch axis: pitch undefined
    q2[n] = cand[k];
    q1[n] = std::atan2(c, a) - std::atan2(d.z(), d.x());
    ++n;
  }
  return n;
}

// Hand point of q in the URDF form of the chain (same as forwardKinematics, checked in the tests; a fraction of
// its cost): S + Ry(q1) Rz(q2) (e + Rx(q3) Rz(q4) (T(L,0,0) + Rx(q5) hw)).
inline Vec3 handPointUrdf(const ArmModel& model, const JointVector& q) {
  double s[5] = {0, 0, 0, 0, 0}, c[5] = {1, 1, 1, 1, 1};
  for (int i = 0; i < model.dof(); ++i) fastSinCos(q[i], s[i], c[i]);
  const Vec3 hw = model.handOffsetFromWrist();
  Vec3 v(model.dimensions().lower_arm_length_m + hw.x(), c[4] * hw.y() - s[4] * hw.z(), s[4] * hw.y() + c[4] * hw.z());
  v = Vec3(c[3] * v.x() - s[3] * v.y(), s[3] * v.x() + c[3] * v.y(), v.z());  // Rz(q4)
  v = Vec3(v.x(), c[2] * v.y() - s[2] * v.z(), s[2] * v.y() + c[2] * v.z());  // Rx(q3)
  v += model.elbowOffset();
  v = Vec3(c[1] * v.x() - s[1] * v.y(), s[1] * v.x() + c[1] * v.y(), v.z());  // Rz(q2)
  v = Vec3(c[0] * v.x() + s[0] * v.z(), v.y(), -s[0] * v.x() + c[0] * v.z());  // Ry(q1)
  return model.shoulderPosition() + v;
}

inline double jointDistance2(const JointVector& a, const JointVector& b, const JointVector& w) {
  double s = 0.0;
  for (int i = 0; i < a.size(); ++i) {
    const double d = a[i] - b[i];  // not wrapped: a joint moves through its range, never across +-pi
    s += (w.size() == a.size() ? w[i] : 1.0) * d * d;
  }
  return s;
}

}  // namespace naograsp::kinematics::ik
