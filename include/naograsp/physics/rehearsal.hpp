#pragma once
/// \file The physics rehearsal of a written grasp run (issue #26): MuJoCo replays the motion trajectory.json
/// sends (the angleInterpolationBezier control points, arm joints, wrist yaw and hand) on a model the project
/// makes itself (nao_V50.urdf's joints, masses and limits, primitives for the arm, palm and digits, the table,
/// target and obstacles of the run's report.json and scene.ply), and reports two tiers separately:
///  - dynamics: servo tracking error per joint, actuator saturation, the hand's contacts with anything but the
///    target before p2, the arm's contacts at all;
///  - grasp ("indicative": finger contact is modelled with primitives): the object lifted at p3, its pose at
///    p4 and at the end against where the run puts it, slip in the hand during the carry.
/// A torso-frame rehearsal: the torso is fixed. An extra, independent check, never a substitute for the
/// kinematic one. Deterministic: the same inputs give the same numbers.
///
/// MuJoCo stays inside src/physics/*.cpp; without it (NAOGRASP_HAVE_MUJOCO = 0) available() is false and
/// rehearseRun/holdingTorques return Status::kFailed "not built with MuJoCo".

#include <optional>
#include <string>
#include <vector>

#include "naograsp/core/error.hpp"
#include "naograsp/core/types.hpp"
#include "naograsp/kinematics/arm_model.hpp"
#include "naograsp/mapping/geometry.hpp"

