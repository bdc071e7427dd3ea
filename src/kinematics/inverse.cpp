#include "naograsp/kinematics/inverse.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "naograsp/kinematics/forward.hpp"

namespace naograsp::kinematics {

namespace {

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

std::string describeLimit(const ArmModel& model, const JointVector& q) {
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
int solveShoulder(const Vec3& v, const Vec3& d, double q1[2], double q2[2]) {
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

double jointDistance2(const JointVector& a, const JointVector& b, const JointVector& w) {
  double s = 0.0;
  for (int i = 0; i < a.size(); ++i) {
    const double d = a[i] - b[i];  // not wrapped: a joint moves through its range, never across +-pi
    s += (w.size() == a.size() ? w[i] : 1.0) * d * d;
  }
  return s;
}

}  // namespace

int PoseIkResult::validCount() const {
  int n = 0;
  for (int i = 0; i < count; ++i) n += solutions[i].within_limits ? 1 : 0;
  return n;
}

PoseIkResult solvePoseIk(const ArmModel& model, const Pose& T_torso_hand, const PoseIkOptions& options) {
  PoseIkResult res;
  const Mat3 R = T_torso_hand.linear();
  const Vec3 p = T_torso_hand.translation();
  if (!R.allFinite() || !p.allFinite()) {
    res.status = Status::kInvalidInput;
    res.message = "target pose is not finite";
    return res;
  }
  const int n = model.dof();
  const Vec3 S = model.shoulderPosition();
  const Vec3 e = model.elbowOffset();
  const double L = model.dimensions().lower_arm_length_m;
  // Wrist and elbow centres follow from the hand frame: the hand offset is fixed in the wrist frame (which
  // has the hand's orientation) and the forearm runs along the hand's x axis.
  const Vec3 W = p - R * model.handOffsetFromWrist();
  const Vec3 E = W - L * R.col(0);
  const Vec3 d = E - S;
  const double upper = e.norm();
  if (std::abs(d.norm() - upper) > options.position_tolerance_m) {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "hand pose out of reach: its elbow would be %.4f m from the shoulder (upper arm is %.4f m)",
                  d.norm(), upper);
    res.status = Status::kUnreachable;
    res.message = buf;
    return res;
  }
  double q1[2], q2[2];
  const int ns = solveShoulder(e, d, q1, q2);
  bool any_singular_shoulder = ns == 0;
  ArmData data(model);
  int reaching_rejected = 0;
  double best_rejected_err = 1e300;
  for (int k = 0; k < ns; ++k) {
    const Mat3 M = (rotY(q1[k]) * rotZ(q2[k])).transpose() * R;  // = Rx(q3) Rz(q4) [Rx(q5)]
    JointVector cands[2];
    bool sing[2] = {false, false};
    int nc = 0;
    if (n == 4) {
      JointVector q(4);
      q << q1[k], q2[k], std::atan2(-M(1, 2), M(2, 2)), std::atan2(-M(0, 1), M(0, 0));
      sing[0] = std::abs(std::sin(q[3])) < 1e-7;  // stretched arm: position Jacobian loses rank
      cands[nc++] = q;
    } else {
      const double c4 = std::clamp(M(0, 0), -1.0, 1.0);
      const double s4abs = std::sqrt(std::max(0.0, 1.0 - c4 * c4));
      if (s4abs < 1e-9) {
        // Wrist yaw and elbow yaw share an axis: choose wrist yaw 0 (only their sum is defined).
        JointVector q(5);
        q << q1[k], q2[k], std::atan2(-M(1, 2), M(2, 2)), std::atan2(-M(0, 1), M(0, 0)), 0.0;
        sing[0] = true;
        cands[nc++] = q;
      } else {
        for (double s4 : {s4abs, -s4abs}) {
          JointVector q(5);
          q << q1[k], q2[k], std::atan2(M(2, 0) / s4, M(1, 0) / s4), std::atan2(s4, c4),
              std::atan2(M(0, 2) / s4, -M(0, 1) / s4);
          sing[nc] = s4abs < 1e-7;
          cands[nc++] = q;
        }
      }
    }
    for (int c = 0; c < nc; ++c) {
      JointVector& q = cands[c];
      for (int i = 0; i < n; ++i) q[i] = wrapPi(q[i]);
      forwardKinematics(model, q, data);
      const Pose& H = data.T_torso_link[static_cast<int>(ArmLink::kHand)];
      IkSolution sol;
      sol.q = q;
      sol.position_error_m = (H.translation() - p).norm();
      sol.rotation_error_rad = rotationDistance(H.linear(), R);
      sol.singular = sing[c];
      sol.within_limits = model.withinLimits(q, 1e-9);
      if (sol.position_error_m > options.position_tolerance_m || sol.rotation_error_rad > options.rotation_tolerance_rad) {
        ++reaching_rejected;
        best_rejected_err = std::min(best_rejected_err, sol.rotation_error_rad);
        continue;
      }
      if (res.count < static_cast<int>(res.solutions.size())) res.solutions[res.count++] = sol;
    }
  }
  // Within-limit solutions first, keeping the branch order otherwise.
  std::stable_partition(res.solutions.begin(), res.solutions.begin() + res.count,
                        [](const IkSolution& s) { return s.within_limits; });
  if (res.count == 0) {
    res.status = any_singular_shoulder ? Status::kSingular : Status::kUnreachable;
    if (any_singular_shoulder) {
      res.message = "shoulder singularity: the upper arm lies on the shoulder pitch axis";
    } else {
      char buf[200];
      std::snprintf(buf, sizeof buf, "orientation not attainable by the %d-DOF arm (closest candidate off by %.3g rad)",
                    n, reaching_rejected ? best_rejected_err : 0.0);
      res.message = buf;
    }
    return res;
  }
  if (res.validCount() > 0) {
    res.status = Status::kOk;
    return res;
  }
  bool all_singular = true;
  for (int i = 0; i < res.count; ++i) all_singular = all_singular && res.solutions[i].singular;
  res.status = all_singular ? Status::kSingular : Status::kUnreachable;
  res.message = std::string(all_singular ? "singular pose (stretched arm); " : "") + std::to_string(res.count) +
                " solution(s) reach the pose but violate joint limits: " + describeLimit(model, res.solutions[0].q);
  return res;
}

int positionIkAtElbowYaw(const ArmModel& model, const Vec3& target_torso_m, double elbow_yaw_rad, double wrist_yaw_rad,
                         std::array<JointVector, 4>& out) {
  const int n = model.dof();
  const Vec3 e = model.elbowOffset();
  const double L = model.dimensions().lower_arm_length_m;
  const Vec3 hw = model.handOffsetFromWrist();
  const double q5 = n == 5 ? wrist_yaw_rad : 0.0;
  const double c5 = std::cos(q5), s5 = std::sin(q5);
  // Hand point in the elbow link frame before elbow roll: (L,0,0) + Rx(q5) hw.
  const Vec3 h(L + hw.x(), c5 * hw.y() - s5 * hw.z(), s5 * hw.y() + c5 * hw.z());
  const Vec3 d = target_torso_m - model.shoulderPosition();
  const double K = 0.5 * (d.squaredNorm() - e.squaredNorm() - h.squaredNorm());
  const double c3 = std::cos(elbow_yaw_rad), s3 = std::sin(elbow_yaw_rad);
  // Generalised law of cosines: e . Rx(q3) Rz(q4) h = K, i.e. A cos q4 + B sin q4 = C.
  const double A = e.x() * h.x() + e.y() * c3 * h.y();
  const double B = e.y() * c3 * h.x() - e.x() * h.y();
  const double C = K + e.y() * s3 * h.z();
  const double rho = std::hypot(A, B);
  if (rho < 1e-15) return 0;
  double ratio = C / rho;
  if (!clampUnit(ratio, 1e-10)) return 0;
  const double phi = std::atan2(B, A);
  const double delta = std::acos(ratio);
  int count = 0;
  const int n4 = delta < 1e-15 ? 1 : 2;
  for (int b = 0; b < n4; ++b) {
    const double q4 = phi + (b == 0 ? delta : -delta);
    const double c4 = std::cos(q4), s4 = std::sin(q4);
    const Vec3 r4(h.x() * c4 - h.y() * s4, h.x() * s4 + h.y() * c4, h.z());
    const Vec3 v = e + Vec3(r4.x(), c3 * r4.y() - s3 * r4.z(), s3 * r4.y() + c3 * r4.z());
    double q1[2], q2[2];
    const int ns = solveShoulder(v, d, q1, q2);
    for (int k = 0; k < ns; ++k) {
      JointVector q(n);
      q[0] = wrapPi(q1[k]);
      q[1] = wrapPi(q2[k]);
      q[2] = wrapPi(elbow_yaw_rad);
      q[3] = wrapPi(q4);
      if (n == 5) q[4] = wrapPi(q5);
      out[count++] = q;
    }
  }
  return count;
}

namespace {

// ---- Position IK over the elbow swivel (closed form per swivel angle, 1-D search for the nearest) ----
//
// With the wrist yaw fixed, the elbow centre E lies on a circle: |E - S| = |e| (upper arm with its offset) and
// |H - E| = |h| (elbow to hand point). Parametrising that circle by the swivel angle phi, every joint follows in
// closed form: shoulder roll from E_y (asin), shoulder pitch from E_x/E_z, elbow roll from the forearm's
// component along the upper arm (acos), elbow yaw from the rest (atan2). Branches: b = 2 * shoulder + elbow.
// The family is one closed curve per branch, so the nearest in-limits solution is a 1-D problem on the circle:
// coarse samples with the cost's derivative (from the null space of the position Jacobian), Illinois root
// solves for the derivative's zeros and for the limit boundaries, and a margin-maximum search for feasible
// intervals narrower than the sampling. The idea of the swivel parametrisation is Tolani, Goswami and Badler,
// "Real-time inverse kinematics techniques for anthropomorphic limbs" (Graphical Models 62, 2000).

constexpr int kSwivelSamples = 16;     // uniform samples of the swivel circle
constexpr int kMaxSamples = 48;        // with refinement where the joints move fast
constexpr double kMaxJointStep = 0.6;  // rad between neighbouring samples before refining
constexpr int kBranches = 4;
constexpr double kFarOutside = -1e3;  // margin of a swivel angle where a branch is undefined
constexpr double kLimitSlack = 1e-10;  // rad
constexpr double kPrune = 0.3;        // a joint this far (rad) outside its limits: skip the remaining joints

struct SwivelProblem {
  Vec3 P;               // target - shoulder
  Vec3 c, u, v;         // elbow circle (relative to the shoulder): c + r (cos phi u + sin phi v)
  double r = 0.0;
  Vec3 h;               // hand point in the elbow link frame before elbow roll (wrist yaw applied)
  double a = 0.0;       // |e|
  double psi = 0.0, cos_psi = 1.0, sin_psi = 0.0;  // e = a (cos psi, sin psi, 0)
  double rho_h = 0.0, gamma = 0.0, cos_gamma = 1.0, sin_gamma = 0.0;  // (h.x, h.y) = rho_h (cos, sin) gamma
  double lo[4], hi[4], w[4], s[4];
  bool derivative = true;
};

// One branch at one swivel angle. Trivially constructible (arrays of them live on the stack per query); every
// field is written by swivelBranch.
struct SwivelPoint {
  double phi;
  bool exists;
  double q[4];
  double margin;   // min over joints of the distance inside the limits (< 0 outside)
  double dmargin;  // its derivative in phi (of the active joint)
  double cost;     // weighted squared joint distance to the seed (4 joints)
  double dcost;    // d cost / d phi
  // Within the limits up to kLimitSlack (clamped afterwards), so that a family touching a corner of the limits
  // at a single swivel angle is still found.
  bool feasible() const { return exists && margin >= -kLimitSlack; }
};

// Elbow on the circle and its tangent, shared by the branches.
struct SwivelPrefix {
  double phi;
  Vec3 D, G, T;  // E - S, H - E, dE/dphi
};

inline SwivelPrefix swivelPrefix(const SwivelProblem& pb, double phi) {
  const double c = std::cos(phi), s = std::sin(phi);
  SwivelPrefix x;
  x.phi = phi;
  x.D = pb.c + pb.r * (c * pb.u + s * pb.v);
  x.G = pb.P - x.D;
  x.T = pb.r * (c * pb.v - s * pb.u);
  return x;
}

inline double det3(const Vec3& a, const Vec3& b, const Vec3& c) { return a.dot(b.cross(c)); }

// Limit margin of joint i and the sign of its derivative's contribution (+1 nearer the lower limit).
inline double jointMargin(const SwivelProblem& pb, int i, double q, double& sign) {
  const double below = q - pb.lo[i], above = pb.hi[i] - q;
  sign = below < above ? 1.0 : -1.0;
  return std::min(below, above);
}

// The branches selected by `mask` (bit b = 2 * shoulder + elbow) at one swivel angle, into out[b]. The
// transcendental work is shared: one atan2 each for shoulder roll and pitch (the second shoulder branch
// follows as q2' = pi - 2 psi - q2, q1' = q1 + pi), one acos per shoulder branch for the elbow roll, one atan2
// per branch for the elbow yaw. Writes q (wrapped), margin, cost and (if pb.derivative) their derivatives; a
// branch more than kPrune outside a limit keeps only the margin of the joints computed so far.
void swivelEval(const SwivelProblem& pb, const SwivelPrefix& x, int mask, SwivelPoint* out) {
  for (int b = 0; b < kBranches; ++b) {
    if (!(mask >> b & 1)) continue;
    SwivelPoint& o = out[b];
    o.phi = x.phi;
    o.exists = false;
    o.q[0] = o.q[1] = o.q[2] = o.q[3] = 0.0;
    o.margin = kFarOutside;
    o.dmargin = 0.0;
    o.cost = std::numeric_limits<double>::infinity();
    o.dcost = 0.0;
  }
  const Vec3& D = x.D;
  const Vec3& G = x.G;
  const double sb = std::clamp(D.y() / pb.a, -1.0, 1.0);  // D_y = a sin(q2 + psi)
  const double cb0 = std::sqrt(std::max(0.0, 1.0 - sb * sb));
  const double rxz2 = D.x() * D.x() + D.z() * D.z();
  if (rxz2 < 1e-24 || pb.a * cb0 < 1e-12) return;  // elbow on the pitch axis: pitch undefined
  double q2_0 = 0.0, q1_0 = 0.0;
  bool have_angles = false;
  for (int shoulder = 0; shoulder < 2; ++shoulder) {
    if (!(mask >> (2 * shoulder) & 3)) continue;
    const double cb = shoulder ? -cb0 : cb0;
    const double m = pb.a * cb;  // (Rz(q2) e)_x
    const double c2 = cb * pb.cos_psi + sb * pb.sin_psi, s2 = sb * pb.cos_psi - cb * pb.sin_psi;
    const double c1 = D.x() / m, s1 = -D.z() / m;  // Ry(q1)^T D = (m, D_y, 0)
    if (!have_angles) {
      // Angles of the first shoulder branch; the second one's follow without trigonometry.
      const double c2f = cb0 * pb.cos_psi + sb * pb.sin_psi, s2f = sb * pb.cos_psi - cb0 * pb.sin_psi;
      q2_0 = std::atan2(s2f, c2f);
      q1_0 = std::atan2(-D.z(), D.x());
      have_angles = true;
    }
    const double q2 = shoulder ? wrapPi(kPi - 2.0 * pb.psi - q2_0) : q2_0;
    double sign2;
    const double m2 = jointMargin(pb, 1, q2, sign2);
    if (m2 < -kPrune) {
      // Far outside the roll limits: the margin of the roll alone, its derivative dq2 = T_y / (a cos b).
      for (int elbow = 0; elbow < 2; ++elbow) {
        SwivelPoint& o = out[2 * shoulder + elbow];
        if (!(mask >> (2 * shoulder + elbow) & 1)) continue;
        o.exists = true;
        o.q[1] = q2;
        o.margin = m2;
        o.dmargin = sign2 * x.T.y() / m;
      }
      continue;
    }
    const double q1 = shoulder ? wrapPi(q1_0 + kPi) : q1_0;
    double sign1;
    const double m1 = jointMargin(pb, 0, q1, sign1);
    // Forearm in the shoulder link frame: w = Rz(q2)^T Ry(q1)^T G = Rx(q3) Rz(q4) h.
    const double gx = c1 * G.x() - s1 * G.z(), gy = G.y(), gz = s1 * G.x() + c1 * G.z();
    const double wx = c2 * gx + s2 * gy, wy = -s2 * gx + c2 * gy, wz = gz;
    const double ca = wx / pb.rho_h;
    const bool stretched = ca > 1.0 + 1e-12 || ca < -1.0 - 1e-12;
    const double cac = std::clamp(ca, -1.0, 1.0);
    const double alpha = std::acos(cac), sa = std::sqrt(std::max(0.0, 1.0 - cac * cac));
    for (int elbow = 0; elbow < 2; ++elbow) {
      const int b = 2 * shoulder + elbow;
      if (!(mask >> b & 1)) continue;
      SwivelPoint& o = out[b];
      const double sgn = elbow ? -1.0 : 1.0;
      const double q4 = wrapPi(sgn * alpha - pb.gamma);
      double sign4;
      const double m4 = jointMargin(pb, 3, q4, sign4);
      o.q[0] = q1;
      o.q[1] = q2;
      o.q[3] = q4;
      if (stretched || m4 < -kPrune) {
        // No solution at this swivel (past the stretched or folded elbow), or far outside the elbow roll
        // limits: the margin of the joints known so far (negative), no derivative.
        o.exists = !stretched;
        o.margin = std::min({m1, m2, m4, stretched ? -1e-9 : 0.0});
        continue;
      }
      // cos/sin(q4) for q4 = +-alpha - gamma.
      const double c4 = cac * pb.cos_gamma + sgn * sa * pb.sin_gamma;
      const double s4 = sgn * sa * pb.cos_gamma - cac * pb.sin_gamma;
      const double ty = s4 * pb.h.x() + c4 * pb.h.y(), tz = pb.h.z();
      const double t2 = ty * ty + tz * tz;
      if (t2 < 1e-24) continue;
      // Rx(q3) (ty, tz) = (wy, wz).
      const double cr = ty * wz - tz * wy, dt = ty * wy + tz * wz;
      const double q3 = std::atan2(cr, dt);
      double sign3;
      const double m3 = jointMargin(pb, 2, q3, sign3);
      o.exists = true;
      o.q[2] = q3;
      const double ms[4] = {m1, m2, m3, m4}, signs[4] = {sign1, sign2, sign3, sign4};
      int active = 0;
      o.cost = 0.0;
      for (int i = 0; i < 4; ++i) {
        if (ms[i] < ms[active]) active = i;
        const double d = o.q[i] - pb.s[i];
        o.cost += pb.w[i] * d * d;
      }
      o.margin = ms[active];
      if (!pb.derivative) continue;
      // Joint velocity along the family: the null vector of the 3x4 position Jacobian (generalised cross
      // product), scaled so that the elbow moves along the circle at dE/dphi.
      const double c3 = dt / t2, s3 = cr / t2;
      const Vec3 z1(0.0, 1.0, 0.0), z2(s1, 0.0, c1);
      const Vec3 z3(c1 * c2, s2, -s1 * c2);
      // z4 = Ry(q1) Rz(q2) (0, -s3, c3).
      const double ax = s2 * s3, ay = -c2 * s3, az = c3;
      const Vec3 z4(c1 * ax + s1 * az, ay, -s1 * ax + c1 * az);
      const Vec3& P = pb.P;
      const Vec3 J1 = z1.cross(P), J2 = z2.cross(P), J3 = z3.cross(G), J4 = z4.cross(G);
      const double n1 = det3(J2, J3, J4), n2 = -det3(J1, J3, J4), n3 = det3(J1, J2, J4), n4 = -det3(J1, J2, J3);
      const Vec3 Ed = n1 * z1.cross(D) + n2 * z2.cross(D);
      const double e2 = Ed.squaredNorm();
      const double lambda = e2 > 1e-30 ? x.T.dot(Ed) / e2 : 0.0;
      const double dq[4] = {lambda * n1, lambda * n2, lambda * n3, lambda * n4};
      o.dcost = 0.0;
      for (int i = 0; i < 4; ++i) o.dcost += 2.0 * pb.w[i] * (o.q[i] - pb.s[i]) * dq[i];
      o.dmargin = signs[active] * dq[active];
    }
  }
}

inline void swivelAt(const SwivelProblem& pb, double phi, int b, SwivelPoint& out) {
  SwivelPoint tmp[kBranches];
  swivelEval(pb, swivelPrefix(pb, phi), 1 << b, tmp);
  out = tmp[b];
}

// Root of g(phi) on the bracket [a, b] (g(a), g(b) of opposite signs) by the Illinois variant of regula
// falsi, one branch evaluated per step. Returns the final bracket end whose g has the sign of g(a) when
// `keep_a_side`, else the last iterate; `evals` counts branch evaluations.
template <class Fn, class Stop>
SwivelPoint illinois(const SwivelProblem& pb, int b, SwivelPoint A, SwivelPoint B, const Fn& g, double tol,
                     bool keep_a_side, int& evals, const Stop& stop) {
  double ga = g(A), gb = g(B);
  SwivelPoint last = A;
  int side = 0;
  for (int it = 0; it < 64 && std::abs(B.phi - A.phi) > tol; ++it) {
    double x = ga != gb ? (A.phi * gb - B.phi * ga) / (gb - ga) : 0.5 * (A.phi + B.phi);
    const double lo = std::min(A.phi, B.phi), hi = std::max(A.phi, B.phi);
    if (!(x > lo && x < hi)) x = 0.5 * (A.phi + B.phi);
    SwivelPoint X;
    swivelAt(pb, x, b, X);
    ++evals;
    const double gx = g(X);
    last = X;
    if (gx == 0.0 || stop(X)) return X;
    if ((gx < 0.0) == (ga < 0.0)) {
      A = X;
      ga = gx;
      if (side == -1) gb *= 0.5;
      side = -1;
    } else {
      B = X;
      gb = gx;
      if (side == 1) ga *= 0.5;
      side = 1;
    }
  }
  return keep_a_side ? A : last;
}

template <class Fn>
SwivelPoint illinois(const SwivelProblem& pb, int b, const SwivelPoint& A, const SwivelPoint& B, const Fn& g,
                     double tol, bool keep_a_side, int& evals) {
  return illinois(pb, b, A, B, g, tol, keep_a_side, evals, [](const SwivelPoint&) { return false; });
}

struct SwivelBest {
  double cost = std::numeric_limits<double>::infinity();
  double q[4] = {0, 0, 0, 0};
  int evals = 0;
  double near_margin = -std::numeric_limits<double>::infinity();  // the least infeasible point offered
  double near_q[4] = {0, 0, 0, 0};
  void offer(const SwivelPoint& p) {
    if (p.exists && std::isfinite(p.cost) && p.margin > near_margin) {
      near_margin = p.margin;
      std::copy(p.q, p.q + 4, near_q);
    }
    if (p.feasible() && p.cost < cost) {
      cost = p.cost;
      std::copy(p.q, p.q + 4, q);
    }
  }
};

constexpr double kPhiTol = 1e-10;

double dmarginOf(const SwivelPoint& p) { return p.exists ? p.dmargin : 0.0; }
double dcostOf(const SwivelPoint& p) { return p.dcost; }

// Minimum over a feasible swivel interval [L, R] (both ends feasible, no limit crossed in between as far as the
// samples tell): the ends, a zero of the cost's derivative where it changes sign, and, when the cubic Hermite
// model of the cost has an interior minimum below the best so far, that minimum and the derivative's zero next
// to it.
void minimiseInterval(const SwivelProblem& pb, int b, const SwivelPoint& L, const SwivelPoint& R, SwivelBest& best) {
  best.offer(L);
  best.offer(R);
  if (L.dcost < 0.0 && R.dcost > 0.0) {
    const SwivelPoint X = illinois(pb, b, L, R, dcostOf, kPhiTol, false, best.evals);
    best.offer(X);
    return;
  }
  // No sign change: a minimum inside needs the derivative to change sign twice. Cubic Hermite model on
  // t in [0, 1]: f(t) with f(0) = L.cost, f(1) = R.cost, f'(0) = h L.dcost, f'(1) = h R.dcost.
  const double h = R.phi - L.phi;
  const double d0 = h * L.dcost, d1 = h * R.dcost, f0 = L.cost, f1 = R.cost;
  // f'(t) = 3 A t^2 + 2 B t + d0 with A = d0 + d1 + 2 (f0 - f1), B = 3 (f1 - f0) - 2 d0 - d1.
  const double A = d0 + d1 + 2.0 * (f0 - f1), B = 3.0 * (f1 - f0) - 2.0 * d0 - d1;
  const double disc = B * B - 3.0 * A * d0;
  if (std::abs(A) < 1e-300 || disc <= 0.0) return;
  const double sq = std::sqrt(disc);
  // The local minimum of the cubic is where f'' = 6 A t + 2 B > 0.
  const double t = (-B + (A > 0.0 ? sq : -sq)) / (3.0 * A);
  if (!(t > 0.0 && t < 1.0)) return;
  const double fm = f0 + t * (d0 + t * (B + t * A));
  if (fm >= best.cost) return;
  SwivelPoint X;
  swivelAt(pb, L.phi + t * h, b, X);
  ++best.evals;
  if (!X.feasible()) return;
  best.offer(X);
  if (X.dcost < 0.0 && R.dcost > 0.0) best.offer(illinois(pb, b, X, R, dcostOf, kPhiTol, false, best.evals));
  else if (L.dcost < 0.0 && X.dcost > 0.0) best.offer(illinois(pb, b, L, X, dcostOf, kPhiTol, false, best.evals));
}

// Limit boundary between a feasible and an infeasible swivel angle: the feasible-side end of the margin's zero.
SwivelPoint boundary(const SwivelProblem& pb, int b, const SwivelPoint& feasible, const SwivelPoint& outside, int& evals) {
  // Bracket with g = -margin so that the kept side (a, negative g) is the feasible one.
  if (feasible.margin == 0.0) return feasible;
  auto g = [](const SwivelPoint& p) { return -p.margin; };
  SwivelPoint X = illinois(pb, b, feasible, outside, g, kPhiTol, true, evals);
  return X;
}

// Whether the margin can cross zero between two samples where it has an extremum (sign +1: a maximum between
// two infeasible samples, -1: a minimum between two feasible ones): the tangents at both ends meet beyond
// -kSlack on the far side of zero (the margin is the minimum of a few smooth joint margins, so the tangent
// construction is exact where the active joint is near linear; the slack covers curvature).
bool crossingPossible(const SwivelPoint& A, const SwivelPoint& B, double sign) {
  constexpr double kSlack = 0.02;
  const double slope = A.dmargin - B.dmargin;
  if (slope == 0.0) return false;
  const double t = (B.margin - A.margin + B.dmargin * (A.phi - B.phi)) / slope;  // phi - A.phi of the crossing
  const double h = B.phi - A.phi;
  const double peak = t <= 0.0 ? A.margin : (t >= h ? B.margin : A.margin + A.dmargin * t);
  return sign * peak > -kSlack;
}

// Nearest in-limits member of the swivel family to the seed, over all branches. Returns false if no swivel
// angle of any branch is within the limits (as far as the samples and the margin-maximum search can tell).
bool solveSwivel(const SwivelProblem& pb, SwivelBest& best) {
  // Uniform samples, refined where some joint of a branch moves by more than kMaxJointStep between two
  // samples (the shoulder swings fast near its singularity, and features narrower than the sampling hide
  // there), up to kMaxSamples.
  struct Sample {
    SwivelPoint at[kBranches];
  };
  std::array<Sample, kMaxSamples + 1> smp;
  int ns = 0;
  auto sampleAt = [&](double phi, Sample& out) {
    swivelEval(pb, swivelPrefix(pb, phi), (1 << kBranches) - 1, out.at);
    ++best.evals;
  };
  for (int k = 0; k < kSwivelSamples; ++k) sampleAt(-kPi + 2.0 * kPi * k / kSwivelSamples, smp[ns++]);
  smp[ns] = smp[0];
  for (auto& p : smp[ns].at) p.phi += 2.0 * kPi;
  auto jump = [&](const Sample& x, const Sample& y) {
    double j = 0.0;
    for (int b = 0; b < kBranches; ++b) {
      const SwivelPoint &A = x.at[b], &B = y.at[b];
      if (!A.exists || !B.exists || !std::isfinite(A.cost) || !std::isfinite(B.cost)) continue;
      for (int i = 0; i < 4; ++i) j = std::max(j, std::abs(A.q[i] - B.q[i]));
    }
    return j;
  };
  for (int k = 0; k < ns && ns < kMaxSamples;) {
    if (jump(smp[k], smp[k + 1]) > kMaxJointStep && smp[k + 1].at[0].phi - smp[k].at[0].phi > 1e-3) {
      for (int j = ns; j > k; --j) smp[j + 1] = smp[j];
      sampleAt(0.5 * (smp[k].at[0].phi + smp[k + 2].at[0].phi), smp[k + 1]);
      ++ns;
    } else {
      ++k;
    }
  }
  // Feasible intervals between samples, each as (left end, right end); boundaries solved where feasibility
  // changes, narrow feasible islands found at maxima of the margin between two infeasible samples.
  struct Interval {
    SwivelPoint L, R;
    int b;
  };
  std::array<Interval, 4 * kMaxSamples> intervals;
  int ni = 0;
  auto pair = [&](const SwivelPoint& A, const SwivelPoint& B, int b, int depth, auto& self) -> void {
    if (depth > 2) return;
    if (ni + 2 > static_cast<int>(intervals.size())) return;
    const bool fa = A.feasible(), fb = B.feasible();
    if (A.exists != B.exists) {
      // One end past the stretched/folded elbow: find where the branch ends (bisection on existence) and
      // look at the existing part, unless it is clearly outside the limits.
      const SwivelPoint& X = A.exists ? A : B;
      if (X.margin < -0.1 && !X.feasible()) return;
      SwivelPoint in = X, out = A.exists ? B : A;
      for (int it = 0; it < 40 && std::abs(out.phi - in.phi) > kPhiTol; ++it) {
        SwivelPoint M;
        swivelAt(pb, 0.5 * (in.phi + out.phi), b, M);
        ++best.evals;
        (M.exists ? in : out) = M;
      }
      // The analytic derivatives degenerate at the stretched elbow: use the secant slope of the margin
      // just inside the end of the branch.
      SwivelPoint near;
      swivelAt(pb, in.phi + (X.phi < in.phi ? -1e-6 : 1e-6), b, near);
      ++best.evals;
      if (near.exists && near.phi != in.phi) {
        in.dmargin = (in.margin - near.margin) / (in.phi - near.phi);
        in.dcost = (in.cost - near.cost) / (in.phi - near.phi);
      }
      if (A.exists) self(A, in, b, depth + 1, self);
      else self(in, B, b, depth + 1, self);
      return;
    }
    if (!A.exists) return;
    if (fa && fb) {
      // The margin may dip below zero between two feasible samples (a joint passes its limit and returns).
      if (A.dmargin < 0.0 && B.dmargin > 0.0 && crossingPossible(A, B, -1.0)) {
        const SwivelPoint X = illinois(pb, b, A, B, dmarginOf, 1e-9, false, best.evals,
                                       [](const SwivelPoint& p) { return !p.feasible(); });
        if (!X.feasible()) {
          intervals[ni++] = {A, boundary(pb, b, A, X, best.evals), b};
          intervals[ni++] = {boundary(pb, b, B, X, best.evals), B, b};
          return;
        }
      }
      if (depth == 0) {
        // A minimum and a maximum of the margin between the samples: probe where an end's tangent reaches zero.
        for (const SwivelPoint* E : {&A, &B}) {
          const double dir = E == &A ? 1.0 : -1.0;
          const double slope = dir * E->dmargin;
          if (!(slope < 0.0)) continue;
          const double t = -E->margin / slope;
          if (t >= B.phi - A.phi) continue;
          SwivelPoint X;
          swivelAt(pb, E->phi + dir * std::min(1.5 * t, 0.5 * (B.phi - A.phi) + 0.5 * t), b, X);
          ++best.evals;
          if (!X.feasible()) {
            self(A, X, b, depth + 1, self);
            self(X, B, b, depth + 1, self);
            return;
          }
        }
      }
      intervals[ni++] = {A, B, b};
    } else if (fa != fb) {
      const SwivelPoint Bd = boundary(pb, b, fa ? A : B, fa ? B : A, best.evals);
      if (fa) intervals[ni++] = {A, Bd, b};
      else intervals[ni++] = {Bd, B, b};
    } else if (A.dmargin > 0.0 && B.dmargin < 0.0 && crossingPossible(A, B, 1.0)) {
      // A feasible island narrower than the sampling: the margin's maximum between two infeasible samples.
      const SwivelPoint X = illinois(pb, b, A, B, dmarginOf, 1e-9, false, best.evals,
                                     [](const SwivelPoint& p) { return p.feasible(); });
      if (X.feasible()) {
        intervals[ni++] = {boundary(pb, b, X, A, best.evals), X, b};
        intervals[ni++] = {X, boundary(pb, b, X, B, best.evals), b};
      }
    } else if (depth == 0) {
      // The margin may have a minimum and a maximum between the samples (a joint wrapping past +-pi, or a
      // fast swing near the shoulder singularity): probe where an end's tangent reaches zero.
      for (const SwivelPoint* E : {&A, &B}) {
        const double dir = E == &A ? 1.0 : -1.0;  // into the interval
        const double slope = dir * E->dmargin;
        if (!(slope > 0.0) || E->margin < -0.1) continue;
        const double t = -E->margin / slope;
        if (t >= B.phi - A.phi) continue;
        SwivelPoint X;
        swivelAt(pb, E->phi + dir * std::min(1.5 * t, 0.5 * (B.phi - A.phi) + 0.5 * t), b, X);
        ++best.evals;
        if (X.feasible()) {
          intervals[ni++] = {boundary(pb, b, X, A, best.evals), X, b};
          intervals[ni++] = {X, boundary(pb, b, X, B, best.evals), b};
          return;
        }
        if (X.exists && dir * X.dmargin < 0.0) {
          self(E == &A ? A : X, E == &A ? X : B, b, depth + 1, self);
          return;
        }
      }
    }
  };
  for (int b = 0; b < kBranches; ++b)
    for (int k = 0; k < ns; ++k) pair(smp[k].at[b], smp[k + 1].at[b], b, 0, pair);
  if (ni == 0) {
    // Nothing feasible seen: the in-limits part of the family may be a point or a sliver at a corner of the
    // limits. Maximise the margin around the best sample of each branch (golden section) before giving up.
    for (int b = 0; b < kBranches; ++b) {
      int kb = -1;
      for (int k = 0; k < ns; ++k) best.offer(smp[k].at[b]);
      for (int k = 0; k < ns; ++k)
        if (smp[k].at[b].exists && std::isfinite(smp[k].at[b].cost) &&
            (kb < 0 || smp[k].at[b].margin > smp[kb].at[b].margin))
          kb = k;
      if (kb < 0 || smp[kb].at[b].margin < -kPrune) continue;
      const double lo_phi = kb > 0 ? smp[kb - 1].at[b].phi : smp[ns - 1].at[b].phi - 2.0 * kPi;
      double x0 = lo_phi, x1 = smp[kb + 1].at[b].phi;
      const double g = 0.5 * (std::sqrt(5.0) - 1.0);
      SwivelPoint P1, P2;
      swivelAt(pb, x1 - g * (x1 - x0), b, P1);
      swivelAt(pb, x0 + g * (x1 - x0), b, P2);
      for (int it = 0; it < 80 && x1 - x0 > 1e-13 && !P1.feasible() && !P2.feasible(); ++it) {
        if (P1.margin > P2.margin) {
          x1 = P2.phi;
          P2 = P1;
          swivelAt(pb, x1 - g * (x1 - x0), b, P1);
        } else {
          x0 = P1.phi;
          P1 = P2;
          swivelAt(pb, x0 + g * (x1 - x0), b, P2);
        }
        best.evals += 1;
      }
      best.offer(P1);
      best.offer(P2);
    }
    return std::isfinite(best.cost);
  }
  // Cheapest intervals first so that the Hermite test prunes the others.
  std::array<int, 4 * kMaxSamples> order;
  for (int i = 0; i < ni; ++i) order[i] = i;
  std::sort(order.begin(), order.begin() + ni, [&](int x, int y) {
    return std::min(intervals[x].L.cost, intervals[x].R.cost) < std::min(intervals[y].L.cost, intervals[y].R.cost);
  });
  for (int i = 0; i < ni; ++i) {
    const Interval& iv = intervals[order[i]];
    minimiseInterval(pb, iv.b, iv.L, iv.R, best);
  }
  return std::isfinite(best.cost);
}

}  // namespace

Result<JointVector> solvePositionIk(const ArmModel& model, const Vec3& target_torso_m, const JointVector& seed,
                                    const PositionIkOptions& options) {
  const int n = model.dof();
  if (seed.size() != n)
    return Result<JointVector>::failure(Status::kInvalidInput, "seed has " + std::to_string(seed.size()) +
                                                                   " joints (expected " + std::to_string(n) + ")");
  if (!seed.allFinite() || !target_torso_m.allFinite())
    return Result<JointVector>::failure(Status::kInvalidInput, "seed or target is not finite");
  const JointVector& w = options.weights;
  const Vec3 P = target_torso_m - model.shoulderPosition();
  const double dist = P.norm();
  if (dist > model.maxReach() + 1e-12) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "target is %.4f m from the shoulder (arm reaches at most %.4f m)", dist,
                  model.maxReach());
    return Result<JointVector>::failure(Status::kUnreachable, buf);
  }
  const double q5 = n == 5 ? std::clamp(seed[4], model.lowerLimits()[4], model.upperLimits()[4]) : 0.0;
  JointVector best(n);
  if (options.elbow_yaw_rad) {
    // The redundancy fixed by the caller: the nearest in-limits branch at that elbow yaw.
    std::array<JointVector, 4> sols;
    const int ns = positionIkAtElbowYaw(model, target_torso_m, *options.elbow_yaw_rad, q5, sols);
    double best_cost = std::numeric_limits<double>::infinity();
    for (int i = 0; i < ns; ++i) {
      if (!model.withinLimits(sols[i], 1e-10)) continue;
      const JointVector q = model.clampToLimits(sols[i]);
      const double c = jointDistance2(q, seed, w);
      if (c < best_cost) {
        best_cost = c;
        best = q;
      }
    }
    if (!std::isfinite(best_cost))
      return Result<JointVector>::failure(Status::kUnreachable,
                                          "no solution within the joint limits reaches the target at this elbow yaw");
  } else {
    SwivelProblem pb;
    const Vec3 e = model.elbowOffset();
    const double L = model.dimensions().lower_arm_length_m;
    const Vec3 hw = model.handOffsetFromWrist();
    const double c5 = std::cos(q5), s5 = std::sin(q5);
    pb.h = Vec3(L + hw.x(), c5 * hw.y() - s5 * hw.z(), s5 * hw.y() + c5 * hw.z());
    pb.a = e.norm();
    pb.cos_psi = e.x() / pb.a;
    pb.sin_psi = e.y() / pb.a;
    pb.rho_h = std::hypot(pb.h.x(), pb.h.y());
    pb.gamma = std::atan2(pb.h.y(), pb.h.x());
    pb.cos_gamma = std::cos(pb.gamma);
    pb.sin_gamma = std::sin(pb.gamma);
    pb.psi = std::atan2(e.y(), e.x());
    pb.P = P;
    for (int i = 0; i < 4; ++i) {
      pb.lo[i] = model.lowerLimits()[i];
      pb.hi[i] = model.upperLimits()[i];
      pb.w[i] = w.size() == n ? w[i] : 1.0;
      pb.s[i] = seed[i];
    }
    // Elbow circle: |D| = a, |P - D| = |h|.
    const double b = pb.h.norm();
    if (dist < 1e-12)
      return Result<JointVector>::failure(Status::kUnreachable, "target is at the shoulder centre");
    const Vec3 nrm = P / dist;
    const double x0 = (pb.a * pb.a - b * b + dist * dist) / (2.0 * dist);
    const double r2 = pb.a * pb.a - x0 * x0;
    if (r2 < -1e-12) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "target is %.4f m from the shoulder (arm reaches %.4f to %.4f m)", dist,
                    std::abs(pb.a - b), pb.a + b);
      return Result<JointVector>::failure(Status::kUnreachable, buf);
    }
    pb.r = std::sqrt(std::max(0.0, r2));
    pb.c = x0 * nrm;
    // Swivel 0 = elbow towards -z (as elbowSwivelAngle measures it), or towards -x for a vertical axis.
    Vec3 ref = Vec3(0.0, 0.0, -1.0) + nrm.z() * nrm;
    if (ref.norm() < 1e-6) ref = Vec3(-1.0, 0.0, 0.0) + nrm.x() * nrm;
    pb.u = ref.normalized();
    pb.v = nrm.cross(pb.u);
    SwivelBest sb;
    if (solveSwivel(pb, sb)) {
      for (int i = 0; i < 4; ++i) best[i] = std::clamp(sb.q[i], pb.lo[i], pb.hi[i]);
      if (n == 5) best[4] = q5;
    } else {
      // Last resort for targets whose in-limits family degenerates to a corner of the limits (hand points of
      // configurations with several joints exactly at a limit): the elbow-yaw limits in closed form, then the
      // numerical IK with its active set from the least infeasible swivel sample and from the seed.
      bool found = false;
      // A family touching the elbow-yaw limits: the closed form at those two elbow yaws.
      double best_cost = std::numeric_limits<double>::infinity();
      for (double q3 : {pb.lo[2], pb.hi[2]}) {
        std::array<JointVector, 4> sols;
        const int ns = positionIkAtElbowYaw(model, target_torso_m, q3, q5, sols);
        for (int i = 0; i < ns; ++i) {
          if (!model.withinLimits(sols[i], kLimitSlack)) continue;
          const JointVector q = model.clampToLimits(sols[i]);
          const double c = jointDistance2(q, seed, w);
          if (c < best_cost) {
            best_cost = c;
            best = q;
            found = true;
          }
        }
      }
      NumericalIkOptions no;
      no.tolerance_m = std::min(options.tolerance_m, 1e-10);
      for (int attempt = 0; attempt < 2 && !found; ++attempt) {
        if (attempt == 0 && !std::isfinite(sb.near_margin)) continue;
        JointVector start = seed;
        if (attempt == 0)
          for (int i = 0; i < 4; ++i) start[i] = sb.near_q[i];
        start = model.clampToLimits(start);
        if (n == 5) start[4] = q5;
        const auto r = solveNumericalIk(model, target_torso_m, start, no, nullptr);
        found = r.ok() && model.withinLimits(r->q) && (n == 4 || r->q[4] == q5);
        if (found) best = r->q;
      }
      if (!found)
        return Result<JointVector>::failure(Status::kUnreachable,
                                            "no solution within the joint limits reaches the target");
    }
  }
  const double err = (handPosition(model, best) - target_torso_m).norm();
  if (err > options.tolerance_m) {
    char buf[120];
    std::snprintf(buf, sizeof buf, "best solution misses the target by %.3g m", err);
    return Result<JointVector>::failure(Status::kUnreachable, buf);
  }
  return best;
}

