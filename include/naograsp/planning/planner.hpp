#pragma once
/// \file Planning problems in R^n (n = 2..7), stop conditions, results, and the three planners of the
/// paper as VAMP-style free functions:
/// - planRrt: LaValle, "Rapidly-exploring random trees", TR 98-11, 1998 (goal-biased, stops at first path).
/// - planRrtStar: Karaman & Frazzoli, "Sampling-based algorithms for optimal motion planning", IJRR 2011
///   (ChooseParent + Rewire; radius from their rule or the paper's fixed r; anytime).
/// - planImprovedRrtStar: Khadka, "Research on humanoid robot grasp object", IJSRP 2019, sec. IV: grid
///   neighbour search plus two trees grown towards each other and connected (after Kuffner & LaValle's
///   RRT-Connect, ICRA 2000, and Klemm et al.'s RRT*-Connect, ROBIO 2015), rewiring in both, anytime.
///   Optional: informed sampling (Gammell et al., "Informed RRT*", IROS 2014), lazy parent selection
///   (checks candidate edges in cost order only until one is valid), direct bridges between the trees
///   before the first path, and path shortcutting.
///
/// Trees are flat arrays (coordinates, parent index, cost, first-child/next-sibling), never pointer trees.
/// Path cost is Euclidean length from the start to the first point inside the goal ball.

#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "naograsp/core/error.hpp"
#include "naograsp/core/progress.hpp"
#include "naograsp/core/rng.hpp"
#include "naograsp/core/types.hpp"
#include "naograsp/planning/state_checker.hpp"

namespace naograsp::planning {

/// A point-robot problem in R^n: box bounds, start, and a goal ball.
struct PlanProblem {
  JointVector low;            ///< Lower bounds, dim values.
  JointVector high;           ///< Upper bounds, dim values.
  JointVector start;          ///< Start state.
  JointVector goal;           ///< Centre of the goal region.
  double goal_radius = 0.0;   ///< Goal region: closed ball of this radius around `goal` (>= 0).

  /// Dimension n.
  int dim() const { return static_cast<int>(start.size()); }
  /// Throws ConfigError "<source>: ..." unless sizes agree, 2 <= n <= 7, low < high, and all values are finite.
  void validate(const std::string& source = "plan problem") const;
  /// True if `q` lies in the closed goal ball.
  bool inGoal(const JointVector& q) const { return (q - goal).norm() <= goal_radius; }
};

/// When to stop: an iteration budget and/or a wall-clock budget and/or an external flag (OMPL's
/// termination conditions). Unset budgets are unlimited; at least one should be set.
struct StopCondition {
  std::uint64_t max_iterations = std::numeric_limits<std::uint64_t>::max();  ///< Iteration budget.
  double max_time_s = std::numeric_limits<double>::infinity();                ///< Time budget (s).
  CancelFn cancel;  ///< Optional: returns true to stop (e.g. on SIGINT). Polled every 64 iterations.

