#pragma once
/// \file The target's centre: the visible centroid, the estimated centre of the whole object (its hidden half
/// included) under a box or cylinder model, its oriented box and a grasp point.

#include <string>
#include <vector>

#include "naograsp/core/types.hpp"
#include "naograsp/core/enum_names.hpp"
#include "naograsp/perception/cloud.hpp"
#include "naograsp/perception/plane.hpp"

namespace naograsp::perception {

/// True-centre estimation and grasp point.
struct CenterParams {
  double edge_percentile = 0.02;  ///< Robust extents: this fraction is trimmed at each end.
  double grasp_height_fraction = 0.5;  ///< Grasp point height as a fraction of the object height.
};

/// The assumption the centre rests on.
enum class CenterModel {
  kVisibleCentroid,  ///< No shape model fits: the centre is the centroid of the visible points.
  kBox,              ///< A box standing on the plane.
  kCylinder,         ///< An upright cylinder (the visible front is an arc).
};
inline constexpr EnumName<CenterModel> kCenterModelNames[] = {{CenterModel::kVisibleCentroid, "visible_centroid"}, {CenterModel::kBox, "box"}, {CenterModel::kCylinder, "cylinder"}};
constexpr const auto& enumNames(CenterModel) { return kCenterModelNames; }
/// "visible_centroid", "box", "cylinder" (the names in reports).
const char* toString(CenterModel m);

/// Plane-aligned oriented box of the target (estimated whole object, not only its visible surface).
struct OrientedBox {
  Vec3 center = Vec3::Zero();     ///< Box centre.
  Mat3 axes = Mat3::Identity();   ///< Columns: box axes (third = plane normal).
  Vec3 size_m = Vec3::Zero();     ///< Edge lengths along the axes.
};

/// What the pipeline knows about the target.
struct TargetEstimate {
  std::vector<int> indices;         ///< Target points (indices into the input cloud).
  Vec3 centroid = Vec3::Zero();     ///< Centroid of the visible points.
  Vec3 center = Vec3::Zero();       ///< Estimated centre of the whole object (hidden half included).
  OrientedBox box;                  ///< Estimated object box.
  Vec3 grasp_point = Vec3::Zero();  ///< Suggested grasp point.
  double height_m = 0;              ///< Height of the top above the plane.
  CenterModel center_model = CenterModel::kVisibleCentroid;  ///< The centre's assumption.
  std::string center_reason;        ///< Why that model (and, for the fallback, why no shape model was used).
};

/// Stage 11: centroid, estimated centre and box, grasp point of the target points standing on `plane`.
/// The camera sees the front half only; the footprint's hidden extent along the viewing direction is
/// taken as the observed extent, or the lateral width when the observed depth is shorter (round or
/// square objects), and the centre height as half the top height above the plane.
TargetEstimate estimateTarget(const Cloud& cloud, const std::vector<int>& idx, const PlaneFit& plane,
                              const CenterParams& p);

}  // namespace naograsp::perception
