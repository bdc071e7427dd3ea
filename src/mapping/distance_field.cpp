// The dense distance field: occupancy from the octree, one-cell dilation, separable exact squared EDT.
#include "naograsp/mapping/distance_field.hpp"
#include "mapping/distance_transform.hpp"

#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <new>

#include "naograsp/core/error.hpp"
#include "naograsp/core/memory.hpp"
#include "naograsp/mapping/occupancy_map.hpp"

namespace naograsp::mapping {

namespace detail {


namespace {

// Lower envelope of the parabolas (pos(t) - x)^2 + val(t) over the sites t < count with finite val (Felzenszwalb
// and Huttenlocher): v[0..k] the sites of its pieces (as t), z[0..k+1] their boundaries. Returns k (-1: no
// site).
template <class Pos, class Val>
std::int64_t lowerEnvelope(std::int64_t count, const Pos& pos, const Val& val, std::int64_t* v, float* z) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  std::int64_t k = -1;
  for (std::int64_t t = 0; t < count; ++t) {
    const float fq = val(t);
    if (!(fq < kInf)) continue;
    const std::int64_t q = pos(t);
    if (k < 0) {
      k = 0;
      v[0] = t;
      z[0] = -kInf;
      z[1] = kInf;
      continue;
    }
    // z[0] = -inf, so the envelope never empties.
    float s;
    for (;;) {
      const std::int64_t p = pos(v[k]);
      s = ((fq + float(q) * float(q)) - (val(v[k]) + float(p) * float(p))) / (2.0f * float(q - p));
      if (s > z[k]) break;
      --k;
    }
    ++k;
    v[k] = t;
    z[k] = s;
    z[k + 1] = kInf;
  }
  return k;
}

}  // namespace

void squaredDistance1d(float* f, std::int64_t n, std::int64_t stride, float* d, std::int64_t* v, float* z) {
  const auto pos = [](std::int64_t t) { return t; };
  const auto val = [&](std::int64_t t) { return f[t * stride]; };
  if (lowerEnvelope(n, pos, val, v, z) < 0) return;  // no site on this line: all stay infinite
  std::int64_t j = 0;
  for (std::int64_t q = 0; q < n; ++q) {
    while (z[j + 1] < float(q)) ++j;
    const float dq = float(q - v[j]);
    d[q] = dq * dq + f[v[j] * stride];
  }
  for (std::int64_t q = 0; q < n; ++q) f[q * stride] = d[q];
}

void squaredDistanceSparse1d(const std::int64_t* pos, const float* val, std::int64_t count, std::int64_t n, float* out,
                             std::int64_t out_stride, std::int64_t* v, float* z) {
  // squaredDistance1d's lower envelope over the given sites only (v holds indices into pos and val).
  const auto at = [&](std::int64_t t) { return pos[t]; };
  const auto value = [&](std::int64_t t) { return val[t]; };
  if (lowerEnvelope(count, at, value, v, z) < 0) {
    for (std::int64_t q = 0; q < n; ++q) out[q * out_stride] = std::numeric_limits<float>::infinity();
    return;
  }
  std::int64_t j = 0;
  for (std::int64_t q = 0; q < n; ++q) {
    while (z[j + 1] < float(q)) ++j;
    const float dq = float(q - pos[v[j]]);
    out[q * out_stride] = dq * dq + val[v[j]];
  }
}

void squaredDistanceToSites1d(float* f, std::int64_t n) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  // Forward: distance to the nearest site at or before q; backward: the nearest at or after. Integers below
  // 2^24, so their squares as floats are what the lower envelope gives on a 0 / infinity line.
  std::int64_t last = -1;
  for (std::int64_t q = 0; q < n; ++q) {
    if (f[q] == 0.0f) last = q;
    else f[q] = last < 0 ? kInf : float((q - last) * (q - last));
  }
  if (last < 0) return;  // no site: all infinite
  last = -1;
  for (std::int64_t q = n - 1; q >= 0; --q) {
    if (f[q] == 0.0f) {
      last = q;
      continue;
    }
    if (last < 0) continue;
    const float b = float((last - q) * (last - q));
    if (b < f[q]) f[q] = b;
  }
}

}  // namespace detail

