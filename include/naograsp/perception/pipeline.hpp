#pragma once
/// \file The perception pipeline of paper section II.E: Kinect cloud -> NaN removal -> crop -> voxel grid
/// (unorganized clouds) -> RANSAC table plane -> objects above the plane -> statistical outlier removal ->
/// HSV colour segmentation (explicit range, or chosen from the H-S histogram) -> median filter and
/// morphology -> Euclidean clustering -> target selection -> visible centroid, oriented box, estimated true
/// centre and grasp point. Each stage is a free function with its own parameter struct; all parameters
/// load from one strict YAML file. Organized clouds are processed as images: neighbours are pixels, so
/// outlier removal and clustering need no k-d tree. Unorganized clouds skip the image stages and segment
/// colour on the points directly (a hash grid replaces the pixel neighbourhood).
/// Coordinates are in the cloud's frame (the camera optical frame for Kinect captures).

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "naograsp/core/error.hpp"
#include "naograsp/core/rng.hpp"
#include "naograsp/core/timer.hpp"
#include "naograsp/core/types.hpp"
#include "naograsp/perception/cloud.hpp"

namespace YAML {
class Node;
}

namespace naograsp::perception {

/// An HSV box in OpenCV units (H 0..179, S and V 0..255). When h_lo > h_hi the hue range wraps through 0
/// (red: 170:10).
struct HsvRange {
  int h_lo = 0, h_hi = 10, s_lo = 100, s_hi = 255, v_lo = 50, v_hi = 255;
  /// True if (h, s, v) lies inside (hue wrap-around honoured).
  bool contains(int h, int s, int v) const;
  /// "H1:H2,S1:S2,V1:V2".
  std::string toString() const;
};
/// Parses "H1:H2,S1:S2,V1:V2" (OpenCV units). Throws ConfigError "<what>: ..." naming the bad part.
HsvRange parseHsvRange(const std::string& text, const std::string& what);

/// Crop box / pass-through on x, y, z (cloud frame, m).
struct CropParams {
  bool enabled = false;
  std::array<double, 3> min_m{-10, -10, -10};  ///< Lower corner.
  std::array<double, 3> max_m{10, 10, 10};     ///< Upper corner.
};
/// Voxel grid, applied to unorganized clouds only (organized clouds keep every pixel: the plane stage
/// samples pixels instead, and the image stages need the full image).
struct VoxelParams {
  bool enabled = true;
  double leaf_size_m = 0.005;  ///< Cubic leaf edge.
};
/// Statistical outlier removal (after PCL's StatisticalOutlierRemoval): a point whose mean distance to its
/// neighbours exceeds mean + std_mul * stddev over all candidates is dropped. Run on the above-plane points.
struct OutlierParams {
  bool enabled = true;
  int window_px = 1;             ///< Organized: neighbours in the (2w+1)^2 pixel window.
  int mean_k = 8;                ///< Unorganized: nearest neighbours used (within radius_m).
  double radius_m = 0.02;        ///< Unorganized: neighbour search radius.
  double std_mul = 3.0;          ///< Threshold in standard deviations.
};
/// Which way the plane normal points.
enum class NormalToward {
  kAuto,     ///< kSensor for organized clouds and for clouds whose origin is > 0.2 m off the plane (camera-frame
             ///< captures); else kObjects.
  kSensor,   ///< Toward the sensor origin.
  kObjects,  ///< Toward the side with more points.
};
/// "auto", "sensor", "objects".
const char* toString(NormalToward n);
/// Parses auto | sensor | objects. Throws ConfigError "<what> = '<text>' (must be auto, sensor or objects)".
NormalToward parseNormalToward(const std::string& text, const std::string& what);

/// How the target's colour is chosen.
enum class ColorMode {
  kAuto,   ///< The H-S histogram peak.
  kRange,  ///< ColorParams::range.
  kNone,   ///< No colour: the above-plane clusters are the candidates.
};
/// "auto", "range", "none".
const char* toString(ColorMode m);
/// Parses auto | range | none. Throws ConfigError "<what> = '<text>' (must be auto, range or none)".
ColorMode parseColorMode(const std::string& text, const std::string& what);

/// RANSAC plane (Fischler & Bolles 1981) on a subsample, refined by least squares on all inliers.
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
/// HSV colour segmentation.
struct ColorParams {
  ColorMode mode = ColorMode::kAuto;  ///< How the colour is chosen.
  HsvRange range;                     ///< Used in ColorMode::kRange.
  int min_saturation = 90;    ///< Auto: only points at least this saturated vote ...
  int min_value = 40;         ///< ... and at least this bright.
  int hue_bin = 6;            ///< Auto: histogram bin width in hue (OpenCV units).
  int sat_bin = 32;           ///< Auto: histogram bin width in saturation.
  int hue_halfwidth = 10;     ///< Auto: chosen range is peak hue +- this.
};
/// Median filter and morphological opening then closing of the colour mask (organized only).
struct MaskParams {
  int median_ksize = 5;  ///< Odd; 1 disables.
  int open_ksize = 3;    ///< Elliptic kernel; 1 disables.
  int close_ksize = 7;   ///< Elliptic kernel; 1 disables.
};
/// Euclidean clustering (Rusu 2009): points closer than tolerance_m are connected.
struct ClusterParams {
  double tolerance_m = 0.02;
  int window_px = 1;        ///< Organized: neighbour pixels within this Chebyshev distance.
  int min_points = 30;
  int max_points = 1000000;
};
/// Target selection among the colour clusters (or above-plane clusters when colour mode is "none").
struct TargetParams {
  bool use_hint = false;                 ///< Nearest cluster to hint_m instead of the largest.
  std::array<double, 3> hint_m{0, 0, 1};  ///< Hint point (cloud frame).
  double ambiguity_ratio = 0.9;          ///< Second-largest >= ratio * largest (no hint): ambiguous.
  int min_points = 30;                   ///< Smallest acceptable target.
};
/// Growing the chosen colour cluster over the above-plane points it touches (organized clouds only), so
/// that the target's unsaturated parts (print, highlights, shadows) join it; pixels of a clearly different
/// saturated colour stop the growth (a neighbouring object of another colour).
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
/// True-centre estimation and grasp point.
struct CenterParams {
  double edge_percentile = 0.02;  ///< Robust extents: this fraction is trimmed at each end.
  double grasp_height_fraction = 0.5;  ///< Grasp point height as a fraction of the object height.
};

/// All parameters, loaded from one YAML file (one section per stage) by loadPerceptionConfig.
struct PerceptionConfig {
  CropParams crop;
  VoxelParams voxel;
  OutlierParams outliers;
  PlaneParams plane;
  AboveParams above;
  ColorParams color;
  MaskParams mask;
  ClusterParams cluster;
  TargetParams target;
  GrowParams grow;
  CenterParams center;
  std::uint64_t seed = 1;  ///< RANSAC's random generator.
  /// Throws ConfigError "<source>: <section>.<key> = v (rule)" for the first invalid value.
  void validate(const std::string& source) const;
};
/// Loads and validates a config file (unknown keys rejected). Missing keys keep the defaults.
PerceptionConfig loadPerceptionConfig(const std::string& path);
/// As loadPerceptionConfig, from a parsed node; `source` names it in messages.
PerceptionConfig perceptionConfigFromYaml(const YAML::Node& node, const std::string& source);
/// The config as YAML text (loadable again), for writing next to outputs.
std::string toYaml(const PerceptionConfig& config);

/// A fitted plane: n . p + d = 0 with |n| = 1.
struct PlaneFit {
  Vec3 normal = Vec3::UnitZ();     ///< Unit normal, oriented as PlaneParams::normal_toward says.
  double d = 0;                     ///< Offset: for the sensor orientation, the distance sensor-plane.
  std::vector<int> inliers;         ///< Indices of candidate points within the threshold.
  double rms_m = 0;                 ///< RMS distance of the inliers.
  /// Signed height of p above the plane (positive on the normal side).
  double height(const Vec3& p) const { return normal.dot(p) + d; }
};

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
  std::string center_model = "visible_centroid";  ///< The centre's assumption: "box", "cylinder", "visible_centroid".
  std::string center_reason;        ///< Why that model (and, for the fallback, why no shape model was used).
};