  /// Only an iteration budget.
  static StopCondition iterations(std::uint64_t n);
  /// Only a time budget.
  static StopCondition seconds(double t);
};

/// How RRT* chooses its neighbour radius.
enum class RadiusMode {
  kFixed,             ///< The paper's fixed r (`fixed_radius`).
  kKaramanFrazzoli,   ///< r = min(step, 1.1 * gamma* (log n / n)^(1/d)), gamma* over the bounds' volume (as OMPL).
};
inline constexpr EnumName<RadiusMode> kRadiusModeNames[] = {{RadiusMode::kFixed, "fixed"}, {RadiusMode::kKaramanFrazzoli, "karaman_frazzoli"}};
constexpr const auto& enumNames(RadiusMode) { return kRadiusModeNames; }

/// RRT settings.
struct RrtSettings {
  double step = 1.0;            ///< Maximum extension length (> 0).
  double goal_bias = 0.05;      ///< Probability of sampling the goal centre, in [0, 1).
  bool record_trees = false;    ///< Copy the tree(s) into the result (for drawings).
  /// Throws ConfigError "<source>: <field> = <value> (<rule>)" if a value is out of range.
  void validate(const std::string& source = "planner settings") const;
};

/// RRT* settings (also the base of the improved RRT*'s).
struct RrtStarSettings {
  double step = 1.0;                           ///< Maximum extension length (> 0).
  double goal_bias = 0.05;                     ///< Probability of sampling the goal centre (one-tree only).
  RadiusMode radius_mode = RadiusMode::kKaramanFrazzoli;  ///< Neighbour radius rule.
  double fixed_radius = 1.5;                   ///< r for RadiusMode::kFixed (> 0).
  bool use_grid = true;                        ///< Grid near/nearest search; false = brute force (for comparison).
  double grid_cell = 0.0;                      ///< Grid cell side; 0 = automatic (max(radius, step)).
  bool lazy = true;                            ///< Check parent candidates in cost order only until one is valid.
  bool stop_at_first = false;                  ///< Return at the first solution instead of improving.
  bool record_trees = false;                   ///< Copy the tree(s) into the result (for drawings).
  /// Throws ConfigError "<source>: <field> = <value> (<rule>)" if a value is out of range.
  void validate(const std::string& source = "planner settings") const;
};

/// Improved RRT* settings: RRT* plus two trees, informed sampling and shortcutting.
struct ImprovedRrtStarSettings : RrtStarSettings {
  bool informed = true;                ///< After the first path, sample only inside its informed ellipse.
  bool shortcut = true;                ///< Shortcut each improved path (random shortcuts, exact checks).
  int shortcut_attempts = 100;         ///< Shortcut attempts per improved path (>= 0).
  /// Shortcut with shortcutPathGreedy (deterministic, no random draws) instead of `shortcut_attempts`
  /// random shortcuts: far fewer motion checks on paths whose edges are costly to check.
  bool shortcut_greedy = false;
  /// Until the first path, grow the trees as plain RRT-Connect (nearest parent, greedy connect, no
  /// ChooseParent/Rewire); at the first path both trees are rewired once and RRT* insertion takes over.
  bool connect_first = true;
  /// Until the first path, also try direct bridges (after BIT*'s heuristic ordering of straight edges,
  /// Gammell et al., IJRR 2020, and RRT-Connect's direct connection): first the straight start-goal edge,
  /// then batches of states drawn in the informed ellipsoid of a growing cost bound, tried cheapest
  /// (|start - x| + |x - goal|) first, each joined by a straight edge of any length to the node of each
  /// tree through which it is cheapest to reach (else the nearest node). All of the first four batches'
  /// iterations, and later every fourth, are bridge attempts.
  bool bridge = true;
  /// After the first path, drop a new state before insertion when even a straight line through it
  /// (|start - x| + |x - goal|) cannot beat the best cost, and skip the connect step when the new node's
  /// cost-to-come plus the distance to the other root cannot beat it.
  bool prune = true;
  /// Feed every improved (post-processed) path back into the start tree as a chain of RRT* insertions,
  /// so the trees rewire around it. Off by default: measured slower (bench planners --ablations, "+seed"),
  /// because tree paths must then beat the post-processed cost before they are post-processed themselves.
  bool seed_trees = false;
  /// Tighten each improved path after shortcutting (tightenPath, `tighten_sweeps` sweeps at most).
  /// Only used when the checker's exactMotions() is true: with a sampling checker, tightened edges graze
  /// obstacles between samples (a finer re-check finds contacts).
  bool tighten = true;
  int tighten_sweeps = 30;  ///< Sweeps of tightenPath per improved path (>= 1).
  /// Throws ConfigError "<source>: <field> = <value> (<rule>)" if a value is out of range.
  void validate(const std::string& source = "planner settings") const;
};

/// One point of the best-cost-over-time curve (recorded at every improvement).
struct CostSample {
  double time_s = 0.0;          ///< Since the planner started.
  std::uint64_t iteration = 0;  ///< Iteration at which it was found.
  double cost = 0.0;            ///< Best path cost so far.
};

/// A tree copied out for drawings: state i at states[i * dim], parent[i] = -1 for the root.
struct TreeSnapshot {
  int dim = 0;
  std::vector<double> states;
  std::vector<int> parent;
};

/// Planner output (after OMPL's PlannerStatus plus VAMP's statistics).
struct PlanResult {
  Status status = Status::kFailed;  ///< kOk (path found), kTimeout (budget spent, no path), kInvalidInput
                                    ///< (settings out of range, malformed problem, or start/goal invalid:
                                    ///< checked before planning), kCancelled. Planners never throw for
                                    ///< their inputs: every such problem is this status with its reason.
  std::string message;              ///< Human-readable reason when status != kOk.
  std::vector<JointVector> path;    ///< Start ... first state in the goal ball (empty without a path).
  double cost = std::numeric_limits<double>::infinity();  ///< Length of `path`.
  std::uint64_t iterations = 0;     ///< Sampling iterations run.
  std::uint64_t nodes = 0;          ///< Nodes in all trees.
  std::uint64_t state_checks = 0;   ///< Calls to StateChecker::isValid.
  std::uint64_t motion_checks = 0;  ///< Calls to StateChecker::isMotionValid.
  double time_s = 0.0;              ///< Total planning time.
  double first_solution_time_s = -1.0;  ///< Time of the first path (-1 if none).
  std::uint64_t first_solution_iteration = 0;  ///< Iteration of the first path.
  double first_solution_cost = std::numeric_limits<double>::infinity();  ///< Cost of the first path.
  std::vector<CostSample> cost_history;  ///< Best cost at every improvement, in time order, non-increasing.
  std::vector<TreeSnapshot> trees;       ///< Start tree (and goal tree), when record_trees is set.

