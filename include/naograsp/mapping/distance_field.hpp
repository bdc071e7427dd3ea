#pragma once
/// \file A dense distance field over an axis-aligned region of the occupancy map, for O(1) sphere tests.
/// The field stores, per cell, a lower bound on the distance from ANY point of that cell to the nearest
/// occupied voxel (the exact cube-to-cube distance), so a sphere whose centre lies in a cell with value
/// greater than its radius cannot touch an occupied voxel. Computed as the exact squared Euclidean distance
/// transform of Felzenszwalb & Huttenlocher ("Distance transforms of sampled functions", Theory of
/// Computing 8, 2012) applied to the occupancy dilated by one cell (a 3x3x3 cube): min over the cube of a
/// squared distance is separable per axis, and dilating by one cell turns centre-to-centre distance into
/// cell-to-cell gap distance.

#include <cstddef>
#include <cstdint>
#include <vector>

#include "naograsp/core/memory.hpp"
#include "naograsp/core/types.hpp"

namespace naograsp::mapping {

class OccupancyMap;

/// Settings of a distance field.
struct DistanceFieldParams {
  Vec3 min_m = Vec3::Constant(-0.5);  ///< Region of interest, torso frame (grown to the voxel grid).
  Vec3 max_m = Vec3::Constant(0.5);
  /// Field cells per map voxel edge (1..4): 2 halves the slack of the bound at 8x the memory.
  int subdivision = 2;
};

/// Distance lower bounds on a regular grid aligned with the map's voxels. Immutable after construction;
/// queries are thread-safe. Points outside the grid get distance 0 (conservative: "maybe in collision").
class DistanceField {
 public:
  /// Builds the field over `params`' region from the map's occupied leaves. Occupied space outside the
  /// region is ignored, so the region must contain every point queried plus the largest radius queried
  /// (callers grow it; ArmStateChecker does). Throws ConfigError if the region is empty or larger than
  /// 2^28 cells, or subdivision is outside 1..4.
  DistanceField(const OccupancyMap& map, const DistanceFieldParams& params);

  /// Lower bound on the distance (m) from `p` to the nearest occupied voxel; 0 inside or next to one, and
  /// outside the grid. O(1).
  double lowerBound(const Vec3& p) const {
    const double fx = (p.x() - origin_.x()) * inv_cell_, fy = (p.y() - origin_.y()) * inv_cell_,
                 fz = (p.z() - origin_.z()) * inv_cell_;
    // One unsigned compare per axis also rejects negative (and NaN-converted) indices.
    const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy), iz = static_cast<std::int64_t>(fz);
    if (!(fx >= 0 && fy >= 0 && fz >= 0) || ix >= nx_ || iy >= ny_ || iz >= nz_) return 0.0;
    return dist_[static_cast<std::size_t>((iz * ny_ + iy) * nx_ + ix)];
  }
  /// True when a sphere of radius `r` centred at `p` certainly touches no occupied voxel.
  bool sphereFree(const Vec3& p, double r) const { return lowerBound(p) > r; }

  /// Grid origin (corner of cell 0,0,0), cell size (m) and cell counts.
  const Vec3& origin() const { return origin_; }
  double cellSize() const { return cell_; }
  std::int64_t nx() const { return nx_; }
  std::int64_t ny() const { return ny_; }
  std::int64_t nz() const { return nz_; }
  /// The map's occupied voxels over the grid's region, at the map's resolution (the field's grid has
  /// `subdivision` cells per voxel edge): voxel (i, j, k) is the cube of edge voxelSize() with its low
  /// corner at origin() + voxelSize() * (i, j, k). False outside the region. For exact tests of the few
  /// spheres the field's bound cannot decide.
  bool voxelOccupied(std::int64_t i, std::int64_t j, std::int64_t k) const {
    if (i < 0 || j < 0 || k < 0 || i >= vnx_ || j >= vny_ || k >= vnz_) return false;
    return vox_[static_cast<std::size_t>((k * vny_ + j) * vnx_ + i)] != 0;
  }
  double voxelSize() const { return voxel_; }
  std::int64_t voxelsX() const { return vnx_; }
  std::int64_t voxelsY() const { return vny_; }
  std::int64_t voxelsZ() const { return vnz_; }
  /// Number of occupied cells (before dilation) found in the region.
  std::size_t occupiedCells() const { return occupied_cells_; }
  /// Memory used by the distances (bytes).
  std::size_t memoryBytes() const { return dist_.size() * sizeof(float); }

 private:
  Vec3 origin_;
  double cell_ = 0, inv_cell_ = 0;
  std::int64_t nx_ = 0, ny_ = 0, nz_ = 0;
  std::size_t occupied_cells_ = 0;
  std::vector<float, LargeAllocator<float>> dist_;
  double voxel_ = 0;
  std::int64_t vnx_ = 0, vny_ = 0, vnz_ = 0;
  std::vector<std::uint8_t> vox_;
};

}  // namespace naograsp::mapping
