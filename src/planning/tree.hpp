#pragma once
// Internal: the planners' flat tree (coordinates, parent, cost-to-root, first-child/next-sibling lists)
// with its grid or brute-force neighbour search, and the shared planning context.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "naograsp/core/timer.hpp"
#include "naograsp/planning/planner.hpp"
#include "naograsp/planning/spatial_grid.hpp"

namespace naograsp::planning::detail {

inline double dist(const double* a, const double* b, int dim) {
  double s = 0.0;
  for (int i = 0; i < dim; ++i) {
    const double d = a[i] - b[i];
    s += d * d;
  }
  return std::sqrt(s);
}

/// A tree in flat arrays. Node 0 is the root.
class Tree {
 public:
  Tree(int dim, const PlanProblem& pb, bool use_grid, double cell)
      : dim_(dim), use_grid_(use_grid), cell_(cell), low_(pb.low), high_(pb.high) {
    // Room for the first path's tree without reallocation (the connect phase is a few hundred nodes).
    constexpr std::size_t kReserve = 512;
    x_.reserve(kReserve * static_cast<std::size_t>(dim));
    parent_.reserve(kReserve);
    cost_.reserve(kReserve);
    first_child_.reserve(kReserve);
    next_sibling_.reserve(kReserve);
  }
  /// Room for `n` nodes (e.g. the iteration budget): growth then never copies the arrays. Reserving only
  /// takes address space; pages are touched as nodes arrive.
  void reserve(std::size_t n) {
    x_.reserve(n * static_cast<std::size_t>(dim_));
    parent_.reserve(n);
    cost_.reserve(n);
    first_child_.reserve(n);
    next_sibling_.reserve(n);
    reserved_ = n;
    if (grid_) grid_->reserve(n);
  }
  int size() const { return static_cast<int>(parent_.size()); }
  int dim() const { return dim_; }
  const double* at(int i) const { return x_.data() + static_cast<std::size_t>(i) * dim_; }
  const double* data() const { return x_.data(); }
  int parent(int i) const { return parent_[i]; }
  double cost(int i) const { return cost_[i]; }

  int add(const double* q, int parent, double cost) {
    const int id = size();
    x_.insert(x_.end(), q, q + dim_);
    parent_.push_back(parent);
    cost_.push_back(cost);
    first_child_.push_back(-1);
    next_sibling_.push_back(-1);
    if (parent >= 0) {
      next_sibling_[id] = first_child_[parent];
      first_child_[parent] = id;
    }
    if (grid_) {
      grid_->insert(id, q);
    } else if (use_grid_ && size() > kScanBelow) {
      // The grid pays off once scans get long; until then a small tree is scanned (and no grid is built
      // for a short connect phase).
      grid_ = std::make_unique<SpatialGrid>(dim_, low_.data(), high_.data(), cell_);
      grid_->reserve(reserved_);
      for (int i = 0; i < size(); ++i) grid_->insert(i, at(i));
    }
    return id;
  }

  int nearest(const double* q) const {
    // A small tree is scanned (faster than the grid pyramid's rings); both give the lowest id on ties.
    if (grid_) return grid_->nearest(x_.data(), q);
    int best = -1;
    double bd = 0.0;
    for (int i = 0; i < size(); ++i) {
      const double d = sq(at(i), q);
      if (best < 0 || d < bd) {
        best = i;
        bd = d;
      }
    }
    return best;
  }

  void near(const double* q, double r, std::vector<int>& out) const {
    if (grid_) {
      grid_->near(x_.data(), q, r, out);
      return;
    }
    out.clear();
    const double r2 = r * r;
    for (int i = 0; i < size(); ++i)
      if (sq(at(i), q) <= r2) out.push_back(i);
  }

  /// Moves node j under `p` with cost `c`, lowering the costs of j's whole subtree by the same amount.
  void reparent(int j, int p, double c) {
    const int old = parent_[j];
    int* link = &first_child_[old];
    while (*link != j) link = &next_sibling_[*link];
    *link = next_sibling_[j];
    next_sibling_[j] = first_child_[p];
    first_child_[p] = j;
    parent_[j] = p;
    const double delta = cost_[j] - c;
    cost_[j] = c;
    stack_.clear();
    for (int ch = first_child_[j]; ch >= 0; ch = next_sibling_[ch]) stack_.push_back(ch);
    while (!stack_.empty()) {
      const int n = stack_.back();
      stack_.pop_back();
      cost_[n] -= delta;
      for (int ch = first_child_[n]; ch >= 0; ch = next_sibling_[ch]) stack_.push_back(ch);
    }
  }

  /// Root ... node, as states.
  void branch(int node, std::vector<JointVector>& out) const {
    out.clear();
    for (int n = node; n >= 0; n = parent_[n]) out.push_back(Eigen::Map<const Eigen::VectorXd>(at(n), dim_));
    std::reverse(out.begin(), out.end());
  }

  TreeSnapshot snapshot() const { return TreeSnapshot{dim_, x_, parent_}; }

