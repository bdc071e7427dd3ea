#include "naograsp/grasp/grasp_run.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "naograsp/core/rng.hpp"
#include "naograsp/core/timer.hpp"
#include "naograsp/grasp/hand_space.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "naograsp/kinematics/inverse.hpp"
#include "naograsp/kinematics/workspace.hpp"
#include "naograsp/mapping/arm_collision.hpp"
#include "naograsp/planning/planner.hpp"

namespace naograsp::grasp {
namespace {

std::string fmt(const Vec3& p) {
  std::ostringstream s;
  s.precision(4);
  s << std::fixed << "(" << p.x() << ", " << p.y() << ", " << p.z() << ")";
  return s.str();
}

JointVector asState(const Vec3& p) {
  JointVector s(3);
  s << p.x(), p.y(), p.z();
  return s;
}

Vec3 asPoint(const JointVector& s) { return Vec3(s[0], s[1], s[2]); }

double polylineLength(const std::vector<Vec3>& path) {
  double l = 0;
  for (std::size_t i = 1; i < path.size(); ++i) l += (path[i] - path[i - 1]).norm();
  return l;
}

/// Points every `spacing` along the polyline, both ends and every vertex included.
std::vector<Vec3> resample(const std::vector<Vec3>& path, double spacing) {
  std::vector<Vec3> out;
  if (path.empty()) return out;
  out.push_back(path.front());
  for (std::size_t i = 1; i < path.size(); ++i) {
    const Vec3 a = path[i - 1], b = path[i];
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / spacing)));
    for (int k = 1; k <= n; ++k) out.push_back(a + (b - a) * (static_cast<double>(k) / n));
  }
  return out;
}

/// Runs the configured planner in the space given by `checker`.
planning::PlanResult runPlanner(const GraspPlannerConfig& pc, const planning::PlanProblem& problem,
                                const planning::StateChecker& checker, double step, Rng& rng,
                                const std::function<bool()>& cancel) {
  planning::StopCondition stop;
  stop.max_iterations = pc.iterations;
  stop.max_time_s = pc.time_s;
  stop.cancel = cancel;
  switch (pc.kind) {
    case PlannerKind::kRrt: {
      planning::RrtSettings s;
      s.step = step;
      return planning::planRrt(problem, checker, s, rng, stop);
    }
    case PlannerKind::kRrtStar: {
      planning::RrtStarSettings s;
      s.step = step;
      s.stop_at_first = pc.stop_at_first;
      return planning::planRrtStar(problem, checker, s, rng, stop);
    }
    case PlannerKind::kImprovedRrtStar: {
      planning::ImprovedRrtStarSettings s;
      s.step = step;
      s.stop_at_first = pc.stop_at_first;
      return planning::planImprovedRrtStar(problem, checker, s, rng, stop);
    }
  }
  return {};
}

struct Stages {
  std::vector<StageTiming>& out;
  Stopwatch sw;
  void mark(const std::string& stage) {
    out.push_back({stage, sw.elapsedMs()});
    sw.restart();
  }
};

}  // namespace

