// Iterated linear total least squares for the seven-parameter model (Khadka 2019, section II.E(3),
// eq. 2.16-2.26), the closed-form Umeyama reference, the degeneracy checks and residual statistics.
#include <Eigen/Geometry>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "naograsp/calibration/calibrate.hpp"
#include "naograsp/core/validate.hpp"

namespace naograsp::calibration {

std::string PointPairs::nameOf(std::size_t i) const {
  if (i < line.size()) return "line " + std::to_string(line[i]);
  return "point " + std::to_string(i + 1);
}

Mat3 preRotationOptical() {
  return (Eigen::AngleAxisd(kPi / 2, Vec3::UnitX()) * Eigen::AngleAxisd(kPi / 2, Vec3::UnitZ()))
      .toRotationMatrix()
      .transpose();
}

Mat3 preRotationPaperDevice() {
  return (Eigen::AngleAxisd(-kPi / 2, Vec3::UnitX()) * Eigen::AngleAxisd(kPi / 2, Vec3::UnitZ()))
      .toRotationMatrix()
      .transpose();
}

Mat3 preRotationByName(const std::string& name, const std::string& what) {
  if (name == "optical") return preRotationOptical();
  if (name == "paper") return preRotationPaperDevice();
  if (name == "identity") return Mat3::Identity();
  throw ConfigError(what + " = '" + name + "' (must be optical, paper or identity)");
}

namespace {

// RMS spreads of a point set along its principal axes, largest first (m).
Vec3 principalSpreads(const std::vector<Vec3>& p) {
  Vec3 c = Vec3::Zero();
  for (const Vec3& x : p) c += x;
  c /= static_cast<double>(p.size());
  Mat3 cov = Mat3::Zero();
  for (const Vec3& x : p) cov += (x - c) * (x - c).transpose();
  cov /= static_cast<double>(p.size());
  Vec3 ev = Eigen::SelfAdjointEigenSolver<Mat3>(cov).eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return {ev[2], ev[1], ev[0]};
}

std::optional<std::string> spreadProblem(const std::vector<Vec3>& p, const char* frame) {
  const Vec3 s = principalSpreads(p);
  std::ostringstream ss;
  if (s[0] < 1e-6) {
    ss << "the " << frame << " points coincide (RMS spread " << s[0] << " m)";
    return ss.str();
  }
  if (s[1] < std::max(1e-6, 1e-3 * s[0])) {
    ss << "the " << frame << " points are collinear (spread across the line " << s[1] << " m vs " << s[0]
       << " m along it): the rotation about that line is undetermined";
    return ss.str();
  }
  return std::nullopt;
}

double weightedCost(const PointPairs& pairs, const Similarity& T, bool use_weights) {
  double c = 0.0;
  for (std::size_t i = 0; i < pairs.size(); ++i)
    c += (use_weights ? pairs.weightOf(i) : 1.0) * (pairs.torso[i] - T.apply(pairs.camera[i])).squaredNorm();
  return c;
}

// dx = (dT, eps, lambda) applied as p -> (1 + lambda) exp(-[eps]x) p + dT on the left of T.
Similarity applyUpdate(const Similarity& T, const Eigen::Matrix<double, 7, 1>& dx) {
  const Vec3 eps = dx.segment<3>(3);
  const double angle = eps.norm();
  const Eigen::Quaterniond R_eps =
      angle > 0.0 ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, -eps / angle)) : Eigen::Quaterniond::Identity();
  Similarity U = Similarity::fromParts(1.0 + dx[6], R_eps, Vec3(dx.head<3>()));
  return U * T;
}

}  // namespace

std::optional<std::string> findDegeneracy(const PointPairs& pairs) {
  std::ostringstream ss;
  if (pairs.camera.size() != pairs.torso.size()) {
    ss << "camera and torso point counts differ (" << pairs.camera.size() << " camera, " << pairs.torso.size()
       << " torso)";
    return ss.str();
  }
  if (!pairs.weight.empty() && pairs.weight.size() != pairs.camera.size()) {
    ss << "weight count differs from point count (expected " << pairs.camera.size() << ", got "
       << pairs.weight.size() << ")";
    return ss.str();
  }
  if (pairs.size() < 3) {
    ss << "fewer than 3 point pairs (got " << pairs.size() << "): the 7 parameters need at least 3 points";
    return ss.str();
  }
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    if (!pairs.camera[i].allFinite() || !pairs.torso[i].allFinite())
      return pairs.nameOf(i) + ": a coordinate is not a finite number";
    const double w = pairs.weightOf(i);
    if (!std::isfinite(w) || w <= 0.0) {
      ss << pairs.nameOf(i) << ": weight = " << w << " (must be > 0)";
      return ss.str();
    }
  }
  if (auto p = spreadProblem(pairs.camera, "camera")) return p;
  if (auto p = spreadProblem(pairs.torso, "torso")) return p;
  return std::nullopt;
}