Result<JointVector> solvePositionIkBySweep(const ArmModel& model, const Vec3& target_torso_m, const JointVector& seed,
                                           int samples) {
  if (seed.size() != model.dof() || !seed.allFinite() || !target_torso_m.allFinite() || samples < 2)
    return Result<JointVector>::failure(Status::kInvalidInput, "bad seed, target or sample count");
  const double lo = model.lowerLimits()[2], hi = model.upperLimits()[2];
  const double q5 = model.dof() == 5 ? seed[4] : 0.0;
  double best_cost = std::numeric_limits<double>::infinity(), best_q3 = 0.0;
  JointVector best(model.dof());
  std::array<JointVector, 4> sols;
  auto scan = [&](double a, double b, int count) {
    for (int i = 0; i <= count; ++i) {
      const double q3 = a + (b - a) * i / count;
      if (q3 < lo || q3 > hi) continue;
      const int ns = positionIkAtElbowYaw(model, target_torso_m, q3, q5, sols);
      for (int k = 0; k < ns; ++k) {
        if (!model.withinLimits(sols[k], 0.0)) continue;
        const double c = (sols[k] - seed).squaredNorm();
        if (c < best_cost) {
          best_cost = c;
          best = sols[k];
          best_q3 = q3;
        }
      }
    }
  };
  scan(lo, hi, samples);
  if (!std::isfinite(best_cost))
    return Result<JointVector>::failure(Status::kUnreachable, "no swept elbow yaw reaches the target in limits");
  double step = (hi - lo) / samples;
  for (int level = 0; level < 3; ++level) {
    scan(best_q3 - 2.0 * step, best_q3 + 2.0 * step, 400);
    step *= 4.0 / 400.0;
  }
  return best;
}

