// The capture mode of `naograsp calibrate`: marker centres from the clouds, torso points from FK.
#include "naograsp/workflow/capture_calibration.hpp"

#include "naograsp/core/atomic_file.hpp"

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <sstream>

#include "naograsp/kinematics/forward.hpp"
#include "naograsp/perception/pcd_io.hpp"

namespace naograsp::workflow {
namespace fs = std::filesystem;

namespace {

// Gauss-Newton for the centre of a sphere of known radius through `pts`: minimises sum (|p_i - c| - r)^2.
// Returns false if the normal equations become singular.
bool fitSphereKnownRadius(const std::vector<Vec3>& pts, double r, Vec3& c, int& iterations) {
  iterations = 0;
  for (int it = 0; it < 50; ++it) {
    Mat3 JtJ = Mat3::Zero();
    Vec3 Jtr = Vec3::Zero();
    for (const Vec3& p : pts) {
      const Vec3 d = p - c;
      const double n = d.norm();
      if (n < 1e-12) continue;
      const Vec3 g = -d / n;  // d(|p - c| - r)/dc
      JtJ += g * g.transpose();
      Jtr += g * (n - r);
    }
    Eigen::LDLT<Mat3> ldlt(JtJ);
    if (ldlt.info() != Eigen::Success || !(JtJ.determinant() > 1e-18)) return false;
    const Vec3 step = -ldlt.solve(Jtr);
    if (!step.allFinite()) return false;
    c += step;
    ++iterations;
    if (step.norm() < 1e-10) break;
  }
  return c.allFinite();
}

double sphereRms(const std::vector<Vec3>& pts, double r, const Vec3& c) {
  double s = 0;
  for (const Vec3& p : pts) s += std::pow((p - c).norm() - r, 2);
  return pts.empty() ? 0.0 : std::sqrt(s / double(pts.size()));
}

std::string mm(double m) {
  std::ostringstream o;
  o.precision(3);
  o << 1e3 * m << " mm";
  return o.str();
}

}  // namespace

Result<MarkerFit> findMarker(const perception::Cloud& cloud, const MarkerSettings& s) {
  using R = Result<MarkerFit>;
  const perception::PerceptionConfig& cfg = s.perception;
  if (!cloud.hasColor()) return R::failure(Status::kInvalidInput, "the cloud has no colour (rgb/rgba field)");
  std::vector<int> idx = perception::removeNaN(cloud);
  idx = perception::cropBox(cloud, idx, cfg.crop);
  if (idx.empty()) return R::failure(Status::kNotFound, "marker not in view: the cloud has no valid point (in the crop box)");
  const std::vector<std::uint8_t> hsv = perception::hsvOfPoints(cloud, idx);
  std::vector<std::uint8_t> mask;
  std::vector<int> sel = perception::segmentColor(cloud, idx, s.hsv, cloud.organized() ? &mask : nullptr, &hsv);
  if (cloud.organized() && !sel.empty()) sel = perception::filterMask(cloud, mask, idx, cfg.mask);
  if (sel.empty()) return R::failure(Status::kNotFound, "marker not in view: no point has the marker colour " + s.hsv.toString());
  const auto clusters = perception::euclideanClusters(cloud, sel, cfg.cluster);
  const Result<int> pick = perception::selectTarget(cloud, clusters, cfg.target);
  if (!pick) {
    std::ostringstream o;
    o << "marker not found: " << sel.size() << " marker-coloured points, " << pick.message();
    return R::failure(pick.status(), o.str());
  }
  const std::vector<int>& blob = clusters[std::size_t(pick.value())];

  // The perception centre estimator, with a support plane tangent to the marker's lowest point (image up is
  // camera -y): the estimator puts the centre at half the height above it and one half-width behind the
  // nearest point, which is the centre of a sphere.
  perception::PlaneFit plane;
  plane.normal = Vec3(0, -1, 0);
  double y_max = -std::numeric_limits<double>::infinity();
  for (int i : blob) y_max = std::max(y_max, double(cloud.xyz[std::size_t(i)].y));
  plane.d = y_max;
  const perception::TargetEstimate est = perception::estimateTarget(cloud, blob, plane, cfg.center);

  MarkerFit fit;
  fit.centroid = est.centroid;
  fit.perception_center = est.center;
  std::vector<Vec3> pts;
  pts.reserve(blob.size());
  for (int i : blob) pts.push_back(cloud.xyz[std::size_t(i)].vec());
  Vec3 c = est.center;
  int it = 0;
  if (!fitSphereKnownRadius(pts, s.radius_m, c, it))
    return R::failure(Status::kNotFound, "marker sphere fit failed (" + std::to_string(pts.size()) + " points)");
  // Refit once without points off the sphere (edge pixels mixing marker and background, the hand).
  const double thr = std::max(3.0 * sphereRms(pts, s.radius_m, c), 0.003);
  std::vector<Vec3> kept;
  kept.reserve(pts.size());
  for (const Vec3& p : pts)
    if (std::abs((p - c).norm() - s.radius_m) <= thr) kept.push_back(p);
  if (int(kept.size()) < cfg.target.min_points)
    return R::failure(Status::kNotFound, "marker sphere fit kept " + std::to_string(kept.size()) + " of " +
                                             std::to_string(pts.size()) + " points (fewer than target.min_points)");
  int it2 = 0;
  if (!fitSphereKnownRadius(kept, s.radius_m, c, it2))
    return R::failure(Status::kNotFound, "marker sphere fit failed (" + std::to_string(kept.size()) + " points)");
  fit.center = c;
  fit.points = int(kept.size());
  fit.rms_m = sphereRms(kept, s.radius_m, c);
  fit.iterations = it + it2;
  // A wrong radius or a blob that is not the marker shows as a poor fit or a centre far from the blob.
  if (fit.rms_m > 0.25 * s.radius_m)
    return R::failure(Status::kNotFound, "marker blob is not sphere-shaped: fit RMS " + mm(fit.rms_m) + " > 25 % of the radius " +
                                             mm(s.radius_m));
  if ((fit.center - fit.centroid).norm() > 2.0 * s.radius_m)
    return R::failure(Status::kNotFound, "marker sphere fit ran off: centre " + mm((fit.center - fit.centroid).norm()) +
                                             " from the visible points");
  return fit;
}

Vec3 markerTorsoPoint(const kinematics::ArmModel& model, const JointVector& q, const Vec3& offset_hand_m) {
  return kinematics::handPose(model, q) * offset_hand_m;
}

Result<CaptureSet> collectCaptures(const CaptureSetInput& in, const CancelFn& cancel, const ProgressFn& progress) {
  std::error_code ec;
  if (!fs::is_directory(in.folder, ec)) {
    const std::string why = statProblem(in.folder);  // missing, a loop, no permission: say which
    throw ConfigError(in.folder + ": " + (why.empty() ? std::string("not a folder") : why));
  }
  if (in.min_captures < 3) throw ConfigError("min_captures = " + std::to_string(in.min_captures) + " (must be >= 3)");
  const calibration::JointLog& log = in.log;
  if (log.dof() != 4 && log.dof() != 5)
    throw ConfigError(in.joints_path + ": " + std::to_string(log.dof()) + " joints per row (must be 4 or 5)");
  const kinematics::ArmModel model = kinematics::ArmModel::nao(in.side, log.dof());

  // Every check on the input before the first capture is read.
  for (const calibration::JointLogEntry& e : log.entries) {
    const fs::path file = fs::path(in.folder) / e.capture;
    if (!fs::is_regular_file(file, ec))
      throw ConfigError(in.joints_path + ":" + std::to_string(e.line) + ":1 (capture): '" + e.capture +
                        "' is not a file in " + in.folder);
    for (int j = 0; j < model.dof(); ++j) {
      const double lo = model.lowerLimits()[j], hi = model.upperLimits()[j];
      if (e.joints_rad[j] < lo - in.limit_tolerance_rad || e.joints_rad[j] > hi + in.limit_tolerance_rad) {
        std::ostringstream o;
        o.precision(4);
        o << in.joints_path << ":" << e.line << ":" << j + 2 << " (" << log.joint_names[std::size_t(j)] << "): "
          << radToDeg(e.joints_rad[j]) << " deg outside " << model.jointNames()[std::size_t(j)] << "'s limits ["
          << radToDeg(lo) << ", " << radToDeg(hi) << "] deg";
        throw ConfigError(o.str());
      }
    }
  }

  CaptureSet out;
  out.pairs.source = in.joints_path;
  calibration::CaptureSetReport& rep = out.report;
  rep.folder = in.folder;
  rep.joints = in.joints_path;
  rep.arm = kinematics::toString(in.side);
  rep.marker_offset_hand_m = in.marker_offset_hand_m;
  rep.marker_radius_m = in.marker.radius_m;
  rep.marker_hsv = in.marker.hsv.toString();
  for (std::size_t k = 0; k < log.entries.size(); ++k) {
    if (cancelled(cancel))
      return Result<CaptureSet>::failure(Status::kCancelled, "interrupted after " + std::to_string(k) + " of " +
                                                                 std::to_string(log.entries.size()) + " captures");
    const calibration::JointLogEntry& e = log.entries[k];
    if (progress) progress(k, log.entries.size(), e.capture);
    calibration::CaptureRecord c;
    c.file = e.capture;
    c.line = e.line;
    c.torso_m = markerTorsoPoint(model, e.joints_rad, in.marker_offset_hand_m);
    const perception::Cloud cloud = perception::loadPcd((fs::path(in.folder) / e.capture).string());
    const Result<MarkerFit> fit = findMarker(cloud, in.marker);
    if (fit) {
      c.used = true;
      c.camera_m = fit->center;
      c.marker_points = fit->points;
      c.fit_rms_m = fit->rms_m;
      c.pair_index = out.pairs.camera.size();
      out.pairs.camera.push_back(fit->center);
      out.pairs.torso.push_back(c.torso_m);
      out.pairs.line.push_back(e.line);
      out.fits.push_back(fit.value());
    } else {
      c.reason = fit.message();
    }
    rep.captures.push_back(std::move(c));
  }
  if (progress) progress(log.entries.size(), log.entries.size(), "");
  if (static_cast<int>(out.pairs.size()) < in.min_captures) {
    std::ostringstream o;
    o << in.folder << ": only " << out.pairs.size() << " of " << log.entries.size()
      << " captures show the marker (need at least " << in.min_captures << ")";
    for (const auto& c : rep.captures)
      if (!c.used) {
        o << "; " << c.file << ": " << c.reason;
        break;
      }
    throw ConfigError(o.str());
  }
  return out;
}

}  // namespace naograsp::workflow
