// Ceres refinement of the full nonlinear similarity: rotation on the unit-quaternion manifold, log-scale,
// translation; robust loss, depth-noise whitening, outlier rejection and ceres::Covariance std devs.
#include <ceres/ceres.h>
#include <glog/logging.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>
#include <sstream>

#include "naograsp/calibration/calibrate.hpp"
#include "naograsp/core/validate.hpp"

namespace naograsp::calibration {

const char* toString(Loss loss) { return enumName(loss); }

Loss lossByName(const std::string& name, const std::string& what) { return parseEnum<Loss>(name, what); }

double DepthNoiseModel::cameraSigma(double depth_m) const {
  const double d = std::max(depth_m - z0_m, 0.0);
  return sigma0_m + k_m * d * d;
}

void RefineSettings::validate(const std::string& source) const {
  auto need = [&](bool ok, const char* field, double v, const char* rule) {
    checkField(source, std::string("refine.") + field, ok, v, rule);
  };
  need(loss_scale > 0.0, "loss_scale", loss_scale, "must be > 0");
  need(noise.sigma0_m > 0.0, "noise.sigma0_m", noise.sigma0_m, "must be > 0");
  need(noise.k_m >= 0.0, "noise.k_m", noise.k_m, "must be >= 0");
  need(noise.sigma_torso_m >= 0.0, "noise.sigma_torso_m", noise.sigma_torso_m, "must be >= 0");
  need(uniform_sigma_m > 0.0, "uniform_sigma_m", uniform_sigma_m, "must be > 0");
  need(outlier_sigmas == 0.0 || outlier_sigmas >= 1.0, "outlier_sigmas", outlier_sigmas, "must be 0 (off) or >= 1");
  need(max_outlier_fraction >= 0.0 && max_outlier_fraction < 1.0, "max_outlier_fraction", max_outlier_fraction,
       "must be in [0, 1)");
  need(max_rejection_rounds >= 1, "max_rejection_rounds", max_rejection_rounds, "must be >= 1");
  need(max_iterations >= 1, "max_iterations", max_iterations, "must be >= 1");
}

namespace {

// Ceres cost functor: whitened residual of one common point (STYLE: observed data, templated operator(), Create).
struct PointResidual {
  PointResidual(const Vec3& camera, const Vec3& torso, double inv_sigma)
      : camera_(camera), torso_(torso), inv_sigma_(inv_sigma) {}

  template <class T>
  bool operator()(const T* q_xyzw, const T* t, const T* log_scale, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q(q_xyzw);
    const Eigen::Matrix<T, 3, 1> p = q * camera_.cast<T>();
    const T s = exp(log_scale[0]);
    for (int k = 0; k < 3; ++k) residual[k] = T(inv_sigma_) * (T(torso_[k]) - (s * p[k] + t[k]));
    return true;
  }

  static ceres::CostFunction* Create(const Vec3& camera, const Vec3& torso, double inv_sigma) {
    return new ceres::AutoDiffCostFunction<PointResidual, 3, 4, 3, 1>(new PointResidual(camera, torso, inv_sigma));
  }