namespace naograsp::physics {

/// True when this build has MuJoCo.
bool available();
/// "MuJoCo 2.2.2" (the library's own version), or "not built with MuJoCo".
std::string engineVersion();

/// What the rehearsal may change of the written run (tests' control cases; none by default).
struct RehearsalOptions {
  std::optional<double> payload_kg;       ///< The object's mass instead of the run's payload_kg.
  std::vector<mapping::Box> extra_boxes;  ///< Further static obstacles (torso frame), e.g. placed after planning.
  double time_scale = 1.0;                ///< Plays the motion this many times faster (> 0; 1 = as written).
  Vec3 object_shift_m = Vec3::Zero();     ///< Moves the object (not the motion) by this before the start.
  /// Puts the arm joints exactly on the commanded motion at every step (no servo): tells the plan's own
  /// contacts from the servos' lag. The hand stays servoed.
  bool ideal_tracking = false;
};

/// Pass thresholds of the two tiers, stated in the report (chosen before any run was simulated).
struct RehearsalLimits {
  double max_tracking_error_rad = 0.035;  ///< 2 deg: about 7 mm at the hand for the whole arm.
  double max_saturated_s = 0.05;          ///< Per arm joint: time its servo asks for more than the force range.
  double min_lift_share = 0.5;            ///< Object height gained at p3 / the hand's lift p2 -> p3.
  double max_place_error_m = 0.02;        ///< Object centre at p4 against the run's (hand pose x held box).
  double max_end_tilt_rad = 0.35;         ///< 20 deg: the object's axis against its start at the end.
  double max_slip_m = 0.015;              ///< Object centre's largest drift in the hand frame during the carry.
};

/// One commanded joint over the rehearsal.
struct JointReport {
  std::string name;
  double max_tracking_error_rad = 0.0;  ///< max |commanded - simulated|.
  double max_tracking_error_time_s = 0.0;
  double saturated_s = 0.0;             ///< Time the servo's demand was beyond the force range.
  double peak_force_Nm = 0.0;           ///< Largest |actuator torque| applied.
  double force_range_Nm = 0.0;          ///< The URDF effort.
};

/// A contact the dynamics tier counts.
struct ContactEvent {
  std::string what;       ///< "hand-table", "forearm-obstacle", ...
  double first_time_s = 0.0;
  double last_time_s = 0.0;
  int steps = 0;           ///< Simulation steps it was present in.
  double max_depth_m = 0.0;  ///< Largest penetration.
};

/// One sample for the plot (every `sample_dt_s`).
struct RehearsalSample {
  double t_s = 0.0;
  std::vector<double> q_cmd, q_sim;  ///< Every commanded joint (arm, wrist yaw, hand), JointReport order.
  Vec3 object_position = Vec3::Zero();
};

/// What a rehearsal found.
struct RehearsalResult {
  std::string engine;             ///< engineVersion().
  std::string grasp_mode;         ///< "centre" or "candidates" (from the run).
  double payload_kg = 0.0;
  double duration_s = 0.0;        ///< Simulated time (the motion plus the settling time).
  double timestep_s = 0.0;
  int steps = 0;
  double wall_ms = 0.0;           ///< Model build and simulation.
  std::vector<double> waypoint_times_s;    ///< p0 .. p4 (p0 = the first move's end).
  std::vector<JointReport> joints;         ///< Arm joints, the wrist yaw, the hand.
  // Dynamics tier.
  std::vector<ContactEvent> hand_contacts_before_grasp;  ///< The hand with anything but the target before p2.
  std::vector<ContactEvent> arm_contacts;                ///< Upper arm and forearm with anything, all the time.
  std::vector<ContactEvent> hand_contacts_after_grasp;   ///< The hand with anything but the target after p2 (info).
  /// The hand's parts (palm, digits) touching the target before p2 (info: a side grasp's fingers reach round
  /// it just before p2; much earlier means the approach knocks it).
  std::vector<ContactEvent> hand_target_contacts_before_grasp;
  bool dynamics_pass = false;
  std::string dynamics_reason;    ///< The first failed criterion, or "" when passed.
  // Grasp tier (indicative).
  double lift_commanded_m = 0.0;  ///< The hand's rise p2 -> p3 in the run.
  double lift_gained_m = 0.0;     ///< The object's height gained at p3 against its start.
  double place_error_m = 0.0;     ///< Object centre at p4 against the run's.
  double end_error_m = 0.0;       ///< Object centre at the end against the run's p4 (after release, settled).
  double end_tilt_rad = 0.0;      ///< Object axis at the end against its start.
  double slip_m = 0.0;            ///< Largest drift of the object centre in the hand frame, p3 .. p4.
  bool grasp_pass = false;
  std::string grasp_reason;
  RehearsalLimits limits;
  std::vector<RehearsalSample> samples;
  /// The model's stated choices (gains, friction, solver options), for the report.
  std::vector<std::string> model_notes;
};

/// Rehearses the run written in `run_dir` (trajectory.json, report.json, config.yaml and the files it names,
/// scene.ply). Throws IoError/ConfigError naming the file and field for a missing or malformed input.
/// Returns kFailed "not built with MuJoCo" without MuJoCo, kInvalidInput when MuJoCo refuses the model.
Result<RehearsalResult> rehearseRun(const std::string& run_dir, const RehearsalOptions& options = {},
                                    const RehearsalLimits& limits = {});

/// The rehearsal as the JSON object report.json holds under "rehearsal".
std::string rehearsalJson(const RehearsalResult& r);
/// One line: "rehearsal: dynamics pass (...); grasp (indicative) fail (...)".
std::string rehearsalLine(const RehearsalResult& r);
/// rehearsal.png: per-joint commanded vs simulated angle over time with p0 .. p4 marked, and the object's height.
std::string rehearsalPng(const RehearsalResult& r);
/// Writes rehearsal.png and report.json (its "rehearsal" key set to rehearsalJson) into `run_dir` as one
/// crash-safe set (temporary names, then renamed, report.json last). Throws IoError naming the file.
void writeRehearsal(const std::string& run_dir, const RehearsalResult& r);

/// The torques the rehearsal's model needs to hold the `side` arm still at q (5 joints: the 4-DOF arm and the
/// wrist yaw) with `payload_kg` as a point mass at the hand point: MuJoCo's inverse dynamics (mj_inverse) and
/// the settled actuator forces after holding the pose with the position servos (contacts off).
struct HoldingTorques {
  JointVector inverse_Nm;   ///< mj_inverse with zero velocity and acceleration (5 entries).
  JointVector servo_Nm;     ///< Actuator forces after 2 s of holding q (5 entries).
  JointVector servo_error_rad;  ///< Their remaining position error.
};
Result<HoldingTorques> holdingTorques(kinematics::Side side, const JointVector& q, double payload_kg);

/// Where the rehearsal's model puts the hand at arm joints q (5) and hand value h (the digits at the mimic
/// angles), torso frame: the hand point frame and each digit's tip (finger 1, finger 2, thumb).
struct ModelPoints {
  Pose T_torso_hand = Pose::Identity();
  std::vector<Vec3> tips;
};
Result<ModelPoints> modelPoints(kinematics::Side side, const JointVector& q, double h);

/// The MJCF of the arm alone (no scene), for inspection: what holdingTorques simulates.
std::string armMjcf(kinematics::Side side, double payload_kg);

}  // namespace naograsp::physics
