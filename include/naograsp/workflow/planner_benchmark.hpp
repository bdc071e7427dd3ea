#pragma once
/// \file Planners side by side on one problem (what `naograsp bench planners` runs): rounds of runs in which
/// every contender runs once with the round's seed (interleaved, so load drifts affect all alike), then
/// per contender the success rate, mean cost and time, the median time to the first path and to a target
/// cost, and the median best cost at time checkpoints and along a log-time curve. The contenders are
/// callbacks, so ours (planning::plan) and the peers (OMPL) are measured by the same loop.

#include <functional>
#include <string>
#include <vector>

#include "naograsp/core/error.hpp"
#include "naograsp/core/progress.hpp"
#include "naograsp/planning/planner.hpp"

namespace naograsp::workflow {

/// One planner in the benchmark.
struct Contender {
  std::string label;    ///< As in the table ("improved RRT*", "OMPL BITstar", ...).
  std::string library;  ///< "naograsp" or the peer's name.
  std::function<planning::PlanResult(std::uint64_t seed)> run;
};

/// The runs, per contender in contender order (complete rounds only).
struct BenchmarkRuns {
  std::vector<std::vector<planning::PlanResult>> runs;
  int complete = 0;          ///< Complete rounds.
  bool interrupted = false;  ///< `cancel` stopped it; the unfinished round was dropped.
};

/// Runs `rounds` rounds (seeds first_seed, first_seed + 1, ...). A contender's kInvalidInput ends the
/// benchmark with that status (the problem is wrong for all). `cancel` is polled before each run; an
/// interrupted benchmark keeps its complete rounds, or fails with kCancelled when there is none.
Result<BenchmarkRuns> runBenchmark(const std::vector<Contender>& contenders, int rounds, std::uint64_t first_seed,
                                   const CancelFn& cancel = {}, const ProgressFn& progress = {});

/// A contender's statistics.
struct ContenderSummary {
  double success = 0, mean_points = 0, mean_cost = 0, mean_time_s = 0, mean_iterations = 0;
  double median_first_s = 0, median_to_target_s = 0;  ///< Infinity when the median run never got there.
  std::vector<double> cost_at_checkpoint;              ///< Median best cost at each checkpoint.
  std::vector<double> curve_time_s, curve_cost;        ///< Median best cost along a log-time axis.
};

/// The summary of a benchmark.
struct BenchmarkSummary {
  double target_cost = 0;      ///< 1.01 x `optimum_cost` when finite, else 1.02 x the best cost found.
  double best_cost_found = 0;  ///< Infinity when no run found a path.
  std::vector<double> checkpoints_s;
  std::vector<ContenderSummary> contenders;
};

/// Summarises the runs; `optimum_cost` may be infinity (unknown).
BenchmarkSummary summarizeBenchmark(const BenchmarkRuns& runs, double optimum_cost);

/// Median of v (infinity for an empty v; infinities count as large values).
double median(std::vector<double> v);

}  // namespace naograsp::workflow
