// Perception speed: our organized-image pipeline beside the stock PCL tutorial pipeline (removeNaN,
// VoxelGrid 1 cm, SACSegmentation, ExtractIndices, EuclideanClusterExtraction 2 cm), on the same frames in
// the same run; plus PCD loading (ours vs pcl::io::loadPCDFile). Per-stage times are reported as counters
// (ms, mean over the iterations). Frames: the shared mOSD captures and the PCL tutorial scene.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdlib>
#include <filesystem>
#include <map>

#include "naograsp/core/memory.hpp"
#include "naograsp/perception/pcd_io.hpp"
#include "naograsp/peers/pcl_reference.hpp"
#include "naograsp/perception/pipeline.hpp"

namespace {
using namespace naograsp::perception;
using namespace naograsp::peers;

const char* kFrames[] = {"mosd_learn2.pcd", "mosd_learn43.pcd", "milk_cartoon_all_small_clorox.pcd"};

std::string framePath(int k) { return std::string(NAOGRASP_SHARED_DIR) + "/clouds/" + kFrames[k]; }

const Cloud& frame(int k) {
  static std::map<int, Cloud> cache;
  auto it = cache.find(k);
  if (it == cache.end()) it = cache.emplace(k, loadPcd(framePath(k))).first;
  return it->second;
}

bool haveFrames(benchmark::State& state) {
  if (std::filesystem::exists(framePath(int(state.range(0))))) return true;
  state.SkipWithError("../shared/clouds is absent");
  return false;
}

void BM_OursPipeline(benchmark::State& state) {
  if (!haveFrames(state)) return;
  const Cloud& c = frame(int(state.range(0)));
  const PerceptionConfig cfg;
  std::map<std::string, double> stage;
  double n = 0;
  for (auto _ : state) {
    auto r = runPipeline(c, cfg);
    if (!r) {
      state.SkipWithError(r.message().c_str());
      return;
    }
    for (const auto& s : r->timing) stage[s.stage] += s.ms;
    n += 1;
    benchmark::DoNotOptimize(r->target.center);
  }
  for (const auto& [k, v] : stage) state.counters["ms_" + k] = v / n;
  state.SetLabel(kFrames[state.range(0)]);
}

// All 45 mOSD learn frames (../shared/clouds/mosd_learn), loaded before timing; one iteration runs our
// pipeline (default config, automatic colour) on every frame and then the PCL tutorial pipeline on every frame
// (each converted once, outside the timing). Counters: median and max thread-CPU ms per frame of each, and the ratio of
// the medians (PCL / ours), measured in the same run on the same warm heap.
// Thread CPU time (ms): under load, wall time also counts the time the scheduler gave to others.
double threadCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e3 * double(t.tv_sec) + 1e-6 * double(t.tv_nsec);
}

void BM_LearnSetOursVsPcl(benchmark::State& state) {
  const std::string dir = std::string(NAOGRASP_SHARED_DIR) + "/clouds/mosd_learn";
  if (!std::filesystem::exists(dir + "/learn0.pcd")) {
    state.SkipWithError("../shared/clouds/mosd_learn is absent");
    return;
  }
  static std::vector<Cloud> frames;
  static std::vector<PclCloud> pcl_frames;
  if (frames.empty())
    for (int k = 0; k < 45; ++k) {
      frames.push_back(loadPcd(dir + "/learn" + std::to_string(k) + ".pcd"));
      pcl_frames.push_back(PclCloud::load(dir + "/learn" + std::to_string(k) + ".pcd"));
    }
  const PerceptionConfig cfg;
  std::vector<double> ours, pcl;
  // Per frame, the fastest of the iterations (of the whole run and of each stage): on a shared machine the
  // median over frames of these is the steadiest figure to compare changes with.
  std::vector<double> ours_best(frames.size(), 1e300);
  std::map<std::string, std::vector<double>> stage_best;
  for (auto _ : state) {
    for (std::size_t f = 0; f < frames.size(); ++f) {
      const double t0 = threadCpuMs();
      auto r = runPipeline(frames[f], cfg);
      const double ms = threadCpuMs() - t0;
      ours.push_back(ms);
      ours_best[f] = std::min(ours_best[f], ms);
      if (r)
        for (const auto& st : r.value().timing) {
          auto& v = stage_best[st.stage];
          v.resize(frames.size(), 1e300);
          v[f] = std::min(v[f], st.ms);
        }
      benchmark::DoNotOptimize(r);
    }
    for (const auto& c : pcl_frames) {
      const double t0 = threadCpuMs();
      const PclTutorialResult r = runPclTutorialPipeline(c);
      pcl.push_back(threadCpuMs() - t0);
      benchmark::DoNotOptimize(r.plane_inliers);
    }
  }
  auto med = [](std::vector<double> v) {
    v.erase(std::remove(v.begin(), v.end(), 1e300), v.end());
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[v.size() / 2];
  };
  state.counters["ours_median_ms"] = med(ours);
  state.counters["ours_max_ms"] = *std::max_element(ours.begin(), ours.end());
  state.counters["ours_best_of_runs_median_ms"] = med(ours_best);
  state.counters["pcl_median_ms"] = med(pcl);
  state.counters["pcl_max_ms"] = *std::max_element(pcl.begin(), pcl.end());
  state.counters["pcl_over_ours"] = med(pcl) / med(ours);
  for (auto& [name, v] : stage_best) state.counters["stage_" + name + "_best_median_ms"] = med(v);
}
BENCHMARK(BM_LearnSetOursVsPcl)->Unit(benchmark::kMillisecond)->Iterations(5);