Result<GraspRun> runGrasp(const perception::Cloud& capture, const calibration::Similarity& T_torso_camera,
                          const GraspConfig& config, const std::function<bool()>& cancel) {
  using R = Result<GraspRun>;
  Stopwatch total;
  GraspRun run;
  Stages stages{run.timing, {}};
  const auto arm = kinematics::ArmModel::nao(config.side, 4);
  run.start_joints = config.start_joints;

  // 1. Target in the camera frame, then in the torso frame.
  auto perceived = perception::runPipeline(capture, config.perception);
  if (!perceived.ok()) return R::failure(Status::kNotFound, "perception: " + perceived.message());
  run.perception = std::move(perceived).value();
  const auto& target = run.perception.target;
  run.target_center_camera = target.center;
  run.target_center_torso = T_torso_camera.apply(target.center);
  run.target_centroid_torso = T_torso_camera.apply(target.centroid);
  run.target_box_torso.T_torso_box.linear() = T_torso_camera.rotationMatrix() * target.box.axes;
  run.target_box_torso.T_torso_box.translation() = T_torso_camera.apply(target.box.center);
  run.target_box_torso.half_extents = 0.5 * T_torso_camera.scale * target.box.size_m;
  stages.mark("perception");

  // 2. Occupancy map from the same capture, without the target and without the arm at its capture state.
  std::vector<Vec3> points;
  points.reserve(capture.size());
  for (const auto& p : capture.xyz)
    if (p.finite()) points.push_back(T_torso_camera.apply(p.vec()));
  mapping::ExclusionRegions exclude;
  exclude.boxes.push_back(run.target_box_torso);
  const auto capsules = mapping::armCapsules(arm, config.collision, config.start_joints);
  exclude.capsules.assign(capsules.begin(), capsules.end());
  exclude.margin_m = config.exclude_margin_m;
  std::size_t removed = 0;
  points = mapping::excludePoints(points, exclude, &removed);
  run.excluded_points = removed;
  run.map_points = points.size();
  auto map = std::make_shared<mapping::OccupancyMap>(config.map);
  map->insertScan(points, T_torso_camera.translation);
  run.map = map;
  stages.mark("map");
  if (cancel && cancel()) return R::failure(Status::kCancelled, "cancelled after mapping");

  // 3. Waypoints and reachability.
  const Vec3 p0 = kinematics::handPosition(arm, config.start_joints);
  const Vec3 p2 = run.target_center_torso + config.grasp_offset_m;
  const Vec3 p1 = p2 + config.approach_distance_m * config.approach_direction;
  const Vec3 p3 = p2 + Vec3(0, 0, config.lift_height_m);
  const Vec3 p4 = config.place_m;
  run.waypoints = {{"p0", p0}, {"p1", p1}, {"p2", p2}, {"p3", p3}, {"p4", p4}};
  // Exact IK decides reachability (the voxel map is quantised); the reachability map is built only to say
  // how far an unreachable waypoint is from the reachable set.
  const HandIkMap reach_ik(arm, config.start_joints);
  for (const auto& w : run.waypoints) {
    if (reach_ik.reachable(w.position)) continue;
    const auto reach = kinematics::ReachabilityMap::build(arm, config.reach_voxel_m);
    const double d = std::max(reach.distanceToReachable(w.position), config.reach_voxel_m);
    if (w.label == "p2") run.reach_distance_m = d;
    return R::failure(Status::kUnreachable,
                      (w.label == "p2" ? "grasp point p2 " : "waypoint " + w.label + " ") + fmt(w.position) +
                          " m (torso) is unreachable for the " + kinematics::toString(config.side) + " arm: about " +
                          std::to_string(d) + " m from its reachable set");
  }
  stages.mark("reachability");

  // 4. The arm checker over the map; the start state and the waypoints must be free.
  mapping::ArmStateChecker joints(arm, config.collision, map, mapping::CheckMode::kFastThenExact);
  const auto start_kind = joints.explain(config.start_joints);
  if (start_kind != mapping::CollisionKind::kNone)
    return R::failure(Status::kInvalidInput, std::string("start configuration is in collision (") +
                                                 mapping::toString(start_kind) + ")");
  const HandIkMap ik(arm, config.start_joints, &joints);
  HandSpaceChecker hand(ik, joints, config.planner.resolution_m, config.planner.max_joint_jump_rad);
  for (std::size_t i = 1; i < run.waypoints.size(); ++i) {
    if (ik.solve(run.waypoints[i].position)) continue;
    const auto q = reach_ik.solve(run.waypoints[i].position);
    return R::failure(Status::kInvalidInput, "waypoint " + run.waypoints[i].label + " " +
                                                 fmt(run.waypoints[i].position) +
                                                 " m: every arm configuration reaching it is in collision (nearest "
                                                 "to the start: " + mapping::toString(joints.explain(*q)) + ")");
  }
  stages.mark("checker");

  // 5. Segments: straight where free, else planned. Hand space unless joint space is asked for.
  Rng rng(config.planner.seed);
  const Vec3 shoulder = arm.shoulderPosition();
  const double reach_m = arm.maxReach() + 0.01;
  const std::pair<int, int> legs[] = {{0, 1}, {1, 2}, {2, 3}, {3, 4}};
  JointVector q_prev = config.start_joints;
  for (const auto& [ia, ib] : legs) {
    Stopwatch sw;
    SegmentResult seg;
    seg.from = run.waypoints[ia].label;
    seg.to = run.waypoints[ib].label;
    const Vec3 a = run.waypoints[ia].position, b = run.waypoints[ib].position;
    const auto qa = q_prev;
    const auto qb = *ik.solve(b);
    if (config.planner.space == PlanningSpace::kCartesian) {
      seg.straight_free = hand.isMotionValid(asState(a), asState(b));
      if (seg.straight_free) {
        seg.hand_path = {a, b};
      } else {
        planning::PlanProblem problem;
        problem.low = asState(shoulder - Vec3::Constant(reach_m));
        problem.high = asState(shoulder + Vec3::Constant(reach_m));
        problem.start = asState(a);
        problem.goal = asState(b);
        problem.goal_radius = config.planner.goal_radius_m;
        seg.planned = true;
        seg.planner = toString(config.planner.kind);
        seg.plan = runPlanner(config.planner, problem, hand, config.planner.step_m, rng, cancel);
        if (seg.plan.status == Status::kCancelled) return R::failure(Status::kCancelled, "cancelled while planning");
        if (!seg.plan.solved())
          return R::failure(Status::kTimeout, "no collision-free path " + seg.from + " -> " + seg.to +
                                                  " within the budget (" + std::to_string(seg.plan.iterations) +
                                                  " iterations, " + std::to_string(seg.plan.time_s) + " s): " +
                                                  seg.plan.message);
        for (const auto& s : seg.plan.path) seg.hand_path.push_back(asPoint(s));
        if ((seg.hand_path.back() - b).norm() > 1e-12) {
          if (!hand.isMotionValid(asState(seg.hand_path.back()), asState(b)))
            return R::failure(Status::kTimeout, "path " + seg.from + " -> " + seg.to + " ends " +
                                                    std::to_string((seg.hand_path.back() - b).norm()) +
                                                    " m from the waypoint and cannot be joined to it");
          seg.hand_path.push_back(b);
        }
        seg.plan.path.clear();
        seg.plan.trees.clear();
      }
      // IK conversion with continuity: nearest to the previous sample; where that branch is blocked or
      // jumps, the reference map the planner validated.
      const auto dense = resample(seg.hand_path, config.planner.resolution_m);
      JointVector q = qa;
      for (std::size_t i = 1; i < dense.size(); ++i) {
        auto next = ik.solveNear(dense[i], q);
        if (!next || (*next - q).cwiseAbs().maxCoeff() > config.planner.max_joint_jump_rad ||
            !joints.isMotionValid(q, *next))
          next = ik.solve(dense[i]);
        if (!next)
          return R::failure(Status::kFailed, "IK conversion of " + seg.from + " -> " + seg.to + " failed at " +
                                                 fmt(dense[i]) + " m");
        q = *next;
        seg.joints.push_back(q);
      }
    } else {
      planning::PlanProblem problem;
      problem.low = arm.lowerLimits();
      problem.high = arm.upperLimits();
      problem.start = qa;
      problem.goal = qb;
      problem.goal_radius = config.planner.goal_radius_rad;
      seg.straight_free = joints.isMotionValid(qa, qb);
      std::vector<JointVector> jpath{qa, qb};
      if (!seg.straight_free) {
        seg.planned = true;
        seg.planner = toString(config.planner.kind);
        seg.plan = runPlanner(config.planner, problem, joints, config.planner.step_rad, rng, cancel);
        if (seg.plan.status == Status::kCancelled) return R::failure(Status::kCancelled, "cancelled while planning");
        if (!seg.plan.solved())
          return R::failure(Status::kTimeout, "no collision-free joint path " + seg.from + " -> " + seg.to +
                                                  " within the budget: " + seg.plan.message);
        jpath = seg.plan.path;
        if ((jpath.back() - qb).norm() > 1e-12) {
          if (!joints.isMotionValid(jpath.back(), qb))
            return R::failure(Status::kTimeout, "joint path " + seg.from + " -> " + seg.to + " cannot be joined to its goal");
          jpath.push_back(qb);
        }
        seg.plan.path.clear();
        seg.plan.trees.clear();
      }
      // Densify in joint space so that keyframes are close together.
      for (std::size_t i = 1; i < jpath.size(); ++i) {
        const int n = std::max(1, static_cast<int>(std::ceil((jpath[i] - jpath[i - 1]).cwiseAbs().maxCoeff() / 0.05)));
        for (int k = 1; k <= n; ++k) seg.joints.push_back(jpath[i - 1] + (jpath[i] - jpath[i - 1]) * (double(k) / n));
      }
      seg.hand_path.push_back(a);
      for (const auto& qq : seg.joints) seg.hand_path.push_back(kinematics::handPosition(arm, qq));
    }
    seg.length_m = polylineLength(seg.hand_path);
    if (!seg.joints.empty()) q_prev = seg.joints.back();
    seg.time_ms = sw.elapsedMs();
    run.segments.push_back(std::move(seg));
  }
  stages.mark("planning");

  // 6. Keyframes every keyframe_spacing_m of hand travel, timed under the velocity limits; hand events.
  JointTrajectory& traj = run.trajectory;
  traj.joint_names = arm.jointNames();
  double t = 0.0;
  JointVector q_cur = config.start_joints;
  for (const auto& seg : run.segments) {
    // Keyframes are executed as joint-space interpolations, so a dense sample is skipped only when the
    // joint segment from the last keyframe to the next kept one is itself valid.
    std::vector<JointVector> keys;
    JointVector last = q_cur;
    Vec3 last_hand = kinematics::handPosition(arm, q_cur);
    for (std::size_t i = 0; i < seg.joints.size(); ++i) {
      const bool final_sample = i + 1 == seg.joints.size();
      const Vec3 next_hand =
          final_sample ? Vec3::Constant(1e9) : kinematics::handPosition(arm, seg.joints[i + 1]);
      const bool next_too_far = (next_hand - last_hand).norm() > config.trajectory.keyframe_spacing_m + 1e-12;
      if (final_sample || next_too_far || !joints.isMotionValid(last, seg.joints[i + 1])) {
        keys.push_back(seg.joints[i]);
        last = seg.joints[i];
        last_hand = kinematics::handPosition(arm, last);
      }
    }
    t = appendTimed(traj, arm, q_cur, t, keys, config.trajectory.velocity_fraction, config.trajectory.min_segment_s,
                    seg.to);
    if (!keys.empty()) q_cur = keys.back();
    if (seg.to == "p2" && config.trajectory.hand_close_s > 0) {
      traj.hand_events.push_back({t, "close", "p2"});
      t += config.trajectory.hand_close_s;
      traj.times_s.push_back(t);
      traj.joints.push_back(q_cur);
      traj.labels.push_back("p2_closed");
    }
  }
  if (config.trajectory.hand_open_s > 0) {
    traj.hand_events.push_back({t, "open", "p4"});
    t += config.trajectory.hand_open_s;
    traj.times_s.push_back(t);
    traj.joints.push_back(q_cur);
    traj.labels.push_back("p4_open");
  }
  stages.mark("trajectory");

  // 7. Independent check: limits, velocities, exact FCL collision along every keyframe interval, and the
  // hand at the grasp point.
  // The check uses half the planning margin: planning validated states at discrete steps with the full
  // margin, so the robot's continuous motion between them stays clear of the other half.
  mapping::ArmCollisionConfig check_collision = config.collision;
  check_collision.safety_margin_m *= 0.5;
  const mapping::FclArmChecker exact(arm, check_collision, map.get());
  run.check = checkTrajectory(traj, config.start_joints, arm, exact, config.check.resolution_rad);
  for (std::size_t k = 0; k < traj.size(); ++k)
    if (traj.labels[k] == "p2") run.final_hand_error_m = (kinematics::handPosition(arm, traj.joints[k]) - p2).norm();
  stages.mark("check");
  run.total_ms = total.elapsedMs();
  if (!run.check.ok())
    return R::failure(Status::kFailed, "independent trajectory check failed: " + run.check.first_problem);
  if (run.final_hand_error_m > config.check.final_tolerance_m)
    return R::failure(Status::kFailed, "hand ends " + std::to_string(run.final_hand_error_m) +
                                           " m from the grasp point (tolerance " +
                                           std::to_string(config.check.final_tolerance_m) + " m)");
  return run;
}

}  // namespace naograsp::grasp
