#pragma once
/// \file The improved RRT*'s grid neighbour search (Khadka 2019, sec. IV): space is cut into cells of
/// side `cell`; a near query with radius r only visits the cells overlapping the ball's bounding box, and a
/// nearest query visits rings of cells outwards from the query's cell until no unvisited cell can hold a
/// closer point. Neither ever scans the whole set. In more than `kMaxGridDims` dimensions the cells are
/// laid over the first kMaxGridDims coordinates (a projection): candidates are still filtered by the full
/// distance, so answers stay exact while the number of visited cells stays bounded.
///
/// Cells are hashed into a bucket table of linked lists over flat int arrays (no per-cell containers, no
/// pointers); when the bounded cell count fits the table, the hash is the identity (a dense grid).

#include <cstdint>
#include <vector>

namespace naograsp::planning {

/// Number of leading coordinates the grid is laid over.
inline constexpr int kMaxGridDims = 3;

/// A point index over flat coordinates owned by the caller (ids are indices into that array).
class SpatialGrid {
 public:
  /// `dim` in 1..7, `low`/`high` the bounds of the space (dim values each), `cell` > 0 the cell side.
  SpatialGrid(int dim, const double* low, const double* high, double cell);

  /// Registers point `id` (ids must be inserted as 0, 1, 2, ...) with coordinates `x` (dim values).
  /// `points` below is the caller's flat array: point i at points[i * dim].
  void insert(int id, const double* x);
  /// Number of points inserted.
  int size() const { return static_cast<int>(next_.size()); }
  /// Cell side.
  double cell() const { return cell_; }

  /// Appends to `out` (cleared first) the ids of all points within distance `r` (<=) of `x`, in no
  /// particular but deterministic order.
  void near(const double* points, const double* x, double r, std::vector<int>& out) const;
  /// The id of the point closest to `x` (lowest id on ties), or -1 if empty.
  int nearest(const double* points, const double* x) const;

 private:
  std::int64_t cellKey(const int* c) const;
  std::uint32_t bucketOf(std::int64_t key) const;
  void cellOf(const double* x, int* c) const;

  int dim_;
  int gdim_;
  double cell_;
  double low_[7];
  double high_[7];
  int ncell_[kMaxGridDims];
  bool dense_;
  std::uint32_t mask_;
  std::vector<int> head_;             // per bucket: first point id or -1
  std::vector<int> next_;             // per point: next id in its bucket or -1
  std::vector<std::int64_t> key_;     // per point: its cell key (filters hash collisions)
};

}  // namespace naograsp::planning
