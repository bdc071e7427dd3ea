#pragma once
/// \file Configuration of the grasp run (paper sec. IV.II): waypoints, planner, trajectory timing and the
/// final checks, plus the per-stage configs it points to (perception, map, arm collision). One YAML file;
/// paths inside it are relative to that file. Units: m, rad, s.

#include <array>
#include <cstdint>
#include <string>

#include "naograsp/core/enum_names.hpp"
#include "naograsp/core/types.hpp"
#include "naograsp/kinematics/arm_model.hpp"
#include "naograsp/mapping/arm_collision.hpp"
#include "naograsp/mapping/occupancy_map.hpp"
#include "naograsp/perception/pipeline.hpp"
#include "naograsp/planning/plan.hpp"

namespace naograsp::grasp {

/// Space the planner searches.
enum class PlanningSpace {
  kCartesian,  ///< 3-D hand position; every state through position IK and the whole-arm checker (default).
  kJoint,      ///< Joint angles directly (for comparison).
};
inline constexpr EnumName<PlanningSpace> kPlanningSpaceNames[] = {{PlanningSpace::kCartesian, "cartesian"}, {PlanningSpace::kJoint, "joint"}};
constexpr const auto& enumNames(PlanningSpace) { return kPlanningSpaceNames; }
const char* toString(PlanningSpace s);

/// Planner settings for every planned segment.
struct GraspPlannerConfig {
  planning::PlannerKind kind = planning::PlannerKind::kImprovedRrtStar;  ///< Plans the free-space segments.
  PlanningSpace space = PlanningSpace::kCartesian;
  double step_m = 0.02;              ///< Extension step in hand space (joint space: step_rad).
  double step_rad = 0.15;            ///< Extension step in joint space.
  double goal_radius_m = 0.002;      ///< Goal ball in hand space (joint space: goal_radius_rad).
  double goal_radius_rad = 0.01;
  double resolution_m = 0.004;       ///< Spacing of IK + arm checks along a Cartesian edge.
  double max_joint_jump_rad = 0.25;  ///< Largest joint change allowed between two checked edge samples.
  bool stop_at_first = true;         ///< Keep the first (shortcut) path instead of improving it until the budget.
  std::uint64_t iterations = 3000;   ///< Iteration budget per segment (decides: the run is deterministic).
  double time_s = 2.0;               ///< Time budget per segment (s): a safety cap, the iterations decide.
  std::uint64_t seed = 1;            ///< Planner random seed (the run is deterministic for a seed).
};

/// How the joint trajectory is timed.
struct TrajectoryConfig {
  /// Of NAO's joint velocity limits on each keyframe interval's straight (linear) motion, in (0, 2/3]: the
  /// interpolation NAOqi executes may be 1.5 x faster at its peak (see checkTrajectory).
  double velocity_fraction = 0.5;
  double keyframe_spacing_m = 0.01;  ///< Hand-path spacing of the keyframes sent to the robot.
  double min_segment_s = 0.05;     ///< Shortest time between keyframes.
  double hand_close_s = 1.0;       ///< Pause while the fingers close at p2.
  double hand_open_s = 1.0;        ///< Pause while they open at p4.
};

/// The independent final check.
struct CheckConfig {
  double resolution_rad = 0.01;       ///< Joint-space spacing of the exact (FCL) checks between samples.
  double final_tolerance_m = 0.005;   ///< Hand at p2 within this of the grasp point.
};

/// How the grasp is chosen.
enum class GraspMode {
  kCandidates,  ///< From the object's shape: top and side candidates the hand can make, planned in rank order.
  kCentre,      ///< The paper's: the hand point at the object's centre + grasp_offset_m, from `approach` (comparison).
};
inline constexpr EnumName<GraspMode> kGraspModeNames[] = {{GraspMode::kCandidates, "candidates"}, {GraspMode::kCentre, "centre"}, {GraspMode::kCentre, "center"}};
constexpr const auto& enumNames(GraspMode) { return kGraspModeNames; }
/// "candidates", "centre".
const char* toString(GraspMode m);

/// The grasp candidates' settings (GraspMode::kCandidates).
struct GraspChoiceConfig {
  GraspMode mode = GraspMode::kCandidates;
  double payload_kg = 0.05;         ///< The object's mass for the torque check (a small can or box).
  double approach_cone_rad = 0.3490658503988659;  ///< Largest angle between the forearm and a candidate's approach (20 deg).
  int azimuths = 24;                ///< Candidate directions round the object (15 deg apart: within the cone of any approach).
  int heights = 6;                  ///< Side- and oblique-grasp heights.
  int max_attempts = 6;             ///< Feasible candidates planned at most, in rank order.
  /// With no candidate feasible from here: search for where to stand (and plan the run from there on the
  /// same capture to confirm it). The confirming run itself does not search again.
  bool suggest_moves = true;
};

/// Everything a grasp run needs besides the capture and the calibration.
struct GraspConfig {
  std::string source;                      ///< The file this came from ("defaults" otherwise).
  std::string perception_source = "defaults";  ///< Where `perception` came from (its file, for messages).
  std::string map_source = "defaults";         ///< Where `map` came from.
  std::string collision_source = "defaults";   ///< Where `collision` came from.
  kinematics::Side side = kinematics::Side::kRight;
  JointVector start_joints;                ///< The arm's joints at capture time (rad); p0 = FK of these.
  perception::PerceptionConfig perception; ///< From `perception_config` (a path) or the defaults.
  mapping::MapConfig map;                  ///< From `map_config` (a path) or the defaults.
  mapping::ArmCollisionConfig collision;   ///< From `collision_config` (a path) or the defaults for `side`.
  Vec3 approach_direction = Vec3::UnitZ(); ///< p1 = p2 + approach_distance_m * this (unit; torso frame).
  double approach_distance_m = 0.05;
  Vec3 grasp_offset_m = Vec3::Zero();      ///< p2 = estimated object centre + this.
  double lift_height_m = 0.04;             ///< p3 = p2 + (0, 0, lift).
  Vec3 place_m = Vec3(0.18, -0.04, 0.05);  ///< p4, torso frame (with place_on_table: x and y; z follows).
  /// p4's height puts the held object's bottom place_clearance_m above the table (as it stood at p2).
  bool place_on_table = true;
  double place_clearance_m = 0.005;
  GraspChoiceConfig grasp;
  double reach_voxel_m = 0.01;             ///< Reachability map voxel (used to report unreachable targets).
  GraspPlannerConfig planner;
  TrajectoryConfig trajectory;
  CheckConfig check;

