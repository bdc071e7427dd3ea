#pragma once
/// \file Grasp candidates from the object's shape, in the way of shape-primitive grasp planners (e.g.
/// mikeferguson/simple_grasping's shape_grasp_planner): the perceived target as an upright box or cylinder,
/// top grasps and side grasps at several azimuths and heights closing across the object's horizontal
/// extent, each with its pre-grasp along its own approach and its lift; then the checks that need no map
/// (the hand's opening, the arm's approach directions) with the reason kept per candidate, and a ranking.

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "naograsp/core/enum_names.hpp"
#include "naograsp/core/types.hpp"
#include "naograsp/grasp/hand_model.hpp"
#include "naograsp/kinematics/arm_model.hpp"
#include "naograsp/mapping/arm_collision.hpp"
#include "naograsp/mapping/geometry.hpp"

namespace naograsp::grasp {

/// The perceived target as a shape primitive, torso frame. The object frame's z axis is the table normal
/// (up) and its origin the object's centre.
struct ObjectShape {
  enum class Model { kBox, kCylinder };
  Model model = Model::kBox;
  Pose T_torso_object = Pose::Identity();
  Vec3 size_m = Vec3::Zero();  ///< Box: extents along the frame's x, y, z; cylinder: (2r, 2r, height).
  double rms_box_m = 0.0;       ///< RMS distance of the visible points to the box's side faces (top view).
  double rms_cylinder_m = 0.0;  ///< RMS distance of the visible points to the fitted circle (top view).
  std::string reason;           ///< Why this model was chosen, with both figures.
  /// Horizontal extent along the unit direction `u` (perpendicular to z): a cylinder's diameter, or the box's
  /// width across `u`.
  double widthAcross(const Vec3& u) const;
  double radius() const { return 0.5 * size_m.x(); }
  double height() const { return size_m.z(); }
  Vec3 center() const { return T_torso_object.translation(); }
  Vec3 up() const { return T_torso_object.linear().col(2); }
  /// Signed distance from `p_torso` to the solid (m; negative inside: minus the depth to the surface).
  double signedDistance(const Vec3& p_torso) const;
};
inline constexpr EnumName<ObjectShape::Model> kShapeModelNames[] = {{ObjectShape::Model::kBox, "box"},
                                                                 {ObjectShape::Model::kCylinder, "cylinder"}};
constexpr const auto& enumNames(ObjectShape::Model) { return kShapeModelNames; }
/// A cylinder is chosen over the box when its circle fits the visible points clearly better (rms at most
/// this share of the box's) and the circle is inside the box's footprint.
inline constexpr double kCylinderRmsShare = 0.6;
/// Fits the target: the oriented box from perception (`box_torso`, its third axis the table normal `up`)
/// and an upright cylinder (algebraic circle fit of the points seen from above); chooses by the points.
ObjectShape fitObjectShape(const std::vector<Vec3>& points_torso, const mapping::Box& box_torso, const Vec3& up);

/// What the candidate generator needs of the hand (HandModel gives the figures).
struct HandReach {
  double max_width_m = 0.06;      ///< Usable opening (tip to tip, finger thickness subtracted).
  double min_width_m = 0.01;      ///< Smallest object the fingers hold.
  double finger_length_m = 0.04;  ///< From the hand point to the fingertips, along the approach.
  double palm_front_m = 0.0;      ///< From the hand point to the palm's front face, along the approach.
  double palm_clearance_m = 0.005;  ///< The palm stays this far from the object's surface.
  /// The fingertips reach at least this far past the line they close on (m).
  double tip_margin_m = 0.005;
  /// Along the approach, from the hand point to where the fingers squeeze an object of a given width (m);
  /// empty: finger_length_m - tip_margin_m for every width.
  std::function<double(double)> squeeze_depth;
  double squeezeDepth(double width_m) const {
    return squeeze_depth ? squeeze_depth(width_m) : finger_length_m - tip_margin_m;
  }
  /// Hand frame: where the centre of an object of a given width lies when the pads touch it (graspCenter at
  /// closingFor(width)): its x is squeezeDepth, its z the offset along the closing axis (the thumb and the
  /// fingers are not symmetric about the hand's x axis). Empty: (squeezeDepth(width), 0, 0).
  std::function<Vec3(double)> grasp_center;
  Vec3 graspCenter(double width_m) const {
    return grasp_center ? grasp_center(width_m) : Vec3(squeezeDepth(width_m), 0.0, 0.0);
  }
  /// The open hand's solids (hand frame): checked against the object on the final approach and at the grasp
  /// (checkCandidates). Empty: not checked.
  std::optional<HandSolids> open_solids;
  /// The hand closed on an object of a given width (hand frame; HandModel::carrySolids): its boxes, grown by
  /// the arm geometry's margin, must clear the known solids at the grasp and the lift. Empty: not checked.
  std::function<std::optional<HandSolids>(double)> carry_solids;
};

/// Smallest signed distance (m; negative: how deep inside) from the hand's solids `solids_torso` (placed in
/// the torso frame) to the object's solid: each phalanx capsule's axis sampled every millimetre (minus its
/// radius), the palm box's faces on a 6 x 6 grid each.
double handClearance(const HandSolids& solids_torso, const ObjectShape& shape);
/// The figures of NAO's hand model: usable opening, smallest width, fingertip reach, palm front, and the
/// squeeze depth from graspCenter(closingFor(width)).
HandReach handReach(const HandModel& hand);

/// One grasp: where the hand point goes, from where it comes, how it closes.
struct GraspCandidate {
  /// kTop: straight down; kSide: horizontal; kOblique: 45 deg down toward the axis (the closing axis
  /// horizontal), for objects the forearm cannot meet level or from straight above.
  enum class Kind { kTop, kSide, kOblique };
  Kind kind = Kind::kTop;
  int index = 0;                       ///< Order of generation (stable across runs).
  Vec3 grasp_point = Vec3::Zero();     ///< The hand point at the grasp (torso frame): the palm, clear of the object.
  Vec3 contact_point = Vec3::Zero();   ///< Between the fingers: where they close on the object (torso frame).
  Vec3 approach = -Vec3::UnitZ();      ///< Unit direction the hand moves along on its way in (the fingers point so).
  Vec3 closing_axis = Vec3::UnitY();   ///< Unit, perpendicular to `approach`: the fingers close along it.
  double width_m = 0.0;                ///< The object's extent along the closing axis.
  double azimuth_rad = 0.0;            ///< Side and oblique grasps: direction from the object's axis to the hand; top: closing axis.
  double height_m = 0.0;               ///< Grasp point height above the object's bottom.
  Vec3 pregrasp = Vec3::Zero();        ///< grasp_point - approach_distance * approach (see from_above).
  bool from_above = false;             ///< Side grasp whose pre-grasp is above the object's top instead.
  bool hold_elbow_yaw = false;         ///< Its final approach holds the grasp's elbow yaw (approachChain).
  double surface_distance_m = 0.0;     ///< At the grasp, from the hand point to the object's near surface along the approach.
  double deeper_m = 0.0;               ///< How much farther out than generated the hand point went (the object nearer the fingertips).
  Vec3 lift = Vec3::Zero();            ///< grasp_point + lift_height * up.
  // Verdict (filled by the checks).
  bool feasible = true;
  bool planned = false;                ///< The run planned it (and, with a reason, failed).
  std::string reason;                  ///< Why rejected ("" while feasible).
  double approach_error_rad = 0.0;     ///< Smallest angle between the forearm and `approach` over the arm's IK family.
  JointVector approach_joints;         ///< The arm joints that achieve it (empty when out of reach).
  double score = 0.0;                  ///< Higher is better (rankCandidates).
};
/// "top", "side" or "oblique".
inline constexpr EnumName<GraspCandidate::Kind> kGraspKindNames[] = {{GraspCandidate::Kind::kTop, "top"}, {GraspCandidate::Kind::kSide, "side"}, {GraspCandidate::Kind::kOblique, "oblique"}};
constexpr const auto& enumNames(GraspCandidate::Kind) { return kGraspKindNames; }
const char* toString(GraspCandidate::Kind k);

struct CandidateParams {
  int azimuths = 24;                ///< Side and oblique grasps: directions round the object (and top grasps' closing axes).
  int heights = 6;                  ///< Side and oblique grasps: heights between the bottom clearance and the top.
  double approach_distance_m = 0.05;
  double lift_height_m = 0.04;
  double bottom_clearance_m = 0.025;  ///< Side grasps keep the fingers this far above the table.
  double approach_cone_rad = 0.3490658503988659;  ///< Largest angle between the forearm and the approach (20 deg).
  /// At the pre-grasp the open fingertips stay this far short of the object (the hand solid's radius and
  /// margin beyond the tips, plus a clearance).
  double tip_clearance_m = 0.005;
  /// When no pre-grasp with the fingertips short of the object works, approach_distance_m and its 3/4 and
  /// 1/2 (never below 2 cm) are tried once more without that rule, the fingertips past the object's near
  /// surface, the open digits either side of it (as MoveIt's pick takes a grasp's min_distance when the
  /// desired one fails). Such a pre-grasp is still taken only with the open hand's boxes, grown by the safety
  /// margin, clear of the object's box (the far phase's rule) and the open hand clear of the object along the
  /// whole approach. (Near the shoulder the arm cannot fold back the full distance: on
  /// `grasp_scenes_bench --scenes 200` this turned 2 of the 4 oracle-feasible scenes the run missed into
  /// checked trajectories.)
  bool straddling_pregrasp = true;
  /// The open hand's solids keep at least this from the object on the final approach and at the grasp, before
  /// the fingers close (the object's width is perceived to a few millimetres).
  double open_hand_clearance_m = 0.001;
  /// Side and oblique grasps rejected at their generated depth are tried again with the hand point this much
  /// farther out along the approach, up to `deeper_steps` times (the object nearer the fingertips, the palm
  /// farther from it), while the fingers still reach round the object's axis.
  /// (In the physics rehearsal of the grasp benchmark's runs, `grasp_scenes_bench --scenes 200 --rehearse`,
  /// the object was held in 7 of 10 runs at the generated depth, 6 of 9 at 4 mm farther out, 0 of 8 at 8 mm
  /// (the object nearer the fingertips slips out); moving the object off the grasp centre across the closing
  /// axis so that the open hand fits held it in 7 of 25 runs, and is not tried.)
  double deeper_step_m = 0.004;
  int deeper_steps = 1;
  /// A rejected side or oblique candidate whose forearm came within the cone plus this of its approach is
  /// tried again from the azimuth its forearm came from (the same height; a cylinder's width unchanged).
  /// Negative: not tried. Off by default: with 24 azimuths (15 deg apart) it found no grasp the run did not,
  /// for about 40 % more candidate checks on the bundled run; the base-move search, whose candidates are 8
  /// azimuths apart, uses 10 deg (`grasp_scenes_bench --scenes 200`: 42 suggested moves instead of 36).
  double azimuth_snap_window_rad = -1.0;
  /// Known solids (torso frame: the table as a box) the arm's capsules must clear on the final approach, at
  /// the grasp and at the lift; `arm_geometry` gives the capsules (radii grown by its safety margin). The
  /// target is not among them (the open hand's fit is checked on its shape). Empty: not checked.
  std::vector<mapping::Box> known_solids;
  std::optional<mapping::ArmCollisionConfig> arm_geometry;
  /// The open hand's solids as the run's checkers have them (boxes in the hand frame, each grown by
  /// arm_geometry's safety margin) must not overlap the known solids at the grasp and on the final approach
  /// (the digits at the table). Empty: not checked.
  std::vector<mapping::Box> open_hand_boxes;
  /// The payload (kg) whose static gravity torque at the grasp and the lift must stay within every joint's
  /// URDF effort (kinematics::gravityTorques; the run checks the whole carried motion). Negative: not checked.
  double payload_kg = -1.0;
  /// Oblique candidates (Kind::kOblique) besides the top and side ones.
  bool oblique = true;
};

/// Smallest clearance (m; negative: how deep) of the arm's capsules at `q` (radii grown by the config's
/// safety margin) from `solids`: each capsule's axis sampled every 2 mm; +inf with no solids.
double armClearance(const kinematics::ArmModel& arm, const mapping::ArmCollisionConfig& geometry, const JointVector& q,
                    const std::vector<mapping::Box>& solids, int* part = nullptr);

/// Top grasps (approach straight down, closing across the object at `azimuths` axes: a box's two axes, a
/// cylinder's diameters; the palm `palm_clearance_m` above the top, the fingers closing on the top
/// min(finger length, height) of the sides) and side grasps (approach horizontal toward the axis from
/// `azimuths` directions at `heights` heights, the palm clear of the near side, closing horizontally
/// across at the object's axis, which the fingers must reach). Nothing is checked yet.
std::vector<GraspCandidate> generateCandidates(const ObjectShape& shape, const HandReach& hand,
                                               const CandidateParams& params);

/// The checks that need no map, each rejection with its measured cause: the width against the hand
/// ("object 205 mm across the closing axis, the hand opens 62 mm"), the fingers' reach round the object
/// (side grasps), and the approach against the arm (the forearm's direction over every position-IK
/// solution at the grasp point, elbow yaw swept).
void checkCandidates(std::vector<GraspCandidate>& candidates, const ObjectShape& shape, const HandReach& hand,
                     const kinematics::ArmModel& arm, const CandidateParams& params);

/// The final approach as the run makes it: the hand point on the straight line from `pre` to `grasp`, the arm
/// from `q_grasp` backwards by position IK each nearest to the next, `step_m` apart, so the hand keeps nearly
/// the grasp's orientation. Returns the joints from `pre` (front) to `q_grasp` (back), or empty when a point is
/// out of reach or a step moves a joint more than `max_jump_rad`.
std::vector<JointVector> approachChain(const kinematics::ArmModel& arm, const Vec3& pre, const Vec3& grasp,
                                       const JointVector& q_grasp, double step_m = 0.002, double max_jump_rad = 0.2,
                                       bool hold_elbow_yaw = false);

/// The smallest clearance of the open hand's solids (hand frame) from the object along `chain` (FK of each
/// state; m, negative inside).
double chainClearance(const kinematics::ArmModel& arm, const std::vector<JointVector>& chain, const HandSolids& open,
                      const ObjectShape& shape);

/// Scores the feasible candidates (higher first): approach alignment, then a preference for grasps near
/// the object's middle height and for top grasps of short objects; returns the feasible ones in rank order
/// (stable), infeasible ones after them.
std::vector<GraspCandidate> rankCandidates(std::vector<GraspCandidate> candidates, const ObjectShape& shape);

/// The narrowest horizontal extent of the object (for refusals: nothing fits when it exceeds the hand).
double narrowestWidth(const ObjectShape& shape);

}  // namespace naograsp::grasp
