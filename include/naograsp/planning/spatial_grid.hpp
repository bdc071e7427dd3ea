#pragma once
/// \file The improved RRT*'s grid neighbour search (Khadka 2019, sec. IV): space is cut into cells of
/// side `cell`; a near query with radius r only visits the cells overlapping the ball's bounding box, and
/// never scans the whole set. Nearest queries use a pyramid of such grids (cell sides cell * 2^L): at each
/// level the query visits its own cell and the ring around it, and stops at the first level where no
/// unvisited cell can hold a closer point, so a sparse set costs no walk through empty fine cells.
/// In more than `kMaxGridDims` dimensions the cells are laid over the first kMaxGridDims coordinates (a
/// projection): candidates are still filtered by the full distance, so answers stay exact while the
/// number of visited cells stays bounded.
///
/// Cells are hashed into bucket tables of linked lists over flat int arrays (no per-cell containers, no
/// pointers); when a level's bounded cell count fits its table, the hash is the identity (a dense grid).

#include <cstdint>
#include <vector>

namespace naograsp::planning {

/// Number of leading coordinates the grid is laid over.
inline constexpr int kMaxGridDims = 3;

/// A point index over flat coordinates owned by the caller (ids are indices into that array).
class SpatialGrid {
 public:
  /// `dim` in 1..7, `low`/`high` the bounds of the space (dim values each), `cell` > 0 the finest cell side.
  SpatialGrid(int dim, const double* low, const double* high, double cell);

  /// Registers point `id` (ids must be inserted as 0, 1, 2, ...) with coordinates `x` (dim values).
  void insert(int id, const double* x);
  /// Room for `n` points without reallocation.
  void reserve(std::size_t n);
  /// Number of points inserted.
  int size() const { return size_; }
  /// Finest cell side.
  double cell() const { return levels_.front().cell; }
  /// Number of pyramid levels.
  int levels() const { return static_cast<int>(levels_.size()); }

  /// Fills `out` (cleared first) with the ids of all points within distance `r` (<=) of `x`, in a
  /// deterministic order. `points` is the caller's flat array: point i at points[i * dim].
  void near(const double* points, const double* x, double r, std::vector<int>& out) const;
  /// The id of the point closest to `x` (lowest id on ties), or -1 if empty.
  int nearest(const double* points, const double* x) const;

 private:
  struct Level {
    double cell = 1.0;
    int ncell[kMaxGridDims] = {1, 1, 1};
    bool dense = true;
    std::vector<int> head;            // per bucket: first point id or -1
    std::vector<int> next;            // per point: next id in its bucket or -1
    std::vector<std::int64_t> key;    // per point: its cell key (filters hash collisions)
  };
  void cellOf(const Level& lv, const double* x, int* c) const;
  std::int64_t cellKey(const Level& lv, const int* c) const;
  std::uint32_t bucketOf(const Level& lv, std::int64_t key) const;

  int dim_;
  int gdim_;
  int size_ = 0;
  double low_[7];
  double high_[7];
  std::vector<Level> levels_;
};

}  // namespace naograsp::planning
