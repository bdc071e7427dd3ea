#include "naograsp/planning/spatial_grid.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

namespace naograsp::planning {

namespace {
constexpr std::int64_t kDenseLimit = std::int64_t{1} << 22;  // cells; above this a level is hashed
constexpr int kHashBits = 20;

inline double sqDist(const double* a, const double* b, int dim) {
  double s = 0.0;
  for (int i = 0; i < dim; ++i) {
    const double d = a[i] - b[i];
    s += d * d;
  }
  return s;
}
}  // namespace

SpatialGrid::SpatialGrid(int dim, const double* low, const double* high, double cell)
    : dim_(dim), gdim_(std::min(dim, kMaxGridDims)) {
  assert(dim >= 1 && dim <= 7 && cell > 0.0);
  for (int i = 0; i < dim_; ++i) {
    low_[i] = low[i];
    high_[i] = high[i];
  }
  // Levels double the cell until every axis has at most two cells.
  for (double c = cell;; c *= 2.0) {
    Level lv;
    lv.cell = c;
    std::int64_t total = 1;
    int widest = 1;
    for (int i = 0; i < gdim_; ++i) {
      const double n = std::ceil((high[i] - low[i]) / c);
      lv.ncell[i] = static_cast<int>(std::clamp(n, 1.0, 1.0e9));
      widest = std::max(widest, lv.ncell[i]);
      total = std::min<std::int64_t>(total * lv.ncell[i], std::int64_t{1} << 62);
    }
    lv.dense = total <= kDenseLimit;
    lv.head.assign(lv.dense ? static_cast<std::size_t>(total) : (std::size_t{1} << kHashBits), -1);
    lv.next.reserve(512);
    lv.key.reserve(512);
    levels_.push_back(std::move(lv));
    if (widest <= 2) break;
  }
}

void SpatialGrid::cellOf(const Level& lv, const double* x, int* c) const {
  for (int i = 0; i < gdim_; ++i) {
    const double f = std::floor((x[i] - low_[i]) / lv.cell);
    c[i] = static_cast<int>(std::clamp(f, 0.0, static_cast<double>(lv.ncell[i] - 1)));
  }
}

std::int64_t SpatialGrid::cellKey(const Level& lv, const int* c) const {
  std::int64_t k = 0;
  for (int i = gdim_ - 1; i >= 0; --i) k = k * lv.ncell[i] + c[i];
  return k;
}

std::uint32_t SpatialGrid::bucketOf(const Level& lv, std::int64_t key) const {
  if (lv.dense) return static_cast<std::uint32_t>(key);
  const std::uint64_t h = static_cast<std::uint64_t>(key) * 0x9E3779B97F4A7C15ull;  // Fibonacci hashing
  return static_cast<std::uint32_t>(h >> (64 - kHashBits));
}

void SpatialGrid::reserve(std::size_t n) {
  for (Level& lv : levels_) {
    lv.next.reserve(n);
    lv.key.reserve(n);
  }
}

void SpatialGrid::insert(int id, const double* x) {
  assert(id == size_);
  (void)id;
  int c[kMaxGridDims];
  for (Level& lv : levels_) {
    cellOf(lv, x, c);
    const std::int64_t key = cellKey(lv, c);
    const std::uint32_t b = bucketOf(lv, key);
    lv.next.push_back(lv.head[b]);
    lv.key.push_back(key);
    lv.head[b] = size_;
  }
  ++size_;
}

void SpatialGrid::near(const double* points, const double* x, double r, std::vector<int>& out) const {
  out.clear();
  if (size_ == 0) return;
  const Level& lv = levels_.front();
  int lo[kMaxGridDims], hi[kMaxGridDims], c[kMaxGridDims];
  for (int i = 0; i < gdim_; ++i) {
    const double top = static_cast<double>(lv.ncell[i] - 1);
    lo[i] = static_cast<int>(std::clamp(std::floor((x[i] - r - low_[i]) / lv.cell), 0.0, top));
    hi[i] = static_cast<int>(std::clamp(std::floor((x[i] + r - low_[i]) / lv.cell), 0.0, top));
    c[i] = lo[i];
  }
  const double r2 = r * r;
  for (;;) {
    const std::int64_t key = cellKey(lv, c);
    for (int id = lv.head[bucketOf(lv, key)]; id >= 0; id = lv.next[id]) {
      if (!lv.dense && lv.key[id] != key) continue;  // another cell hashed into this bucket
      if (sqDist(points + static_cast<std::size_t>(id) * dim_, x, dim_) <= r2) out.push_back(id);
    }
    int i = 0;
    while (i < gdim_ && ++c[i] > hi[i]) {
      c[i] = lo[i];
      ++i;
    }
    if (i == gdim_) break;
  }
}

int SpatialGrid::nearest(const double* points, const double* x) const {
  if (size_ == 0) return -1;
  int best = -1;
  double best_d2 = std::numeric_limits<double>::infinity();
  // Scans one cell's list; a dense level has no hash collisions, so its key check is skipped.
  auto scan = [&](const Level& lv, const int* c) {
    const std::int64_t key = cellKey(lv, c);
    for (int id = lv.head[bucketOf(lv, key)]; id >= 0; id = lv.next[id]) {
      if (!lv.dense && lv.key[id] != key) continue;
      const double d2 = sqDist(points + static_cast<std::size_t>(id) * dim_, x, dim_);
      if (d2 < best_d2 || (d2 == best_d2 && id < best)) {
        best_d2 = d2;
        best = id;
      }
    }
  };
  for (const Level& lv : levels_) {
    int c0[kMaxGridDims], lo[kMaxGridDims], hi[kMaxGridDims], c[kMaxGridDims];
    cellOf(lv, x, c0);
    // The query's own cell first, then the ring around it (the block c0 +- 1, clamped to the grid),
    // skipping ring cells whose box is farther than the best point so far.
    scan(lv, c0);
    for (int i = 0; i < gdim_; ++i) {
      lo[i] = std::max(c0[i] - 1, 0);
      hi[i] = std::min(c0[i] + 1, lv.ncell[i] - 1);
      c[i] = lo[i];
    }
    for (;;) {
      double box2 = 0.0;
      bool own = true;
      for (int i = 0; i < gdim_; ++i) {
        double g = 0.0;
        if (c[i] < c0[i]) g = x[i] - (low_[i] + (c[i] + 1) * lv.cell);
        else if (c[i] > c0[i]) g = low_[i] + c[i] * lv.cell - x[i];
        own = own && c[i] == c0[i];
        if (g > 0.0) box2 += g * g;
      }
      if (!own && box2 <= best_d2) scan(lv, c);
      int i = 0;
      while (i < gdim_ && ++c[i] > hi[i]) {
        c[i] = lo[i];
        ++i;
      }
      if (i == gdim_) break;
    }
    // Any unvisited point lies beyond the block along some grid axis: at least `lb` away.
    double lb = std::numeric_limits<double>::infinity();
    for (int i = 0; i < gdim_; ++i) {
      if (lo[i] > 0) lb = std::min(lb, x[i] - (low_[i] + lo[i] * lv.cell));
      if (hi[i] < lv.ncell[i] - 1) lb = std::min(lb, low_[i] + (hi[i] + 1) * lv.cell - x[i]);
    }
    if (std::isinf(lb)) return best;  // the block covers the whole grid
    if (best >= 0 && lb > 0.0 && best_d2 <= lb * lb) return best;
  }
  return best;
}

}  // namespace naograsp::planning
