// The paper's improved RRT* (Khadka 2019, sec. IV): grid neighbour search and two trees, one rooted at the
// start and one at the goal centre, extended alternately; after each extension the other tree is grown
// greedily towards the new node (RRT-Connect's connect step, with RRT* insertion so both trees rewire).
// Anytime: it keeps improving until the stop condition. Options: plain RRT-Connect growth until the first
// path (Kuffner & LaValle 2000; the trees are rewired once when RRT* insertion takes over), direct bridges
// before the first path (the straight start-goal edge, then informed states tried cheapest first, as BIT*
// orders its edges: Gammell et al., IJRR 2020), informed sampling (Gammell et al. 2014), pruning of states
// that cannot beat the best cost, lazy parent checks, random shortcutting of each improved path (offered
// chunk by chunk) or the deterministic greedy one (shortcutPathGreedy), and feeding each improved path
// back into the start tree.
#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "naograsp/core/sampling.hpp"
#include "naograsp/planning/planner.hpp"
#include "planning/insert.hpp"
#include "planning/tree.hpp"

namespace naograsp::planning {

namespace detail {
namespace {

/// Uniform samples inside the prolate hyperspheroid {x : |x - a| + |x - b| <= c} clipped to the bounds.
class InformedSampler {
 public:
  InformedSampler(const PlanProblem& pb) : dim_(pb.dim()) {
    const JointVector d = pb.goal - pb.start;
    cmin_ = d.norm();
    centre_ = 0.5 * (pb.start + pb.goal);
    // Householder reflection H with H e1 = d / |d| (a reflection serves as well as a rotation: the
    // ellipsoid is symmetric about its axis).
    v_ = JointVector::Zero(dim_);
    if (cmin_ > 0.0) {
      v_ = -d / cmin_;
      v_[0] += 1.0;
    }
    vv_ = v_.squaredNorm();
  }

  /// Returns false if no in-bounds sample was found in `tries` attempts.
  bool sample(Context& ctx, double c, double* out, int tries = 64) {
    c = std::max(c, cmin_ * (1.0 + 1e-9) + 1e-12);
    const double r1 = 0.5 * c;
    const double r2 = 0.5 * std::sqrt(c * c - cmin_ * cmin_);
    JointVector y(dim_);
    for (int t = 0; t < tries; ++t) {
      double n2 = 0.0;
      for (int i = 0; i < dim_; ++i) {
        y[i] = ctx.rng.normal(0.0, 1.0);
        n2 += y[i] * y[i];
      }
      if (n2 <= 0.0) continue;
      const double scale = std::pow(ctx.rng.uniform01(), 1.0 / dim_) / std::sqrt(n2);
      y *= scale;
      y[0] *= r1;
      for (int i = 1; i < dim_; ++i) y[i] *= r2;
      if (vv_ > 1e-24) y -= (2.0 * v_.dot(y) / vv_) * v_;
      bool inside = true;
      for (int i = 0; i < dim_; ++i) {
        out[i] = centre_[i] + y[i];
        if (out[i] < ctx.pb.low[i] || out[i] > ctx.pb.high[i]) inside = false;
      }
      if (inside) return true;
    }
    return false;
  }

 private:
  int dim_;
  double cmin_;
  JointVector centre_, v_;
  double vv_;
};

/// Bridge candidates for the connect phase: batches of kBatch states drawn in the informed ellipsoid of a
/// cost bound c_k = |goal - start| (1 + kSlack0 2^k) that doubles its slack after each batch (uniform in
/// the bounds once the ellipsoid holds more volume than they do), each batch handed out cheapest
/// (|start - x| + |x - goal|) first, as BIT* orders its edges by the heuristic.
class BridgeQueue {
 public:
  static constexpr int kBatch = 16;
  static constexpr double kSlack0 = 0.2;

  BridgeQueue(const PlanProblem& pb, InformedSampler& informed)
      : pb_(pb), informed_(informed), dim_(pb.dim()), cmin_((pb.goal - pb.start).norm()) {
    box_volume_ = 1.0;
    for (int i = 0; i < dim_; ++i) box_volume_ *= pb.high[i] - pb.low[i];
    unit_ball_ = std::pow(kPi, dim_ / 2.0) / std::tgamma(dim_ / 2.0 + 1.0);
  }

  /// Writes the next candidate to `out`.
  void next(Context& ctx, double* out) {
    if (pos_ == order_.size()) refill(ctx);
    const std::size_t k = order_[pos_++].second;
    std::copy(states_.begin() + static_cast<std::ptrdiff_t>(k * dim_),
              states_.begin() + static_cast<std::ptrdiff_t>((k + 1) * dim_), out);
  }