  /// Throws ConfigError "<file>: <key> = <value> (<rule>)" for the first bad field, naming the file the
  /// value came from: `source` (empty: this->source) for the grasp keys, the sub-config's own file for its.
  void validate(const std::string& source = "") const;
};

/// The defaults: the shipped, tested configuration `grasp/grasp.yaml` (with its `collision.yaml`), for
/// either arm (the left mirrors the start joints and the place point). A test keeps the two equal.
GraspConfig defaultGraspConfig(kinematics::Side side = kinematics::Side::kRight);
/// The capture-time arm pose of the shipped configuration: hand out to the side, above the table.
JointVector defaultStartJoints(kinematics::Side side);
/// Loads a grasp config; unknown keys rejected; sub-config paths relative to the file. The top-level
/// `exclude_margin_m` is a shorthand for the map config's `exclude_margin_m` (it wins over map_config).
/// Throws IoError / ConfigError naming the file and key.
GraspConfig loadGraspConfig(const std::string& path);

/// The effective configuration as files that loadGraspConfig reads back to the same values: the grasp
/// file (`main`) refers to the three sub-config files by the given relative names.
struct GraspConfigFiles {
  std::string main, perception, map, collision;
};
GraspConfigFiles toYaml(const GraspConfig& config, const std::string& perception_name = "config_perception.yaml",
                        const std::string& map_name = "config_map.yaml",
                        const std::string& collision_name = "config_collision.yaml");

}  // namespace naograsp::grasp
