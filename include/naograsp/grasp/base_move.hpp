#pragma once
/// \file Out of reach: where to stand (issue #25 item 5). When no grasp candidate is reachable from where the
/// robot stands, the smallest base move (dx, dy, dtheta on the floor, current torso frame: x forward, y left,
/// rotation about z; NAO walks it with ALMotion.moveTo(x, y, theta) in FRAME_ROBOT, taken here as the torso
/// frame projected on the floor) after which a candidate is reachable with margin and the object is still in
/// front of the robot.
///
/// The move (dx, dy, dtheta) puts an object point p of the old torso frame at R(-dtheta) (p - (dx, dy, 0)) in
/// the new one (baseMoveTransform).
///
/// Cost minimised: hypot(dx, dy) + turn_weight * turn_lever_m * |dtheta| (the walking distance, a turn
/// counted as the arc a point `turn_lever_m` from the axis travels; defaults 1 and 0.1 m, so 45 deg costs
/// 7.9 cm).
///
/// Reachable with margin (candidateReachableWithMargin), for one candidate after the move, because NAO's walk
/// misses its target by a few centimetres:
///  - checkCandidates accepts it (width, fingers, the arm's approach within the cone at the grasp point, the
///    arm clear of the known solids, which move with the world);
///  - the grasp point, the pre-grasp and the lift are reached by the position IK within the joint limits;
///  - the grasp point is at least `reach_margin_m` (2 cm) inside the reachable set: the 14 points of the
///    sphere of that radius round it (the 6 axis points and the 8 cube diagonals) are reached too (so every
///    point of the sphere is within about 1 cm of a checked one), and it is within maxReach() - reach_margin_m
///    of the shoulder (the sphere inside the arm's reach sphere). `waypoint_margin_m` (default 0) asks the
///    same of the pre-grasp and the lift: at 1 cm the moves found for a can are 2-4 cm longer, at 2 cm there
///    is none in range (the side grasps' pre-grasp is 5 cm nearer the body, where the reachable set is thin).
/// The approach check is not repeated round the point: after the walk the capture and the calibration are
/// redone and the candidates checked again from there.
/// The object is in front: its centre ahead (x > 0) and at most `max_bearing_rad` (60 deg) off the x axis.
///
/// Search: a coarse grid (3 cm, 15 deg; at 5 cm the thin feasible band of a 35 mm can's grasps, with the open
/// hand's fit checked along the approach, is missed) over dx, dy in [-0.3, 0.3] m and dtheta in [-45, 45] deg, every point
/// in cost order so the first feasible one is the cheapest of that grid; then the fine grid (1 cm, 3 deg, the
/// coarse grid's points among its own) over every point cheaper than that, again in cost order, so the move
/// returned is the cheapest feasible point of the fine grid. When the coarse grid has no feasible point the
/// answer is "not found": a feasible region thinner than the coarse steps in every direction is missed. Each point is tested by necessary conditions
/// first (distances from the shoulder against the arm's reach, then the elbow's distance for the approach
/// cone), then the position IK, and only then checkCandidates; the move found is re-checked on candidates
/// generated afresh from the moved shape (generateCandidates), at the exact values printed by naoqi().

#include <functional>
#include <string>

#include "naograsp/core/types.hpp"
#include "naograsp/grasp/grasp_candidates.hpp"
#include "naograsp/kinematics/arm_model.hpp"

