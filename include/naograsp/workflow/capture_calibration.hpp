#pragma once
/// \file The capture mode of `naograsp calibrate`: a folder of Kinect captures, each showing a coloured
/// marker sphere held in the NAO's hand, plus the joint log (naograsp/calibration/joint_log.hpp). For each
/// capture the marker's centre is found in the cloud (camera frame) and forward kinematics of the logged joints
/// plus the marker offset gives the same point in the torso frame; the pairs then go to the usual LTLS ->
/// Ceres calibration. A workflow: it joins perception, kinematics and calibration.

#include <string>
#include <vector>

#include "naograsp/calibration/calibrate.hpp"
#include "naograsp/calibration/joint_log.hpp"
#include "naograsp/core/error.hpp"
#include "naograsp/core/progress.hpp"
#include "naograsp/core/types.hpp"
#include "naograsp/kinematics/arm_model.hpp"
#include "naograsp/perception/cloud.hpp"
#include "naograsp/perception/pipeline.hpp"

namespace naograsp::workflow {

/// The default marker colour: a saturated green (OpenCV HSV units), absent from skin, wood and the NAO.
inline constexpr const char* kDefaultMarkerHsv = "40:80,120:255,40:255";

/// How the marker is found in a cloud.
struct MarkerSettings {
  perception::HsvRange hsv;                ///< Marker colour (OpenCV HSV units).
  double radius_m = 0.02;                  ///< Marker sphere radius (m), for the centre fit.
  /// Stages reused from the perception pipeline: crop, mask (median, opening, closing), cluster, target
  /// (min_points, ambiguity_ratio, hint) and center.edge_percentile. Plane, above-plane and colour-mode
  /// settings are not used (the marker is held in the air; its colour is `hsv`).
  perception::PerceptionConfig perception;
};

/// The marker found in one cloud (camera frame, m).
struct MarkerFit {
  Vec3 center = Vec3::Zero();             ///< Sphere centre from the known-radius least-squares fit.
  Vec3 centroid = Vec3::Zero();           ///< Centroid of the visible marker points (biased toward the camera).
  Vec3 perception_center = Vec3::Zero();  ///< perception::estimateTarget's centre estimate (the fit's start).
  int points = 0;                         ///< Marker points used by the fit (after trimming).
  double rms_m = 0.0;                     ///< RMS of |p - center| - radius over those points.
  int iterations = 0;                     ///< Gauss-Newton iterations.
};

/// Finds the marker: finite points (in the crop box) of the marker colour, the perception pipeline's mask
/// filter and Euclidean clustering, its target selection, then the centre. The centre starts from the
/// perception centre estimator (perception::estimateTarget, given a support plane tangent to the marker's
/// lowest point with its normal along the image's up direction, so that "half the height above the plane" is
/// the sphere's centre height) and is refined by a known-radius sphere fit (Gauss-Newton on
/// |p_i - c| - r), refitted once without points beyond max(3 RMS, 3 mm). Returns kNotFound (no marker
/// colour, cluster too small, fit failed or not sphere-shaped) or kInvalidInput (ambiguous candidates)
/// with a one-line reason.
Result<MarkerFit> findMarker(const perception::Cloud& cloud, const MarkerSettings& settings);

/// The marker centre in the torso frame: T_torso_hand(q) * offset_hand (m). q has model.dof() entries.
Vec3 markerTorsoPoint(const kinematics::ArmModel& model, const JointVector& q, const Vec3& offset_hand_m);

/// Everything the capture mode needs.
struct CaptureSetInput {
  std::string folder;                 ///< The capture folder.
  std::string joints_path;            ///< The joint log file.
  calibration::JointLog log;          ///< Parsed joint log (readJointLog(joints_path)).
  kinematics::Side side = kinematics::Side::kRight;
  Vec3 marker_offset_hand_m = Vec3::Zero();  ///< Marker centre in the hand frame (m).
  MarkerSettings marker;
  int min_captures = 4;               ///< Fewer usable captures than this is an error (>= 3).
  double limit_tolerance_rad = 0.0175;  ///< Logged joints may exceed the limits by this much (sensor noise).
};

/// The point pairs and the per-capture report.
struct CaptureSet {
  calibration::PointPairs pairs;         ///< One pair per used capture (line = joint-log line).
  calibration::CaptureSetReport report;  ///< Every capture, used or skipped.
  std::vector<MarkerFit> fits;           ///< Per used capture (pairs order).
};

/// Validates the input first (folder exists, every capture named in the log exists, joint count 4 or 5,
/// joints within the limits + tolerance), then processes the captures in log order. Captures without a
/// usable marker are recorded as skipped with the reason. Polls `cancel` before each capture (kCancelled,
/// the message says how many were done; nothing partial is returned) and reports each to `progress`.
/// Throws ConfigError/IoError (naming the file and line) for bad input, including fewer than min_captures
/// usable captures.
Result<CaptureSet> collectCaptures(const CaptureSetInput& input, const CancelFn& cancel = {},
                                   const ProgressFn& progress = {});

}  // namespace naograsp::workflow
