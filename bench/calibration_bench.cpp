// Calibration speed: the full pipeline (LTLS + Ceres with covariance, Umeyama beside) and each method alone,
// on 20, 100 and 1000 common points with Kinect-like noise. Fixtures are built outside the timed loop.
#include <benchmark/benchmark.h>

#include <atomic>
#include <cmath>
#include <string>

#include "naograsp/workflow/capture_calibration.hpp"
#include "naograsp/calibration/calibrate.hpp"
#include "naograsp/calibration/joint_log.hpp"
#include "naograsp/perception/pcd_io.hpp"
#include "naograsp/core/rng.hpp"

namespace {
using naograsp::Rng;
using naograsp::Vec3;
using namespace naograsp::calibration;
namespace workflow = naograsp::workflow;
namespace perception = naograsp::perception;
namespace calibration = naograsp::calibration;

PointPairs makePairs(int n) {
  Rng rng(1000 + n);
  const Similarity T = Similarity::fromParts(
      1.005,
      Eigen::Quaterniond(preRotationOptical()) * Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Vec3(1, -2, 1).normalized())),
      Vec3(-1.0, 0.05, 0.35));
  const Similarity T_ct = T.inverse();
  PointPairs p;
  for (int i = 0; i < n; ++i) {
    const Vec3 pt(rng.uniform(-0.05, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(-0.1, 0.35));
    Vec3 pc = T_ct.apply(pt);
    const double s = 0.0012 + 0.0019 * std::pow(std::max(pc.z() - 0.4, 0.0), 2);
    pc += Vec3(rng.normal(0, s), rng.normal(0, s), rng.normal(0, s));
    p.camera.push_back(pc);
    p.torso.push_back(pt);
  }
  return p;
}

void BM_Calibrate_LtlsCeres(benchmark::State& st) {
  const PointPairs p = makePairs(static_cast<int>(st.range(0)));
  for (auto _ : st) {
    auto r = calibrate(p);
    if (!r) st.SkipWithError(r.message().c_str());
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_Calibrate_LtlsCeres)->Arg(20)->Arg(100)->Arg(1000)->Unit(benchmark::kMillisecond);

void BM_Calibrate_LtlsCeresNoCovariance(benchmark::State& st) {
  const PointPairs p = makePairs(static_cast<int>(st.range(0)));
  CalibrationSettings s;
  s.refine.covariance = false;
  for (auto _ : st) {
    auto r = calibrate(p, s);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_Calibrate_LtlsCeresNoCovariance)->Arg(20)->Arg(100)->Arg(1000)->Unit(benchmark::kMillisecond);

void BM_Ltls(benchmark::State& st) {
  const PointPairs p = makePairs(static_cast<int>(st.range(0)));
  for (auto _ : st) {
    auto r = solveLtls(p);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_Ltls)->Arg(20)->Arg(100)->Arg(1000)->Unit(benchmark::kMillisecond);

void BM_CeresRefine(benchmark::State& st) {
  const PointPairs p = makePairs(static_cast<int>(st.range(0)));
  const Similarity init = solveLtls(p)->T_torso_camera;
  for (auto _ : st) {
    auto r = refineCeres(p, init, RefineSettings{});
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_CeresRefine)->Arg(20)->Arg(100)->Arg(1000)->Unit(benchmark::kMillisecond);

void BM_Umeyama(benchmark::State& st) {
  const PointPairs p = makePairs(static_cast<int>(st.range(0)));
  for (auto _ : st) {
    auto r = solveUmeyama(p);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_Umeyama)->Arg(20)->Arg(100)->Arg(1000)->Unit(benchmark::kMillisecond);

// The capture mode on the shipped set calib/captures (scripts/make-calib-set.sh): per capture, the PCD load and
// the marker search (colour, mask, clusters, sphere fit); and the whole set (all captures, FK, then LTLS + Ceres).
const std::string kCaptureDir = std::string(NAOGRASP_SOURCE_DIR) + "/calib/captures";

workflow::CaptureSetInput shippedInput() {
  workflow::CaptureSetInput in;
  in.folder = kCaptureDir;
  in.joints_path = kCaptureDir + "/joints.csv";
  in.log = calibration::readJointLog(in.joints_path);
  in.marker_offset_hand_m = Vec3(0.03, 0, 0);
  in.marker.radius_m = 0.02;
  in.marker.hsv = perception::parseHsvRange(workflow::kDefaultMarkerHsv, "bench");
  return in;
}

void BM_FindMarker(benchmark::State& st) {
  const workflow::CaptureSetInput in = shippedInput();
  const perception::Cloud cloud = perception::loadPcd(kCaptureDir + "/" + in.log.entries.front().capture);
  for (auto _ : st) {
    auto fit = workflow::findMarker(cloud, in.marker);
    benchmark::DoNotOptimize(fit);
  }
}
BENCHMARK(BM_FindMarker)->Unit(benchmark::kMillisecond);

void BM_CaptureSetCalibration(benchmark::State& st) {
  const workflow::CaptureSetInput in = shippedInput();
  for (auto _ : st) {
    const workflow::CaptureSet cs = workflow::collectCaptures(in).value();
    auto rep = calibration::calibrate(cs.pairs);
    benchmark::DoNotOptimize(rep);
  }
  st.counters["captures"] = double(in.log.entries.size());
}
BENCHMARK(BM_CaptureSetCalibration)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
