#pragma once
/// \file NAO's hand (H25 V5), modelled from the official URDF ../shared/nao/nao_V50.urdf (constants copied from
/// it, cited by joint name in hand_model.cpp; nothing is parsed at run time): the hand joint RHand/LHand as the
/// URDF's mimic joints turn the fingers and the thumb, the fingertip and thumb-tip positions by forward
/// kinematics of the finger chains, the opening between thumb and fingers, the usable opening (finger thickness
/// subtracted), the hand value that closes the fingers on an object of a given width, and collision solids for
/// the open, carrying and closed hand.
///
/// Frame: everything is in the hand link frame, the URDF's r_gripper / l_gripper with the RHand/LHand joint at
/// 0, which is the frame kinematics places at kinematics::ArmLink::kHand (forward.hpp: origin at the hand point,
/// HandOffsetX = 57.75 mm ahead of and HandOffsetZ = 12.31 mm below the wrist, axes parallel to the wrist link:
/// at zero arm joints x forward, y left, z up). The URDF's RHand joint turns r_gripper about x by the hand value;
/// the finger joints hang off r_wrist, not r_gripper, so that rotation moves no finger and is left out (the hand
/// frame stays fixed to the wrist). Units: m, rad.
///
/// The hand's axes, for grasp candidates:
/// - approach axis: +x of the hand frame. The open fingers (h = 1) point exactly along +x.
/// - closing axis: z of the hand frame. The two fingers sit above (+z) and the thumb below (-z); every digit
///   turns in (or, the fingers, within 10 degrees of) the hand's x-z plane, so closing brings fingers down and
///   thumb up. An object is held with its narrow extent across z; the exact pinch line at a hand value h is
///   closingDirection(h) (in the x-z plane; about 45 degrees forward of +z when open, turning towards +x as the
///   hand closes), and the object's centre sits at graspCenter(h).
/// - the two fingers are mirror images across the x-z plane (y = +11.57 mm and -11.57 mm at their bases), the
///   thumb lies in it (y = 0). The left hand's URDF numbers equal the right hand's: in its own hand frame the
///   left hand is the same solid (and, being symmetric, its own mirror image).

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "naograsp/core/enum_names.hpp"
#include "naograsp/core/types.hpp"
#include "naograsp/kinematics/arm_model.hpp"
#include "naograsp/mapping/geometry.hpp"

namespace naograsp::grasp {

/// One digit of the hand.
enum class Digit : int {
  kFinger1 = 0,  ///< RFinger11-13 / LFinger11-13: the finger on the +y side of the hand frame.
  kFinger2 = 1,  ///< RFinger21-23 / LFinger21-23: the finger on the -y side.
  kThumb = 2,    ///< RThumb1-2 / LThumb1-2: the thumb, below the fingers (-z).
};
inline constexpr EnumName<Digit> kDigitNames[] = {{Digit::kFinger1, "finger1"}, {Digit::kFinger2, "finger2"}, {Digit::kThumb, "thumb"}};
constexpr const auto& enumNames(Digit) { return kDigitNames; }
/// "finger1", "finger2", "thumb".
const char* toString(Digit d);

/// Number of finger and thumb joints that mimic the hand joint (per hand): 3 + 3 + 2.
inline constexpr int kNumHandJoints = 8;
/// Number of phalanges (collision capsules) per hand: one per mimic joint.
inline constexpr int kNumPhalanges = 8;

/// Points along one digit in the hand frame (m): points[0] is the proximal joint (the digit's base), then each
/// further joint, and last the tip. A finger has 4 points (3 joints + tip), the thumb 3 (2 joints + tip).
struct DigitPoints {
  std::array<Vec3, 4> points{};
  int count = 0;
  const Vec3& base() const { return points[0]; }
  const Vec3& tip() const { return points[count - 1]; }
};

/// The hand's collision solids in the hand frame (metres). Box::T_torso_box holds the box pose in the HAND
/// frame here (geometry.hpp names it for its usual torso-frame use); `placed` moves a set into the torso frame.
struct HandSolids {
  /// One capsule per phalanx, radius digitThickness()/2 about the digit's centre line: kFinger1's three
  /// (proximal to distal), kFinger2's three, the thumb's two (phalanxIndex gives the index).
  std::array<mapping::Capsule, kNumPhalanges> phalanges{};
  /// The palm: the hand's body between the wrist and the digits' bases (see HandModel::palm).
  mapping::Box palm;
  /// The hand value the solids were made for (0 closed, 1 open).
  double hand_value = 1.0;
};

/// Index into HandSolids::phalanges of phalanx `i` (0 = proximal) of digit `d` (i < 3 for a finger, < 2 for
/// the thumb).
int phalanxIndex(Digit d, int i);

/// `solids` (hand frame) moved to the torso frame with the hand link's pose T_torso_hand.
HandSolids placed(const HandSolids& solids, const Pose& T_torso_hand);

/// Boxes that hold `solids` (in the solids' frame): one per digit whose phalanges lie on a line (the open
/// hand's), else one per phalanx (the axis as the box's x axis, half extents (half length + radius, radius,
/// radius)); then the palm. For collision models that take
/// boxes (mapping::ArmCollisionConfig::hand_solids).
std::vector<mapping::Box> boundingBoxes(const HandSolids& solids);

/// Immutable model of one NAO hand. Cheap to copy; every query is a few 4x4 products (no allocation).
class HandModel {
 public:
  /// The NAO V5 hand of `side` (right: RHand, r_gripper; left: LHand, l_gripper).
  static HandModel nao(kinematics::Side side);

