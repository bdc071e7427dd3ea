#pragma once
/// \file Inverse kinematics of the NAO arm: analytical pose IK returning every solution, position-only IK
/// with the redundant degree exposed (elbow yaw, and the elbow swivel angle for reporting), and numerical
/// IK (Levenberg-Marquardt / damped least squares on the analytic Jacobian) with joint limits.
/// Expected failures (out of reach, singular, outside limits) come back as a status, never as NaN.

#include <array>
#include <optional>
#include <string>

#include "naograsp/core/error.hpp"
#include "naograsp/core/rng.hpp"
#include "naograsp/kinematics/arm_model.hpp"

namespace naograsp::kinematics {

/// One analytical IK solution with its checks.
struct IkSolution {
  JointVector q;                   ///< Joint angles (rad), dof() entries, each wrapped to (-pi, pi].
  bool within_limits = false;      ///< All joints inside the model's limits (1e-9 rad tolerance).
  bool singular = false;           ///< Found at a singularity (a joint was chosen, e.g. wrist yaw = 0).
  double position_error_m = 0.0;   ///< |FK(q) - target| of the hand point.
  double rotation_error_rad = 0.0; ///< Angle of R_FK(q)^T R_target (0 for position-only targets).
};

/// Options of the analytical pose IK.
struct PoseIkOptions {
  double position_tolerance_m = 1e-6;    ///< FK residual above which a candidate is rejected as not reaching.
  double rotation_tolerance_rad = 1e-6;  ///< Likewise for orientation.
};

/// Every analytical solution of a pose target (fixed capacity: no allocation).
struct PoseIkResult {
  /// kOk: at least one solution is within limits and validated by FK. kUnreachable: no candidate reaches the
  /// pose (message says why: distance, orientation not attainable by this arm) or all are outside limits.
  /// kSingular: the only candidates lie at a singularity outside the limits.
  Status status = Status::kFailed;
  std::string message;        ///< Empty when ok.
  int count = 0;              ///< Candidates that reach the target (in or out of limits).
  std::array<IkSolution, 8> solutions;  ///< First `count` entries; within-limit ones first.
  /// Number of solutions that are within limits.
  int validCount() const;
};

/// Analytical IK for a full hand pose T_torso_hand (paper section II.B): the elbow follows from the wrist
/// point and the forearm axis; shoulder roll from the elbow's lateral coordinate, shoulder pitch from its
/// x/z, then elbow yaw, elbow roll (and wrist yaw) from the remaining rotation. Returns every solution,
/// each validated by FK. For the 4-DOF arm only poses with the orientation this arm can reach succeed.
PoseIkResult solvePoseIk(const ArmModel& model, const Pose& T_torso_hand, const PoseIkOptions& options = {});

/// Options of the position-only IK.
struct PositionIkOptions {
  double tolerance_m = 1e-9;              ///< Required FK residual (met down to about 1e-14 m).
  std::optional<double> elbow_yaw_rad;    ///< Fix the redundancy (elbow yaw) instead of searching it.
  JointVector weights;                    ///< Per-joint weights of the distance to the seed (empty: all 1).
};

/// Position-only IK for the hand point `target_torso_m`: among all in-limits solutions (a one-parameter
/// family) returns the one nearest to `seed` (weighted squared joint distance, weights >= 0), so consecutive
/// path points give continuous motion. The wrist yaw of a 5-DOF arm keeps the seed's value (clamped).
/// The family is parametrised by the elbow swivel angle (the elbow centre on its circle about the
/// shoulder-hand axis), every joint in closed form per swivel angle; the nearest member is found by a 1-D
/// search on that circle: the shoulder limits as arcs in closed form, the elbow-roll range bounded per branch,
/// the elbow-yaw (and, where it can bind, elbow-roll) limits and the cost sampled with analytic derivatives,
/// Newton steps for the limit boundaries and secant steps for the cost's stationary points, taken only on the
/// segments whose cubic model can beat the best so far. With options.elbow_yaw_rad the elbow yaw is fixed.
/// The closed form is exact up to rounding (about 2e-11 m near singular arms): an answer missing by more
/// than options.tolerance_m but less than 1e-6 m is polished by minimum-norm Gauss-Newton steps on the arm
/// joints within the limits (it moves by rounding only), so tolerances down to about 1e-14 m are met.
/// Fails with kUnreachable (out of reach or no in-limits solution), kInvalidInput (bad seed/target).
Result<JointVector> solvePositionIk(const ArmModel& model, const Vec3& target_torso_m, const JointVector& seed,
                                    const PositionIkOptions& options = {});

/// Slow reference for tests and benchmarks: the in-limits position-IK solution nearest to `seed` (unweighted)
/// by a dense sweep of the elbow yaw over its range (`samples` values, every branch of positionIkAtElbowYaw),
/// zoomed three times around the best value (400 values over +-2 steps each). Independent of the swivel
/// search of solvePositionIk; no fallback, so it can miss families that touch the limits at a single point.
Result<JointVector> solvePositionIkBySweep(const ArmModel& model, const Vec3& target_torso_m, const JointVector& seed,
                                           int samples = 20000);

/// All position-IK solutions at a given elbow yaw (and wrist yaw for 5-DOF): the elbow roll by the
/// generalised law of cosines on the shoulder-hand distance (paper eq. 2.5-2.7, exact with ElbowOffsetY and
/// HandOffsetZ), then shoulder roll and pitch. Writes up to 4 solutions (limits not checked); returns count.
int positionIkAtElbowYaw(const ArmModel& model, const Vec3& target_torso_m, double elbow_yaw_rad,
                         double wrist_yaw_rad, std::array<JointVector, 4>& out);

/// Elbow swivel angle (rad): rotation of the elbow about the shoulder-to-hand axis, measured from the plane
/// containing that axis and the torso's -z direction. Undefined (returns 0) when the axis is vertical.
double elbowSwivelAngle(const ArmModel& model, const JointVector& q);

/// Options of the numerical IK.
struct NumericalIkOptions {
  bool position_only = true;          ///< Solve the hand point only (else the full pose).
  int max_iterations = 100;           ///< Per attempt.
  int max_restarts = 20;              ///< Extra attempts from random in-limit seeds (needs an Rng).
  double tolerance_m = 1e-10;         ///< Converged when the position error is below this...
  double tolerance_rad = 1e-10;       ///< ...and (pose targets) the rotation error below this.
  double initial_damping = 1e-3;      ///< Levenberg-Marquardt lambda (relative to the diagonal of J^T J).
  double rotation_weight_m = 0.1;     ///< Metres per radian when mixing rotation into the error (pose).
};

/// Result details of the numerical IK.
struct NumericalIkSolution {
  JointVector q;                 ///< In limits.
  int iterations = 0;            ///< Total over all attempts.
  int restarts = 0;              ///< Attempts after the first.
  double position_error_m = 0.0;
  double rotation_error_rad = 0.0;
};

/// Numerical IK by Levenberg-Marquardt on the analytic Jacobian with joint limits (steps projected into the
/// limits). Starts at `seed` (clamped), restarts from random in-limit configurations drawn from `rng` when
/// given. kTimeout when no attempt converged.
Result<NumericalIkSolution> solveNumericalIk(const ArmModel& model, const Pose& T_torso_hand, const JointVector& seed,
                                             const NumericalIkOptions& options = {}, Rng* rng = nullptr);

/// Position-only convenience: target hand point; options.position_only is forced on.
Result<NumericalIkSolution> solveNumericalIk(const ArmModel& model, const Vec3& target_torso_m,
                                             const JointVector& seed, NumericalIkOptions options = {},
                                             Rng* rng = nullptr);

}  // namespace naograsp::kinematics
