// The arm collision model, the fast (distance-field) checker and the planning adapter.
#include "naograsp/mapping/arm_collision.hpp"

#include "naograsp/core/config_table.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "naograsp/core/error.hpp"
#include "naograsp/core/sampling.hpp"
#include "naograsp/core/yaml_util.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "naograsp/mapping/occupancy_map.hpp"

namespace naograsp::mapping {

namespace {

// Sub-micrometre slack so that rounding in the field (float) and FCL's GJK tolerance can never turn a
// touching sphere into a "free" answer.
constexpr double kEps = 1e-6;

const config::Fields<ArmCollisionConfig>& collisionFields() {
  using config::atLeast;
  using config::greaterThan;
  using C = ArmCollisionConfig;
  // A joint step of 1e-3 rad moves the hand at most about 0.3 mm; finer only multiplies the work per edge.
  static const auto t = config::Fields<C>()
                            .rule("upper_arm_radius_m", &C::upper_arm_radius_m, greaterThan(0))
                            .rule("forearm_radius_m", &C::forearm_radius_m, greaterThan(0))
                            .rule("hand_radius_m", &C::hand_radius_m, greaterThan(0))
                            .rule("hand_extension_m", &C::hand_extension_m, atLeast(0))
                            .rule("safety_margin_m", &C::safety_margin_m, atLeast(0))
                            .range("sphere_spacing_m", &C::sphere_spacing_m, 0.002, 0.1)
                            .range("motion_resolution_rad", &C::motion_resolution_rad, 0.001, 0.2)
                            .field("self_collision", &C::self_collision)
                            .range("field_subdivision", &C::field_subdivision, 1, 4);
  return t;
}

Box readBox(YamlMap m) {
  Box b;
  std::array<double, 3> c{}, h{};
  m.require("center", c);
  m.require("half_extents", h);
  m.finish();
  b.T_torso_box = Pose::Identity();
  b.T_torso_box.translation() = Vec3(c[0], c[1], c[2]);
  b.half_extents = Vec3(h[0], h[1], h[2]);
  for (int a = 0; a < 3; ++a) m.check("half_extents", h[a] > 0, h[a], "every half extent must be > 0");
  return b;
}

Sphere readSphere(YamlMap m) {
  Sphere s;
  std::array<double, 3> c{};
  m.require("center", c);
  m.require("radius", s.radius);
  m.finish();
  s.center = Vec3(c[0], c[1], c[2]);
  m.check("radius", s.radius > 0, s.radius, "must be > 0");
  return s;
}

}  // namespace

const char* toString(ArmPart part) { return enumName(part); }

const char* toString(CollisionKind kind) { return enumName(kind); }

CheckMode parseCheckMode(const std::string& text, const std::string& what) { return parseEnum<CheckMode>(text, what); }

void ArmCollisionConfig::validate(const std::string& source) const {
  collisionFields().check(*this, source);
  auto rule = [&](const std::string& key, double value, bool ok, const char* what) {
    checkField(source, key, ok, value, what);
  };
  rule("torso.half_extents", torso.half_extents.minCoeff(), torso.half_extents.minCoeff() > 0, "must be > 0");
  rule("head.radius", head.radius, head.radius > 0, "must be > 0");
  rule("other_shoulder.radius", other_shoulder.radius, other_shoulder.radius > 0, "must be > 0");
  if (has_table)
    rule("table normal length", table.normal.norm(), std::abs(table.normal.norm() - 1.0) < 1e-9,
         "must be 1");
  for (std::size_t i = 0; i < static_boxes.size(); ++i)
    rule("static_boxes[" + std::to_string(i) + "].half_extents", static_boxes[i].half_extents.minCoeff(),
         static_boxes[i].half_extents.minCoeff() > 0, "must be > 0");
  for (std::size_t i = 0; i < arm_only_boxes.size(); ++i)
    rule("arm_only_boxes[" + std::to_string(i) + "].half_extents", arm_only_boxes[i].half_extents.minCoeff(),
         arm_only_boxes[i].half_extents.minCoeff() > 0, "must be > 0");
  auto handBox = [&](const std::string& name, const HeldObject& h) {
    rule(name, h.half_extents.minCoeff(),
         h.half_extents.minCoeff() > 0 && h.half_extents.maxCoeff() <= 0.3 && h.half_extents.allFinite(),
         "must be in (0, 0.3] m");
  };
  if (held.attached) handBox("held object half_extents", held);
  for (std::size_t i = 0; i < hand_solids.size(); ++i)
    handBox("hand_solids[" + std::to_string(i) + "].half_extents", hand_solids[i]);
}

std::string toYaml(const ArmCollisionConfig& c) {
  std::ostringstream s;
  s.precision(17);
  auto v3 = [&](const Vec3& v) {
    std::ostringstream t;
    t.precision(17);
    t << '[' << v.x() << ", " << v.y() << ", " << v.z() << ']';
    return t.str();
  };
  auto box = [&](const Box& b) {
    return "{center: " + v3(b.T_torso_box.translation()) + ", half_extents: " + v3(b.half_extents) + "}";
  };
  s << collisionFields().block(c) << "torso: " << box(c.torso) << "\nhead: {center: "
    << v3(c.head.center) << ", radius: " << c.head.radius << "}\nother_shoulder: {center: "
    << v3(c.other_shoulder.center) << ", radius: " << c.other_shoulder.radius << "}\n";
  if (c.has_table) s << "table_height_m: " << c.table.offset << "\n";
  if (!c.static_boxes.empty()) {
    s << "static_boxes:\n";
    for (const Box& b : c.static_boxes) s << "  - " << box(b) << "\n";
  }
  if (!c.arm_only_boxes.empty()) {
    s << "arm_only_boxes:\n";
    for (const Box& b : c.arm_only_boxes) s << "  - " << box(b) << "\n";
  }
  return s.str();
}

Box heldBox(const HeldObject& held, const Pose& T_torso_hand) {
  Box b;
  b.T_torso_box = T_torso_hand * held.T_hand_object;
  b.half_extents = held.half_extents;
  return b;
}

ArmCollisionConfig defaultArmCollisionConfig(kinematics::Side side) {
  ArmCollisionConfig c;
  c.torso.T_torso_box = Pose::Identity();
  c.torso.T_torso_box.translation() = Vec3(-0.01, 0.0, 0.02);
  c.torso.half_extents = Vec3(0.05, 0.055, 0.105);
  c.head.center = Vec3(0.0, 0.0, 0.18);
  c.head.radius = 0.06;
  const double other_y = side == kinematics::Side::kRight ? 0.098 : -0.098;
  c.other_shoulder.center = Vec3(0.0, other_y, 0.100);
  c.other_shoulder.radius = 0.035;
  return c;
}

ArmCollisionConfig loadArmCollisionConfig(const std::string& path, kinematics::Side side) {
  const YAML::Node root = loadYamlFile(path);
  YamlMap m(root, path);
  ArmCollisionConfig c = defaultArmCollisionConfig(side);
  collisionFields().read(m, c);
  if (m.has("torso")) c.torso = readBox(m.map("torso"));
  if (m.has("head")) c.head = readSphere(m.map("head"));
  if (m.has("other_shoulder")) c.other_shoulder = readSphere(m.map("other_shoulder"));
  double table_h = 0;
  if (m.get("table_height_m", table_h)) {
    c.has_table = true;
    c.table.normal = Vec3::UnitZ();
    c.table.offset = table_h;
  }
  if (m.has("static_boxes")) {
    const YAML::Node list = m.node("static_boxes");
    if (!list.IsSequence()) m.fail("static_boxes", "must be a list of {center, half_extents}");
    for (std::size_t i = 0; i < list.size(); ++i)
      c.static_boxes.push_back(readBox(YamlMap(list[i], path, m.prefix() + "static_boxes[" + std::to_string(i) + "].")));
  }
  if (m.has("arm_only_boxes")) {
    const YAML::Node list = m.node("arm_only_boxes");
    if (!list.IsSequence()) m.fail("arm_only_boxes", "must be a list of {center, half_extents}");
    for (std::size_t i = 0; i < list.size(); ++i)
      c.arm_only_boxes.push_back(
          readBox(YamlMap(list[i], path, m.prefix() + "arm_only_boxes[" + std::to_string(i) + "].")));
  }
  m.finish();
  c.validate(path);
  return c;
}

void armCapsules(const kinematics::ArmModel& arm, const ArmCollisionConfig& config, const JointVector& q,
                 kinematics::ArmData& data, std::array<Capsule, kNumArmParts>& out) {
  using kinematics::ArmLink;
  kinematics::forwardKinematics(arm, q, data);
  const Pose& T_s = data.T_torso_link[static_cast<int>(ArmLink::kShoulder)];
  const Pose& T_e = data.T_torso_link[static_cast<int>(ArmLink::kElbow)];
  const Pose& T_w = data.T_torso_link[static_cast<int>(ArmLink::kWrist)];
  const Pose& T_h = data.T_torso_link[static_cast<int>(ArmLink::kHand)];
  const double m = config.safety_margin_m;
  out[0] = {T_s.translation(), T_e.translation(), config.upper_arm_radius_m + m};
  out[1] = {T_e.translation(), T_w.translation(), config.forearm_radius_m + m};
  out[2] = {T_w.translation(), T_h.translation() + T_h.linear().col(0) * config.hand_extension_m,
            config.hand_radius_m + m};
}

std::array<Capsule, kNumArmParts> armCapsules(const kinematics::ArmModel& arm, const ArmCollisionConfig& config,
                                              const JointVector& q) {
  kinematics::ArmData data(arm);
  std::array<Capsule, kNumArmParts> out;
  armCapsules(arm, config, q, data, out);
  return out;
}

DistanceFieldParams armFieldRegion(const kinematics::ArmModel& arm, const ArmCollisionConfig& config,
                                   double map_resolution_m) {
  const double r_max = std::max({config.upper_arm_radius_m, config.forearm_radius_m, config.hand_radius_m}) +
                       config.safety_margin_m + config.sphere_spacing_m;
  const double reach = arm.maxReach() + config.hand_extension_m + r_max + 2 * map_resolution_m;
  DistanceFieldParams p;
  p.min_m = arm.shoulderPosition() - Vec3::Constant(reach);
  p.max_m = arm.shoulderPosition() + Vec3::Constant(reach);
  p.subdivision = config.field_subdivision;
  return p;
}

// ---------------------------------------------------------------------------------------------------------
// FastArmChecker

FastArmChecker::FastArmChecker(const kinematics::ArmModel& arm, const ArmCollisionConfig& config,
                               std::shared_ptr<const DistanceField> field)
    : arm_(arm), config_(config), field_(std::move(field)) {
  config_.validate();
  // The capsules are rigid: their lengths at q = 0 hold everywhere, so the sphere cover is fixed.
  JointVector q0 = JointVector::Zero(arm_.dof());
  const auto caps = armCapsules(arm_, config_, q0);
  for (int p = 0; p < kNumArmParts; ++p) {
    const double len = (caps[p].b - caps[p].a).norm();
    const int gaps = std::max(1, static_cast<int>(std::ceil(len / config_.sphere_spacing_m)));
    const double s = len / gaps;
    n_spheres_[p] = gaps + 1;
    sphere_radius_[p] = std::sqrt(caps[p].radius * caps[p].radius + 0.25 * s * s);
  }
  // The hand point's distance from the hand capsule's axis (rigid in the hand: HandOffsetZ puts the point
  // a few millimetres off the wrist-to-fingertip axis); the capsule holds the ball of radius
  // radius - this distance about the hand point.
  hand_axis_offset_m_ = distancePointSegment(kinematics::handPosition(arm_, q0), caps[2].a, caps[2].b);
  // A grid of cells of edge <= sphere_spacing_m over each box (a hand solid's box grown by the margin on every
  // side, as the exact checker takes it); each cell inside its circumscribed sphere.
  auto cover = [&](const HeldObject& h, double grow) {
    HandBoxCover c;
    const Vec3 he = h.half_extents + Vec3::Constant(grow);
    int n[3];
    Vec3 cell;
    for (int a = 0; a < 3; ++a) {
      n[a] = std::max(1, static_cast<int>(std::ceil(2 * he[a] / config_.sphere_spacing_m)));
      cell[a] = 2 * he[a] / n[a];
    }
    c.radius = 0.5 * cell.norm();
    for (int i = 0; i < n[0]; ++i)
      for (int j = 0; j < n[1]; ++j)
        for (int k = 0; k < n[2]; ++k) {
          const Vec3 local = -he + Vec3((i + 0.5) * cell.x(), (j + 0.5) * cell.y(), (k + 0.5) * cell.z());
          c.centers.push_back(h.T_hand_object * local);
        }
    c.center = h.T_hand_object.translation();
    c.bound = he.norm();
    hand_covers_.push_back(std::move(c));
  };
  if (config_.held.attached) cover(config_.held, 0.0);
  for (const HeldObject& h : config_.hand_solids) cover(h, config_.safety_margin_m);
}

CollisionKind FastArmChecker::heldHit(const Pose& T) const {
  for (const HandBoxCover& cover : hand_covers_) {
    const Vec3 mid = T * cover.center;
    CollisionKind kind = CollisionKind::kNone;
    const bool near_body = config_.self_collision && sphereHitsBody(mid, cover.bound);
    if (!near_body && !sphereHitsScene(mid, cover.bound, kind)) continue;
    for (const Vec3& local : cover.centers) {
      const Vec3 c = T * local;
      if (near_body && sphereHitsBody(c, cover.radius)) return CollisionKind::kSelf;
      if (sphereHitsScene(c, cover.radius, kind)) return kind;
    }
  }
  return CollisionKind::kNone;
}

bool FastArmChecker::sphereHitsBody(const Vec3& c, double r) const {
  if (distancePointBox(c, config_.torso) <= r + kEps) return true;
  if (config_.has_head && (c - config_.head.center).norm() <= r + config_.head.radius + kEps) return true;
  if (config_.has_other_shoulder && (c - config_.other_shoulder.center).norm() <= r + config_.other_shoulder.radius + kEps)
    return true;
  return false;
}

namespace {
inline bool nearBit(std::uint64_t mask, std::size_t i) { return (mask >> std::min<std::size_t>(i, 63)) & 1u; }

// The robot's own solids (torso, head, other shoulder) in turn: true as soon as `test`, given the distance
// (or its bound) from centre c to one of them, calls it a collision.
template <class Test>
bool bodyHit(const ArmCollisionConfig& cfg, const Vec3& c, Test&& test) {
  if (test(distancePointBox(c, cfg.torso))) return true;
  if (cfg.has_head && test((c - cfg.head.center).norm() - cfg.head.radius)) return true;
  return cfg.has_other_shoulder && test((c - cfg.other_shoulder.center).norm() - cfg.other_shoulder.radius);
}
}  // namespace

FastArmChecker::SceneNear FastArmChecker::sceneNear(const Vec3& mid, double reach) const {
  // The callers' tests accept a distance up to r + kEps; a solid is dropped only beyond reach + kEps
  // plus a margin far above rounding.
  const double far = reach + kEps + 1e-9;
  SceneNear n;
  n.table = config_.has_table && signedDistance(config_.table, mid) <= far;
  n.boxes = 0;
  for (std::size_t i = 0; i < config_.static_boxes.size(); ++i)
    if (i >= 63 || distancePointBox(mid, config_.static_boxes[i]) <= far) n.boxes |= std::uint64_t{1} << std::min<std::size_t>(i, 63);
  n.spheres = 0;
  for (std::size_t i = 0; i < config_.static_spheres.size(); ++i) {
    const Sphere& s = config_.static_spheres[i];
    if (i >= 63 || (mid - s.center).norm() - s.radius <= far) n.spheres |= std::uint64_t{1} << std::min<std::size_t>(i, 63);
  }
  n.arm_boxes = 0;
  for (std::size_t i = 0; i < config_.arm_only_boxes.size(); ++i)
    if (i >= 63 || distancePointBox(mid, config_.arm_only_boxes[i]) <= far)
      n.arm_boxes |= std::uint64_t{1} << std::min<std::size_t>(i, 63);
  return n;
}

bool FastArmChecker::sphereHitsScene(const Vec3& c, double r, CollisionKind& kind, const SceneNear& near) const {
  if (config_.has_table && near.table && signedDistance(config_.table, c) <= r + kEps) {
    kind = CollisionKind::kTable;
    return true;
  }
  for (std::size_t i = 0; i < config_.static_boxes.size(); ++i)
    if (nearBit(near.boxes, i) && distancePointBox(c, config_.static_boxes[i]) <= r + kEps) {
      kind = CollisionKind::kStaticBox;
      return true;
    }
  for (std::size_t i = 0; i < config_.static_spheres.size(); ++i) {
    const Sphere& s = config_.static_spheres[i];
    if (nearBit(near.spheres, i) && (c - s.center).norm() <= r + s.radius + kEps) {
      kind = CollisionKind::kStaticSphere;
      return true;
    }
  }
  if (near.arm_boxes)
    for (std::size_t i = 0; i < config_.arm_only_boxes.size(); ++i)
      if (nearBit(near.arm_boxes, i) && distancePointBox(c, config_.arm_only_boxes[i]) <= r + kEps) {
        kind = CollisionKind::kArmOnlyBox;
        return true;
      }
  if (field_ && field_->lowerBound(c) <= r + kEps) {
    kind = CollisionKind::kMap;
    return true;
  }
  return false;
}

CollisionKind FastArmChecker::check(const JointVector& q) const {
  kinematics::ArmData data(arm_);
  std::array<Capsule, kNumArmParts> caps;
  armCapsules(arm_, config_, q, data, caps);
  // Cheapest first: the body solids (with a whole-capsule bounding-sphere rejection), then the table and
  // boxes, then the map lookups; the hand first, as it is the part most often near obstacles.
  if (config_.self_collision) {
    for (int p = kNumArmParts - 1; p >= 0; --p) {
      const Vec3 mid = 0.5 * (caps[p].a + caps[p].b);
      const double bound = 0.5 * (caps[p].b - caps[p].a).norm() + sphere_radius_[p];
      if (!sphereHitsBody(mid, bound)) continue;
      const Vec3 step = (caps[p].b - caps[p].a) / (n_spheres_[p] - 1);
      for (int i = 0; i < n_spheres_[p]; ++i)
        if (sphereHitsBody(caps[p].a + step * i, sphere_radius_[p])) return CollisionKind::kSelf;
    }
  }
  CollisionKind kind = CollisionKind::kNone;
  for (int p = kNumArmParts - 1; p >= 0; --p) {
    // The part's spheres lie in the ball of radius half length + sphere radius about its middle:
    // solids beyond it are skipped for all of them (same answers, a few tests instead of one per sphere).
    const Vec3 mid = 0.5 * (caps[p].a + caps[p].b);
    SceneNear near = sceneNear(mid, 0.5 * (caps[p].b - caps[p].a).norm() + sphere_radius_[p]);
    if (p == static_cast<int>(ArmPart::kHand)) near.arm_boxes = 0;  // the hand is exempt from them
    const Vec3 step = (caps[p].b - caps[p].a) / (n_spheres_[p] - 1);
    for (int i = 0; i < n_spheres_[p]; ++i)
      if (sphereHitsScene(caps[p].a + step * i, sphere_radius_[p], kind, near)) return kind;
  }
  return heldHit(data.T_torso_link[static_cast<int>(kinematics::ArmLink::kHand)]);
}

FastVerdict FastArmChecker::classify(const JointVector& q) const {
  unsigned unsure;
  return classify(q, unsure);
}

FastVerdict FastArmChecker::classify(const JointVector& q, unsigned& unsure_parts) const {
  unsure_parts = 0;
  kinematics::ArmData data(arm_);
  std::array<Capsule, kNumArmParts> caps;
  armCapsules(arm_, config_, q, data, caps);
  // A centre c on a capsule's axis: the capsule holds the ball of radius R around c. If a solid comes
  // closer to c than R (by more than FCL's tolerance), the exact checker must report a collision.
  constexpr double kSure = 1e-4;
  const double field_slack = field_ ? field_->cellSize() * std::sqrt(3.0) : 0.0;
  bool unsure = false;
  for (int p = kNumArmParts - 1; p >= 0; --p) {
    if (unsure) unsure_parts |= 1u << (p + 1);  // the part before this one (p + 1) was unsure
    unsure = false;
    const double R = caps[p].radius, r = sphere_radius_[p];
    const Vec3 step = (caps[p].b - caps[p].a) / (n_spheres_[p] - 1);
    const Vec3 mid = 0.5 * (caps[p].a + caps[p].b);
    const double bound = 0.5 * (caps[p].b - caps[p].a).norm() + r;
    const bool near_body = config_.self_collision && sphereHitsBody(mid, bound);
    // Solids beyond the part's bounding ball can neither collide with nor come within r of a centre.
    SceneNear near = sceneNear(mid, bound);
    if (p == static_cast<int>(ArmPart::kHand)) near.arm_boxes = 0;  // the hand is exempt from them
    for (int i = 0; i < n_spheres_[p]; ++i) {
      const Vec3 c = caps[p].a + step * i;
      auto test = [&](double d) {  // d: distance (or its bound) from c to a solid
        if (d < R - kSure) return true;
        if (d <= r + kEps) unsure = true;
        return false;
      };
      if (near_body && bodyHit(config_, c, test)) return FastVerdict::kCollision;
      if (config_.has_table && near.table && test(signedDistance(config_.table, c))) return FastVerdict::kCollision;
      for (std::size_t k = 0; k < config_.static_boxes.size(); ++k)
        if (nearBit(near.boxes, k) && test(distancePointBox(c, config_.static_boxes[k]))) return FastVerdict::kCollision;
      for (std::size_t k = 0; k < config_.static_spheres.size(); ++k) {
        const Sphere& sp = config_.static_spheres[k];
        if (nearBit(near.spheres, k) && test((c - sp.center).norm() - sp.radius)) return FastVerdict::kCollision;
      }
      if (near.arm_boxes)
        for (std::size_t k = 0; k < config_.arm_only_boxes.size(); ++k)
          if (nearBit(near.arm_boxes, k) && test(distancePointBox(c, config_.arm_only_boxes[k])))
            return FastVerdict::kCollision;
      if (field_) {
        const double lb = field_->lowerBound(c);
        if (lb <= r + kEps) {
          unsure = true;
          // Outside the grid the bound is 0 without meaning: never "certain" there.
          const Vec3 rel = (c - field_->origin()) / field_->cellSize();
          const bool inside = rel.minCoeff() >= 0 && rel.x() < field_->nx() && rel.y() < field_->ny() && rel.z() < field_->nz();
          if (inside && lb + field_slack < R - kSure) return FastVerdict::kCollision;
        }
      }
    }
  }
  if (unsure) unsure_parts |= 1u;  // the upper arm (part 0)
  // The held object's cover only ever makes a state unsure: the exact checker decides its contacts.
  if (heldHit(data.T_torso_link[static_cast<int>(kinematics::ArmLink::kHand)]) != CollisionKind::kNone)
    unsure_parts |= 1u << kNumArmParts;
  return unsure_parts ? FastVerdict::kUnsure : FastVerdict::kFree;
}

FastVerdict FastArmChecker::refineHandBoxes(const Pose& T_hand) const {
  constexpr double kSure = 1e-4;  // as refineUnsure: contact within this is left to FCL
  const DistanceField* f = field_.get();
  bool clear = true;
  // `o`: a separating-axis overlap or a signed distance's negative (m): above kSure certainly overlapping
  // (FCL agrees), below -kSure certainly apart (a separating axis's gap bounds the distance from below).
  auto test = [&](double o) {
    if (o > kSure) return true;
    if (o >= -kSure) clear = false;
    return false;
  };
  auto one = [&](const HeldObject& h, double grow) {
    Box b = heldBox(h, T_hand);
    b.half_extents += Vec3::Constant(grow);
    const Vec3 c = b.T_torso_box.translation();
    const Mat3 R = b.T_torso_box.linear();
    const Vec3 aabb = R.cwiseAbs() * b.half_extents;  // half extents of the box's axis-aligned bound
    const double bound = b.half_extents.norm();
    auto sphere = [&](const Sphere& sp) { return sp.radius - distancePointBox(sp.center, b); };
    if (config_.self_collision) {
      if (test(boxOverlap(b, config_.torso))) return true;
      if (config_.has_head && test(sphere(config_.head))) return true;
      if (config_.has_other_shoulder && test(sphere(config_.other_shoulder))) return true;
    }
    if (config_.has_table) {
      // FCL's half-space holds the points with n.x <= offset (signedDistance <= 0).
      const Vec3& n = config_.table.normal;
      if (test((R.transpose() * n).cwiseAbs().dot(b.half_extents) - signedDistance(config_.table, c))) return true;
    }
    for (const Box& s : config_.static_boxes)
      if (test(boxOverlap(b, s))) return true;
    for (const Sphere& sp : config_.static_spheres)
      if (test(sphere(sp))) return true;
    if (!f || f->lowerBound(c) > bound + kSure) return false;  // the field clears the box's bounding ball
    // The occupied voxels that meet the box's axis-aligned bound, each as a cube against the box.
    const double vs = f->voxelSize();
    std::int64_t v0[3], v1[3];
    const std::int64_t n[3] = {f->voxelsX(), f->voxelsY(), f->voxelsZ()};
    for (int a = 0; a < 3; ++a) {
      const double lo = (c[a] - aabb[a] - kSure - f->origin()[a]) / vs, hi = (c[a] + aabb[a] + kSure - f->origin()[a]) / vs;
      if (!(lo >= 0.0) || !(hi < static_cast<double>(n[a])) || hi - lo > 64) {
        clear = false;  // beyond the voxel grid (or too large for this test): FCL decides
        return false;
      }
      v0[a] = static_cast<std::int64_t>(std::floor(lo));
      v1[a] = static_cast<std::int64_t>(std::floor(hi));
    }
    Box cube;
    cube.T_torso_box = Pose::Identity();
    cube.half_extents = Vec3::Constant(0.5 * vs);
    const double reach = bound + 0.5 * std::sqrt(3.0) * vs + kSure;
    for (std::int64_t z = v0[2]; z <= v1[2]; ++z)
      for (std::int64_t y = v0[1]; y <= v1[1]; ++y)
        for (std::int64_t x = v0[0]; x <= v1[0]; ++x) {
          if (!f->voxelOccupied(x, y, z)) continue;
          const Vec3 m = f->origin() + vs * Vec3(double(x) + 0.5, double(y) + 0.5, double(z) + 0.5);
          if ((m - c).norm() > reach) continue;
          cube.T_torso_box.translation() = m;
          if (test(boxOverlap(b, cube))) return true;
        }
    return false;
  };
  if (config_.held.attached && one(config_.held, 0.0)) return FastVerdict::kCollision;
  for (const HeldObject& h : config_.hand_solids)
    if (one(h, config_.safety_margin_m)) return FastVerdict::kCollision;
  return clear ? FastVerdict::kFree : FastVerdict::kUnsure;
}

FastVerdict FastArmChecker::refineUnsure(const JointVector& q, unsigned& unsure_parts) const {
  constexpr unsigned kArmBits = (1u << kNumArmParts) - 1;
  constexpr unsigned kHandBit = 1u << kNumArmParts;
  if (unsure_parts == 0) return FastVerdict::kFree;
  kinematics::ArmData data(arm_);
  std::array<Capsule, kNumArmParts> caps;
  armCapsules(arm_, config_, q, data, caps);
  // The held object's and the hand solids' boxes, decided exactly as boxes where the cover was unsure.
  if (unsure_parts & kHandBit) {
    const FastVerdict v = refineHandBoxes(data.T_torso_link[static_cast<int>(kinematics::ArmLink::kHand)]);
    if (v == FastVerdict::kCollision) return v;
    if (v == FastVerdict::kFree) unsure_parts &= ~kHandBit;
  }
  if ((unsure_parts & kArmBits) == 0) return unsure_parts ? FastVerdict::kUnsure : FastVerdict::kFree;
  constexpr double kSure = 1e-4;  // as classify: a centre this much deeper than R is a collision for FCL too
  const DistanceField* f = field_.get();
  for (int p = kNumArmParts - 1; p >= 0; --p) {
    if (!((unsure_parts >> p) & 1u)) continue;
    const double R = caps[p].radius, r = sphere_radius_[p];
    const Vec3 step = (caps[p].b - caps[p].a) / (n_spheres_[p] - 1);
    const bool arm_boxes = p != static_cast<int>(ArmPart::kHand);  // the hand is exempt from them
    bool clear = true;
    // d: the exact distance from centre c to a solid. Below R - kSure: the capsule holds the ball of radius R
    // around c, so it is in collision; at most r (+ slack): this sphere of the cover is not clear.
    auto test = [&](double d) {
      if (d < R - kSure) return true;
      if (d <= r + kEps) clear = false;
      return false;
    };
    for (int i = 0; i < n_spheres_[p]; ++i) {
      const Vec3 c = caps[p].a + step * i;
      if (config_.self_collision && bodyHit(config_, c, test)) return FastVerdict::kCollision;
      if (config_.has_table && test(signedDistance(config_.table, c))) return FastVerdict::kCollision;
      for (const Box& b : config_.static_boxes)
        if (test(distancePointBox(c, b))) return FastVerdict::kCollision;
      for (const Sphere& sp : config_.static_spheres)
        if (test((c - sp.center).norm() - sp.radius)) return FastVerdict::kCollision;
      if (arm_boxes)
        for (const Box& b : config_.arm_only_boxes)
          if (test(distancePointBox(c, b))) return FastVerdict::kCollision;
      if (!f || f->lowerBound(c) > r + kEps) continue;  // the field already clears this sphere of the map
      // Every voxel within r + kEps of c meets the cube of that half-size around c; all of them must lie
      // in the voxel grid, else the grid cannot tell.
      const double reach = r + kEps, vs = f->voxelSize();
      std::int64_t v0[3], v1[3];
      bool inside = true;
      for (int a = 0; a < 3; ++a) {
        const double lo = (c[a] - reach - f->origin()[a]) / vs, hi = (c[a] + reach - f->origin()[a]) / vs;
        const std::int64_t n = a == 0 ? f->voxelsX() : (a == 1 ? f->voxelsY() : f->voxelsZ());
        if (!(lo >= 0.0) || !(hi < static_cast<double>(n))) inside = false;
        v0[a] = static_cast<std::int64_t>(std::floor(lo));
        v1[a] = static_cast<std::int64_t>(std::floor(hi));
      }
      if (!inside) {
        clear = false;
        continue;
      }
      // Point to voxel-cube distance, squared and per axis (a cube's distance is the norm of the three
      // axis gaps); rows whose gaps alone exceed the reach are skipped.
      double gap[3][32];
      for (int a = 0; a < 3; ++a) {
        if (v1[a] - v0[a] >= 32) inside = false;
        for (std::int64_t k = v0[a]; k <= v1[a] && k - v0[a] < 32; ++k) {
          const double lo = f->origin()[a] + vs * static_cast<double>(k);
          const double g = std::max({lo - c[a], c[a] - (lo + vs), 0.0});
          gap[a][k - v0[a]] = g * g;
        }
      }
      if (!inside) {  // a reach of more than 31 voxels: not what this test is for
        clear = false;
        continue;
      }
      const double reach_sq = reach * reach;
      const double hit_sq = R - kSure > 0 ? (R - kSure) * (R - kSure) : -1.0;
      for (std::int64_t z = v0[2]; z <= v1[2]; ++z) {
        const double gz = gap[2][z - v0[2]];
        if (gz > reach_sq) continue;
        for (std::int64_t y = v0[1]; y <= v1[1]; ++y) {
          const double gyz = gz + gap[1][y - v0[1]];
          if (gyz > reach_sq) continue;
          for (std::int64_t x = v0[0]; x <= v1[0]; ++x) {
            const double d_sq = gyz + gap[0][x - v0[0]];
            if (d_sq > reach_sq || !f->voxelOccupied(x, y, z)) continue;
            if (d_sq < hit_sq) return FastVerdict::kCollision;
            clear = false;
          }
        }
      }
    }
    if (clear) unsure_parts &= ~(1u << p);
  }
  return unsure_parts ? FastVerdict::kUnsure : FastVerdict::kFree;
}

bool FastArmChecker::handPointBlocked(const Vec3& c) const {
  // classify()'s "certainly colliding" test for one centre on the hand capsule's axis.
  constexpr double kSure = 1e-4;
  const double R = config_.hand_radius_m + config_.safety_margin_m - hand_axis_offset_m_ - 1e-9;
  if (R <= kSure) return false;
  if (config_.self_collision) {
    if (distancePointBox(c, config_.torso) < R - kSure) return true;
    if (config_.has_head && (c - config_.head.center).norm() - config_.head.radius < R - kSure) return true;
    if (config_.has_other_shoulder &&
        (c - config_.other_shoulder.center).norm() - config_.other_shoulder.radius < R - kSure)
      return true;
  }
  if (config_.has_table && signedDistance(config_.table, c) < R - kSure) return true;
  for (const Box& b : config_.static_boxes)
    if (distancePointBox(c, b) < R - kSure) return true;
  for (const Sphere& sp : config_.static_spheres)
    if ((c - sp.center).norm() - sp.radius < R - kSure) return true;
  if (field_) {
    const Vec3 rel = (c - field_->origin()) / field_->cellSize();
    const bool inside = rel.minCoeff() >= 0 && rel.x() < field_->nx() && rel.y() < field_->ny() && rel.z() < field_->nz();
    if (inside && field_->lowerBound(c) + field_->cellSize() * std::sqrt(3.0) < R - kSure) return true;
  }
  return false;
}

bool FastArmChecker::sphereFree(const Vec3& center, double radius) const {
  CollisionKind kind;
  return !sphereHitsScene(center, radius, kind);
}

// ---------------------------------------------------------------------------------------------------------
// ArmStateChecker

ArmStateChecker::ArmStateChecker(const kinematics::ArmModel& arm, const ArmCollisionConfig& config,
                                 std::shared_ptr<const OccupancyMap> map, CheckMode mode)
    : arm_(arm), config_(config), mode_(mode), map_(std::move(map)) {
  config_.validate();
  if (mode_ != CheckMode::kExact) {
    std::shared_ptr<const DistanceField> field;
    if (map_) field = std::make_shared<DistanceField>(*map_, armFieldRegion(arm_, config_, map_->config().resolution_m));
    fast_ = std::make_unique<FastArmChecker>(arm_, config_, std::move(field));
  }
  if (mode_ != CheckMode::kFast) exact_ = std::make_unique<FclArmChecker>(arm_, config_, map_.get());
}

ArmStateChecker::ArmStateChecker(const ArmStateChecker& base, const HeldObject& held,
                                 const std::vector<HeldObject>& hand_solids)
    : ArmStateChecker(base, held) {
  config_.hand_solids = hand_solids;
  config_.validate("hand solids");
  if (mode_ != CheckMode::kExact)
    fast_ = std::make_unique<FastArmChecker>(arm_, config_, base.fast_ ? base.fast_->sharedField() : nullptr);
  if (mode_ != CheckMode::kFast) exact_ = std::make_unique<FclArmChecker>(arm_, config_, map_.get());
}

ArmStateChecker::ArmStateChecker(const ArmStateChecker& base, const HeldObject& held)
    : arm_(base.arm_), config_(base.config_), mode_(base.mode_), map_(base.map_) {
  config_.held = held;
  config_.validate("held object");
  if (mode_ != CheckMode::kExact)
    fast_ = std::make_unique<FastArmChecker>(arm_, config_, base.fast_ ? base.fast_->sharedField() : nullptr);
  if (mode_ != CheckMode::kFast) exact_ = std::make_unique<FclArmChecker>(arm_, config_, map_.get());
}

ArmStateChecker::ArmStateChecker(const ArmStateChecker& base, const ArmCollisionConfig& config)
    : arm_(base.arm_), config_(config), mode_(base.mode_), map_(base.map_) {
  const char* source = "shared-field arm checker";
  // The fields that fix the distance field's region (armFieldRegion) and the arm's sphere cover: they
  // must be base's exactly, or the shared field could be too small for the new arm.
  const std::pair<const char*, std::pair<double, double>> same[] = {
      {"upper_arm_radius_m", {config.upper_arm_radius_m, base.config_.upper_arm_radius_m}},
      {"forearm_radius_m", {config.forearm_radius_m, base.config_.forearm_radius_m}},
      {"hand_radius_m", {config.hand_radius_m, base.config_.hand_radius_m}},
      {"hand_extension_m", {config.hand_extension_m, base.config_.hand_extension_m}},
      {"safety_margin_m", {config.safety_margin_m, base.config_.safety_margin_m}},
      {"sphere_spacing_m", {config.sphere_spacing_m, base.config_.sphere_spacing_m}},
      {"field_subdivision", {config.field_subdivision, base.config_.field_subdivision}}};
  for (const auto& [name, v] : same)
    if (!(v.first == v.second))
      throw ConfigError(std::string(source) + ": " + name + " = " + fmtNumber(v.first) + " (must equal the base checker's " +
                        fmtNumber(v.second) + ": the map's distance field and the arm's geometry are shared)");
  config_.validate(source);
  if (mode_ != CheckMode::kExact)
    fast_ = std::make_unique<FastArmChecker>(arm_, config_, base.fast_ ? base.fast_->sharedField() : nullptr);
  if (mode_ != CheckMode::kFast) exact_ = std::make_unique<FclArmChecker>(arm_, config_, map_.get());
}

ArmStateChecker::~ArmStateChecker() = default;

bool ArmStateChecker::stateFree(const JointVector& q) const {
  switch (mode_) {
    case CheckMode::kFast: return fast_->isFree(q);
    case CheckMode::kExact: return exact_->isFree(q);
    case CheckMode::kFastThenExact: {
      // FCL only for the parts whose sphere cover could not be cleared, first by the field's bound, then
      // by exact distances to the solids and voxels near each sphere: the others are certainly free (the
      // same certificate that makes a whole state kFree).
      unsigned parts = 0;
      FastVerdict v = fast_->classify(q, parts);
      if (v == FastVerdict::kUnsure) v = fast_->refineUnsure(q, parts);
      return v == FastVerdict::kFree || (v == FastVerdict::kUnsure && exact_->check(q, parts) == CollisionKind::kNone);
    }
  }
  return false;
}

bool ArmStateChecker::isValid(const JointVector& q) const {
  if (q.size() != arm_.dof() || !arm_.withinLimits(q)) return false;
  return stateFree(q);
}

CollisionKind ArmStateChecker::explain(const JointVector& q) const {
  if (q.size() != arm_.dof() || !arm_.withinLimits(q)) return CollisionKind::kJointLimits;
  if (mode_ == CheckMode::kFast) return fast_->check(q);
  return exact_->check(q);
}

bool ArmStateChecker::isMotionValid(const JointVector& a, const JointVector& b) const {
  return motionValid(a, b, true);
}

bool ArmStateChecker::isMotionValidBetweenValid(const JointVector& a, const JointVector& b) const {
  return motionValid(a, b, false);
}

bool ArmStateChecker::motionValid(const JointVector& a, const JointVector& b, bool check_ends) const {
  if (a.size() != arm_.dof() || b.size() != arm_.dof()) return false;
  if (!arm_.withinLimits(a) || !arm_.withinLimits(b)) return false;  // limits are convex: the segment is inside
  const double span = (b - a).cwiseAbs().maxCoeff();
  const auto pieces = edgePieces(span, config_.motion_resolution_rad);
  if (!pieces) return false;  // never valid unless sampled at the resolution
  const long n = static_cast<long>(*pieces);
  long top = 1;
  while (top * 2 < n) top *= 2;
  // Visits t = i/n for i = 0, n, then odd multiples of top, top/2, ..., 1 (each index once): a collision
  // in the middle of the edge is found after few states. Ends known valid are not visited again (the
  // checks are deterministic: the same state gets the same answer).
  JointVector q(a.size());
  long visited = 0;
  bool stopped = false;
  auto visit = [&](auto&& test) {
    auto at = [&](long i) {
      // A stop request ends a long edge within 256 states (well under a millisecond) as "not valid".
      if ((++visited & 255) == 0 && cancelRequested()) {
        stopped = true;
        return false;
      }
      q = a + (b - a) * (static_cast<double>(i) / n);
      return test(q);
    };
    if (check_ends && (!at(0) || !at(n))) return false;
    for (long s = top; s >= 1; s /= 2)
      for (long i = s; i < n; i += 2 * s)
        if ((i / s) % 2 == 1 && !at(i)) return false;
    return true;
  };
  switch (mode_) {
    case CheckMode::kFast: return visit([&](const JointVector& x) { return fast_->isFree(x); });
    case CheckMode::kExact: return visit([&](const JointVector& x) { return exact_->isFree(x); });
    case CheckMode::kFastThenExact:
      // All the cheap tests first; FCL only for the states the fast checker could not clear.
      if (visit([&](const JointVector& x) { return fast_->isFree(x); })) return true;
      if (stopped) return false;
      return visit([&](const JointVector& x) { return stateFree(x); });
  }
  return false;
}

bool ArmStateChecker::isSphereFree(const Vec3& center, double radius) const {
  if (mode_ == CheckMode::kFast) return fast_->sphereFree(center, radius);
  if (mode_ == CheckMode::kExact) return exact_->sphereFree(center, radius);
  return fast_->sphereFree(center, radius) || exact_->sphereFree(center, radius);
}

bool ArmStateChecker::isSegmentFree(const Vec3& a, const Vec3& b, double radius) const {
  const Capsule c{a, b, radius};
  auto fastFree = [&] {
    // Spheres along the segment, enlarged to cover the capsule, like the arm's own cover (conservative).
    const double len = (b - a).norm();
    const int gaps = std::max(1, static_cast<int>(std::ceil(len / config_.sphere_spacing_m)));
    const double s = len / gaps;
    const double r = std::sqrt(radius * radius + 0.25 * s * s);
    for (int i = 0; i <= gaps; ++i)
      if (!fast_->sphereFree(a + (b - a) * (static_cast<double>(i) / gaps), r)) return false;
    return true;
  };
  if (mode_ == CheckMode::kFast) return fastFree();
  if (mode_ == CheckMode::kExact) return exact_->capsuleFree(c);
  return fastFree() || exact_->capsuleFree(c);
}

double ArmStateChecker::clearanceLowerBound(const Vec3& p) const {
  if (fast_ && fast_->field()) return fast_->field()->lowerBound(p);
  if (!map_) return std::numeric_limits<double>::infinity();
  return 0.0;
}

}  // namespace naograsp::mapping
