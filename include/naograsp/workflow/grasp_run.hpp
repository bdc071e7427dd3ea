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
#include "naograsp/grasp/grasp_candidates.hpp"
#include "naograsp/grasp/grasp_config.hpp"
#include "naograsp/grasp/trajectory.hpp"
#include "naograsp/kinematics/dynamics.hpp"
#include "naograsp/mapping/occupancy_map.hpp"
#include "naograsp/perception/cloud.hpp"
#include "naograsp/perception/pipeline.hpp"
#include "naograsp/workflow/scene_checks.hpp"

namespace naograsp::workflow {

using grasp::GraspConfig;
using grasp::JointTrajectory;
using grasp::TrajectoryCheck;

/// A named hand position (torso frame, m).
/// The run's waypoints, in order (GraspRun::waypoints is indexed by them).
enum class WaypointId : int {
  kStart = 0,     ///< p0: the hand at the capture-time pose.
  kPreGrasp = 1,  ///< p1: before the approach.
  kGrasp = 2,     ///< p2: the fingers close.
  kLift = 3,      ///< p3: the object lifted.
  kPlace = 4,     ///< p4: the object released.
};
inline constexpr int kNumWaypoints = 5;
/// "p0" ... "p4", as the report, the trajectory's labels and the messages name them.
const char* label(WaypointId id);

struct Waypoint {
  std::string label;  ///< label(id).
  Vec3 position = Vec3::Zero();
};
/// The waypoint `id` of a run's list.
inline const Waypoint& waypoint(const std::vector<Waypoint>& w, WaypointId id) { return w[std::size_t(id)]; }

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
  /// Where the config's start_joints (the arm at capture time) came from, for the report and messages.
  std::string capture_pose_source = "start_joints_deg (config)";
  /// What messages call the calibration (its file), e.g. when it puts the table on its side.
  std::string calibration_source = "calibration (T_torso_camera)";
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
  std::size_t excluded_target = 0;           ///< Left out as the target (its box grown by the margin, above the table).
  std::size_t excluded_arm = 0;              ///< Left out as the arm at the capture pose (only when the capture shows it).
  std::size_t arm_points_kept = 0;           ///< Inside the arm's solids at the capture pose but kept: the arm not seen.
  std::size_t table_points = 0;              ///< The table top's points: the table solid stands for them in the map.
  ArmEvidence arm_evidence;                  ///< The arm's expected surface at the capture pose against the capture.
  std::string capture_pose_source;           ///< Where the capture pose came from (RobotState::capture_pose_source).
  TableSolid table;                          ///< The table plane and its solid (an obstacle whatever the map holds).
  std::size_t above_table_points = 0;        ///< Points kept in the map within the arm's reach above the table.
  std::size_t above_table_occupied = 0;      ///< ... whose voxel the map holds occupied.
  double first_move_s = 0.0;                 ///< Time of the first arm key (the move from the robot's pose to it).
  bool first_move_checked = false;           ///< That move was checked (the current joints were given).
  double reach_distance_m = 0.0;             ///< Distance of p2 from the reachable set (0 = reachable).
  std::vector<Waypoint> waypoints;
  std::vector<SegmentResult> segments;
  JointVector start_joints;                  ///< The trajectory's first state: the current joints.
  bool current_joints_assumed = true;        ///< No current joints were given: the capture-time pose assumed.
  bool wrist_yaw_assumed = true;             ///< No current wrist yaw was given.
  mapping::HeldObject held;                  ///< The object attached to the hand from p2 to the release.
  grasp::ObjectShape shape;                  ///< The target as a box or cylinder (candidates mode).
  std::vector<grasp::GraspCandidate> candidates;  ///< Every candidate in rank order, with its verdict.
  int chosen = -1;                           ///< Index into candidates of the grasp planned (-1: centre mode).
  mapping::Box target_solid;                 ///< The target's solid the arm is kept clear of (candidates mode).
  /// Candidates mode: the hand's digits and palm outside the hand capsule, hand frame, grown by the margin in
  /// the checkers: the open hand's until the grasp, the hand's closed on the object while it is carried.
  std::vector<mapping::HeldObject> open_hand_solids, carry_hand_solids;
  /// Candidates mode: the smallest clearance of the open hand's solids from the target's shape on the final
  /// approach (p1 -> p2 as sent, sampled every 2 ms; m, negative inside).
  double final_approach_clearance_m = 0.0;
  kinematics::PayloadTorqueReport torque;    ///< Static torques while the object is carried (grasp.payload_kg).
  bool torque_checked = false;
  JointTrajectory trajectory;
  TrajectoryCheck check;
  double final_hand_error_m = 0.0;           ///< |FK(joints at p2) - p2|.
  std::vector<StageTime> timing;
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
  TableSolid table;  ///< The table plane in the torso frame and its solid.
};
/// Stage 1, perceive target: perception's pipeline, then the torso frame. Perception's own status on failure.
Result<PerceivedTarget> perceiveTarget(const perception::Cloud& capture, const calibration::Similarity& T_torso_camera,
                                       const perception::PerceptionConfig& config);