/// Everything the pipeline produced, for reports and output files. Index sets refer to the input cloud.
struct PerceptionResult {
  std::vector<int> filtered;                  ///< After NaN removal, crop and voxel grid.
  PlaneFit plane;                             ///< The table plane.
  std::vector<int> above;                     ///< Above-plane points after outlier removal.
  HsvRange hsv;                               ///< Range used (explicit or chosen).
  bool used_color = false;                    ///< False in colour mode "none".
  std::vector<std::uint8_t> mask;             ///< Organized: final colour mask image (255 = target colour).
  std::vector<std::vector<int>> clusters;     ///< Euclidean clusters of the above-plane points, largest first.
  std::vector<std::vector<int>> candidates;   ///< Colour clusters (target candidates), largest first.
  TargetEstimate target;
  std::string selection_reason;               ///< Why the target won among the candidates (for the report).
  std::vector<StageTime> timing;              ///< Per stage, in order.
  double total_ms = 0;
};

/// Stage 1: indices of the finite points (the cloud itself stays organized).
std::vector<int> removeNaN(const Cloud& cloud);
/// Stage 2: the indices of `idx` inside the crop box (all of them when disabled).
std::vector<int> cropBox(const Cloud& cloud, const std::vector<int>& idx, const CropParams& p);
/// Stage 3: one representative index per occupied voxel (the point nearest the voxel centroid).
std::vector<int> voxelGrid(const Cloud& cloud, const std::vector<int>& idx, const VoxelParams& p);
/// Stage 4: RANSAC plane over `idx`. Fails (kNotFound) without enough inliers.
Result<PlaneFit> fitPlane(const Cloud& cloud, const std::vector<int>& idx, const PlaneParams& p, Rng& rng);
/// Stages 4 and 5 in one pass over the points: as fitPlane, and `above_out` receives exactly what
/// abovePlane(cloud, idx, fit, *above) returns for the fitted plane (runPipeline uses this).
Result<PlaneFit> fitPlane(const Cloud& cloud, const std::vector<int>& idx, const PlaneParams& p, Rng& rng,
                          const AboveParams* above, std::vector<int>* above_out);