double elbowSwivelAngle(const ArmModel& model, const JointVector& q) {
  ArmData data(model);
  forwardKinematics(model, q, data);
  const Vec3 S = model.shoulderPosition();
  const Vec3 H = data.T_torso_link[static_cast<int>(ArmLink::kHand)].translation();
  const Vec3 E = data.T_torso_link[static_cast<int>(ArmLink::kElbow)].translation();
  const Vec3 axis = H - S;
  if (axis.norm() < 1e-12) return 0.0;
  const Vec3 u = axis.normalized();
  const Vec3 v = (E - S) - (E - S).dot(u) * u;
  const Vec3 down(0.0, 0.0, -1.0);
  const Vec3 r = down - down.dot(u) * u;
  if (r.norm() < 1e-9 || v.norm() < 1e-12) return 0.0;
  return std::atan2(u.dot(r.cross(v)), r.dot(v));
}

namespace {

struct LmError {
  Eigen::Matrix<double, 6, 1> e;
  int rows;
  double pos;
  double rot;
};

void lmError(const ArmData& data, const Pose& target, const NumericalIkOptions& o, LmError& out) {
  const Pose& H = data.T_torso_link[static_cast<int>(ArmLink::kHand)];
  out.e.head<3>() = target.translation() - H.translation();
  out.pos = out.e.head<3>().norm();
  out.rows = 3;
  out.rot = 0.0;
  if (!o.position_only) {
    const Eigen::AngleAxisd aa(target.linear() * H.linear().transpose());
    const Vec3 w = aa.axis() * aa.angle();
    out.e.tail<3>() = o.rotation_weight_m * w;
    out.rot = std::abs(aa.angle());
    out.rows = 6;
  }
}

}  // namespace

