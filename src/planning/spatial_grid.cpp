#include "naograsp/planning/spatial_grid.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

namespace naograsp::planning {

namespace {
constexpr std::int64_t kDenseLimit = std::int64_t{1} << 22;  // cells; above this the table is hashed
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
    : dim_(dim), gdim_(std::min(dim, kMaxGridDims)), cell_(cell) {
  assert(dim >= 1 && dim <= 7 && cell > 0.0);
  std::int64_t total = 1;
  for (int i = 0; i < dim_; ++i) {
    low_[i] = low[i];
    high_[i] = high[i];
  }
  for (int i = 0; i < gdim_; ++i) {
    const double n = std::ceil((high[i] - low[i]) / cell);
    ncell_[i] = static_cast<int>(std::clamp(n, 1.0, 1.0e6));
    total *= ncell_[i];
  }
  dense_ = total <= kDenseLimit;
  if (dense_) {
    head_.assign(static_cast<std::size_t>(total), -1);
    mask_ = 0;
  } else {
    head_.assign(std::size_t{1} << kHashBits, -1);
    mask_ = (1u << kHashBits) - 1u;
  }
}

void SpatialGrid::cellOf(const double* x, int* c) const {
  for (int i = 0; i < gdim_; ++i) {
    const double f = std::floor((x[i] - low_[i]) / cell_);
    c[i] = static_cast<int>(std::clamp(f, 0.0, static_cast<double>(ncell_[i] - 1)));
  }
}

std::int64_t SpatialGrid::cellKey(const int* c) const {
  std::int64_t k = 0;
  for (int i = gdim_ - 1; i >= 0; --i) k = k * ncell_[i] + c[i];
  return k;
}

std::uint32_t SpatialGrid::bucketOf(std::int64_t key) const {
  if (dense_) return static_cast<std::uint32_t>(key);
  std::uint64_t h = static_cast<std::uint64_t>(key) * 0x9E3779B97F4A7C15ull;  // Fibonacci hashing
  return static_cast<std::uint32_t>(h >> (64 - kHashBits)) & mask_;
}

void SpatialGrid::insert(int id, const double* x) {
  assert(id == size());
  int c[kMaxGridDims];
  cellOf(x, c);
  const std::int64_t key = cellKey(c);
  const std::uint32_t b = bucketOf(key);
  next_.push_back(head_[b]);
  key_.push_back(key);
  head_[b] = id;
}

void SpatialGrid::near(const double* points, const double* x, double r, std::vector<int>& out) const {
  out.clear();
  if (next_.empty()) return;
  int lo[kMaxGridDims], hi[kMaxGridDims], c[kMaxGridDims];
  for (int i = 0; i < gdim_; ++i) {
    lo[i] = static_cast<int>(std::clamp(std::floor((x[i] - r - low_[i]) / cell_), 0.0, double(ncell_[i] - 1)));
    hi[i] = static_cast<int>(std::clamp(std::floor((x[i] + r - low_[i]) / cell_), 0.0, double(ncell_[i] - 1)));
    c[i] = lo[i];
  }
  const double r2 = r * r;
  for (;;) {
    const std::int64_t key = cellKey(c);
    for (int id = head_[bucketOf(key)]; id >= 0; id = next_[id]) {
      if (key_[id] != key) continue;  // another cell hashed into this bucket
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
  if (next_.empty()) return -1;
  int c0[kMaxGridDims];
  cellOf(x, c0);
  int best = -1;
  double best_d2 = std::numeric_limits<double>::infinity();
  auto scanCell = [&](const int* c) {
    const std::int64_t key = cellKey(c);
    for (int id = head_[bucketOf(key)]; id >= 0; id = next_[id]) {
      if (key_[id] != key) continue;
      const double d2 = sqDist(points + static_cast<std::size_t>(id) * dim_, x, dim_);
      if (d2 < best_d2 || (d2 == best_d2 && id < best)) {
        best_d2 = d2;
        best = id;
      }
    }
  };
  // Visits the cells at Chebyshev distance exactly k from c0 (clamped to the grid): an odometer over the
  // leading axes within c0 +- k; the last axis runs over its whole range when a leading axis is at +-k,
  // otherwise only over its two ends.
  int c[kMaxGridDims];
  auto visitShell = [&](int k) {
    const int last = gdim_ - 1;
    int lo[kMaxGridDims], hi[kMaxGridDims];
    for (int i = 0; i < gdim_; ++i) {
      lo[i] = std::max(c0[i] - k, 0);
      hi[i] = std::min(c0[i] + k, ncell_[i] - 1);
      c[i] = lo[i];
    }
    for (;;) {
      bool on_shell = false;
      for (int i = 0; i < last; ++i) on_shell = on_shell || c[i] == c0[i] - k || c[i] == c0[i] + k;
      if (on_shell || k == 0) {
        for (int v = lo[last]; v <= hi[last]; ++v) {
          c[last] = v;
          scanCell(c);
        }
      } else {
        if (c0[last] - k >= 0) {
          c[last] = c0[last] - k;
          scanCell(c);
        }
        if (c0[last] + k < ncell_[last]) {
          c[last] = c0[last] + k;
          scanCell(c);
        }
      }
      int i = 0;
      while (i < last && ++c[i] > hi[i]) {
        c[i] = lo[i];
        ++i;
      }
      if (i >= last) break;
    }
  };
  for (int k = 0;; ++k) {
    visitShell(k);
    // Any unvisited point lies beyond the block of cells c0 +- k along some grid axis.
    double lb = std::numeric_limits<double>::infinity();
    for (int i = 0; i < gdim_; ++i) {
      if (c0[i] - k > 0) lb = std::min(lb, x[i] - (low_[i] + (c0[i] - k) * cell_));
      if (c0[i] + k < ncell_[i] - 1) lb = std::min(lb, low_[i] + (c0[i] + k + 1) * cell_ - x[i]);
    }
    if (std::isinf(lb)) break;  // the block covers the whole grid
    if (best >= 0 && lb > 0.0 && best_d2 <= lb * lb) break;
  }
  return best;
}

}  // namespace naograsp::planning