/// Stage 2 (candidates): the target as a shape primitive (grasp::fitObjectShape of the target's points of
/// `perception` in the torso frame, its box `box_torso`, the table's normal `up`).
grasp::ObjectShape targetShape(const perception::PerceptionResult& perception, const mapping::Box& box_torso,
                               const Vec3& up, const perception::Cloud& capture,
                               const calibration::Similarity& T_torso_camera);
/// Stage 2 (candidates): the grasp candidates of `shape` generated, checked (the hand's opening, the arm's
/// approach within the cone, the arm clear of config.collision.static_boxes, to which the run adds the
/// table's solid) and ranked, as the run plans them.
std::vector<grasp::GraspCandidate> rankedCandidates(const grasp::ObjectShape& shape, const GraspConfig& config);

/// The occupancy map of the capture without the target and the arm.
struct ObstacleMap {
  std::shared_ptr<mapping::OccupancyMap> map;
  std::size_t points = 0;           ///< Capture points inserted.
  std::size_t excluded = 0;         ///< Left out (target and arm).
  std::size_t excluded_target = 0;  ///< In the target's box grown by the margin and above the table band.
  std::size_t excluded_arm = 0;     ///< In the arm's solids at the capture pose grown by the margin (arm seen).
  std::size_t arm_points_kept = 0;  ///< In those solids but kept: the capture does not show the arm there.
  std::size_t table_points = 0;     ///< In the table band within the table solid's extent: the solid stands for them.
  ArmEvidence arm;                  ///< The arm's expected surface at the capture pose against the capture.
  std::size_t above_table = 0;      ///< Inserted points within the arm's reach, kMinObstacleHeight above the table.
  std::size_t above_table_occupied = 0;  ///< ... whose voxel is occupied.
};
/// Points this close to the table plane (m) belong to the table: within the table's extent the table solid
/// stands for them (exact, where voxels would reach up to a cell above the plane), and the target's box never
/// removes them.
inline constexpr double kTableBandM = 0.005;
/// Points this far above the table (m) are obstacles the map must hold.
inline constexpr double kMinObstacleHeightM = 0.02;
/// Least share of the inserted points above the table within the arm's reach that must be occupied voxels.
inline constexpr double kMinOccupiedShare = 0.5;
/// Stage 3, build obstacle map (after the waypoints: an unreachable target is reported without a map).
/// The target's points (its box grown by the margin, never the table band under it) and, where the capture
/// shows the arm at the capture pose (armEvidence), the arm's are left out; the table band's points within
/// the table's extent are the table solid's (TableSolid::box, a static box of the run's collision model). kInvalidInput, before any ray is
/// cast, when the map config implies more ray steps than mapping::rayStepBudget() or more memory than the
/// budget, when the settings cannot mark a hit occupied (occupancyUnreachable), when map.max_range_m leaves
/// points within the arm's reach out, or when the exclusions would remove more than kMaxExcludedShare of the
/// points; after the insertion, when fewer than kMinOccupiedShare of the points above the table within the
/// arm's reach are occupied voxels. kCancelled when `cancel` asks to stop during the insertion.
Result<ObstacleMap> buildObstacleMap(const perception::Cloud& capture, const calibration::Similarity& T_torso_camera,
                                     const PerceivedTarget& target, const GraspConfig& config,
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
                          const CancelFn& cancel = {});

}  // namespace naograsp::workflow