  kinematics::Side side() const { return side_; }

  // --- The hand joint and the URDF's mimic joints -------------------------------------------------------
  /// "RHand" or "LHand": NAOqi's hand joint, h in [0, 1], 0 closed, 1 open.
  const char* handJointName() const;
  /// The mimic joints in the order of mimicJointAngles: {R,L}Finger11, 12, 13, {R,L}Finger21, 22, 23,
  /// {R,L}Thumb1, 2.
  const std::array<std::string, kNumHandJoints>& mimicJointNames() const { return names_; }
  /// Each mimic joint's angle for hand value h, as the URDF's <mimic multiplier offset> rule gives it:
  /// multiplier * h + offset (h is clamped into [0, 1]; rad).
  std::array<double, kNumHandJoints> mimicJointAngles(double h) const;

  // --- Forward kinematics of the digits -------------------------------------------------------------------
  /// The joint points and tip of digit `d` at hand value h (clamped into [0, 1]), hand frame.
  DigitPoints digitPoints(Digit d, double h) const;
  /// The tip of digit `d` at hand value h, hand frame. The URDF ends each digit at its distal joint (the
  /// distal link has a mesh only); the tip is one phalanx length (14.36 mm, the spacing of every finger and
  /// thumb joint) beyond it along the distal link's x axis: the straight-finger extension of the distal
  /// phalanx. This is the tip of the "about 69 mm tip to tip".
  Vec3 tip(Digit d, double h) const;
  /// Midpoint of the two fingertips (they are mirror images across the x-z plane, so it lies on it).
  Vec3 fingertipMidpoint(double h) const;

  // --- The opening ------------------------------------------------------------------------------------------
  /// Opening between thumb and fingers at hand value h (m): distance from the thumb tip to the fingertips'
  /// midpoint, i.e. the distance between the thumb tip and the fingertips measured along the pinch line (the
  /// fingertips' +-y offsets are across it). Tip to tip, digit centre lines, no thickness. Increasing in h on
  /// [hand value at minWidth(), 1]; below about h = 0.39 the thumb tip passes between the fingers and the
  /// figure grows again (not a graspable opening).
  double opening(double h) const;
  /// Usable opening at h: opening(h) - digitThickness() (the gap between the thumb's pad and the fingers' pads
  /// along the pinch line; negative when the pads would overlap).
  double usableOpening(double h) const { return opening(h) - thickness_m_; }
  /// Unit vector from the thumb tip to the fingertips' midpoint (hand frame, in the x-z plane): the line the
  /// hand squeezes an object along at hand value h.
  Vec3 closingDirection(double h) const;
  /// Where the centre of an object held at hand value h lies: midway between the thumb tip and the fingertips'
  /// midpoint (both pads have the same thickness).
  Vec3 graspCenter(double h) const;