 private:
  void refill(Context& ctx) {
    const double c = cmin_ * (1.0 + kSlack0 * std::pow(2.0, std::min(round_, 60)));
    ++round_;
    const double r2 = 0.5 * std::sqrt(c * c - cmin_ * cmin_);
    const bool uniform = !(unit_ball_ * 0.5 * c * std::pow(r2, dim_ - 1) < box_volume_);
    states_.resize(static_cast<std::size_t>(kBatch * dim_));
    order_.clear();
    for (int k = 0; k < kBatch; ++k) {
      double* x = states_.data() + static_cast<std::size_t>(k * dim_);
      if (uniform || !informed_.sample(ctx, c, x)) ctx.sampleUniform(x);
      order_.emplace_back(dist(pb_.start.data(), x, dim_) + dist(x, pb_.goal.data(), dim_), k);
    }
    std::sort(order_.begin(), order_.end());
    pos_ = 0;
  }

  const PlanProblem& pb_;
  InformedSampler& informed_;
  int dim_;
  double cmin_;
  double box_volume_ = 0.0, unit_ball_ = 0.0;
  int round_ = 0;
  std::vector<double> states_;
  std::vector<std::pair<double, std::size_t>> order_;
  std::size_t pos_ = 0;
};

}  // namespace
}  // namespace detail

namespace detail {
namespace {

/// ChooseParent for nodes already in the tree (used once, when the connect phase hands over to RRT*
/// insertion): each node in id order takes the cheapest valid parent among its neighbours. A descendant
/// of j always costs more than j, so it is never chosen and no cycle can form.
void rewireTree(Context& ctx, Tree& t, double r, StarScratch& s) {
  const int dim = t.dim();
  for (int j = 1; j < t.size(); ++j) {
    t.near(t.at(j), r, s.near);
    s.cand.clear();
    for (const int i : s.near) {
      if (i == j || i == t.parent(j)) continue;
      const double c = t.cost(i) + dist(t.at(i), t.at(j), dim);
      if (c < t.cost(j) - 1e-12) s.cand.emplace_back(c, i);
    }
    std::sort(s.cand.begin(), s.cand.end());
    for (const auto& [c, i] : s.cand)
      if (ctx.motionBetweenValid(t.at(i), t.at(j))) {
        t.reparent(j, i, c);
        break;
      }
  }
}

}  // namespace
}  // namespace detail

namespace detail {
namespace {

/// The outcome of one growth step, as in OMPL's RRTConnect: no step possible, a step short of the target
/// taken, or the target reached.
enum class GrowState { kTrapped, kAdvanced, kReached };

/// The improved RRT*'s search: two trees, the state they share, and the algorithm's steps.
///   run():         the loop below, until the stop condition.
///   bridgeTurn():  before the first path, the straight start-goal edge and then bridges between the trees.
///   extend():      sample (informed after the first path), steer from the nearest node, prune, insert.
///   connect():     grow the other tree greedily toward the new node (RRT-Connect), step by step (growToward).
///   offerLink():   a path through a link between the trees, offered and then post-processed (improvePath).
///   switchToStar(): at the first path, the plain RRT-Connect trees are rewired and RRT* insertion takes over.
///   rescanLinks(): rewiring may have made an older link cheaper: every 64 iterations, the cheapest one is offered.
class ImprovedRrtStarSearch {
 public:
  ImprovedRrtStarSearch(const PlanProblem& problem, const StateChecker& checker, const ImprovedRrtStarSettings& settings,
                        Rng& rng, const StopCondition& stop)
      : pb_(problem),
        checker_(checker),
        s_(settings),
        rng_(rng),
        ctx_(problem, checker, rng, stop),
        dim_(ctx_.dim),
        gamma_(karamanFrazzoliGamma(problem)),
        ts_(dim_, problem, settings.use_grid, gridCell(settings)),
        tg_(dim_, problem, settings.use_grid, gridCell(settings)),
        informed_(problem),
        bridges_(problem, informed_),
        star_(!settings.connect_first),
        tighten_(settings.tighten && checker.exactMotions()) {}

