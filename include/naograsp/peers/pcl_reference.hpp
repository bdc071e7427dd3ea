#pragma once
/// \file PCL used as the reference peer (tests cross-check against it, the benchmark times it beside our
/// pipeline), in the peers module: measured beside ours, not part of the library. Our types only in this
/// header; PCL stays inside src/peers/pcl_reference.cpp.

#include <memory>
#include <string>
#include <vector>

#include "naograsp/perception/cloud.hpp"

namespace naograsp::peers {

using perception::Cloud;

/// Loads `path` with pcl::io::loadPCDFile as PointXYZRGBA (labels as PointXYZRGBL when `with_label`).
/// Throws IoError when PCL fails.
Cloud loadPcdWithPcl(const std::string& path, bool with_label = false);

/// Per-stage result of the stock PCL tutorial pipeline (removeNaNFromPointCloud, VoxelGrid, SACSegmentation
/// plane, ExtractIndices, EuclideanClusterExtraction with a k-d tree).
struct PclTutorialResult {
  double plane[4] = {0, 0, 0, 0};        ///< ax + by + cz + d = 0 as PCL returns it (sign not normalised).
  std::size_t filtered_points = 0;       ///< Points after the voxel grid.
  std::size_t plane_inliers = 0;         ///< Inliers of the plane among the filtered points.
  std::vector<std::size_t> cluster_sizes;  ///< Sizes of the Euclidean clusters, largest first.
  double ms_remove_nan = 0, ms_voxel = 0, ms_plane = 0, ms_extract = 0, ms_cluster = 0;  ///< Stage times.
};

/// Parameters of the tutorial pipeline (defaults: the PCL cluster_extraction tutorial with a 1 cm leaf and
/// 2 cm cluster tolerance).
struct PclTutorialParams {
  double leaf_size_m = 0.01;           ///< VoxelGrid leaf (<= 0: no voxel grid).
  double plane_threshold_m = 0.01;     ///< SAC distance threshold.
  int plane_iterations = 100;          ///< SAC max iterations.
  double cluster_tolerance_m = 0.02;   ///< Euclidean cluster tolerance.
  int min_cluster_size = 100;          ///< Smallest cluster kept.
  int max_cluster_size = 25000;        ///< Largest cluster kept (tutorial value).
};

/// A cloud held in PCL's own type (pcl::PointCloud<PointXYZRGBA>, opaque here), made once: what a PCL
/// user has in hand after pcl::io::loadPCDFile. The benchmark times the tutorial pipeline on it, so the
/// timed stages never include our conversion or its fresh, never-touched memory (converting inside the
/// timed call made removeNaNFromPointCloud look 10-25x slower than in a standalone PCL program).
class PclCloud {
 public:
  /// Converts `in` (NaN points kept, is_dense = false when any is NaN, as loadPCDFile sets it).
  explicit PclCloud(const Cloud& in);
  /// pcl::io::loadPCDFile as PointXYZRGBA. Throws IoError when PCL fails.
  static PclCloud load(const std::string& path);
  std::size_t size() const;
  bool isDense() const;
  struct Impl;
  std::shared_ptr<const Impl> impl;  ///< The PCL cloud.

 private:
  PclCloud() = default;
};

/// Runs the tutorial pipeline on `in` (each stage timed as in bench/pcl_tutorial_standalone.cpp).
PclTutorialResult runPclTutorialPipeline(const PclCloud& in, const PclTutorialParams& params = {});
/// As above on a conversion of `in` (conversion not timed; convert once with PclCloud when timing).
PclTutorialResult runPclTutorialPipeline(const Cloud& in, const PclTutorialParams& params = {});

}  // namespace naograsp::peers
