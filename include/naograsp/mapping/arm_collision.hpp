#pragma once
/// \file The arm collision model and its checkers. The arm is three capsules (upper arm, forearm, hand)
/// placed by forward kinematics; the robot's torso (box), head and other shoulder (spheres) give
/// self-collision; a table may be a half-space and further known obstacles boxes; the scene is the
/// occupancy map. "Arm-only" boxes (ArmCollisionConfig::arm_only_boxes) stop the upper arm and the forearm
/// but not the hand nor the held object (the grasp's target while the open fingers straddle it). Two
/// checkers share the model:
/// - FclArmChecker (exact): FCL capsules/boxes against an fcl::OcTree over the OctoMap (Pan, Chitta &
///   Manocha, "FCL: a general purpose library for collision and proximity queries", ICRA 2012);
/// - FastArmChecker (conservative): each capsule covered by spheres, each sphere tested in O(1) against
///   a DistanceField and analytically against the self and table solids. It never calls a state free that
///   the exact checker calls in collision; it may call a state in collision that is free within about one
///   map voxel (measured by `mapping_bench`).
/// ArmStateChecker puts them behind planning's StateChecker interface, and offers Cartesian queries.

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "naograsp/core/enum_names.hpp"
#include "naograsp/core/types.hpp"
#include "naograsp/kinematics/arm_model.hpp"
#include "naograsp/mapping/distance_field.hpp"
#include "naograsp/mapping/geometry.hpp"
#include "naograsp/core/state_checker.hpp"

namespace naograsp::mapping {

class OccupancyMap;

/// The arm's collision parts.
enum class ArmPart : int { kUpperArm = 0, kForearm = 1, kHand = 2 };
inline constexpr EnumName<ArmPart> kArmPartNames[] = {{ArmPart::kUpperArm, "upper_arm"}, {ArmPart::kForearm, "forearm"}, {ArmPart::kHand, "hand"}};
constexpr const auto& enumNames(ArmPart) { return kArmPartNames; }
/// Number of arm parts.
inline constexpr int kNumArmParts = 3;
/// "upper_arm", "forearm", "hand".
const char* toString(ArmPart part);

/// What a state collides with (the first one found, cheapest test first). kArmOnlyBox: one of
/// ArmCollisionConfig::arm_only_boxes (met by the upper arm or the forearm).
enum class CollisionKind { kNone, kJointLimits, kSelf, kTable, kStaticBox, kMap, kStaticSphere, kArmOnlyBox };
inline constexpr EnumName<CollisionKind> kCollisionKindNames[] = {{CollisionKind::kNone, "none"}, {CollisionKind::kJointLimits, "joint_limits"}, {CollisionKind::kSelf, "self"}, {CollisionKind::kTable, "table"}, {CollisionKind::kStaticBox, "static_box"}, {CollisionKind::kMap, "map"}, {CollisionKind::kStaticSphere, "static_sphere"}, {CollisionKind::kArmOnlyBox, "arm_only_box"}};
constexpr const auto& enumNames(CollisionKind) { return kCollisionKindNames; }
/// "none", "joint_limits", "self", "table", "static_box", "map", "static_sphere", "arm_only_box".
const char* toString(CollisionKind kind);

/// An object held in the hand (MoveIt's "attached object"): a box fixed in the hand link frame. Checked with
/// the arm against the scene and the robot's body; not against the hand holding it.
struct HeldObject {
  bool attached = false;
  Pose T_hand_object = Pose::Identity();  ///< Box pose in the hand link frame.
  Vec3 half_extents = Vec3::Zero();
};

/// Geometry of the arm and of the robot's body, torso frame (m). Defaults are for the right arm; see
/// defaultArmCollisionConfig() for either side.
struct ArmCollisionConfig {
  double upper_arm_radius_m = 0.025;   ///< Shoulder-to-elbow capsule.
  double forearm_radius_m = 0.025;     ///< Elbow-to-wrist capsule.
  double hand_radius_m = 0.028;        ///< Wrist-to-fingertip capsule.
  double hand_extension_m = 0.03;      ///< Fingers beyond the hand point, along the hand's x axis.
  double safety_margin_m = 0.01;       ///< Added to every arm radius, in both checkers.
  double sphere_spacing_m = 0.02;      ///< Largest gap between sphere centres on a capsule axis (fast checker).
  double motion_resolution_rad = 0.02; ///< Largest joint step (max-norm) between checked states of a motion.
  bool self_collision = true;          ///< Check the arm against the torso, head and other shoulder.
  Box torso;                           ///< The torso as a box.
  Sphere head;                         ///< The head as a sphere.
  Sphere other_shoulder;               ///< The other arm's shoulder as a sphere.
  bool has_head = true;                ///< Whether `head` is part of the body (planning scenarios give only a torso).
  bool has_other_shoulder = true;      ///< Whether `other_shoulder` is.
  bool has_table = false;              ///< Whether `table` is used.
  HalfSpace table;                     ///< Solid below the table top (normal up), when has_table.
  std::vector<Box> static_boxes;       ///< Further known obstacles (e.g. the table as a box).
  std::vector<Sphere> static_spheres;  ///< Further known obstacles as spheres (planning scenarios).
  /// Boxes checked against the upper-arm and forearm capsules only: not against the hand capsule, not
  /// against the held object, not by handPointBlocked nor the Cartesian sphere/segment helpers. For the
  /// grasp's final approach, where the open fingers straddle the target (their own solids are checked
  /// separately) but the target's solid must still stop the rest of the arm. Same semantics in both
  /// checkers; a collision with one is CollisionKind::kArmOnlyBox.
  std::vector<Box> arm_only_boxes;
  int field_subdivision = 2;           ///< Distance-field cells per map voxel edge (1..4).
  HeldObject held;                     ///< The object carried by the hand (set by the grasp run, not in YAML).
  /// Further solids fixed in the hand link frame (set by the grasp run, not in YAML): the hand's digits and
  /// palm where they leave the hand capsule (NAO's open thumb reaches about 50 mm from its axis). Each is
  /// grown by safety_margin_m and checked like the held object: against the body, the table, the static
  /// solids and the map, never against the arm-only boxes; a collision is tested with the held object's
  /// part bit.
  std::vector<HeldObject> hand_solids;

