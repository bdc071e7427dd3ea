#pragma once
// Support code of bench/grasp_scenes_bench.cpp (issue #25 item 7): randomized grasp scenes for the
// simulator, an independent brute-force oracle that decides from the TRUE solids whether NAO can grasp the
// target, and measures of a sent motion against the true solids.
//
// The oracle shares no stage with the grasp run under test: it does not call fitObjectShape,
// generateCandidates, checkCandidates, rankCandidates, suggestBaseMove, the hand-space IK map, the arm
// collision model's checkers nor the run's planners. It uses, as physical constants and tested primitives:
// the arm's D-H model and closed-form position IK at a given elbow yaw (kinematics, tested against KDL),
// NAO's hand model (opening, closingFor, graspCenter, the digit and palm solids; tested against the URDF),
// the static RNE torques and URDF efforts (dynamics, tested against KDL), the body solids' figures of
// defaultArmCollisionConfig and the arm capsules' radii, FCL directly, and OMPL's RRTConnect through the
// peers runner (our StateChecker interface only).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "naograsp/core/types.hpp"
#include "naograsp/perception/simulate.hpp"
#include "naograsp/workflow/grasp_run.hpp"

namespace naograsp::benchgrasp {

/// One benchmark scene: the simulator's scene (torso frame), the payload and how it was drawn.
struct BenchScene {
  std::uint64_t seed = 0;
  perception::Scene scene;  ///< Table, the red target, at most one grey obstacle; camera looking at the target.
  double payload_kg = 0.05;
  bool has_obstacle = false;
  std::string description;  ///< "cylinder 45x45x90 mm yaw 12 deg at (0.200, -0.150) ..."
};

/// Draws scene `seed` (deterministic): a box or a cylinder, each horizontal extent 2-12 cm (the narrowest
/// drawn in 2-5.5 cm with probability 0.7, else 5.5-12 cm), 3-15 cm tall, any yaw, on a table whose top is
/// at torso z = -0.02 (x 0.08-0.42 m, y -0.45-0.25 m), its centre (horizontally) from the right
/// shoulder at a bearing of -100..20 deg (65 % at 10-26 cm, the rest 26-36 cm); with probability 0.5 a grey box obstacle
/// (2-6 cm wide, 5-15 cm tall, any yaw) 2-8 cm from the target; the payload 0.02-0.15 kg (75 %) or
/// 0.15-0.6 kg (25 %). The camera stands about where the bundled scenes' does ((0.80, -0.10, 0.40) +- 3 cm)
/// and looks at the target. Draws are repeated until the arm at `start_joints` is clear of every solid by 10 mm (the run's
/// safety margin).
BenchScene makeScene(std::uint64_t seed, const JointVector& start_joints);

/// The scene as seen from the torso after the base move (dx, dy, dtheta) of grasp/base_move.hpp: every
/// solid and the camera moved by T_new_old (p_new = R(-dtheta) (p_old - (dx, dy, 0))).
perception::Scene moveScene(const perception::Scene& scene, double dx, double dy, double dtheta);

/// The oracle's answer classes.
/// kStartBlocked: the arm at its start pose meets a true solid (only after a base move: makeScene never draws
/// such a scene).
enum class Verdict { kFeasible, kTooWide, kTooNarrow, kTooHeavy, kOutOfReach, kNoFreeApproach, kStartBlocked };
/// "feasible", "too_wide", "too_narrow", "too_heavy", "out_of_reach", "no_free_approach", "start_blocked".
const char* toString(Verdict v);

struct OracleParams {
  double cone_rad = 0.3490658503988659;  ///< Forearm and closing axis within 20 deg of the grasp's (as the run).
  double margin_m = 0.003;               ///< Clearance of every arm and hand solid from every true solid...
  double target_hand_margin_m = 0.001;   ///< ... except the open hand from the target on the final approach.
  double approach_distance_m = 0.05;     ///< The straight final approach (also tried: 3 cm).
  double lift_height_m = 0.04;
  Vec3 place_m = Vec3(0.18, -0.04, 0.0);  ///< Hand point's x, y at the release; z puts the object 5 mm over the table.
  double place_clearance_m = 0.005;
  double rrt_time_s = 1.5;               ///< OMPL RRTConnect budget per query.
  int max_plans = 8;                     ///< Grasps whose motions are planned at most.
  int elbow_yaw_samples = 121;           ///< Dense sweep of the arm's redundancy per grasp.
};

/// The oracle's verdict on one scene.
struct OracleResult {
  Verdict verdict = Verdict::kNoFreeApproach;
  std::string detail;           ///< The feasible grasp, or the measured cause.
  std::string grasp_kind;       ///< "top", "side", "oblique" (feasible only).
  double narrowest_m = 0.0;     ///< The true object's narrowest horizontal extent.
  int grid = 0;                 ///< Grasps in the grid.
  int width_ok = 0;             ///< ... whose width the hand holds.
  int in_cone = 0;              ///< ... reached with the forearm and closing axis within the cone.
  int pose_free = 0;            ///< ... whose grasp, approach and lift states are collision-free.
  int planned = 0;              ///< ... planned with RRTConnect (start -> pre-grasp, lift -> place).
  int path_found = 0;           ///< ... for which both plans succeeded.
  double worst_torque_ratio = 0.0;  ///< Of the feasible (or last planned) grasp: peak |tau| / effort.
  double ms = 0.0;
};

/// The oracle (see the file comment) for the arm at `start_joints` (right arm, 4 DOF, wrist yaw 0 as the
/// run holds it).
OracleResult runOracle(const perception::Scene& scene, double payload_kg, const JointVector& start_joints,
                       const OracleParams& params = {});

/// The sent motion against the true solids: the arm's axis (shoulder-elbow-wrist-hand point; FK of the
/// interpolated joints every 2 ms) and the open fingertips' segment (54 mm ahead of the hand point).
struct MotionTruth {
  double target_before_grasp_m = 1e9;   ///< Axis to the true target, until the fingers close (t <= t(p2)).
  double fingers_before_pregrasp_m = 1e9;  ///< Fingertip segment to the true target, until the pre-grasp.
  double obstacles_m = 1e9;             ///< Axis to the obstacles, whole motion.
  double table_m = 1e9;                 ///< Axis to the table solid, whole motion.
  /// The open hand's digits (the hand model's capsules) to the true target from the pre-grasp to the grasp
  /// (negative: they enter it, pushing the object before the fingers close). Reported, not in passesThrough().
  double digits_final_approach_m = 1e9;
  /// The motion passes through a true solid (any of the above negative).
  bool passesThrough() const {
    return target_before_grasp_m < 0 || fingers_before_pregrasp_m < 0 || obstacles_m < 0 || table_m < 0;
  }
};
MotionTruth measureSentMotion(const workflow::GraspRun& run, const perception::Scene& scene);

}  // namespace naograsp::benchgrasp
