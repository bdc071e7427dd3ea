#pragma once
/// \file Growing the chosen colour cluster over the object it belongs to: its unsaturated parts (print,
/// highlights, shadows) join it, and the growth stops at object boundaries (depth discontinuities and
/// concave creases, after LCCP's convexity criterion: Stein et al., "Object Partitioning using Local
/// Convexity", CVPR 2014) and at pixels of a clearly different saturated colour.

#include <cstdint>
#include <memory>
#include <vector>

#include "naograsp/perception/cloud.hpp"
#include "naograsp/perception/color.hpp"
#include "naograsp/perception/plane.hpp"

namespace naograsp::perception {

/// Target growth parameters.
struct GrowParams {
  bool enabled = true;
  double tolerance_m = 0.01;     ///< 3-D distance between neighbouring pixels that connects them.
  int window_px = 1;             ///< Neighbour pixels within this Chebyshev distance.
  int conflict_saturation = 100; ///< A pixel at least this saturated with a hue outside the range blocks.
  /// Organized clouds: the growth may go down to this height above the plane (below above.min_height_m), so
  /// an object's bottom band joins it; concave creases keep the growth off the table.
  double min_height_m = 0.004;
  int baseline_px = 5;           ///< Half-baseline (pixels) of the concavity test.
  /// A pixel lies on a concave crease (object/table or object/object contact, after LCCP's convexity
  /// criterion) when the surface there lies behind the chord of its neighbours +-baseline_px by more than
  /// this fraction of the chord length, in any of four directions. Growth never crosses such pixels.
  double concave_ratio = 0.2;
};

class GrowDomain;
/// Stage 10b: grows `seed` over the connected points of the domain that do not conflict with `range` (see
/// GrowParams) and do not cross an object boundary. Organized clouds: neighbours are pixels; the growth
/// stops at depth discontinuities (grow.tolerance_m) and concave creases; enclosed pixels of another colour
/// (print) are filled in. Unorganized clouds: neighbours within grow.tolerance_m (at least `neighbour_m`,
/// e.g. 1.5 voxel leaves) through a hash grid, and a link is cut where the PCA normals of its ends face each
/// other (LCCP's concavity). Returns sorted indices; disabled (or without colour) returns `seed`.
std::vector<int> growTarget(const Cloud& cloud, const std::vector<int>& seed, const GrowDomain& domain,
                            const HsvRange& range, const GrowParams& p, double neighbour_m = 0);

/// Where the target may grow: the above-plane points with their HSV and, for organized clouds with a plane,
/// the finite pixels of their rectangle down to grow.min_height_m (an object's bottom band), plus the
/// concave-crease test. Creases are evaluated lazily, only where the growth looks (memoised), so the cost
/// follows the target's size, not the scene's. Copies share the memo.
class GrowDomain {
 public:
  std::vector<int> idx;              ///< The above-plane points.
  std::vector<std::uint8_t> hsv;     ///< HSV of idx (3 bytes each).
  /// True for organized clouds: the boundary (crease) test and the bottom band are available.
  bool hasBoundaries() const { return boundaries_ != nullptr; }
  /// True when pixel i lies on a concave crease (see concaveCreases); false for unorganized clouds.
  bool isCrease(int i) const;

  class Boundaries;  ///< The organized cloud's band and memoised crease test (private to the implementation).

 private:
  std::shared_ptr<Boundaries> boundaries_;
  friend GrowDomain buildGrowDomain(const Cloud&, const std::vector<int>&, const std::vector<std::uint8_t>&,
                                    const PlaneFit*, const GrowParams&);
  friend std::vector<int> growTarget(const Cloud&, const std::vector<int>&, const GrowDomain&, const HsvRange&,
                                     const GrowParams&, double);
};

/// Builds the domain from the above-plane points `above` (with `hsv_above` = hsvOfPoints(cloud, above)).
GrowDomain buildGrowDomain(const Cloud& cloud, const std::vector<int>& above, const std::vector<std::uint8_t>& hsv_above,
                           const PlaneFit* plane, const GrowParams& p);
/// As growTarget above, building the domain from `allowed` (its HSV computed when `hsv` is null).
std::vector<int> growTarget(const Cloud& cloud, const std::vector<int>& seed, const std::vector<int>& allowed,
                            const HsvRange& range, const GrowParams& p, const std::vector<std::uint8_t>* hsv = nullptr,
                            const PlaneFit* plane = nullptr, double neighbour_m = 0);
/// Per pixel of an organized cloud (width x height, 1 = crease) for the pixels `idx`: the concavity test of
/// GrowParams (baseline_px, concave_ratio) on 3x3-averaged positions in four directions, thinned to the
/// ridge of the valley measure along its direction (as Canny's non-maximum suppression) and dilated by one
/// pixel so that the line has no diagonal gaps.
std::vector<std::uint8_t> concaveCreases(const Cloud& cloud, const std::vector<int>& idx, const GrowParams& p);

}  // namespace naograsp::perception