  /// Throws ConfigError "<source>: <field> = <value> (<rule>)" for the first bad field.
  void validate(const std::string& source = "arm collision config") const;
};

/// NAO's body solids for one arm: torso box x [-0.06, 0.04], |y| <= 0.055, z [-0.085, 0.125]; head sphere
/// r 0.06 at (0, 0, 0.18); the other shoulder a sphere r 0.035 at (0, +-0.098, 0.100).
ArmCollisionConfig defaultArmCollisionConfig(kinematics::Side side);

/// Loads an ArmCollisionConfig from YAML over the defaults for `side`: the scalar fields by name, and
/// optionally `torso: {center: [x,y,z], half_extents: [..]}`, `head` / `other_shoulder: {center, radius}`,
/// `table_height_m: h` (a half-space below z = h), `static_boxes: [{center, half_extents}, ...]`,
/// `arm_only_boxes: [{center, half_extents}, ...]` (axis-aligned, as static_boxes).
/// Unknown keys are rejected. Throws IoError / ConfigError naming the file and key.
ArmCollisionConfig loadArmCollisionConfig(const std::string& path, kinematics::Side side);
/// The config as YAML that loadArmCollisionConfig reads back to the same values (17 significant digits).
/// Boxes (static_boxes, arm_only_boxes; the latter only when there are some) are written axis-aligned
/// (centre and half extents) and the table as its height, as the loader reads them; the held object is
/// not part of the file.
std::string toYaml(const ArmCollisionConfig& config);

/// The held object's box in the torso frame when the hand link is at `T_torso_hand`.
Box heldBox(const HeldObject& held, const Pose& T_torso_hand);

/// The arm's capsules at `q` (radii include the safety margin), in ArmPart order. Uses `data` as the FK
/// workspace (left holding the link frames of q).
void armCapsules(const kinematics::ArmModel& arm, const ArmCollisionConfig& config, const JointVector& q,
                 kinematics::ArmData& data, std::array<Capsule, kNumArmParts>& out);
/// Convenience overload with its own workspace.
std::array<Capsule, kNumArmParts> armCapsules(const kinematics::ArmModel& arm, const ArmCollisionConfig& config,
                                              const JointVector& q);

/// The distance-field region an arm checker needs: the reach sphere around the shoulder grown by the
/// largest sphere radius and two voxels.
DistanceFieldParams armFieldRegion(const kinematics::ArmModel& arm, const ArmCollisionConfig& config,
                                   double map_resolution_m);

/// The fast checker's three-valued answer.
enum class FastVerdict {
  kFree,       ///< Certainly free (the exact checker agrees).
  kCollision,  ///< Certainly in collision: a point of a capsule's axis lies deeper than the capsule radius
               ///< inside a solid or within the field's distance upper bound of an occupied voxel.
  kUnsure,     ///< Possibly in collision: only the exact checker can tell.
};

/// Conservative O(1)-per-sphere checker. Thread-safe (const, no shared scratch), allocation-free per call.
class FastArmChecker {
 public:
  /// `field` may be null (no map: self, table and boxes only).
  FastArmChecker(const kinematics::ArmModel& arm, const ArmCollisionConfig& config,
                 std::shared_ptr<const DistanceField> field);

