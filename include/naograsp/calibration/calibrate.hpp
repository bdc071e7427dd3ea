#pragma once
/// \file Kinect-to-robot calibration from common points (Khadka 2019, section II.E(3)): the seven-parameter
/// Bursa-Wolf model p_torso = (1 + lambda) R(eps) T p_camera + dT solved by iterated linear total least squares
/// (LTLS, eq. 2.26), then refined by Ceres on the full nonlinear similarity with a robust loss, depth-noise
/// weights, outlier rejection and standard deviations; the closed-form Umeyama solution is computed beside it.
///
/// Frames: `camera` is the Kinect/OpenNI optical frame (x right, y down, z forward) unless another
/// pre-rotation is configured; `torso` is NAO's FRAME_TORSO (x forward, y left, z up). Units: metres, radians.

#include <optional>
#include <string>
#include <vector>

#include "naograsp/calibration/similarity.hpp"
#include "naograsp/core/enum_names.hpp"
#include "naograsp/core/error.hpp"
#include "naograsp/core/types.hpp"

namespace naograsp::calibration {

/// Common points: the same physical points measured in the camera and in the torso frame.
struct PointPairs {
  std::vector<Vec3> camera;    ///< p_camera (m).
  std::vector<Vec3> torso;     ///< p_torso (m), e.g. from forward kinematics.
  std::vector<double> weight;  ///< Optional user weights (> 0), same size as camera, or empty (all 1).
  std::vector<int> line;       ///< Optional source line per pair (for reports), or empty.
  std::string source;          ///< Where the pairs came from (file name), for messages.

