// Benchmarks of the kinematics module on FK-generated targets, side by side with orocos-kdl's
// ChainIkSolverPos_LMA on a chain built from the shared NAO URDF via urdfdom (not kdl_parser, which pulls in
// ROS). Every IK benchmark reports its success rate and worst hand-point error as counters.
//   ./build/bench/kinematics_bench --benchmark_min_time=0.5
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "naograsp/core/memory.hpp"
#include "naograsp/core/rng.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "naograsp/kinematics/inverse.hpp"
#include "naograsp/kinematics/workspace.hpp"

#if NAOGRASP_HAVE_URDF && NAOGRASP_HAVE_KDL
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolverpos_lma.hpp>
#include <urdf_parser/urdf_parser.h>
#define NAOGRASP_BENCH_KDL 1
#else
#define NAOGRASP_BENCH_KDL 0
#endif

namespace {

using namespace naograsp;
using namespace naograsp::kinematics;

constexpr int kTargets = 1000;

struct Fixture {
  explicit Fixture(int dof) : model(ArmModel::nao(Side::kRight, dof)) {
    Rng rng(20191206);
    for (int k = 0; k < kTargets; ++k) {
      JointVector q(dof);
      for (int i = 0; i < dof; ++i) q[i] = rng.uniform(model.lowerLimits()[i], model.upperLimits()[i]);
      joints.push_back(q);
      poses.push_back(handPose(model, q));
    }
    mid = (model.lowerLimits() + model.upperLimits()) / 2;
  }
  ArmModel model;
  std::vector<JointVector> joints;
  std::vector<Pose> poses;
  JointVector mid;
};

const Fixture& fixture(int dof) {
  static const Fixture f4(4), f5(5);
  return dof == 4 ? f4 : f5;
}

void report(benchmark::State& state, long solved, long tried, double max_err) {
  state.counters["success_rate"] = tried ? static_cast<double>(solved) / tried : 0.0;
  state.counters["max_err_m"] = max_err;
}

// Per-call wall times (the goal is on the median): each call timed alone, the median reported in us.
struct CallTimes {
  std::vector<double> us;
  CallTimes() { us.reserve(1 << 20); }
  template <class F>
  auto time(F&& f) {
    const auto t0 = std::chrono::steady_clock::now();
    auto r = f();
    const auto t1 = std::chrono::steady_clock::now();
    if (us.size() < us.capacity()) us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    return r;
  }
  void report(benchmark::State& state) {
    if (us.empty()) return;
    std::nth_element(us.begin(), us.begin() + us.size() / 2, us.end());
    state.counters["median_us"] = us[us.size() / 2];
  }
};

void BM_ForwardKinematics(benchmark::State& state) {
  const Fixture& f = fixture(static_cast<int>(state.range(0)));
  ArmData data(f.model);
  std::size_t k = 0;
  for (auto _ : state) {
    forwardKinematics(f.model, f.joints[k], data);
    benchmark::DoNotOptimize(data.T_torso_link[3]);
    k = (k + 1) % kTargets;
  }
}
BENCHMARK(BM_ForwardKinematics)->Arg(4)->Arg(5);

void BM_Jacobian(benchmark::State& state) {
  const Fixture& f = fixture(4);
  ArmData data(f.model);
  std::size_t k = 0;
  for (auto _ : state) {
    computeJacobian(f.model, f.joints[k], data);
    benchmark::DoNotOptimize(data.jacobian);
    k = (k + 1) % kTargets;
  }
}
BENCHMARK(BM_Jacobian);

// Analytical pose IK: every solution of a full hand pose, each validated by FK.
void BM_AnalyticalPoseIk(benchmark::State& state) {
  const Fixture& f = fixture(static_cast<int>(state.range(0)));
  std::size_t k = 0;
  long solved = 0, tried = 0;
  double max_err = 0.0;
  for (auto _ : state) {
    const PoseIkResult r = solvePoseIk(f.model, f.poses[k]);
    benchmark::DoNotOptimize(r.count);
    ++tried;
    if (r.status == Status::kOk) {
      ++solved;
      max_err = std::max(max_err, r.solutions[0].position_error_m);
    }
    k = (k + 1) % kTargets;
  }
  report(state, solved, tried, max_err);
}
BENCHMARK(BM_AnalyticalPoseIk)->Arg(4)->Arg(5);

// Position-only IK, nearest in-limits solution to a neutral seed. nearest_global: share of the targets where
// the answer is the global nearest (within 1e-6 rad of, or at least as near to the seed as, a dense
// elbow-yaw sweep; computed once outside the timed loop).
void BM_PositionIk(benchmark::State& state) {
  const Fixture& f = fixture(4);
  static const double nearest_global = [&f] {
    int good = 0;
    for (int k = 0; k < kTargets; ++k) {
      const Vec3 p = f.poses[k].translation();
      const auto r = solvePositionIk(f.model, p, f.mid);
      const auto ref = solvePositionIkBySweep(f.model, p, f.mid);
      if (!r.ok() || !ref.ok()) continue;
      good += (*r - *ref).norm() <= 1e-6 ||
              (*r - f.mid).squaredNorm() <= (*ref - f.mid).squaredNorm() + 1e-12;
    }
    return static_cast<double>(good) / kTargets;
  }();
  naograsp::keepFreedMemory();
  CallTimes times;
  std::size_t k = 0;
  long solved = 0, tried = 0;
  double max_err = 0.0;
  for (auto _ : state) {
    const auto r = times.time([&] { return solvePositionIk(f.model, f.poses[k].translation(), f.mid); });
    ++tried;
    if (r.ok()) {
      ++solved;
      max_err = std::max(max_err, (handPosition(f.model, *r) - f.poses[k].translation()).norm());
    }
    k = (k + 1) % kTargets;
  }
  report(state, solved, tried, max_err);
  times.report(state);
  state.counters["nearest_global"] = nearest_global;
}
BENCHMARK(BM_PositionIk);

// Distance to the reachable set for targets outside it (points 2-15 cm beyond the hand points of the
// fixture, along the shoulder-hand direction), interval width <= 1 mm.
void BM_DistanceToReachable(benchmark::State& state) {
  const Fixture& f = fixture(4);
  static const std::vector<Vec3> targets = [&f] {
    std::vector<Vec3> out;
    Rng rng(5);
    for (const Pose& T : f.poses) {
      const Vec3 d = (T.translation() - f.model.shoulderPosition()).normalized();
      const Vec3 p = T.translation() + rng.uniform(0.02, 0.15) * d;
      if (!solvePositionIk(f.model, p, f.mid).ok()) out.push_back(p);
    }
    return out;
  }();
  CallTimes times;
  std::size_t k = 0;
  long converged = 0, tried = 0;
  double boxes = 0.0;
  for (auto _ : state) {
    const ReachDistance d = times.time([&] { return distanceToReachable(f.model, targets[k]); });
    benchmark::DoNotOptimize(d.lower_bound_m);
    ++tried;
    converged += d.converged ? 1 : 0;
    boxes += d.boxes;
    k = (k + 1) % targets.size();
  }
  state.counters["converged_rate"] = tried ? static_cast<double>(converged) / tried : 0.0;
  state.counters["mean_boxes"] = tried ? boxes / tried : 0.0;
  times.report(state);
}
BENCHMARK(BM_DistanceToReachable)->Unit(benchmark::kMicrosecond);

// Numerical IK (Levenberg-Marquardt, joint limits), from the neutral seed with random restarts.
void BM_NumericalIk(benchmark::State& state) {
  const bool pose = state.range(0) != 0;
  const Fixture& f = fixture(4);
  Rng rng(7);
  NumericalIkOptions o;
  o.position_only = !pose;
  std::size_t k = 0;
  long solved = 0, tried = 0;
  double max_err = 0.0;
  for (auto _ : state) {
    const auto r = solveNumericalIk(f.model, f.poses[k], f.mid, o, &rng);
    ++tried;
    if (r.ok()) {
      ++solved;
      max_err = std::max(max_err, r->position_error_m);
    }
    k = (k + 1) % kTargets;
  }
  report(state, solved, tried, max_err);
  state.SetLabel(pose ? "pose" : "position");
}
BENCHMARK(BM_NumericalIk)->Arg(0)->Arg(1);

#if NAOGRASP_BENCH_KDL
// KDL chain torso -> r_gripper from the URDF (joint origins and axes); the wrist yaw is fixed for the 4-DOF
// arm and the gripper joint is fixed; HandOffsetZ taken as 12.31 mm as ../shared/nao/README.md explains.
std::unique_ptr<KDL::Chain> kdlChain(int dof) {
  const auto model = urdf::parseURDFFile(std::string(NAOGRASP_SHARED_DIR) + "/nao/nao_V50.urdf");
  if (!model) return nullptr;
  std::vector<urdf::JointConstSharedPtr> joints;
  for (auto link = model->getLink("r_gripper"); link && link->parent_joint;
       link = model->getLink(link->parent_joint->parent_link_name))
    joints.push_back(link->parent_joint);
  auto chain = std::make_unique<KDL::Chain>();
  for (auto it = joints.rbegin(); it != joints.rend(); ++it) {
    const urdf::Joint& j = **it;
    const urdf::Pose& o = j.parent_to_joint_origin_transform;
    double x, y, z, w;
    o.rotation.getQuaternion(x, y, z, w);
    KDL::Vector p(o.position.x, o.position.y, o.position.z);
    if (j.name == "RHand") p.z(-0.01231);
    const KDL::Frame F(KDL::Rotation::Quaternion(x, y, z, w), p);
    const bool moving = j.type == urdf::Joint::REVOLUTE && j.name != "RHand" && !(dof == 4 && j.name == "RWristYaw");
    if (moving) {
      const KDL::Vector axis = F.M * KDL::Vector(j.axis.x, j.axis.y, j.axis.z);
      chain->addSegment(KDL::Segment(j.child_link_name, KDL::Joint(j.name, F.p, axis, KDL::Joint::RotAxis), F));
    } else {
      chain->addSegment(KDL::Segment(j.child_link_name, KDL::Joint(j.name, KDL::Joint::None), F));
    }
  }
  return chain;
}

// KDL's LMA solver on the same targets, same seed; eps 1e-10 to match our accuracy. range(0): 0 position-only
// (weights 1,1,1,0,0,0), 1 full pose (KDL's default rotation weight 0.01).
void BM_KdlLma(benchmark::State& state) {
  const bool pose = state.range(0) != 0;
  const Fixture& f = fixture(4);
  const auto chain = kdlChain(4);
  if (!chain || chain->getNrOfJoints() != 4) {
    state.SkipWithError("cannot build the KDL chain from ../shared/nao/nao_V50.urdf");
    return;
  }
  Eigen::Matrix<double, 6, 1> L;
  L << 1, 1, 1, pose ? 0.01 : 0.0, pose ? 0.01 : 0.0, pose ? 0.01 : 0.0;
  KDL::ChainIkSolverPos_LMA solver(*chain, L, 1e-10, 500, 1e-15);
  KDL::ChainFkSolverPos_recursive fk(*chain);
  KDL::JntArray seed(4), out(4);
  for (int i = 0; i < 4; ++i) seed(i) = f.mid[i];
  std::vector<KDL::Frame> targets;
  for (const Pose& T : f.poses) {
    KDL::Frame F;
    for (int r = 0; r < 3; ++r) {
      F.p(r) = T.translation()[r];
      for (int c = 0; c < 3; ++c) F.M(r, c) = T.linear()(r, c);
    }
    targets.push_back(F);
  }
  // Sanity: KDL's FK of a configuration equals ours.
  {
    KDL::JntArray q(4);
    for (int i = 0; i < 4; ++i) q(i) = f.joints[0][i];
    KDL::Frame F;
    fk.JntToCart(q, F);
    const Vec3 p(F.p.x(), F.p.y(), F.p.z());
    if ((p - f.poses[0].translation()).norm() > 1e-9) {
      state.SkipWithError("KDL chain disagrees with our FK");
      return;
    }
  }
  naograsp::keepFreedMemory();
  CallTimes times;
  std::size_t k = 0;
  long solved = 0, tried = 0;
  double max_err = 0.0;
  for (auto _ : state) {
    const int rc = times.time([&] { return solver.CartToJnt(seed, targets[k], out); });
    ++tried;
    JointVector q(4);
    for (int i = 0; i < 4; ++i) q[i] = out(i);
    const double err = (handPosition(f.model, q) - f.poses[k].translation()).norm();
    if (rc >= 0 && err < 1e-6) {
      ++solved;
      max_err = std::max(max_err, err);
    }
    k = (k + 1) % kTargets;
  }
  report(state, solved, tried, max_err);
  times.report(state);
  state.SetLabel(pose ? "pose" : "position");
}
BENCHMARK(BM_KdlLma)->Arg(0)->Arg(1);
#endif

}  // namespace

BENCHMARK_MAIN();