  /// First collision found at `q` (joint limits not checked), cheapest first: self, table, boxes (the
  /// arm-only boxes for the upper arm and forearm only), map.
  CollisionKind check(const JointVector& q) const;
  /// True when `check(q)` is kNone.
  bool isFree(const JointVector& q) const { return check(q) == CollisionKind::kNone; }
  /// Free / certainly colliding / unsure at `q` (joint limits not checked). The field's bound is tight
  /// within one cell diagonal, which gives the "certainly colliding" side.
  FastVerdict classify(const JointVector& q) const;
  /// As classify; for kUnsure also the parts the exact checker must look at in `unsure` (bit p for
  /// ArmPart p, bit kNumArmParts for the held object): every other part's sphere cover is certainly clear
  /// of every solid, so the exact checker would find that part free.
  FastVerdict classify(const JointVector& q, unsigned& unsure) const;
  /// After classify(q, unsure) answered kUnsure: decides the arm parts in `unsure` exactly where their
  /// sphere cover allows, with exact distances from every sphere centre to every solid (the map's occupied
  /// voxels as boxes, from the field's voxel grid, instead of the field's bound, which can be a cell
  /// diagonal short). A part whose spheres are all clear of every solid is free (its bit is cleared); a
  /// part with a centre deeper than its capsule radius inside a solid is in collision (kCollision). The
  /// same certificates as classify's, without the field's slack, so FCL agrees with both answers. The held
  /// object's bit is decided by refineHandBoxes. What stays unsure (contact within about a millimetre, spheres
  /// leaving the field's region) is left in `unsure` for the exact checker. Returns kFree when nothing is left.
  FastVerdict refineUnsure(const JointVector& q, unsigned& unsure) const;
  /// Collision of an arbitrary sphere (torso frame) with the table, static boxes, static spheres and map
  /// (not the body solids, not the arm-only boxes).
  bool sphereFree(const Vec3& center, double radius) const;
  /// True only if every arm state whose hand point is at `p` is certainly in collision: the hand capsule
  /// (radius hand_radius_m + safety_margin_m) holds the ball about the hand point of that radius less the
  /// point's (fixed) distance from the capsule's axis, and a solid (body, table, box, sphere or, inside the field, an occupied voxel)
  /// comes closer to p than that radius by more than FCL's tolerance: classify() would answer kCollision
  /// or kUnsure and the exact checker a collision, for any joints. False says nothing. The arm-only boxes
  /// are not tested (the hand is exempt from them).
  bool handPointBlocked(const Vec3& p) const;
  /// Spheres used per arm part, and their radius (m).
  int spheresPerPart(ArmPart p) const { return n_spheres_[static_cast<int>(p)]; }
  double sphereRadius(ArmPart p) const { return sphere_radius_[static_cast<int>(p)]; }

  const kinematics::ArmModel& arm() const { return arm_; }
  const ArmCollisionConfig& config() const { return config_; }
  const DistanceField* field() const { return field_.get(); }
  const std::shared_ptr<const DistanceField>& sharedField() const { return field_; }

