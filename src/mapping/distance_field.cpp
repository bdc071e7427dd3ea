// The dense distance field: occupancy from the octree, one-cell dilation, separable exact squared EDT.
#include "naograsp/mapping/distance_field.hpp"

#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "naograsp/core/error.hpp"
#include "naograsp/mapping/occupancy_map.hpp"

namespace naograsp::mapping {

namespace detail {

void squaredDistance1d(float* f, std::int64_t n, std::int64_t stride, float* d, std::int64_t* v, float* z) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  // Lower envelope of the parabolas (q - v)^2 + f(v) over the sites with finite f.
  std::int64_t k = -1;
  for (std::int64_t q = 0; q < n; ++q) {
    const float fq = f[q * stride];
    if (!(fq < kInf)) continue;
    if (k < 0) {
      k = 0;
      v[0] = q;
      z[0] = -kInf;
      z[1] = kInf;
      continue;
    }
    // z[0] = -inf, so the envelope never empties.
    float s;
    for (;;) {
      const std::int64_t p = v[k];
      s = ((fq + float(q) * float(q)) - (f[p * stride] + float(p) * float(p))) / (2.0f * float(q - p));
      if (s > z[k]) break;
      --k;
    }
    ++k;
    v[k] = q;
    z[k] = s;
    z[k + 1] = kInf;
  }
  if (k < 0) return;  // no site on this line: all stay infinite
  std::int64_t j = 0;
  for (std::int64_t q = 0; q < n; ++q) {
    while (z[j + 1] < float(q)) ++j;
    const float dq = float(q - v[j]);
    d[q] = dq * dq + f[v[j] * stride];
  }
  for (std::int64_t q = 0; q < n; ++q) f[q * stride] = d[q];
}

}  // namespace detail

DistanceField::DistanceField(const OccupancyMap& map, const DistanceFieldParams& params) {
  if (params.subdivision < 1 || params.subdivision > 4)
    throw ConfigError("distance field: subdivision = " + std::to_string(params.subdivision) + " (must be 1..4)");
  if (!params.min_m.allFinite() || !params.max_m.allFinite() || (params.max_m.array() <= params.min_m.array()).any())
    throw ConfigError("distance field: region is empty or not finite (need max > min on every axis)");
  const auto* tree = map.octree();
  const double res = tree->getResolution();
  cell_ = res / params.subdivision;
  inv_cell_ = 1.0 / cell_;
  // Align the grid with the voxel boundaries (voxel i spans [i res, (i + 1) res)).
  Vec3 lo, hi;
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::floor(params.min_m[a] / res) * res;
    hi[a] = std::ceil(params.max_m[a] / res) * res;
  }
  origin_ = lo;
  nx_ = std::llround((hi.x() - lo.x()) * inv_cell_);
  ny_ = std::llround((hi.y() - lo.y()) * inv_cell_);
  nz_ = std::llround((hi.z() - lo.z()) * inv_cell_);
  const std::int64_t n = nx_ * ny_ * nz_;
  if (n <= 0 || n > (std::int64_t(1) << 28))
    throw ConfigError("distance field: region of " + std::to_string(nx_) + " x " + std::to_string(ny_) + " x " +
                      std::to_string(nz_) + " cells (must be 1 .. 2^28)");

  constexpr float kInf = std::numeric_limits<float>::infinity();
  auto idx = [&](std::int64_t x, std::int64_t y, std::int64_t z) { return static_cast<std::size_t>((z * ny_ + y) * nx_ + x); };
  // The field starts as the occupancy dilated by one cell (a 3x3x3 cube): 0 at the sites, infinity elsewhere.
  // The occupied cells' cubes are written directly (the map is sparse: far fewer writes than separable
  // passes over the whole grid, the same set of sites).
  dist_.assign(static_cast<std::size_t>(n), kInf);
  std::vector<std::uint8_t> occ(static_cast<std::size_t>(n), 0);
  const octomap::point3d bmin(float(lo.x()), float(lo.y()), float(lo.z())), bmax(float(hi.x()), float(hi.y()), float(hi.z()));
  for (auto it = tree->begin_leafs_bbx(bmin, bmax), end = tree->end_leafs_bbx(); it != end; ++it) {
    if (!tree->isNodeOccupied(*it)) continue;
    const double h = it.getSize() / 2;
    const Vec3 c(it.getX(), it.getY(), it.getZ());
    std::int64_t a0[3], a1[3];
    for (int a = 0; a < 3; ++a) {
      const std::int64_t na = a == 0 ? nx_ : (a == 1 ? ny_ : nz_);
      // Cells fully inside the leaf's cube (the grid is aligned, so these tile it exactly).
      a0[a] = std::max<std::int64_t>(0, std::llround((c[a] - h - lo[a]) * inv_cell_));
      a1[a] = std::min<std::int64_t>(na, std::llround((c[a] + h - lo[a]) * inv_cell_));
    }
    for (std::int64_t z = a0[2]; z < a1[2]; ++z)
      for (std::int64_t y = a0[1]; y < a1[1]; ++y)
        for (std::int64_t x = a0[0]; x < a1[0]; ++x) {
          std::uint8_t& o = occ[idx(x, y, z)];
          if (o) continue;
          ++occupied_cells_;
          o = 1;
          for (std::int64_t dz = std::max<std::int64_t>(0, z - 1); dz <= std::min(nz_ - 1, z + 1); ++dz)
            for (std::int64_t dy = std::max<std::int64_t>(0, y - 1); dy <= std::min(ny_ - 1, y + 1); ++dy)
              for (std::int64_t dx = std::max<std::int64_t>(0, x - 1); dx <= std::min(nx_ - 1, x + 1); ++dx)
                dist_[idx(dx, dy, dz)] = 0.0f;
        }
  }

  const std::int64_t m = std::max({nx_, ny_, nz_});
  std::vector<float> d(static_cast<std::size_t>(m)), zz(static_cast<std::size_t>(m + 1));
  std::vector<std::int64_t> v(static_cast<std::size_t>(m));
  float* f = dist_.data();
  for (std::int64_t z = 0; z < nz_; ++z)
    for (std::int64_t y = 0; y < ny_; ++y) detail::squaredDistance1d(f + idx(0, y, z), nx_, 1, d.data(), v.data(), zz.data());
  for (std::int64_t z = 0; z < nz_; ++z)
    for (std::int64_t x = 0; x < nx_; ++x) detail::squaredDistance1d(f + idx(x, 0, z), ny_, nx_, d.data(), v.data(), zz.data());
  for (std::int64_t y = 0; y < ny_; ++y)
    for (std::int64_t x = 0; x < nx_; ++x)
      detail::squaredDistance1d(f + idx(x, y, 0), nz_, nx_ * ny_, d.data(), v.data(), zz.data());

  // Squared cell units to metres. With no occupied cell at all the field stays infinite (free everywhere).
  for (float& x : dist_) x = std::isfinite(x) ? static_cast<float>(std::sqrt(double(x)) * cell_) : kInf;
}

}  // namespace naograsp::mapping
