// Mapping benchmarks: scan insertion (ours beside OctoMap's stock insertPointCloud, same frame, same
// resolution), and arm-state checks (fast distance-field checker beside the FCL checker, same map), plus
// the fast checker's disagreement rate against FCL on 10^5 random states.
//
//   build/bench/mapping_bench                       # everything
//   build/bench/mapping_bench --benchmark_filter=Insert
//
// Frames: the mOSD captures (camera optical frame) are placed in the torso frame with a fixed, documented
// camera pose (0.55 m up, 0.15 m behind the torso origin, pitched 0.9 rad down), so the table lies in the
// arm's workspace. The insert benchmarks cast from that camera origin.
#include <benchmark/benchmark.h>

#include <octomap/OcTree.h>

#include <cstdio>
#include <memory>

#include "naograsp/core/rng.hpp"
#include "naograsp/kinematics/arm_model.hpp"
#include "naograsp/mapping/arm_collision.hpp"
#include "naograsp/mapping/occupancy_map.hpp"
#include "naograsp/perception/pcd_io.hpp"
#include "naograsp/perception/pipeline.hpp"

namespace {

using namespace naograsp;
using namespace naograsp::mapping;

struct Frame {
  std::vector<Vec3> full;      // every finite point, torso frame
  std::vector<Vec3> voxel1cm;  // one point per 1 cm voxel (perception's voxel grid)
  Vec3 origin;
  bool ok = false;
};

const Frame& frame(const std::string& name) {
  static std::map<std::string, Frame> cache;
  auto it = cache.find(name);
  if (it != cache.end()) return it->second;
  Frame f;
  try {
    const perception::Cloud cloud = perception::loadPcd(std::string(NAOGRASP_SHARED_DIR) + "/clouds/" + name);
    const Mat3 R_torso_optical = (Mat3() << 0, 0, 1, -1, 0, 0, 0, -1, 0).finished();
    const Mat3 R = Eigen::AngleAxisd(0.9, Vec3::UnitY()).toRotationMatrix() * R_torso_optical;
    f.origin = Vec3(-0.15, -0.05, 0.55);
    std::vector<int> finite;
    for (std::size_t i = 0; i < cloud.size(); ++i)
      if (cloud.xyz[i].finite()) {
        finite.push_back(static_cast<int>(i));
        f.full.push_back(R * cloud.xyz[i].vec() + f.origin);
      }
    perception::VoxelParams vp;
    vp.leaf_size_m = 0.01;
    for (int i : perception::voxelGrid(cloud, finite, vp)) f.voxel1cm.push_back(R * cloud.xyz[i].vec() + f.origin);
    f.ok = true;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mapping_bench: %s\n", e.what());
  }
  return cache.emplace(name, std::move(f)).first->second;
}

octomap::Pointcloud toOctomap(const std::vector<Vec3>& pts) {
  octomap::Pointcloud c;
  for (const Vec3& p : pts) c.push_back(float(p.x()), float(p.y()), float(p.z()));
  return c;
}

const char* kFrames[] = {"mosd_learn2.pcd", "mosd_learn43.pcd"};

// OctoMap's stock insert: insertPointCloud(cloud, origin, max_range 3 m, lazy = false, discretize = false) on
// a prebuilt octomap::Pointcloud (its conversion is not timed), into a fresh 1 cm tree.
void BM_InsertStock(benchmark::State& state, bool voxel) {
  const Frame& f = frame(kFrames[state.range(0)]);
  if (!f.ok) return state.SkipWithError("shared clouds missing");
  const octomap::Pointcloud cloud = toOctomap(voxel ? f.voxel1cm : f.full);
  const octomap::point3d o(float(f.origin.x()), float(f.origin.y()), float(f.origin.z()));
  for (auto _ : state) {
    octomap::OcTree tree(0.01);
    tree.insertPointCloud(cloud, o, 3.0, false, false);
    benchmark::DoNotOptimize(tree.size());
  }
  state.counters["points"] = double(cloud.size());
  state.SetLabel(kFrames[state.range(0)]);
}

// Ours: OccupancyMap::insertScan(kFast) into a fresh 1 cm map (includes the conversion from our points).
void BM_InsertOurs(benchmark::State& state, bool voxel) {
  const Frame& f = frame(kFrames[state.range(0)]);
  if (!f.ok) return state.SkipWithError("shared clouds missing");
  const auto& pts = voxel ? f.voxel1cm : f.full;
  InsertStats st;
  for (auto _ : state) {
    OccupancyMap map;
    st = map.insertScan(pts, f.origin, InsertMethod::kFast);
    benchmark::DoNotOptimize(st.free_updates);
  }
  state.counters["points"] = double(pts.size());
  state.counters["rays"] = double(st.endpoint_voxels);
  state.counters["free_updates"] = double(st.free_updates);
  state.counters["scratch_cells"] = double(st.scratch_cells);
  state.SetLabel(kFrames[state.range(0)]);
}
BENCHMARK_CAPTURE(BM_InsertStock, full_frame, false)->DenseRange(0, 1)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_InsertOurs, full_frame, false)->DenseRange(0, 1)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_InsertStock, voxel_1cm, true)->DenseRange(0, 1)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_InsertOurs, voxel_1cm, true)->DenseRange(0, 1)->Unit(benchmark::kMillisecond);