  /// True when a path was found.
  bool solved() const { return status == Status::kOk; }
  /// Best cost at time t (infinity before the first path), from cost_history.
  double costAtTime(double t_s) const;
  /// First time the best cost was <= `cost` (-1 if never).
  double timeToCost(double cost) const;
};

/// Goal-biased RRT; returns at the first path. Start and goal centre must be valid (else kInvalidInput).
/// All three planners follow one error rule: bad settings, a malformed problem and an invalid start or goal
/// give PlanResult::status kInvalidInput with the reason (the field named), never an exception.
PlanResult planRrt(const PlanProblem& problem, const StateChecker& checker, const RrtSettings& settings, Rng& rng,
                   const StopCondition& stop);
/// RRT* (one tree, goal bias, ChooseParent + Rewire); anytime until `stop` unless stop_at_first.
PlanResult planRrtStar(const PlanProblem& problem, const StateChecker& checker, const RrtStarSettings& settings,
                       Rng& rng, const StopCondition& stop);
/// The paper's improved RRT*: grid search, two rewired trees joined by a connect step, anytime.
PlanResult planImprovedRrtStar(const PlanProblem& problem, const StateChecker& checker,
                               const ImprovedRrtStarSettings& settings, Rng& rng, const StopCondition& stop);

/// Euclidean length of a polyline.
double pathLength(const std::vector<JointVector>& path);
/// Cuts a path at its first point inside the goal ball (entering point computed exactly on the segment).
/// Returns the path unchanged if it never enters the ball.
std::vector<JointVector> truncateAtGoal(const std::vector<JointVector>& path, const JointVector& goal,
                                        double goal_radius);
/// Random shortcutting with exact motion checks: `attempts` times picks two points along the path (by arc
/// length) and replaces the stretch between them by a straight segment if it is valid. Never lengthens
/// the path; counts motion checks in `motion_checks`.
std::vector<JointVector> shortcutPath(const std::vector<JointVector>& path, const StateChecker& checker, int attempts,
                                      Rng& rng, std::uint64_t* motion_checks = nullptr);

/// Deterministic shortcutting (no random draws: the same path always gives the same result). Vertex
/// pruning first: from the start, the farthest later vertex joined to the current one by a valid straight
/// edge is the next vertex (the last vertex tried first, then the ones between by bisection: a heuristic,
/// validity along a path is not monotone; with none, the path's own edge). Then up to three sweeps of
/// corner cutting (fewer when a sweep does not shorten the path): each corner v between a (the last point kept) and b is replaced by the points v + t (a - v) and
/// v + t (b - v), for the largest t of 1/2, 1/4, 1/8 whose three new edges are valid. Every edge of the
/// result passed `checker` as it stands, endpoints and direction, which matters for sampling checkers (the
/// one exception: where no farther vertex is reachable, the path's own edge is kept even if its check
/// fails, as the planner's). Never lengthens the path; counts motion checks in `motion_checks`: about
/// log2(vertices) + 1 per vertex kept plus at most 9 per corner and sweep, instead of one per random attempt.
std::vector<JointVector> shortcutPathGreedy(const std::vector<JointVector>& path, const StateChecker& checker,
                                            std::uint64_t* motion_checks = nullptr);

/// Local path optimisation by corner cutting (after Chaikin's scheme, with validity): sweeps over the
/// interior vertices; a vertex is dropped when the straight edge between its neighbours is valid, else it
/// is replaced by two points at equal distance l along its two edges, with l the largest valid value found
/// by bisection (the cut edge then grazes the obstacle, so the path converges onto the taut path in its
/// homotopy class). Stops after `max_sweeps`, when a sweep gains less than 1e-6 of the length, or at
/// `max_points` points. Endpoints are kept; never lengthens the path; counts motion checks.
std::vector<JointVector> tightenPath(const std::vector<JointVector>& path, const StateChecker& checker, int max_sweeps,
                                     std::uint64_t* motion_checks = nullptr, std::size_t max_points = 256);

}  // namespace naograsp::planning