void LtlsSettings::validate(const std::string& source) const {
  auto need = [&](bool ok, const char* field, double v, const char* rule) {
    checkField(source, std::string("ltls.") + field, ok, v, rule);
  };
  need(max_iterations >= 1, "max_iterations", max_iterations, "must be >= 1");
  need(step_tolerance > 0.0, "step_tolerance", step_tolerance, "must be > 0");
  need(max_rotation_step_rad > 0.0, "max_rotation_step_rad", max_rotation_step_rad, "must be > 0");
  need(rigid_phase_rad >= 0.0, "rigid_phase_rad", rigid_phase_rad, "must be >= 0");
  const double orth = (pre_rotation * pre_rotation.transpose() - Mat3::Identity()).norm();
  need(orth < 1e-9 && pre_rotation.determinant() > 0.0, "pre_rotation", orth, "must be a rotation matrix");
}

Eigen::MatrixXd ltlsDesignMatrix(const std::vector<Vec3>& p) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(3 * static_cast<Eigen::Index>(p.size()), 7);
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double x = p[i].x(), y = p[i].y(), z = p[i].z();
    const Eigen::Index r = 3 * static_cast<Eigen::Index>(i);
    // Eq. 2.26, row by row.
    A.row(r) << 1, 0, 0, 0, -z, y, x;
    A.row(r + 1) << 0, 1, 0, z, 0, -x, y;
    A.row(r + 2) << 0, 0, 1, -y, x, 0, z;
  }
  return A;
}