// ---------------------------------------------------------------------------------------------------------
// Arm-state checks against the map of mosd_learn43 (5-DOF right arm, default geometry).

struct CheckFixture {
  std::shared_ptr<OccupancyMap> map;
  kinematics::ArmModel arm = kinematics::ArmModel::nao(kinematics::Side::kRight, 5);
  ArmCollisionConfig cfg = defaultArmCollisionConfig(kinematics::Side::kRight);
  std::unique_ptr<ArmStateChecker> fast, exact, both;
  std::vector<JointVector> states;
  bool ok = false;
};

const CheckFixture& checkFixture() {
  static CheckFixture fx = [] {
    CheckFixture c;
    const Frame& f = frame("mosd_learn43.pcd");
    if (!f.ok) return c;
    c.map = std::make_shared<OccupancyMap>();
    c.map->insertScan(f.full, f.origin);
    c.fast = std::make_unique<ArmStateChecker>(c.arm, c.cfg, c.map, CheckMode::kFast);
    c.exact = std::make_unique<ArmStateChecker>(c.arm, c.cfg, c.map, CheckMode::kExact);
    c.both = std::make_unique<ArmStateChecker>(c.arm, c.cfg, c.map, CheckMode::kFastThenExact);
    Rng rng(2024);
    for (int k = 0; k < 100000; ++k) {
      JointVector q(c.arm.dof());
      for (int i = 0; i < c.arm.dof(); ++i) q[i] = rng.uniform(c.arm.lowerLimits()[i], c.arm.upperLimits()[i]);
      c.states.push_back(q);
    }
    c.ok = true;
    return c;
  }();
  return fx;
}

void runChecks(benchmark::State& state, const ArmStateChecker& checker) {
  const CheckFixture& fx = checkFixture();
  std::size_t i = 0, n_valid = 0, n = 0;
  for (auto _ : state) {
    n_valid += checker.isValid(fx.states[i]);
    ++n;
    if (++i == fx.states.size()) i = 0;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(n));
  state.counters["valid_fraction"] = double(n_valid) / double(n);
}

void BM_StateCheck_Fast(benchmark::State& state) {
  if (!checkFixture().ok) return state.SkipWithError("shared clouds missing");
  runChecks(state, *checkFixture().fast);
}
void BM_StateCheck_FastThenExact(benchmark::State& state) {
  if (!checkFixture().ok) return state.SkipWithError("shared clouds missing");
  runChecks(state, *checkFixture().both);
}
void BM_StateCheck_Fcl(benchmark::State& state) {
  if (!checkFixture().ok) return state.SkipWithError("shared clouds missing");
  runChecks(state, *checkFixture().exact);
}
BENCHMARK(BM_StateCheck_Fast);
BENCHMARK(BM_StateCheck_FastThenExact);
BENCHMARK(BM_StateCheck_Fcl);

// One FCL capsule-vs-octree collide call (the figure DEVELOPERS.md quotes, ~170k/s): the forearm capsule
// of the random states.
void BM_FclCapsuleVsOctree(benchmark::State& state) {
  const CheckFixture& fx = checkFixture();
  if (!fx.ok) return state.SkipWithError("shared clouds missing");
  std::vector<Capsule> caps;
  for (std::size_t k = 0; k < 10000; ++k) caps.push_back(armCapsules(fx.arm, fx.cfg, fx.states[k])[1]);
  std::size_t i = 0, hits = 0;
  for (auto _ : state) {
    hits += fx.exact->exact()->capsuleHitsMap(caps[i]);
    if (++i == caps.size()) i = 0;
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["hit_fraction"] = double(hits) / double(state.iterations());
}
BENCHMARK(BM_FclCapsuleVsOctree);

// Distance-field construction for the arm's region (what ArmStateChecker does once per map).
void BM_BuildDistanceField(benchmark::State& state) {
  const CheckFixture& fx = checkFixture();
  if (!fx.ok) return state.SkipWithError("shared clouds missing");
  const DistanceFieldParams p = armFieldRegion(fx.arm, fx.cfg, 0.01);
  std::size_t cells = 0;
  for (auto _ : state) {
    DistanceField f(*fx.map, p);
    cells = f.nx() * f.ny() * f.nz();
    benchmark::DoNotOptimize(f.occupiedCells());
  }
  state.counters["cells"] = double(cells);
}
BENCHMARK(BM_BuildDistanceField)->Unit(benchmark::kMillisecond);

// The fast checker's disagreement with FCL on the 10^5 random states (once; counters, not timing).
void BM_Disagreement(benchmark::State& state) {
  const CheckFixture& fx = checkFixture();
  if (!fx.ok) return state.SkipWithError("shared clouds missing");
  std::size_t fcl_coll = 0, fast_only = 0, unsafe = 0;
  for (auto _ : state) {
    fcl_coll = fast_only = unsafe = 0;
    for (const JointVector& q : fx.states) {
      const bool f = fx.fast->isValid(q), e = fx.exact->isValid(q);
      fcl_coll += !e;
      fast_only += (!f && e);
      unsafe += (f && !e);
    }
  }
  const double n = double(fx.states.size());
  state.counters["states"] = n;
  state.counters["fcl_collision_rate"] = double(fcl_coll) / n;
  state.counters["fast_only_collision_rate"] = double(fast_only) / n;
  state.counters["fast_free_fcl_collision"] = double(unsafe);
}
BENCHMARK(BM_Disagreement)->Iterations(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
