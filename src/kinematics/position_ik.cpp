// Position IK of the NAO arm: the closed form at a given elbow yaw, and the nearest in-limits solution over
// the elbow swivel (swivel_search.cpp) with its fallbacks (the elbow-yaw limits, the numerical IK, a polish).
#include "naograsp/kinematics/inverse.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "swivel_search.hpp"
#include "naograsp/kinematics/forward.hpp"

namespace naograsp::kinematics {

using namespace ik;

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

// The closed form per swivel angle is exact up to rounding, which near a singular arm (nearly stretched
// elbow, shoulder near its pitch axis) grows to about 2e-11 m. An answer that misses by more than the
// tolerance but less than kPolishBelowM is polished by minimum-norm Gauss-Newton steps on the four arm
// joints (the wrist yaw kept), which move the joints least. The nearest answer often has a joint at a
// limit: a joint the step would push out is held where it is and the step re-solved with the other three
// (a second such joint ends the polish: two joints cannot meet three equations). A step that does not
// reduce the miss ends it too.
constexpr double kPolishBelowM = 1e-6;
void polishPosition(const ArmModel& model, const Vec3& target, double tolerance_m, JointVector& q, double& err) {
  ArmData data(model);
  for (int it = 0; it < 4 && err > tolerance_m; ++it) {
    computeJacobian(model, q, data);
    Eigen::Matrix<double, 3, 4> J = data.jacobian.topLeftCorner<3, 4>();
    const Vec3 e = target - handPointUrdf(model, q);
    JointVector next = q;
    int held = 0;
    for (;;) {
      const Eigen::LDLT<Eigen::Matrix3d> ldlt(J * J.transpose());
      if (ldlt.info() != Eigen::Success) return;
      const Eigen::Vector4d dq = J.transpose() * ldlt.solve(e);
      if (!dq.allFinite()) return;
      int out = -1;
      for (int i = 0; i < 4; ++i) {
        next[i] = q[i] + dq[i];
        if (out < 0 && (next[i] < model.lowerLimits()[i] || next[i] > model.upperLimits()[i])) out = i;
      }
      if (out < 0) break;
      if (++held == 2) return;
      J.col(out).setZero();
    }
    const double next_err = (handPointUrdf(model, next) - target).norm();
    if (!(next_err < err)) return;
    q = next;
    err = next_err;
  }
}

}  // namespace

namespace {

// solvePositionIk's strategies, in the order it tries them.

// At a given elbow yaw q3 (closed form): the in-limits member nearest the seed, where it beats `best_cost`
// (both updated). True if one did.
bool nearestAtElbowYaw(const ArmModel& model, const Vec3& target, double q3, double q5, const JointVector& seed,
                       const JointVector& w, double& best_cost, JointVector& best) {
  std::array<JointVector, 4> sols;
  const int ns = positionIkAtElbowYaw(model, target, q3, q5, sols);
  bool found = false;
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
  return found;
}

// At the two elbow-yaw limits, in closed form. A family can touch the limits at isolated points (the elbow-yaw
// and elbow-roll limits at once, near the stretched elbow) that the sampled swivel search does not see.
bool nearestAtYawLimits(const ArmModel& model, const Vec3& target, double q5, const JointVector& seed,
                        const JointVector& w, double& best_cost, JointVector& best) {
  bool found = false;
  for (double q3 : {model.lowerLimits()[2], model.upperLimits()[2]})
    found = nearestAtElbowYaw(model, target, q3, q5, seed, w, best_cost, best) || found;
  return found;
}

// The swivel search's problem for `target` in `pb`; "" or why there is none (the target outside the shell the
// arm reaches).
std::string swivelProblem(const ArmModel& model, const Vec3& target, const JointVector& seed, const JointVector& w,
                          double q5, SwivelProblem& pb) {
  const int n = model.dof();
  const Vec3 P = target - model.shoulderPosition();
  const double dist = P.norm();
  const Vec3 e = model.elbowOffset();
  const double L = model.dimensions().lower_arm_length_m;
  const Vec3 hw = model.handOffsetFromWrist();
  double c5, s5;
  fastSinCos(q5, s5, c5);
  pb.h = Vec3(L + hw.x(), c5 * hw.y() - s5 * hw.z(), s5 * hw.y() + c5 * hw.z());
  pb.a = e.norm();
  pb.cos_psi = e.x() / pb.a;
  pb.sin_psi = e.y() / pb.a;
  pb.rho_h = std::sqrt(pb.h.x() * pb.h.x() + pb.h.y() * pb.h.y());
  pb.inv_rho_h = 1.0 / pb.rho_h;
  pb.inv_a = 1.0 / pb.a;
  pb.gamma = fastAtan2(pb.h.y(), pb.h.x());
  pb.cos_gamma = pb.h.x() / pb.rho_h;
  pb.sin_gamma = pb.h.y() / pb.rho_h;
  pb.psi = fastAtan2(e.y(), e.x());
  pb.P = P;
  for (int i = 0; i < 4; ++i) {
    pb.lo[i] = model.lowerLimits()[i];
    pb.hi[i] = model.upperLimits()[i];
    pb.w[i] = w.size() == n ? w[i] : 1.0;
    pb.s[i] = seed[i];
  }
  // Elbow circle: |D| = a, |P - D| = |h|.
  const double b = pb.h.norm();
  if (dist < 1e-12) return "target is at the shoulder centre";
  const Vec3 nrm = P / dist;
  const double x0 = (pb.a * pb.a - b * b + dist * dist) / (2.0 * dist);
  const double r2 = pb.a * pb.a - x0 * x0;
  if (r2 < -1e-12) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "target is %.4f m from the shoulder (arm reaches %.4f to %.4f m)", dist,
                  std::abs(pb.a - b), pb.a + b);
    return buf;
  }
  pb.r = std::sqrt(std::max(0.0, r2));
  pb.c = x0 * nrm;
  // Swivel 0 = elbow towards -z (as elbowSwivelAngle measures it), or towards -x for a vertical axis.
  Vec3 ref = Vec3(0.0, 0.0, -1.0) + nrm.z() * nrm;
  if (ref.norm() < 1e-6) ref = Vec3(-1.0, 0.0, 0.0) + nrm.x() * nrm;
  pb.u = ref.normalized();
  pb.v = nrm.cross(pb.u);
  pb.ru = pb.r * pb.u;
  pb.rv = pb.r * pb.v;
  pb.J1 = Vec3(P.z(), 0.0, -P.x());
  return "";
}