// Ours alone over the learn set (for profiling: `perf record ./perception_bench --benchmark_filter=LearnSetOurs`).
void BM_LearnSetOurs(benchmark::State& state) {
  const std::string dir = std::string(NAOGRASP_SHARED_DIR) + "/clouds/mosd_learn";
  if (!std::filesystem::exists(dir + "/learn0.pcd")) {
    state.SkipWithError("../shared/clouds/mosd_learn is absent");
    return;
  }
  std::vector<Cloud> frames;
  for (int k = 0; k < 45; ++k) frames.push_back(loadPcd(dir + "/learn" + std::to_string(k) + ".pcd"));
  const PerceptionConfig cfg;
  for (auto _ : state)
    for (const auto& c : frames) benchmark::DoNotOptimize(runPipeline(c, cfg));
  state.counters["ms_per_frame"] = benchmark::Counter(45.0 * 1e-3, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_LearnSetOurs)->Unit(benchmark::kMillisecond)->MinTime(3.0);

// The cloud as a PCL user has it: loaded once by pcl::io::loadPCDFile (bench/pcl_tutorial_standalone.cpp
// times the same stages in a program of its own, and must agree with this).
const PclCloud& pclFrame(int k) {
  static std::map<int, PclCloud> cache;
  auto it = cache.find(k);
  if (it == cache.end()) it = cache.emplace(k, PclCloud::load(framePath(k))).first;
  return it->second;
}

void BM_PclTutorialPipeline(benchmark::State& state) {
  if (!haveFrames(state)) return;
  const PclCloud& c = pclFrame(int(state.range(0)));
  double nan = 0, vox = 0, plane = 0, ex = 0, cl = 0, n = 0;
  for (auto _ : state) {
    const PclTutorialResult r = runPclTutorialPipeline(c);
    nan += r.ms_remove_nan, vox += r.ms_voxel, plane += r.ms_plane, ex += r.ms_extract, cl += r.ms_cluster, n += 1;
    benchmark::DoNotOptimize(r.plane_inliers);
  }
  state.counters["ms_remove_nan"] = nan / n;
  state.counters["ms_voxel"] = vox / n;
  state.counters["ms_plane"] = plane / n;
  state.counters["ms_extract"] = ex / n;
  state.counters["ms_cluster"] = cl / n;
  state.counters["ms_stages_sum"] = (nan + vox + plane + ex + cl) / n;
  state.SetLabel(kFrames[state.range(0)]);
}

// The old, wrong baseline kept for the record: converting into PCL's type inside every call (fresh 2 x 10 MB
// each time, handed back to the kernel after the call) inflated removeNaNFromPointCloud from ~1 ms to 9-27 ms
// (page faults of its never-touched output). Not the figure to publish; see BM_PclTutorialPipeline.
void BM_PclTutorialConvertingEachCall(benchmark::State& state) {
  if (!haveFrames(state)) return;
  const Cloud& c = frame(int(state.range(0)));
  double nan = 0, n = 0;
  for (auto _ : state) {
    const PclTutorialResult r = runPclTutorialPipeline(c);
    nan += r.ms_remove_nan, n += 1;
    benchmark::DoNotOptimize(r.plane_inliers);
  }
  state.counters["ms_remove_nan"] = nan / n;
  state.SetLabel(kFrames[state.range(0)]);
}

void BM_LoadOurs(benchmark::State& state) {
  if (!haveFrames(state)) return;
  const std::string p = framePath(int(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(loadPcd(p).xyz.data());
  state.SetLabel(kFrames[state.range(0)]);
}

void BM_LoadPcl(benchmark::State& state) {
  if (!haveFrames(state)) return;
  const std::string p = framePath(int(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(loadPcdWithPcl(p).xyz.data());
  state.SetLabel(kFrames[state.range(0)]);
}

// Writing a capture's clouds: our PCD encoder on a whole frame (binary_compressed is what naograsp cloud
// writes; binary for comparison), bytes in memory, no file system.
void BM_EncodeOurs(benchmark::State& state) {
  if (!haveFrames(state)) return;
  const Cloud& c = frame(int(state.range(0)));
  const auto enc = state.range(1) ? naograsp::perception::PcdEncoding::kBinaryCompressed
                                  : naograsp::perception::PcdEncoding::kBinary;
  std::size_t bytes = 0;
  for (auto _ : state) bytes = naograsp::perception::encodePcd(c, enc).size();
  state.counters["MB_out"] = double(bytes) / 1e6;
  state.SetLabel(std::string(kFrames[state.range(0)]) + (state.range(1) ? " binary_compressed" : " binary"));
}

BENCHMARK(BM_EncodeOurs)->ArgsProduct({{0, 1, 2}, {0, 1}})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OursPipeline)->DenseRange(0, 2)->Unit(benchmark::kMillisecond)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_PclTutorialPipeline)->DenseRange(0, 2)->Unit(benchmark::kMillisecond)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_PclTutorialConvertingEachCall)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LoadOurs)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LoadPcl)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);

}  // namespace

using naograsp::perception::setImageThreads;

int main(int argc, char** argv) {
  // One core: OpenCV's worker threads would otherwise hide work from the per-thread CPU time.
  setImageThreads(1);
  // Contenders run one after another on the same warm heap (DEVELOPERS.md): no page faults for whoever
  // runs after a big run. NAOGRASP_BENCH_COLD_HEAP=1 leaves glibc's defaults (to show the effect).
  if (!std::getenv("NAOGRASP_BENCH_COLD_HEAP")) naograsp::keepFreedMemory();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