Result<NumericalIkSolution> solveNumericalIk(const ArmModel& model, const Pose& T_torso_hand, const JointVector& seed,
                                             const NumericalIkOptions& o, Rng* rng) {
  const int n = model.dof();
  using Res = Result<NumericalIkSolution>;
  if (seed.size() != n)
    return Res::failure(Status::kInvalidInput,
                        "seed has " + std::to_string(seed.size()) + " joints (expected " + std::to_string(n) + ")");
  if (!seed.allFinite() || !T_torso_hand.matrix().allFinite())
    return Res::failure(Status::kInvalidInput, "seed or target is not finite");
  ArmData data(model);
  NumericalIkSolution out;
  double best_err = std::numeric_limits<double>::infinity();
  const int attempts = 1 + (rng ? std::max(0, o.max_restarts) : 0);
  LmError err, err_new;
  Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, 7> J(6, n);
  for (int attempt = 0; attempt < attempts; ++attempt) {
    JointVector q(n);
    if (attempt == 0) {
      q = model.clampToLimits(seed);
    } else {
      for (int i = 0; i < n; ++i) q[i] = rng->uniform(model.lowerLimits()[i], model.upperLimits()[i]);
      ++out.restarts;
    }
    computeJacobian(model, q, data);
    lmError(data, T_torso_hand, o, err);
    double lambda = o.initial_damping;
    for (int it = 0; it < o.max_iterations; ++it) {
      if (err.pos <= o.tolerance_m && (o.position_only || err.rot <= o.tolerance_rad)) break;
      ++out.iterations;
      J.topRows<3>() = data.jacobian.topRows<3>();
      if (!o.position_only) J.bottomRows<3>() = o.rotation_weight_m * data.jacobian.bottomRows<3>();
      const auto Jr = J.topRows(err.rows);
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 7, 7> A = Jr.transpose() * Jr;
      const Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 7, 1> g = Jr.transpose() * err.e.head(err.rows);
      bool improved = false;
      for (int tries = 0; tries < 12 && !improved; ++tries) {
        Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 7, 7> Ad = A;
        for (int i = 0; i < n; ++i) Ad(i, i) += lambda * (A(i, i) + 1e-6);
        Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 7, 1> dq = Ad.ldlt().solve(g);
        // Active set: a joint at a limit that the step pushes outward is frozen and the step re-solved, so
        // the other joints still make progress (plain clamping stalls there).
        bool frozen[7] = {false, false, false, false, false, false, false};
        for (int pass = 0; pass < n; ++pass) {
          bool changed = false;
          for (int i = 0; i < n; ++i) {
            if (frozen[i]) continue;
            const bool at_lo = q[i] <= model.lowerLimits()[i] + 1e-12 && dq[i] < 0.0;
            const bool at_hi = q[i] >= model.upperLimits()[i] - 1e-12 && dq[i] > 0.0;
            if (at_lo || at_hi) frozen[i] = changed = true;
          }
          if (!changed) break;
          Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 7, 7> Af = Ad;
          Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 7, 1> gf = g;
          for (int i = 0; i < n; ++i) {
            if (!frozen[i]) continue;
            Af.row(i).setZero();
            Af.col(i).setZero();
            Af(i, i) = 1.0;
            gf[i] = 0.0;
          }
          dq = Af.ldlt().solve(gf);
        }
        const JointVector q_new = model.clampToLimits(q + dq);
        computeJacobian(model, q_new, data);
        lmError(data, T_torso_hand, o, err_new);
        const double cost_old = err.e.head(err.rows).squaredNorm();
        const double cost_new = err_new.e.head(err_new.rows).squaredNorm();
        if (cost_new < cost_old) {
          q = q_new;
          err = err_new;
          lambda = std::max(lambda / 3.0, 1e-12);
          improved = true;
        } else {
          lambda *= 4.0;
        }
      }
      if (!improved) {
        computeJacobian(model, q, data);  // restore data for q (stuck at a limit or a local minimum)
        break;
      }
    }
    const double total = err.pos + (o.position_only ? 0.0 : o.rotation_weight_m * err.rot);
    if (total < best_err) {
      best_err = total;
      out.position_error_m = err.pos;
      out.rotation_error_rad = err.rot;
    }
    if (err.pos <= o.tolerance_m && (o.position_only || err.rot <= o.tolerance_rad)) {
      out.q = q;
      out.position_error_m = err.pos;
      out.rotation_error_rad = err.rot;
      return out;
    }
  }
  char buf[200];
  std::snprintf(buf, sizeof buf, "no convergence after %d attempt(s): best position error %.3g m, rotation %.3g rad",
                attempts, out.position_error_m, out.rotation_error_rad);
  return Res::failure(Status::kTimeout, buf);
}

Result<NumericalIkSolution> solveNumericalIk(const ArmModel& model, const Vec3& target_torso_m,
                                             const JointVector& seed, NumericalIkOptions options, Rng* rng) {
  options.position_only = true;
  Pose T = Pose::Identity();
  T.translation() = target_torso_m;
  return solveNumericalIk(model, T, seed, options, rng);
}

}  // namespace naograsp::kinematics
