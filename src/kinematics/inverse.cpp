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

// Best in-limits solution at one elbow yaw; returns its cost (infinity if none). Also keeps the candidate
// with the smallest limit violation seen so far (for the numerical fallback).
double bestAtElbowYaw(const ArmModel& model, const Vec3& target, double q3, double q5, const JointVector& seed,
                      const JointVector& w, JointVector& best, JointVector& near_miss, double& near_miss_violation,
                      double& min_violation) {
  std::array<JointVector, 4> sols;
  const int n = positionIkAtElbowYaw(model, target, q3, q5, sols);
  double best_cost = std::numeric_limits<double>::infinity();
  min_violation = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    double violation = 0.0;
    for (int j = 0; j < model.dof(); ++j)
      violation += std::max({0.0, model.lowerLimits()[j] - sols[i][j], sols[i][j] - model.upperLimits()[j]});
    min_violation = std::min(min_violation, violation);
    if (violation > 1e-10) {
      if (violation < near_miss_violation) {
        near_miss_violation = violation;
        near_miss = sols[i];
      }
      continue;
    }
    const JointVector q = model.clampToLimits(sols[i]);
    const double c = jointDistance2(q, seed, w);
    if (c < best_cost) {
      best_cost = c;
      best = q;
    }
  }
  return best_cost;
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
  const double dist = (target_torso_m - model.shoulderPosition()).norm();
  if (dist > model.maxReach() + 1e-12) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "target is %.4f m from the shoulder (arm reaches at most %.4f m)", dist,
                  model.maxReach());
    return Result<JointVector>::failure(Status::kUnreachable, buf);
  }
  const JointVector& w = options.weights;
  const double lo3 = model.lowerLimits()[2], hi3 = model.upperLimits()[2];
  const double q5 = n == 5 ? std::clamp(seed[4], model.lowerLimits()[4], model.upperLimits()[4]) : 0.0;
  JointVector best(n), cand(n), near_miss(n);
  double near_miss_violation = std::numeric_limits<double>::infinity();
  double near_miss_q3 = 0.0;
  double best_cost = std::numeric_limits<double>::infinity();
  double last_violation = 0.0;
  auto consider = [&](double q3) {
    const double v_before = near_miss_violation;
    const double c = bestAtElbowYaw(model, target_torso_m, q3, q5, seed, w, cand, near_miss, near_miss_violation,
                                    last_violation);
    if (near_miss_violation < v_before) near_miss_q3 = q3;
    if (c < best_cost) {
      best_cost = c;
      best = cand;
    }
    return c;
  };
  // Golden-section minimisation of f over [a, b] to `tol` rad (any elbow yaw gives an exact hand point, so
  // this only decides how near to the seed the answer is; the best value seen is kept anyway).
  auto golden = [](double a, double b, const auto& f, double tol) {
    const double g = 0.5 * (std::sqrt(5.0) - 1.0);
    double x1 = b - g * (b - a), x2 = a + g * (b - a);
    double f1 = f(x1), f2 = f(x2);
    while (b - a > tol) {
      if (f1 < f2) {
        b = x2;
        x2 = x1;
        f2 = f1;
        x1 = b - g * (b - a);
        f1 = f(x1);
      } else {
        a = x1;
        x1 = x2;
        f1 = f2;
        x2 = a + g * (b - a);
        f2 = f(x2);
      }
    }
    return 0.5 * (a + b);
  };
  // Smallest limit violation over the branches at q3 (0 where an in-limits solution exists).
  auto violationAt = [&](double q3) {
    consider(q3);
    return last_violation;
  };
  if (options.elbow_yaw_rad) {
    consider(*options.elbow_yaw_rad);
  } else {
    consider(std::clamp(seed[2], lo3, hi3));
    constexpr int kMaxSamples = 128;
    std::array<double, kMaxSamples> costs{}, viol{};
    const int m = std::min(std::max(3, options.redundancy_samples), kMaxSamples);
    const double step = (hi3 - lo3) / (m - 1);
    for (int i = 0; i < m; ++i) {
      costs[i] = consider(lo3 + step * i);
      viol[i] = last_violation;
    }
    const double inf = std::numeric_limits<double>::infinity();
    auto localMinima = [&](const std::array<double, kMaxSamples>& f, bool positive_only,
                           std::array<std::pair<double, int>, kMaxSamples>& out) {
      int nm = 0;
      for (int i = 0; i < m; ++i) {
        if (!std::isfinite(f[i]) || (positive_only && !(f[i] > 0.0))) continue;
        const double left = i > 0 ? f[i - 1] : inf, right = i + 1 < m ? f[i + 1] : inf;
        if (f[i] <= left && f[i] <= right) out[nm++] = {f[i], i};
      }
      std::sort(out.begin(), out.begin() + nm);
      return nm;
    };
    std::array<std::pair<double, int>, kMaxSamples> minima;
    std::array<double, 2> extra_centres{};
    int n_extra = 0;
    // Feasible elbow-yaw intervals can be narrower than the sampling (joints near their limits): look for
    // them at the two smallest local minima of the sampled limit violation.
    const int nv = localMinima(viol, true, minima);
    for (int k = 0; k < std::min(nv, 2); ++k) {
      if (std::isfinite(best_cost)) break;  // only when no sample is feasible (keeps the common case fast)
      const double c = lo3 + step * minima[k].second;
      const double x = golden(std::max(lo3, c - step), std::min(hi3, c + step), violationAt, 1e-8);
      if (last_violation <= 1e-10) extra_centres[n_extra++] = x;
    }
    if (best_cost > 0.0) {
      // Refine around the two best local minima of the sampled cost (branches and joint limits cut it into
      // pieces), around newly found narrow intervals, and around the seed's own elbow yaw.
      const int nm = localMinima(costs, false, minima);
      for (int k = 0; k < std::min(nm, 2); ++k) {
        // The second basin only when its sampled cost is close to the best one.
        if (k == 1 && minima[1].first > 1.5 * minima[0].first + 1e-3) break;
        const double c = lo3 + step * minima[k].second;
        golden(std::max(lo3, c - step), std::min(hi3, c + step), consider, 1e-4);
      }
      for (int k = 0; k < n_extra; ++k)
        golden(std::max(lo3, extra_centres[k] - step), std::min(hi3, extra_centres[k] + step), consider, 1e-4);
      const double s3 = std::clamp(seed[2], lo3, hi3);
      golden(std::max(lo3, s3 - step), std::min(hi3, s3 + step), consider, 1e-4);
    }
  }
  if (!std::isfinite(best_cost) && !options.elbow_yaw_rad) {
    // Near the boundary of the workspace the in-limits elbow yaws form an interval narrower than the
    // sampling: fall back to the numerical IK from the least-violating candidate (clamped) and from the seed.
    NumericalIkOptions no;
    no.tolerance_m = std::min(options.tolerance_m, 1e-10);
    for (int attempt = 0; attempt < 2 && !std::isfinite(best_cost); ++attempt) {
      if (attempt == 0 && !std::isfinite(near_miss_violation)) continue;
      const JointVector start = model.clampToLimits(attempt == 0 ? near_miss : seed);
      const auto r = solveNumericalIk(model, target_torso_m, start, no, nullptr);
      if (r.ok() && model.withinLimits(r->q)) {
        best = r->q;
        best_cost = jointDistance2(best, seed, w);
      }
    }
  }
  if (!std::isfinite(best_cost))
    return Result<JointVector>::failure(Status::kUnreachable,
                                        "no solution within the joint limits reaches the target");
  const double err = (handPosition(model, best) - target_torso_m).norm();
  if (err > options.tolerance_m) {
    char buf[120];
    std::snprintf(buf, sizeof buf, "best solution misses the target by %.3g m", err);
    return Result<JointVector>::failure(Status::kUnreachable, buf);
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
  JointVector best_q = model.clampToLimits(seed);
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
      best_q = q;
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
