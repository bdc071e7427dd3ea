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

PlanResult planImprovedRrtStar(const PlanProblem& problem, const StateChecker& checker,
                               const ImprovedRrtStarSettings& settings, Rng& rng, const StopCondition& stop) {
  using namespace detail;
  settings.validate();
  Context ctx(problem, checker, rng, stop);
  PlanResult r;
  if (!checkEndpoints(ctx, r)) return r;
  const int dim = ctx.dim;
  const double gamma = karamanFrazzoliGamma(problem);
  const double rmax = settings.radius_mode == RadiusMode::kFixed ? settings.fixed_radius : settings.step;
  const double cell = settings.grid_cell > 0.0 ? settings.grid_cell : std::max(rmax, settings.step);
  Tree ts(dim, problem, settings.use_grid, cell);
  Tree tg(dim, problem, settings.use_grid, cell);
  ts.reserve(reservedNodes(stop));
  tg.reserve(reservedNodes(stop));
  ts.add(problem.start.data(), -1, 0.0);
  tg.add(problem.goal.data(), -1, 0.0);
  InformedSampler informed(problem);
  BridgeQueue bridges(problem, informed);
  StarScratch scratch;
  std::vector<std::pair<int, int>> links;  // (start-tree node, goal-tree node) at the same state
  std::vector<JointVector> path, tail;
  double best_tree_cost = std::numeric_limits<double>::infinity();
  bool dirty = false;  // some rewiring happened since the last scan of the links
  bool star = !settings.connect_first;  // RRT* insertion (else plain RRT-Connect growth until the first path)
  const bool tighten = settings.tighten && checker.exactMotions();
  std::uint64_t it = 0;
  double x_rand[7], x_new[7], y[7];

  // Adds x to tree t, reached from node `from` by a motion already checked: RRT* insertion, or in the
  // connect phase the plain RRT-Connect node with `from` as parent.
  auto insert = [&](Tree& t, int from, const double* x) {
    if (!star) return t.add(x, from, t.cost(from) + dist(t.at(from), x, dim));
    bool rw = false;
    const int id = insertStar(ctx, t, from, x, starRadius(settings, gamma, dim, t.size()), settings.lazy, scratch, rw);
    dirty = dirty || rw;
    return id;
  };

  // The improved path as a chain of start-tree insertions (pieces of at most one step, each re-checked),
  // ending at the goal centre when the goal ball's last piece is free, where it links to the goal root.
  auto seedTrees = [&](const std::vector<JointVector>& p) {
    int prev = 0;
    for (std::size_t k = 1; k < p.size(); ++k) {
      const JointVector& a = p[k - 1];
      const double len = (p[k] - a).norm();
      const auto n = edgePieces(len, settings.step);
      if (!n) return;
      const std::int64_t pieces = *n;
      for (std::int64_t q = 1; q <= pieces; ++q) {
        const JointVector x = a + (p[k] - a) * (static_cast<double>(q) / pieces);
        if (!ctx.motion(ts.at(prev), x.data())) return;
        prev = insert(ts, prev, x.data());
      }
    }
    if (!ctx.motion(ts.at(prev), problem.goal.data())) return;
    prev = insert(ts, prev, problem.goal.data());
    links.emplace_back(prev, 0);
    best_tree_cost = std::min(best_tree_cost, ts.cost(prev));
  };

  auto offerLink = [&](int a, int b) {
    const double c = ts.cost(a) + tg.cost(b);
    if (!(c < best_tree_cost - 1e-12)) return;
    best_tree_cost = c;
    ts.branch(a, path);
    tg.branch(b, tail);
    path.insert(path.end(), tail.rbegin() + 1, tail.rend());  // the shared state once
    std::vector<JointVector> p = truncateAtGoal(path, problem.goal, problem.goal_radius);
    // The trees' path counts from the moment it exists; the post-processed one is offered after it.
    const double before = r.cost;
    offerPath(ctx, r, p, it);
    if (settings.shortcut && settings.shortcut_greedy) {
      std::uint64_t mc = 0;
      p = shortcutPathGreedy(p, checker, &mc);
      r.motion_checks += mc;
    } else if (settings.shortcut) {
      // In chunks, each result offered at once: the cost falls while shortcutting goes on (the chunks
      // draw the same random numbers as one call with all the attempts).
      constexpr int kChunk = 10;
      for (int done = 0; done < settings.shortcut_attempts; done += kChunk) {
        std::uint64_t mc = 0;
        p = shortcutPath(p, checker, std::min(kChunk, settings.shortcut_attempts - done), rng, &mc);
        r.motion_checks += mc;
        offerPath(ctx, r, p, it);
      }
    }
    if (tighten) {
      std::uint64_t mc = 0;
      p = tightenPath(p, checker, settings.tighten_sweeps, &mc);
      r.motion_checks += mc;
    }
    offerPath(ctx, r, p, it);
    if (star && settings.seed_trees && (settings.shortcut || tighten) && r.cost < before && !settings.stop_at_first)
      seedTrees(p);
  };

  // Connect phase over: rewire what the plain growth built, then continue with RRT* insertion.
  auto switchToStar = [&]() {
    star = true;
    rewireTree(ctx, ts, starRadius(settings, gamma, dim, ts.size()), scratch);
    rewireTree(ctx, tg, starRadius(settings, gamma, dim, tg.size()), scratch);
    dirty = true;
    if (settings.seed_trees && (settings.shortcut || tighten)) seedTrees(r.path);
  };

  // Until the first path: the straight start-goal edge, then bridges from the queue (the bridge setting).
  auto tryDirect = [&]() {
    if (!ctx.motionBetweenValid(problem.start.data(), problem.goal.data())) return;
    const int a = insert(ts, 0, problem.goal.data());
    links.emplace_back(a, 0);
    offerLink(a, 0);
  };
  auto tryBridge = [&]() {
    bridges.next(ctx, x_rand);
    if (!ctx.valid(x_rand)) return;
    // Each side joins the node through which the state is cheapest to reach (cost-to-come plus the
    // straight edge, by a scan while the tree is small), else its nearest node. Both sides are tried
    // whatever the first answers: a one-sided bridge still grows that tree.
    auto join = [&](const Tree& t, int& n) {
      constexpr int kScanUpTo = 1024;  // beyond, a scan per bridge would make long searches quadratic
      const int nn = t.nearest(x_rand);
      n = nn;
      const int scan = t.size() <= kScanUpTo ? t.size() : 0;
      double bc = std::numeric_limits<double>::infinity();
      for (int i = 0; i < scan; ++i) {
        const double c = t.cost(i) + dist(t.at(i), x_rand, dim);
        if (c < bc) {
          bc = c;
          n = i;
        }
      }
      if (ctx.motionBetweenValid(t.at(n), x_rand)) return true;
      if (nn == n) return false;
      n = nn;
      return ctx.motionBetweenValid(t.at(n), x_rand);
    };
    int ns = 0, ng = 0;
    const bool to_s = join(ts, ns);
    const bool to_g = join(tg, ng);
    const int a = to_s ? insert(ts, ns, x_rand) : -1;
    const int b = to_g ? insert(tg, ng, x_rand) : -1;
    if (a >= 0 && b >= 0) {
      links.emplace_back(a, b);
      offerLink(a, b);
    }
  };
  constexpr std::uint64_t kAllBridges = 4 * BridgeQueue::kBatch;  // the first rounds: bridges only
  constexpr std::uint64_t kBridgeEvery = 4;                       // then one iteration in four
  std::uint64_t grown = 0;  // growth iterations (the trees take turns on these)

  if (problem.inGoal(problem.start)) {
    r.path = {problem.start};
    r.cost = 0.0;
    r.first_solution_time_s = 0.0;
    r.first_solution_cost = 0.0;
    r.cost_history.push_back({0.0, 0, 0.0});
  }
  while (!ctx.done(it)) {
    if (settings.stop_at_first && !r.path.empty()) break;
    if (!star && !r.path.empty()) switchToStar();
    ++it;
    if (settings.bridge && r.path.empty()) {
      if (it == 1) {
        tryDirect();
        continue;
      }
      if (it <= kAllBridges || it % kBridgeEvery == 0) {
        tryBridge();
        continue;
      }
    }
    ++grown;
    const bool a_is_start = (grown & 1u) != 0;
    Tree& ta = a_is_start ? ts : tg;
    Tree& tb = a_is_start ? tg : ts;
    if (!(settings.informed && !r.path.empty() &&
          informed.sample(ctx, r.cost + problem.goal_radius, x_rand)))
      ctx.sampleUniform(x_rand);
    const int n = ta.nearest(x_rand);
    if (steer(ta.at(n), x_rand, settings.step, dim, x_new) <= 0.0) continue;
    if (settings.prune && !r.path.empty() &&
        dist(problem.start.data(), x_new, dim) + dist(x_new, problem.goal.data(), dim) >=
            r.cost + problem.goal_radius)
      continue;
    if (!ctx.valid(x_new) || !ctx.motionBetweenValid(ta.at(n), x_new)) continue;
    const int a_new = insert(ta, n, x_new);
    // A path through a_new costs at least this much; skip the connect step when it cannot help.
    const double lower = ta.cost(a_new) + dist(x_new, (a_is_start ? problem.goal : problem.start).data(), dim);
    if (lower < best_tree_cost - 1e-12 && (!settings.prune || r.path.empty() || lower < r.cost + problem.goal_radius)) {
      int b = tb.nearest(x_new);
      bool linked = false;
      for (;;) {
        const double full = dist(tb.at(b), x_new, dim);
        if (full <= 0.0) {
          linked = true;
          break;
        }
        // The last piece ends exactly on x_new (valid); an intermediate one on y, checked first.
        const double* target = x_new;
        if (full > settings.step) {
          steer(tb.at(b), x_new, settings.step, dim, y);
          if (!ctx.valid(y)) break;
          target = y;
        }
        if (!ctx.motionBetweenValid(tb.at(b), target)) break;
        b = insert(tb, b, target);
        if (full <= settings.step) {
          linked = true;
          break;
        }
      }
      if (linked) {
        const std::pair<int, int> link = a_is_start ? std::make_pair(a_new, b) : std::make_pair(b, a_new);
        links.push_back(link);
        offerLink(link.first, link.second);
      }
    }
    if (dirty && (it & 63u) == 0 && !links.empty()) {
      dirty = false;
      int ba = -1, bb = -1;
      double bc = best_tree_cost - 1e-12;
      for (const auto& [a, b] : links)
        if (ts.cost(a) + tg.cost(b) < bc) {
          bc = ts.cost(a) + tg.cost(b);
          ba = a;
          bb = b;
        }
      if (ba >= 0) offerLink(ba, bb);
    }
  }
  if (settings.record_trees) {
    r.trees.push_back(ts.snapshot());
    r.trees.push_back(tg.snapshot());
  }
  finishResult(ctx, r, it, static_cast<std::uint64_t>(ts.size() + tg.size()));
  return r;
}

}  // namespace naograsp::planning
