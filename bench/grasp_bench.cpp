// The whole grasp run, capture to checked trajectory, on the bundled scenes (issue goal: <= 1 s on the
// obstacle scene; the paper needed about 17 s for the arm planning alone). Counters give the per-stage
// breakdown in milliseconds (mean over the iterations) and the exact (FCL) state checks.
//   build/bench/grasp_bench --benchmark_min_time=2
#include <benchmark/benchmark.h>

#include <map>
#include <string>

#include "naograsp/calibration/similarity.hpp"
#include "naograsp/core/timer.hpp"
#include "naograsp/mapping/arm_collision.hpp"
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
  double planned = 0, exact_checks = 0, check_exact = 0;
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
    exact_checks += static_cast<double>(r->exact_checks);
    check_exact += static_cast<double>(r->check.exact_checks);
    benchmark::DoNotOptimize(r->trajectory.times_s.data());
  }
  const double n = static_cast<double>(state.iterations());
  for (const auto& [stage, ms] : stage_ms) state.counters[stage + "_ms"] = ms / n;
  state.counters["planned_segments"] = planned / n;
  // FCL state checks: those the planning, conversion and keyframe stages could not leave to the fast
  // checker, and the independent check's (all FCL by design).
  state.counters["fcl_states"] = exact_checks / n;
  state.counters["fcl_states_check"] = check_exact / n;
}

void BM_GraspObstacleCartesian(benchmark::State& s) { runScene(s, "grasp_obstacle", grasp::PlanningSpace::kCartesian); }
void BM_GraspObstacleJoint(benchmark::State& s) { runScene(s, "grasp_obstacle", grasp::PlanningSpace::kJoint); }
void BM_GraspClearCartesian(benchmark::State& s) { runScene(s, "grasp_clear", grasp::PlanningSpace::kCartesian); }

// The expected failures of `naograsp grasp`: how long each takes to answer, the whole run and (counters) the
// stages it passes through, timed by calling the stage functions one after another as runGrasp does
// (perception; waypoints and reachability; map; the start state's FCL check).
enum class Failure { kUnreachable, kOutOfReachMove, kStartInCollision, kNoTarget };

void runFailure(benchmark::State& state, Failure f) {
  auto config = grasp::loadGraspConfig(repo("grasp/grasp.yaml"));
  Status expected = Status::kUnreachable;
  Vec3 scene_shift = Vec3::Zero();  // the whole scene moved (the calibration's translation), torso frame
  switch (f) {
    case Failure::kUnreachable:  // the paper's grasp (--grasp centre) 25 cm beyond the can
      config.grasp.mode = grasp::GraspMode::kCentre;
      config.grasp_offset_m = Vec3(0.25, 0, 0);
      break;
    case Failure::kOutOfReachMove:  // the can 12 cm farther ahead: candidates, then where to stand
      scene_shift = Vec3(0.12, 0, 0);
      break;

    case Failure::kStartInCollision:  // arm folded across the chest, into the torso
      config.start_joints << degToRad(0), degToRad(18), degToRad(0), degToRad(88);
      expected = Status::kInvalidInput;
      break;
    case Failure::kNoTarget:  // nothing green in the scene
      config.perception.color.range = perception::parseHsvRange("50:70,100:255,50:255", "bench");
      expected = Status::kNotFound;
      break;
  }
  auto T = calibration::loadCalibration(repo("calib/calib.yaml"));
  T.translation += scene_shift;
  const auto cloud = perception::loadPcd(repo("clouds/grasp_clear.pcd"));
  std::map<std::string, double> stage_ms;
  for (auto _ : state) {
    auto r = workflow::runGrasp(cloud, T, config, {});
    if (r.ok() || r.status() != expected) {
      state.SkipWithError(("unexpected outcome: " + r.message()).c_str());
      return;
    }
    benchmark::DoNotOptimize(r.message().data());
    state.PauseTiming();
    Stopwatch sw;
    auto t = workflow::perceiveTarget(cloud, T, config.perception);
    stage_ms["perception"] += sw.elapsedMs();
    if (t) {
      sw.restart();
      auto w = workflow::checkWaypoints(t->center_torso, config);
      stage_ms["reachability"] += sw.elapsedMs();
      if (w) {
        sw.restart();
        auto m = workflow::buildObstacleMap(cloud, T, *t, config);
        stage_ms["map"] += sw.elapsedMs();
        sw.restart();  // the start state's check (FCL), as runGrasp does before it builds the arm checker
        const auto arm = kinematics::ArmModel::nao(config.side, 4);
        const mapping::FclArmChecker exact(arm, config.collision, m->map.get());
        benchmark::DoNotOptimize(exact.check(config.start_joints));
        stage_ms["checker"] += sw.elapsedMs();
      }
    }
    state.ResumeTiming();
  }
  const double n = static_cast<double>(state.iterations());
  for (const auto& [stage, ms] : stage_ms) state.counters[stage + "_ms"] = ms / n;
}

void BM_GraspFailUnreachable(benchmark::State& s) { runFailure(s, Failure::kUnreachable); }
void BM_GraspFailOutOfReachMove(benchmark::State& s) { runFailure(s, Failure::kOutOfReachMove); }
void BM_GraspFailStartInCollision(benchmark::State& s) { runFailure(s, Failure::kStartInCollision); }
void BM_GraspFailNoTarget(benchmark::State& s) { runFailure(s, Failure::kNoTarget); }

void BM_LoadCapture(benchmark::State& state) {
  for (auto _ : state) {
    auto c = perception::loadPcd(repo("clouds/grasp_obstacle.pcd"));
    benchmark::DoNotOptimize(c.xyz.data());
  }
}

BENCHMARK(BM_GraspObstacleCartesian)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_GraspObstacleJoint)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_GraspClearCartesian)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_GraspFailUnreachable)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_GraspFailOutOfReachMove)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_GraspFailStartInCollision)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_GraspFailNoTarget)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_LoadCapture)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