/// Stage 5: the indices of `idx` in the band above the plane.
std::vector<int> abovePlane(const Cloud& cloud, const std::vector<int>& idx, const PlaneFit& plane,
                            const AboveParams& p);
/// Stage 6: statistical outlier removal over `idx` (pixel window when organized, hash grid otherwise).
std::vector<int> removeOutliers(const Cloud& cloud, const std::vector<int>& idx, const OutlierParams& p);
/// Stage 7a: the HSV range from the H-S histogram peak of the saturated points of `idx` (paper: the
/// threshold is read off the histogram). Fails without colour or without saturated points.
/// `hsv`, if given, is hsvOfPoints(cloud, idx) computed once by the caller.
Result<HsvRange> chooseHsvRange(const Cloud& cloud, const std::vector<int>& idx, const ColorParams& p,
                                const std::vector<std::uint8_t>* hsv = nullptr);
/// HSV (OpenCV 8-bit units, 3 bytes per point) of the points `idx`, via cv::cvtColor on the bounding
/// rectangle of `idx` (organized) or on a strip of the points (unorganized). Requires colour.
std::vector<std::uint8_t> hsvOfPoints(const Cloud& cloud, const std::vector<int>& idx);
/// Limits OpenCV's worker threads (the benchmark measures one core); n <= 0 restores OpenCV's default.
void setImageThreads(int n);
/// Stage 7b: the points of `idx` whose colour lies in `range` (OpenCV's HSV conversion). For organized
/// clouds `mask` (width x height, 0/255) is filled too.
std::vector<int> segmentColor(const Cloud& cloud, const std::vector<int>& idx, const HsvRange& range,
                              std::vector<std::uint8_t>* mask = nullptr, const std::vector<std::uint8_t>* hsv = nullptr);
/// Stage 8: median filter, opening, closing of an organized mask; the result is ANDed with `allowed`
/// (points that may belong to the target) and returned as indices.
std::vector<int> filterMask(const Cloud& cloud, std::vector<std::uint8_t>& mask,
                            const std::vector<int>& allowed, const MaskParams& p);
/// Stage 9: Euclidean clusters of `idx`, largest first.
std::vector<std::vector<int>> euclideanClusters(const Cloud& cloud, const std::vector<int>& idx,
                                                const ClusterParams& p);