  PlanResult run() {
    if (!checkEndpoints(ctx_, r_)) return r_;
    ts_.reserve(reservedNodes(ctx_.stop));
    tg_.reserve(reservedNodes(ctx_.stop));
    ts_.add(pb_.start.data(), -1, 0.0);
    tg_.add(pb_.goal.data(), -1, 0.0);
    if (pb_.inGoal(pb_.start)) {
      r_.path = {pb_.start};
      r_.cost = 0.0;
      r_.first_solution_time_s = 0.0;
      r_.first_solution_cost = 0.0;
      r_.cost_history.push_back({0.0, 0, 0.0});
    }
    while (!ctx_.done(it_)) {
      if (s_.stop_at_first && !r_.path.empty()) break;
      if (!star_ && !r_.path.empty()) switchToStar();
      ++it_;
      if (bridgeTurn()) continue;
      ++grown_;
      const bool a_is_start = (grown_ & 1u) != 0;  // the trees take turns
      Tree& ta = a_is_start ? ts_ : tg_;
      Tree& tb = a_is_start ? tg_ : ts_;
      int a_new = -1;
      if (extend(ta, a_new) == GrowState::kTrapped) continue;
      if (connectMayHelp(ta, a_new, a_is_start)) {
        int b = -1;
        if (connect(tb, x_new_, b) == GrowState::kReached) {
          const std::pair<int, int> link = a_is_start ? std::make_pair(a_new, b) : std::make_pair(b, a_new);
          links_.push_back(link);
          offerLink(link.first, link.second);
        }
      }
      if (dirty_ && (it_ & 63u) == 0 && !links_.empty()) rescanLinks();
    }
    if (s_.record_trees) {
      r_.trees.push_back(ts_.snapshot());
      r_.trees.push_back(tg_.snapshot());
    }
    finishResult(ctx_, r_, it_, static_cast<std::uint64_t>(ts_.size() + tg_.size()));
    return r_;
  }

 private:
  static constexpr std::uint64_t kAllBridges = 4 * BridgeQueue::kBatch;  // the first rounds: bridges only
  static constexpr std::uint64_t kBridgeEvery = 4;                       // then one iteration in four

  static double gridCell(const ImprovedRrtStarSettings& s) {
    const double rmax = s.radius_mode == RadiusMode::kFixed ? s.fixed_radius : s.step;
    return s.grid_cell > 0.0 ? s.grid_cell : std::max(rmax, s.step);
  }

  /// Adds x to tree t, reached from node `from` by a motion already checked: RRT* insertion, or in the
  /// connect phase the plain RRT-Connect node with `from` as parent.
  int insert(Tree& t, int from, const double* x) {
    if (!star_) return t.add(x, from, t.cost(from) + dist(t.at(from), x, dim_));
    bool rw = false;
    const int id = insertStar(ctx_, t, from, x, starRadius(s_, gamma_, dim_, t.size()), s_.lazy, scratch_, rw);
    dirty_ = dirty_ || rw;
    return id;
  }

  /// Until the first path (with the bridge setting): iteration 1 tries the straight start-goal edge, the
  /// first kAllBridges iterations and then every kBridgeEvery-th try a bridge. True when this iteration was
  /// such a turn.
  bool bridgeTurn() {
    if (!s_.bridge || !r_.path.empty()) return false;
    if (it_ == 1) {
      tryDirect();
      return true;
    }
    if (it_ <= kAllBridges || it_ % kBridgeEvery == 0) {
      tryBridge();
      return true;
    }
    return false;
  }

  void tryDirect() {
    if (!ctx_.motionBetweenValid(pb_.start.data(), pb_.goal.data())) return;
    const int a = insert(ts_, 0, pb_.goal.data());
    links_.emplace_back(a, 0);
    offerLink(a, 0);
  }

  /// A state from the bridge queue, joined to each tree by one straight edge; both sides are tried whatever
  /// the first answers (a one-sided bridge still grows that tree), and a two-sided one links the trees.
  void tryBridge() {
    bridges_.next(ctx_, x_rand_);
    if (!ctx_.valid(x_rand_)) return;
    int ns = 0, ng = 0;
    const bool to_s = joinBridge(ts_, ns);
    const bool to_g = joinBridge(tg_, ng);
    const int a = to_s ? insert(ts_, ns, x_rand_) : -1;
    const int b = to_g ? insert(tg_, ng, x_rand_) : -1;
    if (a >= 0 && b >= 0) {
      links_.emplace_back(a, b);
      offerLink(a, b);
    }
  }

