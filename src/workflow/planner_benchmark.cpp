#include "naograsp/workflow/planner_benchmark.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace naograsp::workflow {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}

double median(std::vector<double> v) {
  if (v.empty()) return kInf;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

Result<BenchmarkRuns> runBenchmark(const std::vector<Contender>& contenders, int rounds, std::uint64_t first_seed,
                                   const CancelFn& cancel, const ProgressFn& progress) {
  using R = Result<BenchmarkRuns>;
  BenchmarkRuns out;
  out.runs.resize(contenders.size());
  const std::size_t total = static_cast<std::size_t>(std::max(rounds, 0)) * contenders.size();
  std::size_t done = 0;
  for (int round = 0; round < rounds; ++round) {
    for (std::size_t i = 0; i < contenders.size(); ++i) {
      if (cancelled(cancel)) {
        out.interrupted = true;
        break;
      }
      planning::PlanResult r = contenders[i].run(first_seed + static_cast<std::uint64_t>(round));
      if (r.status == Status::kInvalidInput) return R::failure(Status::kInvalidInput, r.message);
      r.path.shrink_to_fit();
      out.runs[i].push_back(std::move(r));
      if (progress) progress(++done, total, contenders[i].label);
    }
    // A run stopped by the cancel flag mid-way makes its round incomplete too.
    if (out.interrupted || cancelled(cancel)) {
      out.interrupted = true;
      break;
    }
    out.complete = round + 1;
  }
  if (out.interrupted) {
    if (out.complete == 0) return R::failure(Status::kCancelled, "interrupted during the first round of runs");
    for (auto& r : out.runs) r.resize(static_cast<std::size_t>(out.complete));
  }
  return out;
}

BenchmarkSummary summarizeBenchmark(const BenchmarkRuns& b, double optimum_cost) {
  BenchmarkSummary s;
  s.best_cost_found = kInf;
  double t_max = 0.0;
  for (const auto& runs : b.runs)
    for (const auto& r : runs) {
      if (r.solved()) s.best_cost_found = std::min(s.best_cost_found, r.cost);
      t_max = std::max(t_max, r.time_s);
    }
  s.target_cost = std::isfinite(optimum_cost) ? 1.01 * optimum_cost : 1.02 * s.best_cost_found;
  for (double t : {0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0})
    if (t <= t_max * 1.0001) s.checkpoints_s.push_back(t);
  for (const auto& runs : b.runs) {
    ContenderSummary c;
    std::vector<double> firsts, targets;
    int ok = 0;
    for (const auto& r : runs) {
      firsts.push_back(r.solved() ? r.first_solution_time_s : kInf);
      const double tt = r.timeToCost(s.target_cost);
      targets.push_back(tt >= 0 ? tt : kInf);
      c.mean_time_s += r.time_s;
      c.mean_iterations += static_cast<double>(r.iterations);
      if (!r.solved()) continue;
      ++ok;
      c.mean_points += static_cast<double>(r.path.size());
      c.mean_cost += r.cost;
    }
    const double n = static_cast<double>(runs.size());
    c.success = n > 0 ? ok / n : 0.0;
    c.mean_points = ok ? c.mean_points / ok : kInf;
    c.mean_cost = ok ? c.mean_cost / ok : kInf;
    c.mean_time_s = n > 0 ? c.mean_time_s / n : 0.0;
    c.mean_iterations = n > 0 ? c.mean_iterations / n : 0.0;
    c.median_first_s = median(firsts);
    c.median_to_target_s = median(targets);
    auto medianCostAt = [&](double t) {
      std::vector<double> v;
      for (const auto& r : runs) v.push_back(r.costAtTime(t));
      return median(v);
    };
    for (double t : s.checkpoints_s) c.cost_at_checkpoint.push_back(medianCostAt(t));
    const double lt0 = std::log10(1e-4), lt1 = std::log10(std::max(t_max, 2e-4));
    for (int k = 0; k <= 80; ++k) {
      const double t = std::pow(10.0, lt0 + (lt1 - lt0) * k / 80.0);
      c.curve_time_s.push_back(t);
      c.curve_cost.push_back(medianCostAt(t));
    }
    s.contenders.push_back(std::move(c));
  }
  return s;
}

}  // namespace naograsp::workflow
