#pragma once
// Internal: the RRT* step shared by planRrtStar and both trees of planImprovedRrtStar.

#include <utility>
#include <vector>

#include "planning/tree.hpp"

namespace naograsp::planning::detail {

/// Scratch buffers reused across iterations (no allocation in steady state).
struct StarScratch {
  std::vector<int> near;
  std::vector<std::pair<double, int>> cand;
  std::vector<signed char> known;  // per near index: -1 unchecked, 0 invalid, 1 valid motion to x_new
};

/// Neighbour radius for a tree of `n` nodes (before insertion), per the settings.
inline double starRadius(const RrtStarSettings& s, double gamma, int dim, int n) {
  if (s.radius_mode == RadiusMode::kFixed) return s.fixed_radius;
  const double card = static_cast<double>(n + 1);
  return std::min(s.step, gamma * std::pow(std::log(card) / card, 1.0 / dim));
}

/// Inserts valid state `x_new`, already known reachable from node `from` by a valid motion, with the best
/// parent among the nodes within `r` (ChooseParent), then rewires those nodes through it (Rewire).
/// Returns the new node id; sets `rewired` if any node got a cheaper parent.
inline int insertStar(Context& ctx, Tree& t, int from, const double* x_new, double r, bool lazy, StarScratch& s,
                      bool& rewired) {
  const int dim = t.dim();
  t.near(x_new, r, s.near);
  const std::size_t m = s.near.size();
  s.known.assign(m, -1);
  int best_parent = from;
  double best_cost = t.cost(from) + dist(t.at(from), x_new, dim);
  s.cand.clear();
  for (std::size_t k = 0; k < m; ++k) {
    const int i = s.near[k];
    if (i == from) {
      s.known[k] = 1;
      continue;
    }
    const double c = t.cost(i) + dist(t.at(i), x_new, dim);
    if (lazy) {
      if (c < best_cost) s.cand.emplace_back(c, static_cast<int>(k));
    } else {
      // Eager: check every neighbour's edge, so Rewire needs no further checks.
      const bool ok = ctx.motionBetweenValid(t.at(i), x_new);
      s.known[k] = ok ? 1 : 0;
      if (ok && c < best_cost) {
        best_cost = c;
        best_parent = i;
      }
    }
  }
  if (lazy && !s.cand.empty()) {
    std::sort(s.cand.begin(), s.cand.end());
    for (const auto& [c, k] : s.cand) {
      const bool ok = ctx.motionBetweenValid(t.at(s.near[k]), x_new);
      s.known[k] = ok ? 1 : 0;
      if (ok) {
        best_cost = c;
        best_parent = s.near[k];
        break;
      }
    }
  }
  const int id = t.add(x_new, best_parent, best_cost);
  for (std::size_t k = 0; k < m; ++k) {
    const int j = s.near[k];
    if (j == best_parent) continue;
    const double c = best_cost + dist(t.at(j), x_new, dim);
    if (c >= t.cost(j) - 1e-12) continue;
    if (s.known[k] < 0) s.known[k] = ctx.motionBetweenValid(x_new, t.at(j)) ? 1 : 0;
    if (s.known[k] == 1) {
      t.reparent(j, id, c);
      rewired = true;
    }
  }
  return id;
}

/// Moves from `a` towards `b` by at most `step`; writes the end point and returns the distance moved.
inline double steer(const double* a, const double* b, double step, int dim, double* out) {
  const double d = dist(a, b, dim);
  const double f = d > step ? step / d : 1.0;
  for (int i = 0; i < dim; ++i) out[i] = a[i] + (b[i] - a[i]) * f;
  return d > step ? step : d;
}

}  // namespace naograsp::planning::detail