namespace {

/// Calls fn(centre, edge) for every occupied leaf whose cube meets the box [lo, hi] (and possibly a few more
/// next to it). Subtrees are skipped as FCL's octree collision skips them: an inner node holds the largest
/// occupancy below it, so one under the threshold has no occupied leaf (free and unknown space is never
/// walked, unlike OctoMap's leaf iterator, which visits every free leaf in the box).
template <typename Fn>
void forEachOccupiedLeaf(const octomap::OcTree& tree, const Vec3& lo, const Vec3& hi, Fn&& fn) {
  const octomap::OcTreeNode* root = tree.getRoot();
  if (!root) return;
  const unsigned depth_max = tree.getTreeDepth();
  const octomap::key_type max_val = static_cast<octomap::key_type>(1u << (depth_max - 1));
  struct Item {
    const octomap::OcTreeNode* node;
    octomap::OcTreeKey key;
    unsigned depth;
  };
  std::vector<Item> stack{{root, octomap::OcTreeKey(max_val, max_val, max_val), 0}};
  while (!stack.empty()) {
    const Item top = stack.back();
    stack.pop_back();
    if (!tree.isNodeOccupied(top.node)) continue;
    const double size = tree.getNodeSize(top.depth);
    const Vec3 c(tree.keyToCoord(top.key[0], top.depth), tree.keyToCoord(top.key[1], top.depth),
                 tree.keyToCoord(top.key[2], top.depth));
    // A little slack: a leaf touching the box is passed on (the caller clips to its grid).
    const double h = size / 2 + 1e-9;
    if ((c.array() + h < lo.array()).any() || (c.array() - h > hi.array()).any()) continue;
    if (top.depth == depth_max || !tree.nodeHasChildren(top.node)) {
      fn(c, size);
      continue;
    }
    const octomap::key_type offset = static_cast<octomap::key_type>(max_val >> (top.depth + 1));
    for (int i = 7; i >= 0; --i) {
      if (!tree.nodeChildExists(top.node, static_cast<unsigned>(i))) continue;
      Item child{tree.getNodeChild(top.node, static_cast<unsigned>(i)), {}, top.depth + 1};
      octomap::computeChildKey(static_cast<unsigned>(i), offset, top.key, child.key);
      stack.push_back(child);
    }
  }
}

}  // namespace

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
  std::vector<std::uint8_t, LargeAllocator<std::uint8_t>> occ(static_cast<std::size_t>(n), 0);
  voxel_ = res;
  vnx_ = nx_ / params.subdivision;
  vny_ = ny_ / params.subdivision;
  vnz_ = nz_ / params.subdivision;
  vox_.assign(static_cast<std::size_t>(vnx_ * vny_ * vnz_), 0);
  // The x and y passes leave a z plane without sites infinite: such planes are skipped.
  std::vector<std::uint8_t> plane_has_site(static_cast<std::size_t>(nz_), 0);
  forEachOccupiedLeaf(*tree, lo, hi, [&](const Vec3& c, double size) {
    const double h = size / 2;
    {
      std::int64_t v0[3], v1[3];
      for (int a = 0; a < 3; ++a) {
        const std::int64_t na = a == 0 ? vnx_ : (a == 1 ? vny_ : vnz_);
        v0[a] = std::max<std::int64_t>(0, std::llround((c[a] - h - lo[a]) / res));
        v1[a] = std::min<std::int64_t>(na, std::llround((c[a] + h - lo[a]) / res));
      }
      for (std::int64_t z = v0[2]; z < v1[2]; ++z)
        for (std::int64_t y = v0[1]; y < v1[1]; ++y)
          for (std::int64_t x = v0[0]; x < v1[0]; ++x) vox_[static_cast<std::size_t>((z * vny_ + y) * vnx_ + x)] = 1;
    }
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
            plane_has_site[static_cast<std::size_t>(dz)] = 1;
          for (std::int64_t dz = std::max<std::int64_t>(0, z - 1); dz <= std::min(nz_ - 1, z + 1); ++dz)
            for (std::int64_t dy = std::max<std::int64_t>(0, y - 1); dy <= std::min(ny_ - 1, y + 1); ++dy)
              for (std::int64_t dx = std::max<std::int64_t>(0, x - 1); dx <= std::min(nx_ - 1, x + 1); ++dx)
                dist_[idx(dx, dy, dz)] = 0.0f;
        }
  });

  const std::int64_t m = std::max({nx_, ny_, nz_});
  std::vector<float> d(static_cast<std::size_t>(m)), zz(static_cast<std::size_t>(m + 1));
  std::vector<std::int64_t> v(static_cast<std::size_t>(m));
  float* f = dist_.data();
  for (std::int64_t z = 0; z < nz_; ++z) {
    if (!plane_has_site[static_cast<std::size_t>(z)]) continue;
    for (std::int64_t y = 0; y < ny_; ++y) detail::squaredDistanceToSites1d(f + idx(0, y, z), nx_);
    for (std::int64_t x = 0; x < nx_; ++x) detail::squaredDistance1d(f + idx(x, 0, z), ny_, nx_, d.data(), v.data(), zz.data());
  }
  // The z pass. Planes without sites are still infinite after the x and y passes, so every z line has its
  // finite values (its sites for this pass) only in the planes with sites: the lower envelope is built from
  // those values alone, in z order (the same sites, in the same order, with the same arithmetic as a scan
  // of the whole line: the same result), and evaluated along the whole line. One xz slice at a time: the
  // site planes' rows are read contiguously, and the results, converted to metres, are written to a
  // buffer whose rows are copied back.
  // Squared cell units to metres. With no occupied cell at all the field stays infinite (free everywhere).
  // The squared distances are sums of squared integers (exact in float up to 2^24), so a table of their
  // square roots gives the same values as computing each one.
  const std::int64_t max_sq = nx_ * nx_ + ny_ * ny_ + nz_ * nz_;
  std::vector<float> root_of;
  if (max_sq < (std::int64_t(1) << 24)) {
    root_of.resize(static_cast<std::size_t>(max_sq + 1));
    for (std::int64_t k = 0; k <= max_sq; ++k)
      root_of[static_cast<std::size_t>(k)] = static_cast<float>(std::sqrt(double(k)) * cell_);
  }
  const auto roots = static_cast<std::int64_t>(root_of.size());
  auto toMetres = [&](float x) {
    if (!std::isfinite(x)) return x;
    const auto k = static_cast<std::int64_t>(x);
    return k >= 0 && k < roots && float(k) == x ? root_of[static_cast<std::size_t>(k)]
                                                : static_cast<float>(std::sqrt(double(x)) * cell_);
  };
  std::vector<std::int64_t> site_planes;
  for (std::int64_t z = 0; z < nz_; ++z)
    if (plane_has_site[static_cast<std::size_t>(z)]) site_planes.push_back(z);
  const auto ns = static_cast<std::int64_t>(site_planes.size());
  std::vector<float> rows(static_cast<std::size_t>(ns * nx_)), line(static_cast<std::size_t>(ns)),
      out(static_cast<std::size_t>(nx_ * nz_));
  for (std::int64_t y = 0; ns > 0 && y < ny_; ++y) {
    for (std::int64_t k = 0; k < ns; ++k)
      std::copy_n(f + idx(0, y, site_planes[static_cast<std::size_t>(k)]), nx_, rows.data() + k * nx_);
    for (std::int64_t x = 0; x < nx_; ++x) {
      for (std::int64_t k = 0; k < ns; ++k) line[static_cast<std::size_t>(k)] = rows[static_cast<std::size_t>(k * nx_ + x)];
      detail::squaredDistanceSparse1d(site_planes.data(), line.data(), ns, nz_, out.data() + x, nx_, v.data(), zz.data());
    }
    for (std::int64_t z = 0; z < nz_; ++z) {
      float* row = f + idx(0, y, z);
      const float* o = out.data() + z * nx_;
      for (std::int64_t x = 0; x < nx_; ++x) row[x] = toMetres(o[x]);
    }
  }
}

}  // namespace naograsp::mapping
