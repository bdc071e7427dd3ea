// The whole grasp run, capture to checked trajectory, on the bundled scenes (issue goal: <= 1 s on the
// obstacle scene; the paper needed about 17 s for the arm planning alone). Counters give the per-stage
// breakdown in milliseconds (mean over the iterations).
//   build/bench/grasp_bench --benchmark_min_time=2
#include <benchmark/benchmark.h>

#include <map>
#include <string>

#include "naograsp/calibration/similarity.hpp"
#include "naograsp/workflow/grasp_run.hpp"
#include "naograsp/perception/pcd_io.hpp"

namespace {

using namespace naograsp;

std::string repo(const std::string& rel) { return std::string(NAOGRASP_SOURCE_DIR) + "/" + rel; }

void runScene(benchmark::State& state, const std::string& scene, grasp::PlanningSpace space) {
  auto config = grasp::loadGraspConfig(repo("grasp/grasp.yaml"));
  config.planner.space = space;
  const auto T = calibration::loadCalibration(repo("calib/calib.yaml"));
  std::map<std::string, double> stage_ms;
  double planned = 0;
  for (auto _ : state) {
    state.PauseTiming();
    const auto cloud = perception::loadPcd(repo("clouds/" + scene + ".pcd"));  // loading is timed apart below
    state.ResumeTiming();
    auto r = workflow::runGrasp(cloud, T, config, {});
    if (!r.ok()) {
      state.SkipWithError(r.message().c_str());
      return;
    }
    for (const auto& s : r->timing) stage_ms[s.stage] += s.ms;
    for (const auto& s : r->segments) planned += s.planned;
    benchmark::DoNotOptimize(r->trajectory.times_s.data());
  }
  const double n = static_cast<double>(state.iterations());
  for (const auto& [stage, ms] : stage_ms) state.counters[stage + "_ms"] = ms / n;
  state.counters["planned_segments"] = planned / n;
}

void BM_GraspObstacleCartesian(benchmark::State& s) { runScene(s, "grasp_obstacle", grasp::PlanningSpace::kCartesian); }
void BM_GraspObstacleJoint(benchmark::State& s) { runScene(s, "grasp_obstacle", grasp::PlanningSpace::kJoint); }
void BM_GraspClearCartesian(benchmark::State& s) { runScene(s, "grasp_clear", grasp::PlanningSpace::kCartesian); }

void BM_LoadCapture(benchmark::State& state) {
  for (auto _ : state) {
    auto c = perception::loadPcd(repo("clouds/grasp_obstacle.pcd"));
    benchmark::DoNotOptimize(c.xyz.data());
  }
}

BENCHMARK(BM_GraspObstacleCartesian)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_GraspObstacleJoint)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_GraspClearCartesian)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_LoadCapture)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