  Vec3 camera_, torso_;
  double inv_sigma_;
};

// Ceres reports through glog, which prints warnings (pointers, -nan, file:line) on stderr: our messages are
// the only output a user sees, one line each, so glog keeps only what precedes a crash.
void silenceGlog() {
  static std::once_flag once;
  std::call_once(once, [] {
    FLAGS_minloglevel = google::GLOG_FATAL;
    FLAGS_stderrthreshold = google::GLOG_FATAL;
    FLAGS_logtostderr = false;
  });
}

// The median of chi with 3 degrees of freedom: the median of |r| / sigma for isotropic Gaussian noise.
constexpr double kChi3Median = 1.5381722;

struct SolveOutcome {
  bool ok = false;
  int iterations = 0;
  std::string message;
};

}  // namespace

Result<RefineResult> refineCeres(const PointPairs& pairs, const Similarity& initial, const RefineSettings& settings) {
  settings.validate();
  silenceGlog();
  if (auto why = findDegeneracy(pairs)) return Result<RefineResult>::failure(Status::kInvalidInput, *why);
  const std::size_t n = pairs.size();
  RefineResult out;
  out.inlier.assign(n, true);
  out.sigma_m.resize(n);

  // Depth along the camera's forward axis: the camera axis the pre-rotation maps onto torso x.
  const Vec3 forward = settings.pre_rotation.row(0).transpose();
  for (std::size_t i = 0; i < n; ++i) {
    double s;
    if (settings.depth_weights) {
      const double sc = initial.scale * settings.noise.cameraSigma(forward.dot(pairs.camera[i]));
      s = std::hypot(sc, settings.noise.sigma_torso_m);
    } else {
      s = settings.uniform_sigma_m;
    }
    out.sigma_m[i] = s / std::sqrt(pairs.weightOf(i));
  }

  Eigen::Quaterniond q = initial.rotation.normalized();
  Vec3 t = initial.translation;
  double log_s = std::log(initial.scale);

  std::unique_ptr<ceres::LossFunction> loss;
  if (settings.loss == Loss::kHuber) loss = std::make_unique<ceres::HuberLoss>(settings.loss_scale);
  if (settings.loss == Loss::kCauchy) loss = std::make_unique<ceres::CauchyLoss>(settings.loss_scale);

  auto buildProblem = [&](ceres::Problem& problem, std::vector<ceres::ResidualBlockId>* ids = nullptr) {
    for (std::size_t i = 0; i < n; ++i) {
      if (!out.inlier[i]) continue;
      const ceres::ResidualBlockId id =
          problem.AddResidualBlock(PointResidual::Create(pairs.camera[i], pairs.torso[i], 1.0 / out.sigma_m[i]),
                                   loss.get(), q.coeffs().data(), t.data(), &log_s);
      if (ids) ids->push_back(id);
    }
    problem.SetManifold(q.coeffs().data(), new ceres::EigenQuaternionManifold);
  };
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;

  auto solve = [&]() {
    ceres::Problem problem(problem_options);
    buildProblem(problem);
    ceres::Solver::Options options;
    // Seven parameters: the normal equations are 7 x 7 (O(n) to form), where DENSE_QR factored a fresh
    // 3n x 7 copy of the Jacobian every iteration (with 10^5 points, nearly all of the run).
    options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
    options.max_num_iterations = settings.max_iterations;
    options.function_tolerance = 1e-15;
    options.gradient_tolerance = 1e-16;
    options.parameter_tolerance = 1e-15;
    options.num_threads = 1;
    options.logging_type = ceres::SILENT;
    options.minimizer_progress_to_stdout = false;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    SolveOutcome o;
    o.ok = summary.IsSolutionUsable();
    o.iterations = static_cast<int>(summary.iterations.size());
    o.message = summary.message;
    return o;
  };

  const std::size_t max_rejected = static_cast<std::size_t>(std::floor(settings.max_outlier_fraction * n));
  for (int round = 0; round < settings.max_rejection_rounds; ++round) {
    const SolveOutcome o = solve();
    out.iterations += o.iterations;
    out.rounds = round + 1;
    out.termination = o.message;
    if (!o.ok) return Result<RefineResult>::failure(Status::kFailed, "Ceres refinement failed: " + o.message);
    if (settings.outlier_sigmas <= 0.0) break;

    // Robust noise scale from the inliers' whitened residuals, never below the model itself: the model is an
    // envelope (the Kinect's lateral noise is far below its axial noise, so the isotropic chi-3 median
    // underestimates the scale), and exact data must not turn rounding errors into outliers.
    const Similarity T = Similarity::fromParts(std::exp(log_s), q, t);
    std::vector<double> w_res(n), inl;
    for (std::size_t i = 0; i < n; ++i) {
      w_res[i] = (pairs.torso[i] - T.apply(pairs.camera[i])).norm() / out.sigma_m[i];
      if (out.inlier[i]) inl.push_back(w_res[i]);
    }
    std::nth_element(inl.begin(), inl.begin() + inl.size() / 2, inl.end());
    const double scale_factor = std::max(inl[inl.size() / 2] / kChi3Median, 1.0);
    const double thr = settings.outlier_sigmas * scale_factor;

    std::vector<std::size_t> fresh;
    for (std::size_t i = 0; i < n; ++i)
      if (out.inlier[i] && w_res[i] > thr) fresh.push_back(i);
    if (fresh.empty()) break;
    if (out.rejected.size() + fresh.size() > max_rejected) {
      std::ostringstream ss;
      ss << "outlier rejection would remove " << out.rejected.size() + fresh.size() << " of " << n
         << " points (max " << max_rejected << " = max_outlier_fraction " << settings.max_outlier_fraction
         << "): the pairs do not fit one similarity";
      return Result<RefineResult>::failure(Status::kFailed, ss.str());
    }
    for (std::size_t i : fresh) {
      Rejection r;
      r.index = i;
      r.residual_m = w_res[i] * out.sigma_m[i];
      r.threshold_m = thr * out.sigma_m[i];
      std::ostringstream ss;
      ss.setf(std::ios::fixed);
      ss.precision(1);
      ss << pairs.nameOf(i) << ": residual " << 1e3 * r.residual_m << " mm = " << w_res[i] / scale_factor
         << " sigma > " << settings.outlier_sigmas << " sigma threshold " << 1e3 * r.threshold_m << " mm";
      r.reason = ss.str();
      out.rejected.push_back(r);
      out.inlier[i] = false;
    }
    const std::size_t kept = static_cast<std::size_t>(std::count(out.inlier.begin(), out.inlier.end(), true));
    PointPairs rest;
    for (std::size_t i = 0; i < n; ++i)
      if (out.inlier[i]) {
        rest.camera.push_back(pairs.camera[i]);
        rest.torso.push_back(pairs.torso[i]);
      }
    if (auto why = findDegeneracy(rest))
      return Result<RefineResult>::failure(Status::kFailed, "after rejecting outliers (" + std::to_string(kept) +
                                                                " points left): " + *why);
    if (round + 1 == settings.max_rejection_rounds) {
      const SolveOutcome last = solve();  // the final estimate must not include the points just rejected
      out.iterations += last.iterations;
      out.termination = last.message;
      if (!last.ok) return Result<RefineResult>::failure(Status::kFailed, "Ceres refinement failed: " + last.message);
    }
  }
  std::sort(out.rejected.begin(), out.rejected.end(),
            [](const Rejection& a, const Rejection& b) { return a.index < b.index; });
  out.T_torso_camera = Similarity::fromParts(std::exp(log_s), q, t);

  if (settings.covariance) {
    ceres::Problem problem(problem_options);
    std::vector<ceres::ResidualBlockId> ids;
    buildProblem(problem, &ids);
    double cost = 0.0;
    problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr);
    const int m = static_cast<int>(std::count(out.inlier.begin(), out.inlier.end(), true));
    const int dof = 3 * m - 7;
    // The covariance of the 7 tangent-space parameters (rotation delta, translation, log-scale) is the inverse
    // of J^T J, J the Jacobian of the whitened (and robustified) residuals, as ceres::Covariance computes it.
    // J^T J is accumulated over chunks of residual blocks: ceres::Covariance's dense SVD (3n x 8 with its thin
    // U) and sparse QR took most of a 10^5-point run, and their Jacobian copies grow with n.
    Eigen::Matrix<double, 7, 7> H = Eigen::Matrix<double, 7, 7>::Zero();
    ceres::Problem::EvaluateOptions eo;
    eo.parameter_blocks = {q.coeffs().data(), t.data(), &log_s};
    constexpr std::size_t kChunk = 4096;
    bool evaluated = true;
    for (std::size_t b = 0; b < ids.size() && evaluated; b += kChunk) {
      eo.residual_blocks.assign(ids.begin() + long(b), ids.begin() + long(std::min(ids.size(), b + kChunk)));
      ceres::CRSMatrix J;
      evaluated = problem.Evaluate(eo, nullptr, nullptr, nullptr, &J);
      if (!evaluated || J.num_cols != 7) {
        evaluated = false;
        break;
      }
      for (int r = 0; r < J.num_rows; ++r) {
        Eigen::Matrix<double, 7, 1> row = Eigen::Matrix<double, 7, 1>::Zero();
        for (int k = J.rows[std::size_t(r)]; k < J.rows[std::size_t(r) + 1]; ++k) row[J.cols[std::size_t(k)]] = J.values[std::size_t(k)];
        H.selfadjointView<Eigen::Lower>().rankUpdate(row);
      }
    }
    H = H.selfadjointView<Eigen::Lower>();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 7, 7>> eig(H);
    const auto& ev = eig.eigenvalues();  // ascending
    // ceres::Covariance's default min_reciprocal_condition_number (1e-14), on the eigenvalues of J^T J.
    const bool full_rank = evaluated && eig.info() == Eigen::Success && ev[0] > 1e-14 * ev[6] && ev[6] > 0.0;
    if (dof <= 0) {
      out.std_dev.note = "no redundancy (3 points determine the 7 parameters exactly)";
    } else if (!full_rank) {
      out.std_dev.note = "covariance failed (rank-deficient Jacobian)";
    } else {
      const Eigen::Matrix<double, 7, 7> C =
          eig.eigenvectors() * ev.cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
      // sigma0^2 = 2 cost / dof (Ceres's cost is half the sum of squares); scales the covariance when the noise
      // model is off by a constant factor.
      const double sigma0 = std::sqrt(2.0 * cost / dof);
      const double f = std::max(sigma0, 1e-300);
      const Eigen::Matrix3d cq = C.block<3, 3>(0, 0), ct = C.block<3, 3>(3, 3);
      const double cs = C(6, 6);
      out.std_dev.available = true;
      out.std_dev.sigma0 = sigma0;
      // The quaternion manifold's tangent delta is half the rotation vector: q' = [cos|d|, sin|d| d/|d|] q.
      out.std_dev.rotation_rad = 2.0 * f * cq.diagonal().cwiseMax(0.0).cwiseSqrt();
      out.std_dev.translation_m = f * ct.diagonal().cwiseMax(0.0).cwiseSqrt();
      out.std_dev.scale = f * std::exp(log_s) * std::sqrt(std::max(cs, 0.0));
    }
  } else {
    out.std_dev.note = "not computed (covariance off)";
  }
  return out;
}

}  // namespace naograsp::calibration
