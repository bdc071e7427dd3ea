#pragma once
/// \file The whole grasp run (paper sec. IV.II): capture -> target centre (perception) -> torso frame
/// (calibration) -> reachability of the grasp point -> occupancy map without the target and the arm ->
/// waypoints p0 (hand at the capture-time pose), p1 (pre-grasp), p2 (grasp), p3 (lift), p4 (place) -> the
/// move from the robot's current joints to p0 (joint space), then each segment straight where free, else
/// planned by the improved RRT* in hand space with the whole arm checked; from p2 to the release at p4 the
/// held object's box is attached to the hand and checked with the arm -> IK conversion with continuity ->
/// timing under NAO's velocity limits -> an independent exact re-check of the straight and the sent motion.

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "naograsp/calibration/similarity.hpp"
#include "naograsp/core/error.hpp"
#include "naograsp/core/progress.hpp"
#include "naograsp/grasp/grasp_config.hpp"
#include "naograsp/grasp/trajectory.hpp"
#include "naograsp/mapping/occupancy_map.hpp"
#include "naograsp/perception/cloud.hpp"
#include "naograsp/perception/pipeline.hpp"

namespace naograsp::workflow {

using grasp::GraspConfig;
using grasp::JointTrajectory;
using grasp::TrajectoryCheck;

/// A named hand position (torso frame, m).
struct Waypoint {
  std::string label;  ///< "p0" ... "p4".
  Vec3 position = Vec3::Zero();
};

/// One hand-path segment between two waypoints.
struct SegmentResult {
  std::string from, to;
  bool straight_free = false;       ///< The straight hand segment passed the hand-space edge check.
  bool planned = false;             ///< A planner was run (the straight segment was not free).
  std::string planner;              ///< Planner name when planned.
  planning::PlanResult plan;        ///< Planner statistics when planned (path/trees dropped from copies).
  std::vector<Vec3> hand_path;      ///< Hand positions from `from` to `to` (after shortcutting).
  std::vector<JointVector> joints;  ///< IK of the dense resampled hand path (continuity kept).
  double length_m = 0.0;            ///< Hand path length.
  double time_ms = 0.0;             ///< Straight check + planning + IK conversion.
};

/// Where the robot is when the trajectory starts.
struct RobotState {
  std::optional<JointVector> arm;       ///< Current arm joints (4, rad); unset: assumed at config.start_joints.
  std::optional<double> wrist_yaw_rad;  ///< Current wrist yaw; unset: unknown (its first keyframe allows a
                                        ///< full-range move at the velocity fraction).
};

/// One stage's wall time.
struct StageTiming {
  std::string stage;
  double ms = 0.0;
};

/// Everything a successful run produced.
struct GraspRun {
  perception::PerceptionResult perception;   ///< Camera-frame perception output.
  Vec3 target_center_camera = Vec3::Zero();
  Vec3 target_center_torso = Vec3::Zero();
  Vec3 target_centroid_torso = Vec3::Zero(); ///< Visible-surface centroid.
  mapping::Box target_box_torso;             ///< Estimated object box (left out of the map).
  std::shared_ptr<mapping::OccupancyMap> map;
  std::size_t map_points = 0;                ///< Capture points inserted.
  std::size_t excluded_points = 0;           ///< Left out (target and own arm).
  double reach_distance_m = 0.0;             ///< Distance of p2 from the reachable set (0 = reachable).
  std::vector<Waypoint> waypoints;
  std::vector<SegmentResult> segments;
  JointVector start_joints;                  ///< The trajectory's first state: the current joints.
  bool current_joints_assumed = true;        ///< No current joints were given: the capture-time pose assumed.
  bool wrist_yaw_assumed = true;             ///< No current wrist yaw was given.
  mapping::HeldObject held;                  ///< The object attached to the hand from p2 to the release.
  JointTrajectory trajectory;
  TrajectoryCheck check;
  double final_hand_error_m = 0.0;           ///< |FK(joints at p2) - p2|.
  std::vector<StageTiming> timing;
  double total_ms = 0.0;
  /// Exact (FCL) state checks of the arm checkers, from the waypoints to the keyframes (the independent
  /// check's own count is check.exact_checks): what the fast checker could not decide.
  std::uint64_t exact_checks = 0;
};

// ---- The stages, in the order runGrasp calls them. Each returns a Result; runGrasp stops at the first
// failure and passes its status on.

/// The target found in the capture, in the camera and the torso frame.
struct PerceivedTarget {
  perception::PerceptionResult perception;
  Vec3 center_camera = Vec3::Zero();
  Vec3 center_torso = Vec3::Zero();
  Vec3 centroid_torso = Vec3::Zero();
  mapping::Box box_torso;
};
/// Stage 1, perceive target: perception's pipeline, then the torso frame. Perception's own status on failure.
Result<PerceivedTarget> perceiveTarget(const perception::Cloud& capture, const calibration::Similarity& T_torso_camera,
                                       const perception::PerceptionConfig& config);

/// The occupancy map of the capture without the target and the arm.
struct ObstacleMap {
  std::shared_ptr<mapping::OccupancyMap> map;
  std::size_t points = 0;    ///< Capture points inserted.
  std::size_t excluded = 0;  ///< Left out (target box and the arm at capture time, grown by the margin).
};
/// Stage 3, build obstacle map (after the waypoints: an unreachable target is reported without a map).
/// kInvalidInput when the map config implies more ray steps than mapping::rayStepBudget() (checked before
/// any is cast), kCancelled when `cancel` asks to stop during the insertion.
Result<ObstacleMap> buildObstacleMap(const perception::Cloud& capture, const calibration::Similarity& T_torso_camera,
                                     const mapping::Box& target_box_torso, const GraspConfig& config,
                                     const CancelFn& cancel = {});

/// Stage 2, check waypoints: p0 .. p4 from the target and the config; every one reachable (exact IK; the
/// message gives the distance to the reachable set otherwise), and `reach_distance_m` set for p2.
Result<std::vector<Waypoint>> checkWaypoints(const Vec3& target_center_torso, const GraspConfig& config,
                                             double* reach_distance_m = nullptr);

/// Stage 4, plan segments; stage 5, convert and time; stage 6, verify: see runGrasp (they need the
/// checkers of the run and are internal to it).

/// Runs the grasp pipeline on one capture (camera optical frame) with `T_torso_camera`, the robot at
/// `current`. Expected failures come back as a status: perception's own (kNotFound: no target;
/// kInvalidInput: no table plane or an unusable cloud), kUnreachable (p2 or another waypoint out of reach;
/// the message gives the distance to the reachable set: a certified lower bound, with the nearest
/// reachable point found and its distance, an upper bound), kInvalidInput (start or current configuration
/// in collision, whose message also gives p2's distance to the reachable set, 0; a waypoint in collision,
/// or a planning problem the planner refuses), kTimeout (no collision-free path
/// within the budget), kFailed (IK conversion or the independent check rejected the trajectory: nothing
/// may be sent), kCancelled (`cancel` returned true).
Result<GraspRun> runGrasp(const perception::Cloud& capture, const calibration::Similarity& T_torso_camera,
                          const GraspConfig& config, const RobotState& current = {},
                          const std::function<bool()>& cancel = {});

}  // namespace naograsp::workflow
