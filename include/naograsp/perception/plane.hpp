#pragma once
/// \file The table plane: RANSAC (Fischler & Bolles 1981) on a subsample, refined by least squares on the
/// inliers, and the band of object points above it.

#include <string>
#include <vector>

#include "naograsp/core/error.hpp"
#include "naograsp/core/enum_names.hpp"
#include "naograsp/core/rng.hpp"
#include "naograsp/core/types.hpp"
#include "naograsp/perception/cloud.hpp"

namespace naograsp::perception {

/// Which way the plane normal points.
enum class NormalToward {
  kAuto,     ///< kSensor for organized clouds and for clouds whose origin is > 0.2 m off the plane (camera-frame
             ///< captures); else kObjects.
  kSensor,   ///< Toward the sensor origin.
  kObjects,  ///< Toward the side with more points.
};
inline constexpr EnumName<NormalToward> kNormalTowardNames[] = {{NormalToward::kAuto, "auto"}, {NormalToward::kSensor, "sensor"}, {NormalToward::kObjects, "objects"}};
constexpr const auto& enumNames(NormalToward) { return kNormalTowardNames; }
/// "auto", "sensor", "objects".
const char* toString(NormalToward n);
/// Parses auto | sensor | objects. Throws ConfigError "<what> = '<text>' (must be auto, sensor or objects)".
NormalToward parseNormalToward(const std::string& text, const std::string& what);

/// RANSAC plane on a subsample, refined by least squares on all inliers.
struct PlaneParams {
  int iterations = 60;                   ///< RANSAC hypotheses.
  double distance_threshold_m = 0.01;    ///< Inlier band half-width.
  int max_samples = 1500;                ///< Points RANSAC scores hypotheses on.
  double min_inlier_fraction = 0.05;     ///< Fewer inliers (of the candidates) than this: "no plane".
  NormalToward normal_toward = NormalToward::kAuto;  ///< Which way the normal points.
};
/// The object band above the plane.
struct AboveParams {
  double min_height_m = 0.01;  ///< Points closer to the plane belong to it.
  double max_height_m = 0.40;  ///< Higher points are ignored (walls, people).
};

/// A fitted plane: n . p + d = 0 with |n| = 1.
struct PlaneFit {
  Vec3 normal = Vec3::UnitZ();     ///< Unit normal, oriented as PlaneParams::normal_toward says.
  double d = 0;                     ///< Offset: for the sensor orientation, the distance sensor-plane.
  std::vector<int> inliers;         ///< Indices of candidate points within the threshold.
  double rms_m = 0;                 ///< RMS distance of the inliers.
  /// Signed height of p above the plane (positive on the normal side).
  double height(const Vec3& p) const { return normal.dot(p) + d; }
};

/// Stage 4: RANSAC plane over `idx`. Fails (kNotFound) without enough inliers.
Result<PlaneFit> fitPlane(const Cloud& cloud, const std::vector<int>& idx, const PlaneParams& p, Rng& rng);
/// Stage 5: the indices of `idx` in the band above the plane.
std::vector<int> abovePlane(const Cloud& cloud, const std::vector<int>& idx, const PlaneFit& plane,
                            const AboveParams& p);

/// The plane and the points above it.
struct PlaneAndAbove {
  PlaneFit plane;
  std::vector<int> above;  ///< Exactly abovePlane(cloud, idx, plane, above_params).
};
/// Stages 4 and 5 in one pass over the points (the plane's final pass also sorts the points into the band):
/// the same plane as fitPlane with the same generator state, and the same band as abovePlane.
Result<PlaneAndAbove> fitPlaneAndAbove(const Cloud& cloud, const std::vector<int>& idx, const PlaneParams& p,
                                       const AboveParams& above, Rng& rng);

}  // namespace naograsp::perception