namespace naograsp::grasp {

/// Settings of the base-move search (defaults as in the file comment).
struct BaseMoveParams {
  double max_shift_m = 0.3;                  ///< |dx|, |dy| at most this.
  double max_turn_rad = degToRad(45.0);      ///< |dtheta| at most this.
  double coarse_step_m = 0.03;               ///< Coarse grid spacing of dx, dy.
  double coarse_turn_rad = degToRad(15.0);   ///< Coarse grid spacing of dtheta.
  double fine_step_m = 0.01;                 ///< Fine grid spacing of dx, dy (the coarse step a multiple of it).
  double fine_turn_rad = degToRad(3.0);      ///< Fine grid spacing of dtheta.
  double turn_lever_m = 0.1;                 ///< A turn costs turn_weight * turn_lever_m * |dtheta|.
  double turn_weight = 1.0;
  double reach_margin_m = 0.02;              ///< The grasp point this deep inside the reachable set.
  double waypoint_margin_m = 0.0;            ///< The pre-grasp and the lift this deep (0: reached is enough).
  double max_bearing_rad = degToRad(60.0);   ///< The object's centre at most this far off straight ahead.
  /// The run's own start check against its known solids (the table) as seen after the move `T_new_old`
  /// (baseMoveTransform): false when the arm where it stands would meet them, and the move is not taken.
  /// Called only for moves after which a candidate passes. Empty: not checked.
  std::function<bool(const Pose& T_new_old)> start_clear;
  /// The run itself, planned after the move `T_new_old` on the same capture (the world as seen moved):
  /// "" when it gives a checked trajectory, else why not. Called for moves that pass every other test, at
  /// most `max_verifications` times; a move that does not plan is not taken and the search goes on.
  /// Empty: not checked.
  std::function<std::string(const Pose& T_new_old)> verify;
  int max_verifications = 4;
};

/// The answer of suggestBaseMove.
struct BaseMove {
  bool found = false;   ///< A move (possibly none: `needed` false) after which a candidate is feasible.
  bool needed = true;   ///< False when a candidate is feasible from where the robot stands (no move).
  double dx = 0.0;      ///< Forward (m), current torso frame.
  double dy = 0.0;      ///< Left (m).
  double dtheta = 0.0;  ///< Counter-clockwise turn about z (rad).
  double cost = 0.0;    ///< baseMoveCost of the move.
  int candidate = -1;   ///< GraspCandidate::index of the best candidate after the move (-1 when not found).
  int moves_checked = 0;  ///< Grid points examined (both stages).
  int verified = 0;       ///< Moves planned by BaseMoveParams::verify (including the one returned).
  /// When no move is returned but some were rejected by verify: the first such move and why it did not plan.
  std::string verify_failure;
  std::string reason;   ///< When not found: why, with the measured cause.
  /// "ALMotion.moveTo(0.06, -0.03, 0.0)": metres to 2 decimals (the fine grid's 1 cm), radians to 3.
  std::string naoqi() const;
};

/// The cost of a move (see the file comment).
double baseMoveCost(double dx, double dy, double dtheta, const BaseMoveParams& params = {});

/// T_new_old of a move: p_new = R(-dtheta) (p_old - (dx, dy, 0)).
Pose baseMoveTransform(double dx, double dy, double dtheta);

/// The shape as seen from the torso after the move.
ObjectShape moveShape(const ObjectShape& shape, double dx, double dy, double dtheta);

/// True when the object's centre is in front (ahead and within params.max_bearing_rad of straight ahead).
bool objectInFront(const ObjectShape& shape, const BaseMoveParams& params = {});

/// A necessary condition of checkCandidates' approach check, for the grasp point `p` (torso) approached along
/// the unit `approach` within `cone_rad`: the elbow (|E - shoulder| fixed) is p - L approach - (forearm
/// deviation), so |(|p - L approach - shoulder|) - |E - shoulder|| <= L |f - approach| + HandOffsetZ, with
/// |f - approach| <= 2 sin(cone / 2) (L = LowerArmLength + HandOffsetX). False means no IK solution can
/// approach so; true decides nothing.
bool approachMayPass(const kinematics::ArmModel& arm, const Vec3& p, const Vec3& approach, double cone_rad);

/// The margin test of the file comment for one candidate `g` of `shape` (both in the frame they are to be
/// judged in): runs checkCandidates on a copy of `g`, then the position-IK tests. `why`, if given, receives
/// the first test that failed ("" when it passes).
bool candidateReachableWithMargin(const GraspCandidate& g, const ObjectShape& shape, const HandReach& hand,
                                  const kinematics::ArmModel& arm, const CandidateParams& cparams,
                                  const BaseMoveParams& params = {}, std::string* why = nullptr);

/// False when some candidate of `shape` passes checkCandidates from where the robot stands (no move
/// needed; the margin is for moves, whose walk is imprecise).
bool needsBaseMove(const ObjectShape& shape, const HandReach& hand, const kinematics::ArmModel& arm,
                   const CandidateParams& cparams);

/// The smallest move (file comment) after which a candidate of `shape` is reachable with margin; found with
/// needed = false and a zero move when needsBaseMove is false. Deterministic. Not found: `reason` names the
/// cause (the object's narrowest width against the hand's opening, no candidate the hand can hold, or no
/// move in range).
BaseMove suggestBaseMove(const ObjectShape& shape, const HandReach& hand, const kinematics::ArmModel& arm,
                         const CandidateParams& cparams, const BaseMoveParams& params = {});

}  // namespace naograsp::grasp