 private:
  double sq(const double* a, const double* b) const {
    double s = 0.0;
    for (int i = 0; i < dim_; ++i) {
      const double d = a[i] - b[i];
      s += d * d;
    }
    return s;
  }
  static constexpr int kScanBelow = 128;
  std::size_t reserved_ = 0;
  int dim_;
  bool use_grid_;
  double cell_;
  JointVector low_, high_;
  std::vector<double> x_;
  std::vector<int> parent_;
  std::vector<double> cost_;
  std::vector<int> first_child_;
  std::vector<int> next_sibling_;
  std::vector<int> stack_;
  std::unique_ptr<SpatialGrid> grid_;
};

/// Checker calls with counting, stop polling, sampling.
class Context {
 public:
  Context(const PlanProblem& pb, const StateChecker& chk, Rng& rng, const StopCondition& stop)
      : pb(pb), chk(chk), rng(rng), stop(stop), dim(pb.dim()) {
    qa.resize(dim);
    qb.resize(dim);
  }
  bool valid(const double* p) {
    ++state_checks;
    for (int i = 0; i < dim; ++i) qa[i] = p[i];
    return chk.isValid(qa);
  }
  bool motion(const double* a, const double* b) {
    loadEnds(a, b);
    return chk.isMotionValid(qa, qb);
  }
  /// motion() for two states already known valid (tree nodes, checked samples): the checker may skip
  /// re-checking the ends (StateChecker::isMotionValidBetweenValid); every interior state is still checked.
  bool motionBetweenValid(const double* a, const double* b) {
    loadEnds(a, b);
    return chk.isMotionValidBetweenValid(qa, qb);
  }
  /// Counts a motion check and copies its ends into qa, qb.
  void loadEnds(const double* a, const double* b) {
    ++motion_checks;
    for (int i = 0; i < dim; ++i) {
      qa[i] = a[i];
      qb[i] = b[i];
    }
  }
  /// True when the budget is spent; sets `cancelled` if the cancel flag stopped it.
  bool done(std::uint64_t it) {
    if (it >= stop.max_iterations) return true;
    if ((it & 15u) == 0) {
      if (watch.elapsedS() >= stop.max_time_s) return true;
      if ((it & 63u) == 0 && stop.cancel && stop.cancel()) {
        cancelled = true;
        return true;
      }
    }
    return false;
  }
  void sampleUniform(double* out) {
    for (int i = 0; i < dim; ++i) out[i] = rng.uniform(pb.low[i], pb.high[i]);
  }

  const PlanProblem& pb;
  const StateChecker& chk;
  Rng& rng;
  const StopCondition& stop;
  int dim;
  JointVector qa, qb;
  std::uint64_t state_checks = 0;
  std::uint64_t motion_checks = 0;
  bool cancelled = false;
  Stopwatch watch;
};

/// The gamma of OMPL's RRT* radius rule r = min(step, gamma * (log n / n)^(1/d)):
/// gamma = 1.1 * (2 (1 + 1/d) mu / zeta_d)^(1/d), with mu the volume of the bounds and zeta_d the unit-ball volume.
double karamanFrazzoliGamma(const PlanProblem& pb);

/// The planners' one error rule: a planner never throws for its inputs. Settings out of range, a malformed
/// problem (sizes, dimension, bounds, non-finite values) and an invalid start or goal all come back before
/// planning as kInvalidInput with the reason in `message` (the settings' and problem's own ConfigError
/// text, naming the field). acceptInputs checks the settings and the problem; it runs before a Context is
/// made (whose buffers assume a well-formed problem).
template <class Settings>
bool acceptInputs(const PlanProblem& pb, const Settings& settings, PlanResult& r) {
  try {
    settings.validate();
    pb.validate();
  } catch (const ConfigError& e) {
    r.status = Status::kInvalidInput;
    r.message = e.what();
    return false;
  }
  return true;
}

/// Validates start and goal (in the bounds, valid) before planning; fills `r` and returns false if planning
/// cannot start. Call after acceptInputs.
bool checkEndpoints(Context& ctx, PlanResult& r);

/// Nodes to reserve per tree for a stop condition: the iteration budget (plus root and goal) up to a cap
/// (reservation is address space only, pages are touched as the tree grows).
inline std::size_t reservedNodes(const StopCondition& stop) {
  constexpr std::uint64_t kCap = std::uint64_t{1} << 17;
  if (stop.max_iterations >= kCap) return 0;  // a time budget: grow as needed (big reservations cost mmaps)
  return static_cast<std::size_t>(stop.max_iterations + 2);
}

/// Records `path` (cut at its entry into the goal ball) as the new best path if it is cheaper than the
/// current one: cost, first-solution statistics and the cost history.
void offerPath(Context& ctx, PlanResult& r, std::vector<JointVector> path, std::uint64_t it);

/// Fills the statistics shared by all planners at the end of a run.
void finishResult(Context& ctx, PlanResult& r, std::uint64_t iterations, std::uint64_t nodes);

}  // namespace naograsp::planning::detail