  /// The node of t through which the bridge state is cheapest to reach (cost-to-come plus the straight
  /// edge, by a scan while the tree is small) if its edge is valid, else the nearest node if its edge is.
  bool joinBridge(const Tree& t, int& n) {
    constexpr int kScanUpTo = 1024;  // beyond, a scan per bridge would make long searches quadratic
    const int nn = t.nearest(x_rand_);
    n = nn;
    const int scan = t.size() <= kScanUpTo ? t.size() : 0;
    double bc = std::numeric_limits<double>::infinity();
    for (int i = 0; i < scan; ++i) {
      const double c = t.cost(i) + dist(t.at(i), x_rand_, dim_);
      if (c < bc) {
        bc = c;
        n = i;
      }
    }
    if (ctx_.motionBetweenValid(t.at(n), x_rand_)) return true;
    if (nn == n) return false;
    n = nn;
    return ctx_.motionBetweenValid(t.at(n), x_rand_);
  }

  /// One extension of tree ta: a sample (inside the informed ellipse once there is a path), one step from
  /// its nearest node to x_new_, dropped when pruning says it cannot beat the best cost, inserted when
  /// valid (the new node in `a_new`).
  GrowState extend(Tree& ta, int& a_new) {
    if (!(s_.informed && !r_.path.empty() && informed_.sample(ctx_, r_.cost + pb_.goal_radius, x_rand_)))
      ctx_.sampleUniform(x_rand_);
    const int n = ta.nearest(x_rand_);
    if (steer(ta.at(n), x_rand_, s_.step, dim_, x_new_) <= 0.0) return GrowState::kTrapped;
    if (s_.prune && !r_.path.empty() &&
        dist(pb_.start.data(), x_new_, dim_) + dist(x_new_, pb_.goal.data(), dim_) >= r_.cost + pb_.goal_radius)
      return GrowState::kTrapped;
    if (!ctx_.valid(x_new_) || !ctx_.motionBetweenValid(ta.at(n), x_new_)) return GrowState::kTrapped;
    a_new = insert(ta, n, x_new_);
    return GrowState::kAdvanced;
  }

  /// A path through a_new costs at least its cost-to-come plus the distance to the other root: the connect
  /// step is skipped when that cannot beat the trees' best (or, pruning, the best path's) cost.
  bool connectMayHelp(const Tree& ta, int a_new, bool a_is_start) const {
    const double lower = ta.cost(a_new) + dist(x_new_, (a_is_start ? pb_.goal : pb_.start).data(), dim_);
    return lower < best_tree_cost_ - 1e-12 && (!s_.prune || r_.path.empty() || lower < r_.cost + pb_.goal_radius);
  }

  /// RRT-Connect's connect: tree tb grows from its node nearest x toward x until it reaches x (kReached,
  /// the node at x in `b`) or is trapped.
  GrowState connect(Tree& tb, const double* x, int& b) {
    b = tb.nearest(x);
    GrowState g = GrowState::kAdvanced;
    while (g == GrowState::kAdvanced) g = growToward(tb, b, x);
    return g;
  }

  /// One step of at most `step` from node `from` toward x: the last piece ends exactly on x (already
  /// valid), an intermediate one on a new state, checked first. `from` becomes the new node.
  GrowState growToward(Tree& t, int& from, const double* x) {
    const double full = dist(t.at(from), x, dim_);
    if (full <= 0.0) return GrowState::kReached;
    const double* target = x;
    if (full > s_.step) {
      steer(t.at(from), x, s_.step, dim_, y_);
      if (!ctx_.valid(y_)) return GrowState::kTrapped;
      target = y_;
    }
    if (!ctx_.motionBetweenValid(t.at(from), target)) return GrowState::kTrapped;
    from = insert(t, from, target);
    return full <= s_.step ? GrowState::kReached : GrowState::kAdvanced;
  }

  /// The path through link (a, b) when it beats the trees' best: offered as it is, then post-processed.
  void offerLink(int a, int b) {
    const double c = ts_.cost(a) + tg_.cost(b);
    if (!(c < best_tree_cost_ - 1e-12)) return;
    best_tree_cost_ = c;
    ts_.branch(a, path_);
    tg_.branch(b, tail_);
    path_.insert(path_.end(), tail_.rbegin() + 1, tail_.rend());  // the shared state once
    // The trees' path counts from the moment it exists; the post-processed one is offered after it.
    const double before = r_.cost;
    std::vector<JointVector> p = truncateAtGoal(path_, pb_.goal, pb_.goal_radius);
    offerPath(ctx_, r_, p, it_);
    p = improvePath(std::move(p));
    if (star_ && s_.seed_trees && (s_.shortcut || tighten_) && r_.cost < before && !s_.stop_at_first) seedTrees(p);
  }