  std::size_t size() const { return camera.size(); }
  /// The user weight of pair i (1 when no weights were given).
  double weightOf(std::size_t i) const { return weight.empty() ? 1.0 : weight[i]; }
  /// "line L" when lines are known, else "point i" (1-based), for messages.
  std::string nameOf(std::size_t i) const;
};

/// The paper's pre-rotation read in the optical frame of PCL/OpenNI clouds: p' = T p maps x right, y down,
/// z forward to torso axes x forward, y left, z up, i.e. p' = (z, -x, -y). As a product of coordinate
/// rotations this is Rz(-pi/2) Rx(-pi/2) = (Rx(pi/2) Rz(pi/2))^T: rotating the camera axes first about x by
/// +pi/2, then about the new z by +pi/2, aligns them with the torso axes.
Mat3 preRotationOptical();
/// The paper's own pre-rotation (eq. 2.23/2.24) for its device frame (x right, y up, z towards the viewer):
/// p' = (-z, -x, y) = (Rx(-pi/2) Rz(pi/2))^T p, i.e. the camera axes rotated by Rx(-pi/2) then Rz(pi/2)
/// (eq. 2.23 read as a rotation of the axes; its matrix product applied to coordinates gives (-y, z, -x),
/// which does not match eq. 2.24).
Mat3 preRotationPaperDevice();
/// A pre-rotation by name: "optical" (default), "paper" (the paper's device frame) or "identity".
/// Throws ConfigError naming `what` otherwise.
Mat3 preRotationByName(const std::string& name, const std::string& what);

/// Checks the pairs before solving. Returns a one-line reason (counts mismatch, fewer than 3 points,
/// non-finite or non-positive values, coincident or collinear points in either frame), or nullopt if usable.
std::optional<std::string> findDegeneracy(const PointPairs& pairs);

// ---------------------------------------------------------------------------------------------- LTLS

/// Settings of the iterated LTLS solver.
struct LtlsSettings {
  Mat3 pre_rotation = preRotationOptical();  ///< T of eq. 2.23: the starting rotation.
  int max_iterations = 100;                  ///< Re-linearisations.
  double step_tolerance = 1e-12;             ///< Stop when |dT| (m), |eps| (rad) and |lambda| are all below.
  double max_rotation_step_rad = 0.35;       ///< Per-iteration cap on |eps| (keeps large-angle starts stable).
  double rigid_phase_rad = 0.1;              ///< While |eps| exceeds this, lambda is held at 0 (6 parameters).
  bool use_weights = true;                   ///< Use PointPairs::weight as the weight matrix P (paper: P = E).
  /// Throws ConfigError "<source>: <field> = <value> (<rule>)" if a value is out of range.
  void validate(const std::string& source = "calibration settings") const;
};

/// Outcome of LTLS.
struct LtlsResult {
  Similarity T_torso_camera;  ///< The estimate (pre-rotation folded in).
  int iterations = 0;         ///< Linearisations performed.
  bool converged = false;     ///< The last update was below step_tolerance.
  double last_step = 0.0;     ///< max(|dT|, |eps|, |lambda|) of the last update.
  int ls_fallbacks = 0;       ///< Iterations where TLS had no solution (v8 ~ 0) and plain LS was used.
};

/// The 3n x 7 coefficient matrix A of eq. 2.26 at points p (rows x, y, z per point; columns dTx, dTy, dTz,
/// eps_x, eps_y, eps_z, lambda), so that A dx = dT + p x eps + lambda p.
Eigen::MatrixXd ltlsDesignMatrix(const std::vector<Vec3>& p);

/// Iterated LTLS (paper eq. 2.16-2.26): start at (1, pre_rotation, 0); at each step form A (eq. 2.26) at the
/// currently transformed camera points q_i and l = q_i - p_torso_i, take the smallest right singular vector v of
/// the (weighted) augmented matrix [A | l], dx = v_1..7 / v_8 (so A dx + l ~ 0), and apply
/// p -> (1 + lambda) R(eps) p + dT with R(eps) = exp(-[eps]x) (the frame-rotation sign of eq. 2.26's A).
/// The fixed point is the least-squares similarity. Fails with kInvalidInput on degenerate input.
Result<LtlsResult> solveLtls(const PointPairs& pairs, const LtlsSettings& settings = {});

// ------------------------------------------------------------------------------------------- Umeyama

/// The closed-form least-squares similarity (Umeyama 1991, via Eigen::umeyama), the reference a user would
/// otherwise use. Fails with kInvalidInput on degenerate input. Ignores weights.
Result<Similarity> solveUmeyama(const PointPairs& pairs);

// -------------------------------------------------------------------------------------------- Ceres

/// Robust loss of the Ceres refinement.
enum class Loss { kNone, kHuber, kCauchy };
inline constexpr EnumName<Loss> kLossNames[] = {{Loss::kNone, "none"}, {Loss::kHuber, "huber"}, {Loss::kCauchy, "cauchy"}};
constexpr const auto& enumNames(Loss) { return kLossNames; }
/// "none", "huber", "cauchy".
const char* toString(Loss loss);
/// Parses a loss name; throws ConfigError naming `what`.
Loss lossByName(const std::string& name, const std::string& what);

/// Kinect depth-noise model: sigma(z) = sigma0_m + k_m * max(z - z0_m, 0)^2 per axis, where z is the depth of
/// the camera point along the camera's forward axis (the row of the pre-rotation that maps onto torso x).
/// The torso point's own noise adds in quadrature.
struct DepthNoiseModel {
  double sigma0_m = 0.0012;        ///< Noise at z0 (m).
  double k_m = 0.0019;             ///< Growth (m per m^2).
  double z0_m = 0.4;               ///< Depth of minimum noise (m).
  double sigma_torso_m = 0.0003;   ///< Noise of the torso point (FK, marker offset) (m).
  /// sigma of a camera point at depth z (m).
  double cameraSigma(double depth_m) const;
};

/// Settings of the Ceres refinement.
struct RefineSettings {
  Loss loss = Loss::kHuber;         ///< Robust loss on the whitened residual.
  double loss_scale = 3.0;          ///< Loss scale, in units of each point's sigma.
  bool depth_weights = true;        ///< Whiten by the depth-noise model; else by uniform_sigma_m.
  DepthNoiseModel noise;            ///< Used when depth_weights.
  double uniform_sigma_m = 0.002;   ///< Per-point sigma when !depth_weights (m).
  Mat3 pre_rotation = preRotationOptical();  ///< Only to find the camera's forward (depth) axis.
  double outlier_sigmas = 4.0;      ///< Reject points whose residual exceeds this many sigmas; 0 disables.
  double max_outlier_fraction = 0.4;  ///< At most this fraction of the points may be rejected.
  int max_rejection_rounds = 5;     ///< Solve-reject rounds.
  int max_iterations = 100;         ///< Ceres iterations per solve.
  bool covariance = true;           ///< Compute standard deviations with ceres::Covariance.
  /// Throws ConfigError "<source>: <field> = <value> (<rule>)" if a value is out of range.
  void validate(const std::string& source = "calibration settings") const;
};

/// A point excluded by outlier rejection.
struct Rejection {
  std::size_t index = 0;     ///< Index into PointPairs.
  double residual_m = 0.0;   ///< |p_torso - T p_camera| when rejected (m).
  double threshold_m = 0.0;  ///< The threshold it exceeded (m).
  std::string reason;        ///< One line, e.g. "residual 52.1 mm > 4.0 sigma threshold 8.3 mm".
};

/// Standard deviations of the refined parameters (from ceres::Covariance, scaled by sigma0).
struct StdDevs {
  bool available = false;
  Vec3 rotation_rad = Vec3::Zero();     ///< Of a small rotation vector applied on the left (torso frame).
  Vec3 translation_m = Vec3::Zero();    ///< Of t (m).
  double scale = 0.0;                   ///< Of the scale.
  double sigma0 = 0.0;                  ///< A-posteriori unit-weight std dev (1 when the noise model fits).
  std::string note;                     ///< Why unavailable, if so.
};

/// Outcome of the refinement.
struct RefineResult {
  Similarity T_torso_camera;
  std::vector<bool> inlier;              ///< Per pair.
  std::vector<Rejection> rejected;       ///< In index order.
  std::vector<double> sigma_m;           ///< Per-pair sigma used for whitening (m).
  StdDevs std_dev;
  int iterations = 0;                    ///< Ceres iterations, all rounds.
  int rounds = 0;                        ///< Solve-reject rounds.
  std::string termination;               ///< Ceres's last termination message.
};

/// Refines `initial` by Ceres: rotation as a unit quaternion on ceres::EigenQuaternionManifold, log-scale,
/// translation; residual (p_torso - s R p_camera - t) / sigma_i with a robust loss; then rejects outliers and
/// re-solves until no further point exceeds the threshold. Fails (kFailed) if Ceres fails or more than
/// max_outlier_fraction of the points would be rejected, (kInvalidInput) if the pairs are degenerate.
Result<RefineResult> refineCeres(const PointPairs& pairs, const Similarity& initial, const RefineSettings& settings);

// --------------------------------------------------------------------------------------- pipeline

/// Residuals of a transform over the pairs.
struct Residuals {
  std::vector<double> per_point_m;  ///< |p_torso - T p_camera| per pair (m).
  double rms_m = 0.0;               ///< Over the counted pairs.
  double max_m = 0.0;               ///< Over the counted pairs.
};
/// Residuals of T over all pairs, statistics over those with `counted[i]` (all if null).
Residuals computeResiduals(const PointPairs& pairs, const Similarity& T, const std::vector<bool>* counted = nullptr);

/// Settings of the whole calibration.
struct CalibrationSettings {
  LtlsSettings ltls;
  RefineSettings refine;
  bool refine_with_ceres = true;  ///< false: the result is LTLS alone (the paper's method).
  double accept_rms_m = 0.01;     ///< The paper's acceptance: transformed points within 1 cm.
  /// Throws ConfigError "<source>: <field> = <value> (<rule>)" if a value is out of range.
  void validate(const std::string& source = "calibration settings") const;
};

/// Everything a calibration run reports.
struct CalibrationReport {
  Similarity T_torso_camera;             ///< The final estimate.
  std::vector<std::string> method_chain; ///< e.g. {"ltls", "ceres"}.
  LtlsResult ltls;
  Similarity umeyama;                    ///< Reference closed form.
  Residuals residuals;                   ///< Of the final estimate (statistics over inliers).
  Residuals ltls_residuals;              ///< Of LTLS alone (all points).
  Residuals umeyama_residuals;           ///< Of Umeyama (all points).
  std::optional<RefineResult> refine;    ///< When refined.
  bool accepted = false;                 ///< residuals.rms_m <= accept_rms_m and a plausible scale.
  std::string rejection;                 ///< Why it was not accepted (empty when accepted).
};

/// LTLS, then (optionally) Ceres, with Umeyama beside. Fails with kInvalidInput on degenerate input and with
/// the refinement's status if it fails.
Result<CalibrationReport> calibrate(const PointPairs& pairs, const CalibrationSettings& settings = {});

// ------------------------------------------------------------------------------------------- files

/// Reads `kx,ky,kz,rx,ry,rz[,weight]` (metres; header required; k = camera, r = robot torso). Throws
/// ConfigError "file:line:col: reason" for malformed files, for a weight <= 0, or for degenerate pairs.
/// (At most NAOGRASP_MAX_PAIRS rows, default 200000: a larger file is refused before it is parsed.)
PointPairs readPairsCsv(const std::string& path);

/// One capture of a capture-based calibration (`naograsp calibrate --captures`), for the report.
struct CaptureRecord {
  std::string file;                  ///< Capture file name, as in the joint log.
  int line = 0;                      ///< Its line in the joint log.
  bool used = false;                 ///< The marker was found: the capture gave a point pair.
  std::string reason;                ///< Why it was skipped (one line), empty when used.
  Vec3 camera_m = Vec3::Zero();      ///< Marker centre found in the cloud (camera frame, m), when used.
  Vec3 torso_m = Vec3::Zero();       ///< Marker centre from FK + marker offset (torso frame, m).
  int marker_points = 0;             ///< Cloud points of the marker (0 when not found).
  double fit_rms_m = 0.0;            ///< RMS distance of those points from the fitted sphere (m).
  std::size_t pair_index = 0;        ///< Index into the PointPairs, when used.
};

/// The capture set of a capture-based calibration, written into the calibration file's `captures` section.
struct CaptureSetReport {
  std::string folder;                  ///< The capture folder.
  std::string joints;                  ///< The joint log file.
  std::string arm;                     ///< "right" or "left".
  Vec3 marker_offset_hand_m = Vec3::Zero();  ///< Marker centre in the hand frame (m).
  double marker_radius_m = 0.0;        ///< Sphere radius used by the centre fit (m).
  std::string marker_hsv;              ///< HSV range of the marker ("H1:H2,S1:S2,V1:V2").
  std::vector<CaptureRecord> captures; ///< In joint-log order.
};

/// The calibration file text (`format: naograsp-calibration/1`): T_torso_camera (scale, translation, quaternion,
/// roll-pitch-yaw), method chain, pre-rotation, residual RMS/max/per point, rejected points with reasons,
/// standard deviations, LTLS and Umeyama results, the input file names and the settings. loadCalibration reads it.
/// With `captures`, a `captures` section lists every capture (used, or skipped with the reason, with its
/// marker points and residual).
std::string calibrationYaml(const CalibrationReport& report, const PointPairs& pairs, const CalibrationSettings& settings,
                            const std::vector<std::string>& inputs, const CaptureSetReport* captures = nullptr);

}  // namespace naograsp::calibration