 private:
  bool sphereHitsBody(const Vec3& c, double r) const;
  /// The scene solids (table, static boxes, static spheres, arm-only boxes) that may come within `reach`
  /// of `mid`: those farther are missed by every sphere of radius r inside the ball of radius reach - r
  /// about mid (distance to a convex solid is 1-Lipschitz), so a part's spheres need not test them. The
  /// default tests every solid except the arm-only boxes (what the hand, the held object and the
  /// Cartesian helpers meet).
  struct SceneNear {
    bool table = true;
    std::uint64_t boxes = ~std::uint64_t{0};    ///< Bit i: box i (bit 63: box 63 and all after it).
    std::uint64_t spheres = ~std::uint64_t{0};  ///< Likewise for the static spheres.
    std::uint64_t arm_boxes = 0;                ///< Likewise for the arm-only boxes (none by default).
  };
  SceneNear sceneNear(const Vec3& mid, double reach) const;
  bool sphereHitsScene(const Vec3& c, double r, CollisionKind& kind) const {
    return sphereHitsScene(c, r, kind, SceneNear{});
  }
  bool sphereHitsScene(const Vec3& c, double r, CollisionKind& kind, const SceneNear& near) const;
  /// The held object's cover at hand pose T: kNone, or what one of its spheres hits (body: kSelf).
  CollisionKind heldHit(const Pose& T_torso_hand) const;
  /// The held object's and the hand solids' boxes at hand pose T as the exact checker takes them, tested
  /// exactly (separating axes against the boxes and the map's occupied voxels, distances to the spheres
  /// and the table's plane): kFree or kCollision only where FCL must agree (1e-4 m either side), else kUnsure.
  FastVerdict refineHandBoxes(const Pose& T_torso_hand) const;
  kinematics::ArmModel arm_;
  ArmCollisionConfig config_;
  std::shared_ptr<const DistanceField> field_;
  std::array<int, kNumArmParts> n_spheres_{};
  std::array<double, kNumArmParts> sphere_radius_{};
  /// A sphere cover of one box fixed in the hand frame (the held object, a hand solid).
  struct HandBoxCover {
    std::vector<Vec3> centers;     ///< Hand frame.
    double radius = 0.0;           ///< Their radius.
    Vec3 center = Vec3::Zero();    ///< Bounding sphere of the box, hand frame.
    double bound = 0.0;
  };
  std::vector<HandBoxCover> hand_covers_;  ///< The held object's (when held), then the hand solids'.
  double hand_axis_offset_m_ = 0.0;  ///< Distance of the hand point from the hand capsule's axis.
};

/// Exact checker through FCL. Thread-safe; each check allocates a little inside FCL.
class FclArmChecker {
 public:
  /// `map` may be null (no map). The map must outlive nothing: its octree is shared.
  FclArmChecker(const kinematics::ArmModel& arm, const ArmCollisionConfig& config, const OccupancyMap* map);
  ~FclArmChecker();
  FclArmChecker(FclArmChecker&&) noexcept;
  FclArmChecker& operator=(FclArmChecker&&) noexcept;