  /// Path post-processing: shortcutting (the greedy form, or random shortcuts in chunks with each chunk's
  /// result offered at once, so the cost falls while shortcutting goes on; the chunks draw the same random
  /// numbers as one call with all the attempts), then tightening; the result is offered and returned.
  std::vector<JointVector> improvePath(std::vector<JointVector> p) {
    if (s_.shortcut && s_.shortcut_greedy) {
      std::uint64_t mc = 0;
      p = shortcutPathGreedy(p, checker_, &mc);
      r_.motion_checks += mc;
    } else if (s_.shortcut) {
      constexpr int kChunk = 10;
      for (int done = 0; done < s_.shortcut_attempts; done += kChunk) {
        std::uint64_t mc = 0;
        p = shortcutPath(p, checker_, std::min(kChunk, s_.shortcut_attempts - done), rng_, &mc);
        r_.motion_checks += mc;
        offerPath(ctx_, r_, p, it_);
      }
    }
    if (tighten_) {
      std::uint64_t mc = 0;
      p = tightenPath(p, checker_, s_.tighten_sweeps, &mc);
      r_.motion_checks += mc;
    }
    offerPath(ctx_, r_, p, it_);
    return p;
  }

  /// The improved path as a chain of start-tree insertions (pieces of at most one step, each re-checked),
  /// ending at the goal centre when the goal ball's last piece is free, where it links to the goal root.
  void seedTrees(const std::vector<JointVector>& p) {
    int prev = 0;
    for (std::size_t k = 1; k < p.size(); ++k) {
      const JointVector& a = p[k - 1];
      const double len = (p[k] - a).norm();
      const auto n = edgePieces(len, s_.step);
      if (!n) return;
      const std::int64_t pieces = *n;
      for (std::int64_t q = 1; q <= pieces; ++q) {
        const JointVector x = a + (p[k] - a) * (static_cast<double>(q) / pieces);
        if (!ctx_.motion(ts_.at(prev), x.data())) return;
        prev = insert(ts_, prev, x.data());
      }
    }
    if (!ctx_.motion(ts_.at(prev), pb_.goal.data())) return;
    prev = insert(ts_, prev, pb_.goal.data());
    links_.emplace_back(prev, 0);
    best_tree_cost_ = std::min(best_tree_cost_, ts_.cost(prev));
  }

  /// Connect phase over: rewire what the plain growth built, then continue with RRT* insertion.
  void switchToStar() {
    star_ = true;
    rewireTree(ctx_, ts_, starRadius(s_, gamma_, dim_, ts_.size()), scratch_);
    rewireTree(ctx_, tg_, starRadius(s_, gamma_, dim_, tg_.size()), scratch_);
    dirty_ = true;
    if (s_.seed_trees && (s_.shortcut || tighten_)) seedTrees(r_.path);
  }

  /// Rewiring since the last scan may have made an older link cheaper than the best: offer the cheapest.
  void rescanLinks() {
    dirty_ = false;
    int ba = -1, bb = -1;
    double bc = best_tree_cost_ - 1e-12;
    for (const auto& [a, b] : links_)
      if (ts_.cost(a) + tg_.cost(b) < bc) {
        bc = ts_.cost(a) + tg_.cost(b);
        ba = a;
        bb = b;
      }
    if (ba >= 0) offerLink(ba, bb);
  }

  const PlanProblem& pb_;
  const StateChecker& checker_;
  const ImprovedRrtStarSettings& s_;
  Rng& rng_;
  Context ctx_;
  const int dim_;
  const double gamma_;
  Tree ts_, tg_;  // rooted at the start and at the goal centre
  InformedSampler informed_;
  BridgeQueue bridges_;
  StarScratch scratch_;
  std::vector<std::pair<int, int>> links_;  // (start-tree node, goal-tree node) at the same state
  std::vector<JointVector> path_, tail_;
  PlanResult r_;
  double best_tree_cost_ = std::numeric_limits<double>::infinity();
  bool dirty_ = false;  // some rewiring happened since the last scan of the links
  bool star_;           // RRT* insertion (else plain RRT-Connect growth until the first path)
  const bool tighten_;
  std::uint64_t it_ = 0;
  std::uint64_t grown_ = 0;  // growth iterations (the trees take turns on these)
  double x_rand_[7], x_new_[7], y_[7];
};

}  // namespace
}  // namespace detail

PlanResult planImprovedRrtStar(const PlanProblem& problem, const StateChecker& checker,
                               const ImprovedRrtStarSettings& settings, Rng& rng, const StopCondition& stop) {
  PlanResult r;
  if (!detail::acceptInputs(problem, settings, r)) return r;
  return detail::ImprovedRrtStarSearch(problem, checker, settings, rng, stop).run();
}

}  // namespace naograsp::planning
