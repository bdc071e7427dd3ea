#pragma once
/// \file The perception pipeline of paper section II.E, composed from its stages: Kinect cloud -> NaN removal
/// -> crop -> voxel grid (unorganized clouds) -> RANSAC table plane -> objects above the plane -> statistical
/// outlier removal (filters.hpp, plane.hpp) -> HSV colour segmentation, explicit range or chosen from the H-S
/// histogram, median filter and morphology (color.hpp) -> Euclidean clustering (clusters.hpp) -> target
/// selection (select.hpp) -> growth over the object (grow.hpp, occlusion.hpp) -> visible centroid, oriented
/// box, estimated true centre and grasp point (center.hpp). Each stage is a free function with its own
/// parameter struct; all parameters load from one strict YAML file (perception_config.hpp). Organized clouds
/// are processed as images: neighbours are pixels, so outlier removal and clustering need no k-d tree.
/// Unorganized clouds skip the image stages and segment colour on the points directly (a hash grid replaces
/// the pixel neighbourhood). Coordinates are in the cloud's frame (the camera optical frame for Kinect captures).

#include <cstdint>
#include <string>
#include <vector>

#include "naograsp/core/error.hpp"
#include "naograsp/core/timer.hpp"
#include "naograsp/perception/center.hpp"
#include "naograsp/perception/cloud.hpp"
#include "naograsp/perception/clusters.hpp"
#include "naograsp/perception/color.hpp"
#include "naograsp/perception/filters.hpp"
#include "naograsp/perception/grow.hpp"
#include "naograsp/perception/occlusion.hpp"
#include "naograsp/perception/perception_config.hpp"
#include "naograsp/perception/plane.hpp"
#include "naograsp/perception/select.hpp"

namespace naograsp::perception {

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

/// Runs all stages. Expected failures come back as a status with "stage <name>: <why>".
Result<PerceptionResult> runPipeline(const Cloud& cloud, const PerceptionConfig& config);

}  // namespace naograsp::perception