  /// First collision found at `q` (joint limits not checked): self, table, boxes, map.
  CollisionKind check(const JointVector& q) const { return check(q, kAllParts); }
  /// As check, testing only the parts in `parts` (bit p for ArmPart p, bit kNumArmParts for the held object).
  CollisionKind check(const JointVector& q, unsigned parts) const;
  bool isFree(const JointVector& q) const { return check(q) == CollisionKind::kNone; }
  static constexpr unsigned kAllParts = (1u << (kNumArmParts + 1)) - 1;
  /// Collision of one capsule with the map only (one FCL collide call), for benchmarks and tests.
  bool capsuleHitsMap(const Capsule& c) const;
  /// Collision of a sphere / capsule (torso frame) with the table, static boxes, static spheres and map
  /// (not the arm-only boxes).
  bool sphereFree(const Vec3& center, double radius) const;
  bool capsuleFree(const Capsule& c) const;
  /// Smallest distance (m) between the arm's capsules and the map's occupied voxels by fcl::distance
  /// (far slower than a collision test: for diagnostics). Infinity without a map; <= 0 in collision.
  double mapDistance(const JointVector& q) const;
  /// States checked so far by check() (all threads; for statistics: the benchmarks' exact-check counts).
  std::uint64_t checkCount() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// How ArmStateChecker decides.
enum class CheckMode {
  kFast,           ///< FastArmChecker only (conservative).
  kExact,          ///< FclArmChecker only.
  kFastThenExact,  ///< Fast first; FCL only where the fast checker reports a collision (= exact answers).
};
inline constexpr EnumName<CheckMode> kCheckModeNames[] = {{CheckMode::kFast, "fast"}, {CheckMode::kExact, "exact"}, {CheckMode::kFastThenExact, "fast_then_exact"}};
constexpr const auto& enumNames(CheckMode) { return kCheckModeNames; }
/// Parses "fast", "exact", "fast_then_exact". Throws ConfigError naming `what`.
CheckMode parseCheckMode(const std::string& text, const std::string& what = "check mode");

/// The planning interface over the arm model and the map (plus Cartesian helpers for the grasp run).
/// Thread-safe.
class ArmStateChecker final : public StateChecker {
 public:
  /// Builds the distance field (for kFast, kFastThenExact) and FCL objects (for kExact, kFastThenExact)
  /// over `map` (may be null: no scene obstacles). Calls config.validate().
  ArmStateChecker(const kinematics::ArmModel& arm, const ArmCollisionConfig& config,
                  std::shared_ptr<const OccupancyMap> map, CheckMode mode = CheckMode::kFastThenExact);
  /// The same checker (map, distance field, mode) for the arm holding `held` (MoveIt's attached object).
  /// The rest of base's config (arm_only_boxes too) is kept.
  ArmStateChecker(const ArmStateChecker& base, const HeldObject& held);
  /// As above, with the hand's own solids `hand_solids` (ArmCollisionConfig::hand_solids) replaced too: the
  /// hand closed on the held object.
  ArmStateChecker(const ArmStateChecker& base, const HeldObject& held, const std::vector<HeldObject>& hand_solids);
  /// A checker over base's map and distance field (not rebuilt) and mode, with another collision config:
  /// e.g. with and without the grasp target's solid in arm_only_boxes. Only the solids may differ from
  /// base's config (body, table, static boxes and spheres, arm-only boxes, held object, self_collision)
  /// and motion_resolution_rad; the arm's geometry, which fixes the field's region and the sphere cover
  /// (upper_arm_radius_m, forearm_radius_m, hand_radius_m, hand_extension_m, safety_margin_m,
  /// sphere_spacing_m, field_subdivision), must equal base's, else ConfigError naming the field. Calls
  /// config.validate(). Gives the same answers as ArmStateChecker(base.arm(), config, base's map, mode).
  ArmStateChecker(const ArmStateChecker& base, const ArmCollisionConfig& config);
  ~ArmStateChecker() override;

  /// In joint limits (q.size() == arm dof) and collision-free.
  bool isValid(const JointVector& q) const override;
  /// Every state on the straight joint-space segment at config.motion_resolution_rad, both ends included,
  /// is valid. States are visited ends first then by bisection; in kFastThenExact all fast tests run
  /// before any FCL test.
  bool isMotionValid(const JointVector& a, const JointVector& b) const override;
  /// isMotionValid(a, b) for ends already known valid: only the states strictly between them are
  /// checked (the same states, in the same order, as isMotionValid visits after its two ends). With
  /// isValid(a) and isValid(b) true the answer equals isMotionValid(a, b).
  bool isMotionValidBetweenValid(const JointVector& a, const JointVector& b) const override;
  /// Why q is invalid (kNone when valid).
  CollisionKind explain(const JointVector& q) const;
  /// FastArmChecker::handPointBlocked (false in kExact mode: no fast checker).
  bool handPointBlocked(const Vec3& p) const { return fast_ && fast_->handPointBlocked(p); }

  /// Cartesian helpers (torso frame): a sphere / a swept sphere (capsule from a to b) free of the
  /// table, static boxes, static spheres and map (the robot's body solids and the arm-only boxes are not
  /// included). Exact in kExact and kFastThenExact, conservative in kFast.
  bool isSphereFree(const Vec3& center, double radius) const;
  bool isSegmentFree(const Vec3& a, const Vec3& b, double radius) const;
  /// Lower bound on the distance from p to the map's occupied voxels (0 outside the field's region).
  double clearanceLowerBound(const Vec3& p) const;

  CheckMode mode() const { return mode_; }
  const FastArmChecker* fast() const { return fast_.get(); }
  const FclArmChecker* exact() const { return exact_.get(); }
  const kinematics::ArmModel& arm() const { return arm_; }
  const ArmCollisionConfig& config() const { return config_; }

 private:
  bool stateFree(const JointVector& q) const;
  bool motionValid(const JointVector& a, const JointVector& b, bool check_ends) const;
  kinematics::ArmModel arm_;
  ArmCollisionConfig config_;
  CheckMode mode_;
  std::shared_ptr<const OccupancyMap> map_;
  std::unique_ptr<FastArmChecker> fast_;
  std::unique_ptr<FclArmChecker> exact_;
};

}  // namespace naograsp::mapping
