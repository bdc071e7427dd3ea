#pragma once
// Internal to src/perception: the sorted hash grid the unorganized-cloud stages share (voxel filter,
// outliers, clustering, growth).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "naograsp/perception/cloud.hpp"

namespace naograsp::perception::detail {

// Cells of size `cell` over the points `idx`, sorted by key so that a cell's members are contiguous.
class GridIndex {
 public:
  GridIndex(const Cloud& c, const std::vector<int>& idx, double cell) : inv_(1.0 / cell) {
    entries_.reserve(idx.size());
    for (int i : idx) entries_.push_back({key(c.xyz[i].x, c.xyz[i].y, c.xyz[i].z), i});
    std::sort(entries_.begin(), entries_.end());
  }
  // Calls f(j) for every point j in the 27 cells around p.
  template <class F>
  void forNeighbours(const Xyz& p, F&& f) const {
    const std::int64_t cx = coord(p.x), cy = coord(p.y), cz = coord(p.z);
    for (std::int64_t dx = -1; dx <= 1; ++dx)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dz = -1; dz <= 1; ++dz) {
          const std::uint64_t k = pack(cx + dx, cy + dy, cz + dz);
          auto it = std::lower_bound(entries_.begin(), entries_.end(), Entry{k, std::numeric_limits<int>::min()});
          for (; it != entries_.end() && it->key == k; ++it) f(it->index);
        }
  }
  struct Entry {
    std::uint64_t key;
    int index;
    bool operator<(const Entry& o) const { return key < o.key || (key == o.key && index < o.index); }
  };
  const std::vector<Entry>& entries() const { return entries_; }

 private:
  // Clamped before the cast (a far or huge coordinate must not overflow; the exact distance test decides).
  std::int64_t coord(float v) const {
    return static_cast<std::int64_t>(std::clamp(std::floor(double(v) * inv_), -4.0e18, 4.0e18));
  }
  static std::uint64_t pack(std::int64_t x, std::int64_t y, std::int64_t z) {
    const std::uint64_t m = (1u << 21) - 1;
    return ((std::uint64_t(x) & m) << 42) | ((std::uint64_t(y) & m) << 21) | (std::uint64_t(z) & m);
  }
  std::uint64_t key(float x, float y, float z) const { return pack(coord(x), coord(y), coord(z)); }
  double inv_;
  std::vector<Entry> entries_;
};

}  // namespace naograsp::perception::detail
