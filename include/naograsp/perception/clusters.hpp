#pragma once
/// \file Euclidean clustering (Rusu 2009): points closer than a tolerance are connected. Organized clouds use
/// the pixel window as the neighbourhood (no search structure), unorganized ones a sorted hash grid.

#include <vector>

#include "naograsp/perception/cloud.hpp"

namespace naograsp::perception {

/// Euclidean clustering parameters.
struct ClusterParams {
  double tolerance_m = 0.02;
  int window_px = 1;        ///< Organized: neighbour pixels within this Chebyshev distance.
  int min_points = 30;
  int max_points = 1000000;
};

/// Stage 9: Euclidean clusters of `idx` (each in ascending index order), largest first, ties by first index.
std::vector<std::vector<int>> euclideanClusters(const Cloud& cloud, const std::vector<int>& idx,
                                                const ClusterParams& p);

}  // namespace naograsp::perception