// Last resort for targets whose in-limits family degenerates to a corner of the limits (hand points of
// configurations with several joints exactly at a limit): the numerical IK with its active set from the least
// infeasible swivel sample, then from the seed.
bool numericalFallback(const ArmModel& model, const Vec3& target, const JointVector& seed, double q5,
                       const SwivelBest& sb, const PositionIkOptions& options, JointVector& best) {
  const int n = model.dof();
  NumericalIkOptions no;
  no.tolerance_m = std::min(options.tolerance_m, 1e-10);
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (attempt == 0 && !std::isfinite(sb.near_margin)) continue;
    JointVector start = seed;
    if (attempt == 0)
      for (int i = 0; i < 4; ++i) start[i] = sb.near_q[i];
    start = model.clampToLimits(start);
    if (n == 5) start[4] = q5;
    const auto r = solveNumericalIk(model, target, start, no, nullptr);
    if (r.ok() && model.withinLimits(r->q) && (n == 4 || r->q[4] == q5)) {
      best = r->q;
      return true;
    }
  }
  return false;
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
  const double dist = (target_torso_m - model.shoulderPosition()).norm();
  if (dist > model.maxReach() + 1e-12) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "target is %.4f m from the shoulder (arm reaches at most %.4f m)", dist,
                  model.maxReach());
    return Result<JointVector>::failure(Status::kUnreachable, buf);
  }
  const double q5 = n == 5 ? std::clamp(seed[4], model.lowerLimits()[4], model.upperLimits()[4]) : 0.0;
  JointVector best(n);
  double best_cost = std::numeric_limits<double>::infinity();
  if (options.elbow_yaw_rad) {
    // The redundancy fixed by the caller.
    if (!nearestAtElbowYaw(model, target_torso_m, *options.elbow_yaw_rad, q5, seed, w, best_cost, best))
      return Result<JointVector>::failure(Status::kUnreachable,
                                          "no solution within the joint limits reaches the target at this elbow yaw");
  } else {
    SwivelProblem pb;
    if (const std::string why = swivelProblem(model, target_torso_m, seed, w, q5, pb); !why.empty())
      return Result<JointVector>::failure(Status::kUnreachable, why);
    SwivelBest sb;
    if (solveSwivel(pb, sb)) {
      // The swivel search's nearest, and where the elbow roll binds near the stretched elbow, the yaw limits.
      for (int i = 0; i < 4; ++i) best[i] = std::clamp(sb.q[i], pb.lo[i], pb.hi[i]);
      if (n == 5) best[4] = q5;
      if (sb.near_stretched && sb.roll_binds) {
        best_cost = jointDistance2(best, seed, w);
        nearestAtYawLimits(model, target_torso_m, q5, seed, w, best_cost, best);
      }
    } else if (!nearestAtYawLimits(model, target_torso_m, q5, seed, w, best_cost, best) &&
               !numericalFallback(model, target_torso_m, seed, q5, sb, options, best)) {
      return Result<JointVector>::failure(Status::kUnreachable, "no solution within the joint limits reaches the target");
    }
  }
  // Then polished where it misses by more than the tolerance but less than kPolishBelowM.
  double err = (handPointUrdf(model, best) - target_torso_m).norm();
  if (err > options.tolerance_m && err < kPolishBelowM) polishPosition(model, target_torso_m, options.tolerance_m, best, err);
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

}  // namespace naograsp::kinematics
