// Numerical IK of the NAO arm (damped least squares, Levenberg-Marquardt) for a pose or a position.
#include "naograsp/kinematics/inverse.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>

#include "ik_common.hpp"
#include "naograsp/kinematics/forward.hpp"

namespace naograsp::kinematics {

using namespace ik;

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
