#include "naograsp/planning/planner.hpp"

#include "naograsp/core/validate.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <sstream>

#include "planning/insert.hpp"
#include "planning/tree.hpp"

namespace naograsp::planning {

namespace {
[[noreturn]] void badSetting(const std::string& source, const std::string& field, double value, const std::string& rule) {
  checkField(source, field, false, value, rule);
  throw ConfigError(source);  // not reached
}
}  // namespace

void PlanProblem::validate(const std::string& source) const {
  const auto n = start.size();
  if (n < 2 || n > 7) throw ConfigError(source + ": dimension " + std::to_string(n) + " (must be 2..7)");
  auto same = [&](const JointVector& v, const char* what) {
    if (v.size() != n)
      throw ConfigError(source + ": " + what + " has " + std::to_string(v.size()) +
                        " values (expected " + std::to_string(n) + ")");
    if (!v.allFinite()) throw ConfigError(source + ": " + what + " is not finite");
  };
  same(low, "low bounds");
  same(high, "high bounds");
  same(goal, "goal");
  same(start, "start");
  for (Eigen::Index i = 0; i < n; ++i)
    if (!(low[i] < high[i])) throw ConfigError(source + ": bounds axis " + std::to_string(i) + " has low >= high");
  if (!(goal_radius >= 0.0) || !std::isfinite(goal_radius)) badSetting(source, "goal_radius", goal_radius, "must be >= 0");
}

StopCondition StopCondition::iterations(std::uint64_t n) {
  StopCondition s;
  s.max_iterations = n;
  return s;
}

StopCondition StopCondition::seconds(double t) {
  StopCondition s;
  s.max_time_s = t;
  return s;
}

void RrtSettings::validate(const std::string& source) const {
  if (!(step > 0.0) || !std::isfinite(step)) badSetting(source, "step", step, "must be > 0");
  if (!(goal_bias >= 0.0 && goal_bias < 1.0)) badSetting(source, "goal_bias", goal_bias, "must be in [0, 1)");
}

void RrtStarSettings::validate(const std::string& source) const {
  if (!(step > 0.0) || !std::isfinite(step)) badSetting(source, "step", step, "must be > 0");
  if (!(goal_bias >= 0.0 && goal_bias < 1.0)) badSetting(source, "goal_bias", goal_bias, "must be in [0, 1)");
  if (!(fixed_radius > 0.0) || !std::isfinite(fixed_radius)) badSetting(source, "fixed_radius", fixed_radius, "must be > 0");
  if (!(grid_cell >= 0.0) || !std::isfinite(grid_cell)) badSetting(source, "grid_cell", grid_cell, "must be >= 0");
}

void ImprovedRrtStarSettings::validate(const std::string& source) const {
  RrtStarSettings::validate(source);
  if (shortcut_attempts < 0) badSetting(source, "shortcut_attempts", shortcut_attempts, "must be >= 0");
  if (tighten_sweeps < 1) badSetting(source, "tighten_sweeps", tighten_sweeps, "must be >= 1");
}

double PlanResult::costAtTime(double t_s) const {
  double c = std::numeric_limits<double>::infinity();
  for (const auto& s : cost_history) {
    if (s.time_s > t_s) break;
    c = s.cost;
  }
  return c;
}

double PlanResult::timeToCost(double c) const {
  for (const auto& s : cost_history)
    if (s.cost <= c) return s.time_s;
  return -1.0;
}

double pathLength(const std::vector<JointVector>& path) {
  double l = 0.0;
  for (std::size_t i = 1; i < path.size(); ++i) l += (path[i] - path[i - 1]).norm();
  return l;
}

std::vector<JointVector> truncateAtGoal(const std::vector<JointVector>& path, const JointVector& goal,
                                        double goal_radius) {
  if (path.empty()) return path;
  const double r2 = goal_radius * goal_radius;
  if ((path[0] - goal).squaredNorm() <= r2) return {path[0]};
  for (std::size_t i = 1; i < path.size(); ++i) {
    // Smallest t in [0, 1] with |a + t (b - a) - g| <= R: |f + t d|^2 = R^2.
    const JointVector d = path[i] - path[i - 1];
    const JointVector f = path[i - 1] - goal;
    const double a = d.squaredNorm(), b = 2.0 * f.dot(d), c = f.squaredNorm() - r2;
    if (a <= 0.0) continue;
    const double disc = b * b - 4.0 * a * c;
    if (disc < 0.0) continue;
    const double t = (-b - std::sqrt(disc)) / (2.0 * a);
    if (t > 1.0) continue;
    if (t < 0.0 && (-b + std::sqrt(disc)) / (2.0 * a) < 0.0) continue;  // ball behind the segment
    std::vector<JointVector> out(path.begin(), path.begin() + static_cast<std::ptrdiff_t>(i));
    out.push_back(path[i - 1] + std::clamp(t, 0.0, 1.0) * d);
    return out;
  }
  return path;
}

std::vector<JointVector> shortcutPath(const std::vector<JointVector>& path, const StateChecker& checker, int attempts,
                                      Rng& rng, std::uint64_t* motion_checks) {
  std::vector<JointVector> p = path;
  if (p.size() < 3) return p;
  std::vector<double> s;
  auto arc = [&]() {
    s.assign(p.size(), 0.0);
    for (std::size_t i = 1; i < p.size(); ++i) s[i] = s[i - 1] + (p[i] - p[i - 1]).norm();
  };
  arc();
  auto locate = [&](double u) {
    const auto it = std::upper_bound(s.begin(), s.end(), u);
    std::size_t i = static_cast<std::size_t>(it - s.begin());
    return std::min(i == 0 ? 0 : i - 1, p.size() - 2);
  };
  auto pointAt = [&](std::size_t i, double u) -> JointVector {
    const double len = s[i + 1] - s[i];
    const double t = len > 0.0 ? std::clamp((u - s[i]) / len, 0.0, 1.0) : 0.0;
    return p[i] + t * (p[i + 1] - p[i]);
  };
  std::vector<JointVector> next;
  for (int a = 0; a < attempts && p.size() >= 3; ++a) {
    double u1 = rng.uniform(0.0, s.back()), u2 = rng.uniform(0.0, s.back());
    if (u1 > u2) std::swap(u1, u2);
    const std::size_t i1 = locate(u1), i2 = locate(u2);
    if (i1 == i2) continue;  // same segment: nothing to gain
    const JointVector p1 = pointAt(i1, u1), p2 = pointAt(i2, u2);
    if (motion_checks) ++*motion_checks;
    if (!checker.isMotionValid(p1, p2)) continue;
    const double old_len = u2 - u1, new_len = (p2 - p1).norm();
    if (new_len >= old_len - 1e-12) continue;
    next.clear();
    next.insert(next.end(), p.begin(), p.begin() + static_cast<std::ptrdiff_t>(i1 + 1));
    if ((p1 - next.back()).norm() > 1e-12) next.push_back(p1);
    if ((p2 - p[i2 + 1]).norm() > 1e-12) next.push_back(p2);
    next.insert(next.end(), p.begin() + static_cast<std::ptrdiff_t>(i2 + 1), p.end());
    p.swap(next);
    arc();
  }
  return p;
}

namespace {

using MotionCheck = std::function<bool(const JointVector&, const JointVector&)>;

/// shortcutPathGreedy's vertex pruning.
std::vector<JointVector> pruneVertices(const std::vector<JointVector>& path, const MotionCheck& valid) {
  // From each kept vertex the farthest later one joined by a valid edge, the last tried first, then by
  // bisection (lo reachable, hi not). With none, the path's own edge, checked too, so that a sampling
  // checker (whose samples of a reversed or cut edge differ) has passed every edge it can.
  const std::size_t last = path.size() - 1;
  std::vector<JointVector> p{path[0]};
  for (std::size_t i = 0; i < last;) {
    std::size_t j = i + 1;
    if (j < last && valid(path[i], path[last])) {
      j = last;
    } else if (j < last) {
      std::size_t hi = last;
      while (hi - j > 1) {
        const std::size_t mid = j + (hi - j) / 2;
        if (valid(path[i], path[mid])) j = mid;
        else hi = mid;
      }
    }
    if (j == i + 1) valid(path[i], path[j]);  // counted; kept whatever it says (the planner's own edge)
    p.push_back(path[j]);
    i = j;
  }
  return p;
}

/// One sweep of shortcutPathGreedy's corner cutting.
std::vector<JointVector> cutCorners(const std::vector<JointVector>& p, const MotionCheck& valid) {
  // Corner v between a (the last point kept) and b is replaced by va, vb on its two edges when the three
  // edges a-va, va-vb and vb-b are valid (each checked as it will stand in the path: the next corner
  // starts from vb).
  std::vector<JointVector> q{p[0]};
  for (std::size_t k = 1; k + 1 < p.size(); ++k) {
    const JointVector& a = q.back();
    const JointVector& v = p[k];
    const JointVector& b = p[k + 1];
    bool cut = false;
    for (const double t : {0.5, 0.25, 0.125}) {
      const JointVector va = v + t * (a - v), vb = v + t * (b - v);
      if (!valid(va, vb) || !valid(a, va) || !valid(vb, b)) continue;
      q.push_back(va);
      q.push_back(vb);
      cut = true;
      break;
    }
    if (!cut) q.push_back(v);
  }
  q.push_back(p.back());
  return q;
}

}  // namespace

std::vector<JointVector> shortcutPathGreedy(const std::vector<JointVector>& path, const StateChecker& checker,
                                            std::uint64_t* motion_checks) {
  if (path.size() < 3) return path;
  const MotionCheck valid = [&](const JointVector& a, const JointVector& b) {
    if (motion_checks) ++*motion_checks;
    return checker.isMotionValid(a, b);
  };
  std::vector<JointVector> p = pruneVertices(path, valid);
  // Three sweeps at most, fewer when one gains nothing: each further sweep shortens the trajectory less
  // than the one before while costing as much run time (measured by grasp_bench on the obstacle scene;
  // the figures are in the notes of the issue that chose three).
  constexpr int kCornerSweeps = 3;
  for (int sweep = 0; sweep < kCornerSweeps && p.size() >= 3; ++sweep) {
    auto q = cutCorners(p, valid);
    if (!(pathLength(q) < pathLength(p))) break;
    p.swap(q);
  }
  return pathLength(p) < pathLength(path) ? p : path;
}

std::vector<JointVector> tightenPath(const std::vector<JointVector>& path, const StateChecker& checker, int max_sweeps,
                                     std::uint64_t* motion_checks, std::size_t max_points) {
  std::vector<JointVector> p = path, q;
  auto valid = [&](const JointVector& a, const JointVector& b) {
    if (motion_checks) ++*motion_checks;
    return checker.isMotionValid(a, b);
  };
  double len = pathLength(p);
  for (int sweep = 0; sweep < max_sweeps && p.size() >= 3; ++sweep) {
    q.clear();
    q.push_back(p[0]);
    for (std::size_t i = 1; i + 1 < p.size(); ++i) {
      const JointVector& a = q.back();
      const JointVector& v = p[i];
      const JointVector& b = p[i + 1];
      if (valid(a, b)) continue;  // v is not needed
      const JointVector da = a - v, db = b - v;
      const double la = da.norm(), lb = db.norm(), m = std::min(la, lb);
      // Cuts shorter than 1e-6 of the length gain nothing measurable and would leave edges grazing the
      // obstacle at rounding distance, where two exact tests may disagree.
      if (m <= 1e-6 * len || q.size() + (p.size() - i) + 1 > max_points) {
        q.push_back(v);
        continue;
      }
      const JointVector ua = da / la, ub = db / lb;
      // Largest valid cut length in (0, m): bisection from lo = 0 (the vertex itself).
      double lo = 0.0, hi = m;
      for (int k = 0; k < 6; ++k) {
        const double mid = 0.5 * (lo + hi);
        if (valid(v + mid * ua, v + mid * ub)) lo = mid;
        else hi = mid;
      }
      if (lo <= 0.0) {
        q.push_back(v);
        continue;
      }
      const JointVector va = v + lo * ua, vb = v + lo * ub;
      // The pieces a-va and vb-b lie on valid edges; checked again so discrete checkers agree too.
      if (!valid(a, va) || !valid(vb, b)) {
        q.push_back(v);
        continue;
      }
      q.push_back(va);
      q.push_back(vb);
    }
    q.push_back(p.back());
    const double nlen = pathLength(q);
    if (!(nlen < len)) break;  // never lengthen (rounding)
    p.swap(q);
    const double gain = len - nlen;
    len = nlen;
    if (gain < 1e-6 * len) break;
  }
  return p;
}

namespace detail {

double karamanFrazzoliGamma(const PlanProblem& pb) {
  const int d = pb.dim();
  double mu = 1.0;
  for (int i = 0; i < d; ++i) mu *= pb.high[i] - pb.low[i];
  const double zeta = std::pow(kPi, d / 2.0) / std::tgamma(d / 2.0 + 1.0);
  return 1.1 * std::pow(2.0 * (1.0 + 1.0 / d) * (mu / zeta), 1.0 / d);
}

bool checkEndpoints(Context& ctx, PlanResult& r) {
  auto inside = [&](const JointVector& q) {
    for (int i = 0; i < ctx.dim; ++i)
      if (q[i] < ctx.pb.low[i] || q[i] > ctx.pb.high[i]) return false;
    return true;
  };
  std::string why;
  if (!inside(ctx.pb.start)) why = "start is outside the bounds";
  else if (!ctx.valid(ctx.pb.start.data())) why = "start is in collision";
  else if (!inside(ctx.pb.goal)) why = "goal is outside the bounds";
  else if (!ctx.valid(ctx.pb.goal.data())) why = "goal is in collision";
  if (why.empty()) return true;
  r.status = Status::kInvalidInput;
  r.message = why + " (checked before planning)";
  r.state_checks = ctx.state_checks;
  return false;
}

void finishResult(Context& ctx, PlanResult& r, std::uint64_t iterations, std::uint64_t nodes) {
  r.iterations = iterations;
  r.nodes = nodes;
  r.state_checks = ctx.state_checks;
  r.motion_checks += ctx.motion_checks;
  r.time_s = ctx.watch.elapsedS();
  if (!r.path.empty()) {
    r.status = Status::kOk;
    if (ctx.cancelled) r.message = "cancelled; best path so far";
  } else if (ctx.cancelled) {
    r.status = Status::kCancelled;
    r.message = "cancelled before a path was found";
  } else {
    r.status = Status::kTimeout;
    std::ostringstream ss;
    ss << "no path found within the budget (" << iterations << " iterations, " << r.time_s << " s)";
    r.message = ss.str();
  }
}

void offerPath(Context& ctx, PlanResult& r, std::vector<JointVector> path, std::uint64_t it) {
  path = truncateAtGoal(path, ctx.pb.goal, ctx.pb.goal_radius);
  const double c = pathLength(path);
  if (!(c < r.cost)) return;
  const double t = ctx.watch.elapsedS();
  if (r.path.empty()) {
    r.first_solution_time_s = t;
    r.first_solution_iteration = it;
    r.first_solution_cost = c;
  }
  r.path = std::move(path);
  r.cost = c;
  r.cost_history.push_back({t, it, c});
}

}  // namespace detail

PlanResult planRrt(const PlanProblem& problem, const StateChecker& checker, const RrtSettings& settings, Rng& rng,
                   const StopCondition& stop) {
  using namespace detail;
  PlanResult r;
  if (!acceptInputs(problem, settings, r)) return r;
  Context ctx(problem, checker, rng, stop);
  if (!checkEndpoints(ctx, r)) return r;
  const int dim = ctx.dim;
  const double cell = settings.step;
  Tree t(dim, problem, true, cell);
  t.reserve(reservedNodes(stop));
  t.add(problem.start.data(), -1, 0.0);
  std::vector<JointVector> branch;
  std::uint64_t it = 0;
  double x_rand[7], x_new[7];
  if (problem.inGoal(problem.start)) offerPath(ctx, r, {problem.start}, 0);
  while (r.path.empty() && !ctx.done(it)) {
    ++it;
    if (rng.uniform01() < settings.goal_bias)
      std::copy(problem.goal.data(), problem.goal.data() + dim, x_rand);
    else
      ctx.sampleUniform(x_rand);
    const int n = t.nearest(x_rand);
    if (steer(t.at(n), x_rand, settings.step, dim, x_new) <= 0.0) continue;
    if (!ctx.valid(x_new) || !ctx.motionBetweenValid(t.at(n), x_new)) continue;
    const int id = t.add(x_new, n, t.cost(n) + dist(t.at(n), x_new, dim));
    if (Eigen::Map<const Eigen::VectorXd>(x_new, dim).operator-(problem.goal).norm() <= problem.goal_radius) {
      t.branch(id, branch);
      offerPath(ctx, r, branch, it);
    }
  }
  if (settings.record_trees) r.trees.push_back(t.snapshot());
  finishResult(ctx, r, it, static_cast<std::uint64_t>(t.size()));
  return r;
}

PlanResult planRrtStar(const PlanProblem& problem, const StateChecker& checker, const RrtStarSettings& settings,
                       Rng& rng, const StopCondition& stop) {
  using namespace detail;
  PlanResult r;
  if (!acceptInputs(problem, settings, r)) return r;
  Context ctx(problem, checker, rng, stop);
  if (!checkEndpoints(ctx, r)) return r;
  const int dim = ctx.dim;
  const double gamma = karamanFrazzoliGamma(problem);
  const double rmax = settings.radius_mode == RadiusMode::kFixed ? settings.fixed_radius : settings.step;
  const double cell = settings.grid_cell > 0.0 ? settings.grid_cell : std::max(rmax, settings.step);
  Tree t(dim, problem, settings.use_grid, cell);
  t.reserve(reservedNodes(stop));
  t.add(problem.start.data(), -1, 0.0);
  StarScratch scratch;
  std::vector<int> goal_nodes;
  std::vector<JointVector> branch;
  double best_tree_cost = std::numeric_limits<double>::infinity();
  bool dirty = false;
  std::uint64_t it = 0;
  double x_rand[7], x_new[7];
  if (problem.inGoal(problem.start)) offerPath(ctx, r, {problem.start}, 0);
  const double gr2 = problem.goal_radius * problem.goal_radius;
  while (!ctx.done(it)) {
    if (settings.stop_at_first && !r.path.empty()) break;
    ++it;
    if (rng.uniform01() < settings.goal_bias)
      std::copy(problem.goal.data(), problem.goal.data() + dim, x_rand);
    else
      ctx.sampleUniform(x_rand);
    const int n = t.nearest(x_rand);
    if (steer(t.at(n), x_rand, settings.step, dim, x_new) <= 0.0) continue;
    if (!ctx.valid(x_new) || !ctx.motionBetweenValid(t.at(n), x_new)) continue;
    bool rewired = false;
    const double rad = starRadius(settings, gamma, dim, t.size());
    const int id = insertStar(ctx, t, n, x_new, rad, settings.lazy, scratch, rewired);
    double g2 = 0.0;
    for (int i = 0; i < dim; ++i) g2 += (x_new[i] - problem.goal[i]) * (x_new[i] - problem.goal[i]);
    const bool new_goal = g2 <= gr2;
    if (new_goal) goal_nodes.push_back(id);
    dirty = dirty || rewired;
    // A new goal node is compared at once; rewiring can lower any goal node's cost, so every 64
    // iterations all goal nodes are compared (a scan per iteration would cost O(goal nodes) each time).
    int best = -1;
    if (new_goal && t.cost(id) < best_tree_cost - 1e-12) best = id;
    if (dirty && (it & 63u) == 0) {
      dirty = false;
      double bc = best >= 0 ? t.cost(best) : best_tree_cost;
      for (int g : goal_nodes)
        if (t.cost(g) < bc - 1e-12) {
          bc = t.cost(g);
          best = g;
        }
    }
    if (best >= 0) {
      best_tree_cost = t.cost(best);
      t.branch(best, branch);
      offerPath(ctx, r, branch, it);
    }
  }
  if (settings.record_trees) r.trees.push_back(t.snapshot());
  finishResult(ctx, r, it, static_cast<std::uint64_t>(t.size()));
  return r;
}

}  // namespace naograsp::planning