/// Stage 10: index of the chosen cluster, or kNotFound (none big enough) / kInvalidInput (ambiguous).
Result<int> selectTarget(const Cloud& cloud, const std::vector<std::vector<int>>& clusters, const TargetParams& p);
/// Where the target may grow: the above-plane points with their HSV and, for organized clouds with a plane,
/// the finite pixels of their rectangle down to grow.min_height_m (an object's bottom band), plus the
/// concave-crease test. Creases are evaluated lazily, only where the growth looks (memoised), so the cost
/// follows the target's size, not the scene's.
struct GrowDomain {
  std::vector<int> idx;              ///< The above-plane points.
  std::vector<std::uint8_t> hsv;     ///< HSV of idx (3 bytes each).
  /// True when pixel i lies on a concave crease (see concaveCreases); false for unorganized clouds.
  bool isCrease(int i) const;
  struct Cache;
  std::shared_ptr<Cache> cache;      ///< Organized clouds: membership, band, memoised crease test.
};
/// Builds the domain from the above-plane points `above` (with `hsv_above` = hsvOfPoints(cloud, above)).
GrowDomain buildGrowDomain(const Cloud& cloud, const std::vector<int>& above, const std::vector<std::uint8_t>& hsv_above,
                           const PlaneFit* plane, const GrowParams& p);
/// Stage 10b: grows `seed` over the connected points of the domain that do not conflict with `range` (see
/// GrowParams) and do not cross an object boundary. Organized clouds: neighbours are pixels; the growth
/// stops at depth discontinuities (grow.tolerance_m) and concave creases; enclosed pixels of another colour
/// (print) are filled in. Unorganized clouds: neighbours within grow.tolerance_m (at least `neighbour_m`,
/// e.g. 1.5 voxel leaves) through a hash grid, and a link is cut where the PCA normals of its ends face each
/// other (LCCP's concavity: Stein et al., "Object Partitioning using Local Convexity", CVPR 2014). Returns
/// sorted indices; disabled (or without colour) returns `seed`.
std::vector<int> growTarget(const Cloud& cloud, const std::vector<int>& seed, const GrowDomain& domain,
                            const HsvRange& range, const GrowParams& p, double neighbour_m = 0);
/// As above, building the domain from `allowed` (its HSV computed when `hsv` is null).
std::vector<int> growTarget(const Cloud& cloud, const std::vector<int>& seed, const std::vector<int>& allowed,
                            const HsvRange& range, const GrowParams& p, const std::vector<std::uint8_t>* hsv = nullptr,
                            const PlaneFit* plane = nullptr, double neighbour_m = 0);
/// Per pixel of an organized cloud (width x height, 1 = crease) for the pixels `idx`: the concavity test of
/// GrowParams (baseline_px, concave_ratio) on 3x3-averaged positions in four directions, thinned to the
/// ridge of the valley measure along its direction (as Canny's non-maximum suppression) and dilated by one
/// pixel so that the line has no diagonal gaps.
std::vector<std::uint8_t> concaveCreases(const Cloud& cloud, const std::vector<int>& idx, const GrowParams& p);
/// Occlusion: other candidates of the target colour that are parts of the same object seen on both sides of
/// something in front of it. A candidate joins when the image segment between its nearest pixels and the
/// target's crosses only pixels at least 2 cm nearer the sensor (or invalid ones) and the two ends lie at
/// similar range from the sensor (within 3 cm + 15 % of their gap). Returns the indices of the candidates that join.
std::vector<int> occludedParts(const Cloud& cloud, const std::vector<std::vector<int>>& candidates, int target,
                               int min_points);
/// Stage 11: centroid, estimated centre and box, grasp point of the target points standing on `plane`.
/// The camera sees the front half only; the footprint's hidden extent along the viewing direction is
/// taken as the observed extent, or the lateral width when the observed depth is shorter (round or
/// square objects), and the centre height as half the top height above the plane.
TargetEstimate estimateTarget(const Cloud& cloud, const std::vector<int>& idx, const PlaneFit& plane,
                              const CenterParams& p);

/// Runs all stages. Expected failures come back as a status with "stage <name>: <why>".
Result<PerceptionResult> runPipeline(const Cloud& cloud, const PerceptionConfig& config);

}  // namespace naograsp::perception
