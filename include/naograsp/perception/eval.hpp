#pragma once
/// \file Accuracy of the perception pipeline on labelled captures (`naograsp eval`). Truth comes from a
/// per-point `label` field (mOSD convention: 0 NaN, 1-9 table, 10k..10k+9 object k, so object = label / 10
/// with 2 the first object) or from a CSV of object centroids (columns file, object, cx, cy, cz, optionally
/// hue_band and colour_unique). For every object whose colour alone tells it apart in its frame, the pipeline
/// runs with that hue band (S 100:255, V 40:255, as ../shared/tools/real_eval.py does) and is scored:
/// visible-centroid error, IoU with the labelled points, table-plane angle. Library code: no printing, a
/// progress callback instead; the app (apps/cmd_eval.cpp) parses, calls and prints.

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "naograsp/perception/cloud.hpp"
#include "naograsp/perception/pipeline.hpp"

namespace naograsp::perception {

/// The colour-uniqueness rule (the one ../shared/clouds/mosd_learn/objects.csv was made with).
struct UniquenessParams {
  int hue_half = 12;             ///< Half-width of the hue band (OpenCV units).
  int min_saturation = 100;      ///< A point is "saturated" from this S ...
  int min_value = 40;            ///< ... and this V.
  double min_saturated_fraction = 0.5;  ///< At least this fraction of the object's points are saturated ...
  int min_saturated_points = 300;       ///< ... and at least this many.
  double min_band_fraction = 0.6;  ///< The band holds at least this fraction of the object's saturated points.
  double max_other_fraction = 0.08;  ///< Every other object has fewer than this fraction of its points in the band.
};

/// One labelled (or CSV-given) object of a frame.
struct LabelledObject {
  int object = 0;                 ///< label / 10 (2 = first object).
  std::size_t points = 0;         ///< Labelled points (0 for CSV truth).
  Vec3 centroid = Vec3::Zero();   ///< Visible centroid (cloud frame, m).
  bool colour_unique = false;     ///< Colour alone tells it apart (see UniquenessParams).
  std::optional<HsvRange> band;   ///< Its hue band when colour-unique.
};

/// Truth of one frame.
struct FrameTruth {
  std::vector<LabelledObject> objects;
  std::vector<int> object_of_point;   ///< Per point: object number, 1 table, 0 none (empty for CSV truth).
  std::optional<Vec3> table_normal;   ///< Least-squares normal of the table-labelled points (labels only).
};

/// Truth from the cloud's label field. Throws IoError "<source>: ..." if the cloud has no label field, no
/// labelled object, or labels outside the convention.
FrameTruth truthFromLabels(const Cloud& cloud, const std::string& source, const UniquenessParams& u = {});

/// Centroid truth from a CSV (header with at least file, object, cx, cy, cz; optional hue_band "H1:H2" and
/// colour_unique 0/1). Keyed by file name (no folder). Throws IoError/ConfigError naming file, line, column.
std::map<std::string, std::vector<LabelledObject>> loadCentroidCsv(const std::string& path);

/// mOSD scene category from a file name "learnN.pcd"/"testN.pcd" (boxes, stacked, occluded, cylindric for
/// the learn set; mixed categories of the test set likewise), else "uncategorised".
std::string sceneCategory(const std::string& file_name);

/// The score of one colour-unique object.
struct ObjectScore {
  std::string file;                ///< File name (no folder).
  std::string category;
  int object = 0;
  std::string hsv;                 ///< Band the pipeline ran with.
  bool found = false;              ///< The pipeline returned a target.
  std::string message;             ///< Pipeline failure, or the target's selection reason.
  std::size_t truth_points = 0, found_points = 0;
  double centroid_error_mm = -1;   ///< Visible centroid vs truth (-1 when not found).
  double center_to_centroid_mm = -1;  ///< Estimated whole-object centre vs visible truth centroid.
  double iou = -1;                 ///< With the labelled points (unorganized: those the voxel grid kept; -1 for CSV truth or not found).
  double plane_angle_deg = -1;     ///< Fitted vs labelled table normal (-1 when unknown).
  CenterModel center_model = CenterModel::kVisibleCentroid;  ///< The centre estimate's assumption (when found).
  std::string center_reason;       ///< Why that assumption.
  Vec3 centroid = Vec3::Zero(), center = Vec3::Zero();
  std::vector<int> found_indices;  ///< Target points (for overlays).
};

/// Per frame.
struct FrameEval {
  std::string path, file, category;
  std::uint32_t width = 0, height = 0;
  std::size_t objects = 0, unique_objects = 0;
  std::vector<ObjectScore> scores;
  std::vector<LabelledObject> truth;
  std::vector<int> object_of_point;  ///< As FrameTruth (empty for CSV truth).
  std::vector<std::uint32_t> rgba;   ///< Colour image, kept for the overlay (organized clouds only).
  double pipeline_ms = 0;            ///< Sum over its targets.
};

/// Summary over a set of scores.
struct EvalSummary {
  std::size_t frames = 0, objects = 0, targets = 0, found = 0, within_10mm = 0, within_20mm = 0;
  double median_error_mm = -1, median_iou = -1, worst_error_mm = -1, median_plane_deg = -1;
};
EvalSummary summarize(const std::vector<FrameEval>& frames, const std::string& category = "");

/// Evaluates one cloud. `truth` comes from truthFromLabels or the CSV. The pipeline runs with `base` and the
/// object's band (colour mode "range").
FrameEval evaluateFrame(const Cloud& cloud, const std::string& path, const FrameTruth& truth,
                        const PerceptionConfig& base);

/// The PNG: one tile per evaluated target (truth only blue, found only red, both green; the truth
/// centroid as a cross), an error histogram and the summary. Returns an 8-bit BGR image as PNG bytes.
std::string renderEvalPng(const std::vector<FrameEval>& frames);

}  // namespace naograsp::perception
