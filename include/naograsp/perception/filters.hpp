#pragma once
/// \file The point filters of the perception pipeline (paper section II.E): NaN removal, crop box, voxel grid
/// and statistical outlier removal. Each takes the indices still in play and returns those it keeps (indices
/// into the cloud, which itself is never copied, so organized clouds stay organized).

#include <array>
#include <vector>

#include "naograsp/perception/cloud.hpp"

namespace naograsp::perception {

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

/// Stage 1: indices of the finite points (the cloud itself stays organized).
std::vector<int> removeNaN(const Cloud& cloud);
/// Stage 2: the indices of `idx` inside the crop box (all of them when disabled).
std::vector<int> cropBox(const Cloud& cloud, const std::vector<int>& idx, const CropParams& p);
/// Stage 3: one representative index per occupied voxel (the point nearest the voxel centroid).
std::vector<int> voxelGrid(const Cloud& cloud, const std::vector<int>& idx, const VoxelParams& p);
/// Stage 6: statistical outlier removal over `idx` (pixel window when organized, hash grid otherwise).
std::vector<int> removeOutliers(const Cloud& cloud, const std::vector<int>& idx, const OutlierParams& p);

}  // namespace naograsp::perception