Result<LtlsResult> solveLtls(const PointPairs& pairs, const LtlsSettings& settings) {
  settings.validate();
  if (auto why = findDegeneracy(pairs)) return Result<LtlsResult>::failure(Status::kInvalidInput, *why);
  LtlsResult out;
  Similarity T = Similarity::fromParts(1.0, settings.pre_rotation, Vec3::Zero());
  double cost = weightedCost(pairs, T, settings.use_weights);

  // Each iteration needs only R, the 8 x 8 triangular factor of M = [A | l] (3n x 8): M = Q R with Q
  // orthonormal, so M and R have the same singular values and right singular vectors (the TLS step) and
  // ||A x + l|| = ||R_A x + r_l|| (the LS step). R is accumulated over chunks of rows (TSQR), so an
  // iteration costs O(n) with about 100 KiB of scratch instead of SVDs of fresh 3n x 8 copies (10^6
  // points: 190 MB per copy, whose page faults and SVDs dominated the run; calibration_bench measures it).
  constexpr Eigen::Index kChunkPoints = 512;
  Eigen::Matrix<double, Eigen::Dynamic, 8> W(8 + 3 * kChunkPoints, 8);
  Eigen::Matrix<double, 8, 8> R;
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(W.rows(), 8);
  for (int it = 0; it < settings.max_iterations; ++it) {
    // Linearise around the current estimate: A at the transformed camera points, l = q - p_torso.
    R.setZero();
    for (std::size_t b = 0; b < pairs.size(); b += kChunkPoints) {
      const std::size_t e = std::min(pairs.size(), b + static_cast<std::size_t>(kChunkPoints));
      W.topRows<8>() = R;
      Eigen::Index r = 8;
      for (std::size_t i = b; i < e; ++i, r += 3) {
        const Vec3 q = T.apply(pairs.camera[i]);
        const double x = q.x(), y = q.y(), z = q.z();
        const Vec3 l = q - pairs.torso[i];
        // Eq. 2.26, row by row (as ltlsDesignMatrix), and l.
        W.row(r) << 1, 0, 0, 0, -z, y, x, l.x();
        W.row(r + 1) << 0, 1, 0, z, 0, -x, y, l.y();
        W.row(r + 2) << 0, 0, 1, -y, x, 0, z, l.z();
        if (settings.use_weights) W.middleRows<3>(r) *= std::sqrt(pairs.weightOf(i));
      }
      qr.compute(W.topRows(r));
      R = qr.matrixQR().topRows<8>().triangularView<Eigen::Upper>();
    }

    // Total least squares: the right singular vector of [A | l] for the smallest singular value.
    auto tls = [&](bool with_scale, Eigen::Matrix<double, 7, 1>& dx) {
      const int k = with_scale ? 7 : 6;
      Eigen::MatrixXd Mk(8, k + 1);
      Mk.leftCols(k) = R.leftCols(k);
      Mk.col(k) = R.col(7);
      Eigen::JacobiSVD<Eigen::MatrixXd> svd(Mk, Eigen::ComputeFullV);
      const Eigen::VectorXd v = svd.matrixV().col(k);
      dx.setZero();
      if (std::abs(v[k]) < 1e-9) return false;
      dx.head(k) = v.head(k) / v[k];
      return dx.allFinite();
    };
    auto ls = [&](bool with_scale, Eigen::Matrix<double, 7, 1>& dx) {
      const int k = with_scale ? 7 : 6;
      dx.setZero();
      dx.head(k) = Eigen::MatrixXd(R.leftCols(k)).colPivHouseholderQr().solve(Eigen::VectorXd(-R.col(7)));
      return dx.allFinite();
    };
    // Caps scale the whole update, so that it keeps its (descent) direction.
    auto limited = [&](Eigen::Matrix<double, 7, 1> dx) {
      const double a = dx.segment<3>(3).norm();
      if (a > settings.max_rotation_step_rad) dx *= settings.max_rotation_step_rad / a;
      if (std::abs(dx[6]) > 0.5) dx *= 0.5 / std::abs(dx[6]);
      return dx;
    };

    Eigen::Matrix<double, 7, 1> dx;
    // Rigid step first: far from the solution a free scale would shrink towards 0 to absorb the rotation
    // error (the cost of a badly rotated set falls as it shrinks); the scale joins once the rotation is close.
    bool with_scale = false;
    bool ok = tls(false, dx);
    if (!ok || dx.segment<3>(3).norm() <= settings.rigid_phase_rad) {
      with_scale = true;
      ok = tls(true, dx);
    }
    if (!ok || dx.segment<3>(3).norm() > settings.max_rotation_step_rad) {
      // No TLS solution, or one far outside the small-angle range where TLS's perturbation of A misleads it:
      // take the plain least-squares (Gauss-Newton) step of the same linearised system.
      ++out.ls_fallbacks;
      ok = false;
      ls(with_scale, dx);
    }
    dx = limited(dx);
    Similarity T_new = applyUpdate(T, dx);
    double cost_new = weightedCost(pairs, T_new, settings.use_weights);
    if (!(cost_new <= cost * (1.0 + 1e-12) + 1e-300) && ok) {
      // The TLS step went uphill (large residuals relative to A's spectrum): take the LS step instead.
      Eigen::Matrix<double, 7, 1> dx_ls;
      ++out.ls_fallbacks;
      ls(with_scale, dx_ls);
      dx = limited(dx_ls);
      T_new = applyUpdate(T, dx);
      cost_new = weightedCost(pairs, T_new, settings.use_weights);
    }
    for (int h = 0; h < 30 && !(cost_new <= cost * (1.0 + 1e-12) + 1e-300); ++h) {
      dx *= 0.5;
      T_new = applyUpdate(T, dx);
      cost_new = weightedCost(pairs, T_new, settings.use_weights);
    }
    T = T_new;
    cost = cost_new;
    out.iterations = it + 1;
    out.last_step = std::max({dx.head<3>().norm(), dx.segment<3>(3).norm(), std::abs(dx[6])});
    if (out.last_step < settings.step_tolerance && with_scale) {
      out.converged = true;
      break;
    }
  }
  out.T_torso_camera = T;
  return out;
}

Result<Similarity> solveUmeyama(const PointPairs& pairs) {
  if (auto why = findDegeneracy(pairs)) return Result<Similarity>::failure(Status::kInvalidInput, *why);
  Eigen::Matrix3Xd src(3, pairs.size()), dst(3, pairs.size());
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    src.col(static_cast<Eigen::Index>(i)) = pairs.camera[i];
    dst.col(static_cast<Eigen::Index>(i)) = pairs.torso[i];
  }
  return Similarity::fromMatrix(Eigen::umeyama(src, dst, true));
}

Residuals computeResiduals(const PointPairs& pairs, const Similarity& T, const std::vector<bool>* counted) {
  Residuals r;
  r.per_point_m.resize(pairs.size());
  double sum2 = 0.0;
  std::size_t m = 0;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const double e = (pairs.torso[i] - T.apply(pairs.camera[i])).norm();
    r.per_point_m[i] = e;
    if (counted && !(*counted)[i]) continue;
    sum2 += e * e;
    r.max_m = std::max(r.max_m, e);
    ++m;
  }
  r.rms_m = m ? std::sqrt(sum2 / static_cast<double>(m)) : 0.0;
  return r;
}

}  // namespace naograsp::calibration