  /// opening(1): the largest opening, tip to tip without thickness (about 68.6 mm).
  double maxOpening() const { return max_opening_m_; }
  /// usableOpening(1): the widest object the fingers close on (about 54.7 mm).
  double maxUsableOpening() const { return max_opening_m_ - thickness_m_; }
  /// Thickness of a digit (m), thumb and fingers alike: 13.9 mm. No Aldebaran/SoftBank document we could find
  /// states the finger dimensions and the meshes are not shipped, so it is derived from the URDF: the centre
  /// lines of thumb and fingers come closest (13.94 mm) when the hand is fully closed (h = 0); digits that
  /// close fully without jamming are at most that thick (thumb radius + finger radius). Taking the largest
  /// value consistent with the kinematics (rounded down to 0.1 mm) is conservative: it never overstates the
  /// usable opening.
  double digitThickness() const { return thickness_m_; }
  /// The smallest width the fingers hold (m, about 2.5 mm, at h = 0.518): the usable opening at the hand value
  /// where the fingertips come level with the thumb tip (the pinch line perpendicular to the closing axis z).
  /// Closing further, the fingertips go below the thumb tip and push the object along the approach axis into
  /// the palm instead of pressing it against the thumb. A kinematic limit: perception's width error (a few mm
  /// from a Kinect) matters long before it.
  double minWidth() const { return min_width_m_; }
  /// The hand value at minWidth(): the lower end of the holding range.
  double minHoldHandValue() const { return min_hold_h_; }
  /// The hand value at which the pads touch an object of `width_m` (the inverse of usableOpening on
  /// [minHoldHandValue(), 1], by bisection to 1e-12), or nullopt when the width is outside
  /// [minWidth(), maxUsableOpening()] or not finite.
  std::optional<double> closingFor(double width_m) const;

  // --- Dimensions ---------------------------------------------------------------------------------------------
  /// Finger length, proximal joint to tip (m): three phalanges of 14.36 mm, 43.08 mm.
  double fingerLength() const { return 3.0 * phalanx_m_; }
  /// Thumb length, proximal joint to tip (m): two phalanges, 28.72 mm.
  double thumbLength() const { return 2.0 * phalanx_m_; }
  /// The palm as a box in the hand frame: from the wrist centre (x = -HandOffsetX) to the fingers' bases
  /// (x = 11.32 mm), across the two fingers' bases (y = +-11.57 mm) and from the thumb's base (z = -14.07 mm)
  /// to the fingers' bases (z = +9.27 mm), padded by half a digit thickness except at the front (the digits'
  /// capsules cover it). About 69.1 x 37.0 x 37.2 mm.
  const mapping::Box& palm() const { return palm_; }
  /// The palm box's full side lengths (m).
  Vec3 palmSize() const { return 2.0 * palm_.half_extents; }

  /// The approach axis (+x of the hand frame: where the open fingers point).
  static Vec3 approachAxis() { return Vec3::UnitX(); }
  /// The closing axis (z of the hand frame: fingers on +z, thumb on -z).
  static Vec3 closingAxis() { return Vec3::UnitZ(); }

  // --- Collision solids -------------------------------------------------------------------------------------
  /// The solids at hand value h (clamped into [0, 1]).
  HandSolids solidsAt(double h) const;
  /// The open hand (h = 1), for the approach.
  HandSolids approachSolids() const { return solidsAt(1.0); }
  /// The hand closed on an object of `width_m` (at closingFor(width_m)), for carrying it; nullopt when the
  /// width is outside [minWidth(), maxUsableOpening()].
  std::optional<HandSolids> carrySolids(double width_m) const;
  /// The closed hand (h = 0).
  HandSolids closedSolids() const { return solidsAt(0.0); }

 private:
  HandModel() = default;
  kinematics::Side side_ = kinematics::Side::kRight;
  std::array<std::string, kNumHandJoints> names_;
  std::array<Pose, 3> T_hand_base_{};  ///< Each digit's proximal joint frame (mimic angle 0), hand frame.
  double phalanx_m_ = 0.0;
  double multiplier_ = 1.0;
  double offset_rad_ = 0.0;
  double phalanx_yaw_rad_ = 0.0;  ///< Fixed z rotation in the origin of every non-proximal digit joint.
  double thickness_m_ = 0.0;
  double max_opening_m_ = 0.0;
  double min_hold_h_ = 0.0;
  double min_width_m_ = 0.0;
  mapping::Box palm_;
};

}  // namespace naograsp::grasp
