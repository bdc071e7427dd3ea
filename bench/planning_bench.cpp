// Planning benchmarks (Google Benchmark): grid vs brute-force neighbour queries, and our RRT* against
// OMPL's RRTstar (radius mode and k-nearest mode) at the same iteration count on the shared 2-D and 3-D
// scenarios, same exact checker. The full tables (time to first solution, cost over time, BIT*, RRTConnect)
// come from `naograsp bench planners`.
#include <benchmark/benchmark.h>

#include <vector>

#include "naograsp/core/memory.hpp"
#include "naograsp/peers/ompl_runner.hpp"
#include "naograsp/planning/planner.hpp"
#include "naograsp/planning/scenario.hpp"
#include "naograsp/planning/spatial_grid.hpp"

namespace {
using namespace naograsp;
using namespace naograsp::planning;

std::string scen(const char* f) { return std::string(NAOGRASP_SOURCE_DIR) + "/tests/data/scenarios/" + f; }

void fill(int n, int dim, std::vector<double>& pts, double lo, double hi, Rng& rng) {
  pts.resize(static_cast<std::size_t>(n) * dim);
  for (auto& v : pts) v = rng.uniform(lo, hi);
}

void BM_GridNearest(benchmark::State& st) {
  const int n = static_cast<int>(st.range(0)), dim = static_cast<int>(st.range(1));
  Rng rng(1);
  std::vector<double> pts;
  fill(n, dim, pts, 0, 40, rng);
  const double lo[7] = {0, 0, 0, 0, 0, 0, 0}, hi[7] = {40, 40, 40, 40, 40, 40, 40};
  SpatialGrid g(dim, lo, hi, 0.5 * dim);
  for (int i = 0; i < n; ++i) g.insert(i, &pts[static_cast<std::size_t>(i) * dim]);
  std::vector<double> q;
  fill(1024, dim, q, 0, 40, rng);
  std::size_t k = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(g.nearest(pts.data(), &q[(k++ & 1023) * dim]));
  }
}
BENCHMARK(BM_GridNearest)->Args({1000, 2})->Args({20000, 2})->Args({20000, 3})->Args({20000, 5});

void BM_BruteNearest(benchmark::State& st) {
  const int n = static_cast<int>(st.range(0)), dim = static_cast<int>(st.range(1));
  Rng rng(1);
  std::vector<double> pts, q;
  fill(n, dim, pts, 0, 40, rng);
  fill(1024, dim, q, 0, 40, rng);
  std::size_t k = 0;
  for (auto _ : st) {
    const double* x = &q[(k++ & 1023) * dim];
    int best = -1;
    double bd = 1e300;
    for (int i = 0; i < n; ++i) {
      double d = 0;
      for (int j = 0; j < dim; ++j) d += (pts[i * dim + j] - x[j]) * (pts[i * dim + j] - x[j]);
      if (d < bd) {
        bd = d;
        best = i;
      }
    }
    benchmark::DoNotOptimize(best);
  }
}
BENCHMARK(BM_BruteNearest)->Args({1000, 2})->Args({20000, 2})->Args({20000, 3})->Args({20000, 5});

// Our RRT* (Karaman-Frazzoli radius capped at the step, as OMPL's radius mode) for the scenario's iterations.
void BM_OursRrtStar(benchmark::State& st, const char* file, bool grid) {
  const Scenario s = loadScenario(scen(file));
  ScenarioChecker chk(s);
  RrtStarSettings set;
  set.step = s.step;
  set.use_grid = grid;
  std::uint64_t seed = 1;
  double cost = 0;
  for (auto _ : st) {
    Rng rng(seed++);
    const PlanResult r = planRrtStar(s.problem, chk, set, rng, StopCondition::iterations(s.iterations));
    cost += r.cost;
    benchmark::DoNotOptimize(r.cost);
  }
  st.counters["cost"] = cost / st.iterations();
  st.counters["iterations"] = s.iterations;
}
BENCHMARK_CAPTURE(BM_OursRrtStar, plane2d_grid, "plane2d_two_quads.yaml", true)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OursRrtStar, plane2d_bruteforce, "plane2d_two_quads.yaml", false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OursRrtStar, box3d_grid, "box3d_four_spheres.yaml", true)->Unit(benchmark::kMillisecond);

void BM_OursImproved(benchmark::State& st, const char* file) {
  const Scenario s = loadScenario(scen(file));
  ScenarioChecker chk(s);
  ImprovedRrtStarSettings set;
  set.step = s.step;
  std::uint64_t seed = 1;
  double cost = 0;
  for (auto _ : st) {
    Rng rng(seed++);
    const PlanResult r = planImprovedRrtStar(s.problem, chk, set, rng, StopCondition::iterations(s.iterations));
    cost += r.cost;
    benchmark::DoNotOptimize(r.cost);
  }
  st.counters["cost"] = cost / st.iterations();
}
BENCHMARK_CAPTURE(BM_OursImproved, plane2d, "plane2d_two_quads.yaml")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OursImproved, box3d, "box3d_four_spheres.yaml")->Unit(benchmark::kMillisecond);

#if NAOGRASP_HAVE_OMPL
void BM_OmplRrtStar(benchmark::State& st, const char* file, const char* label) {
  const Scenario s = loadScenario(scen(file));
  ScenarioChecker chk(s);
  naograsp::peers::seedOmpl(1);
  double cost = 0, iters = 0;
  for (auto _ : st) {
    const PlanResult r =
        naograsp::peers::runOmplPlanner(label, s, chk, StopCondition::iterations(static_cast<std::uint64_t>(s.iterations)));
    cost += r.cost;
    iters += static_cast<double>(r.iterations);
    benchmark::DoNotOptimize(r.cost);
  }
  st.counters["cost"] = cost / st.iterations();
  st.counters["iterations"] = iters / st.iterations();
}
BENCHMARK_CAPTURE(BM_OmplRrtStar, plane2d_radius, "plane2d_two_quads.yaml", "OMPL RRTstar(radius)")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OmplRrtStar, plane2d_knearest, "plane2d_two_quads.yaml", "OMPL RRTstar")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OmplRrtStar, box3d_radius, "box3d_four_spheres.yaml", "OMPL RRTstar(radius)")
    ->Unit(benchmark::kMillisecond);
#endif

}  // namespace

int main(int argc, char** argv) {
  naograsp::keepFreedMemory();  // the same warm heap for our planners and OMPL's
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
