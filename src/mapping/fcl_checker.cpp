// The exact arm checker through FCL: capsules against an fcl::OcTree over the OctoMap, and against boxes,
// spheres and a half-space for the body and the table, and the arm-only boxes for the upper arm and forearm.
#include <fcl/geometry/octree/octree.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/geometry/shape/halfspace.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>
#include <octomap/OcTree.h>

#include <atomic>
#include <limits>

#include "naograsp/kinematics/forward.hpp"
#include "naograsp/mapping/arm_collision.hpp"
#include "naograsp/mapping/occupancy_map.hpp"

namespace naograsp::mapping {

namespace {

using Geom = std::shared_ptr<fcl::CollisionGeometryd>;

struct Placed {
  Geom geom;
  fcl::Transform3d tf;
};

fcl::Transform3d toFcl(const Pose& p) {
  fcl::Transform3d t = fcl::Transform3d::Identity();
  t.linear() = p.linear();
  t.translation() = p.translation();
  return t;
}

Placed placedBox(const Box& b) {
  auto g = std::make_shared<fcl::Boxd>(2 * b.half_extents);
  g->computeLocalAABB();
  return {g, toFcl(b.T_torso_box)};
}

Placed placedSphere(const Sphere& s) {
  auto g = std::make_shared<fcl::Sphered>(s.radius);
  g->computeLocalAABB();
  fcl::Transform3d t = fcl::Transform3d::Identity();
  t.translation() = s.center;
  return {g, t};
}

// FCL's capsule is centred at its origin with its axis along z.
fcl::Transform3d capsuleTransform(const Capsule& c) {
  fcl::Transform3d t = fcl::Transform3d::Identity();
  const Vec3 d = c.b - c.a;
  const double len = d.norm();
  if (len > 0) t.linear() = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), d / len).toRotationMatrix();
  t.translation() = 0.5 * (c.a + c.b);
  return t;
}

bool collide(const fcl::CollisionGeometryd* a, const fcl::Transform3d& ta, const fcl::CollisionGeometryd* b,
             const fcl::Transform3d& tb) {
  fcl::CollisionRequestd req;  // one contact, no contact details: a yes/no query
  fcl::CollisionResultd res;
  return fcl::collide(a, ta, b, tb, req, res) > 0;
}

}  // namespace

struct FclArmChecker::Impl {
  kinematics::ArmModel arm;
  ArmCollisionConfig config;
  std::shared_ptr<fcl::OcTreed> tree;  // null without a map
  std::array<std::shared_ptr<fcl::Capsuled>, kNumArmParts> capsules;
  std::vector<Placed> body;    // torso, head, other shoulder
  std::vector<Placed> scene;   // static boxes, then static spheres
  std::size_t scene_boxes = 0;
  std::vector<Placed> arm_only;  // arm-only boxes: for the upper arm and the forearm alone
  std::shared_ptr<fcl::Halfspaced> table;
  std::shared_ptr<fcl::Boxd> held;  // the held object, when attached
  std::vector<std::shared_ptr<fcl::Boxd>> hand_solids;  // config.hand_solids, grown by the margin
  mutable std::atomic<std::uint64_t> checks{0};  // statistics only
  explicit Impl(const kinematics::ArmModel& a) : arm(a) {}

  // `with_arm_only`: whether the arm-only boxes are tested (the upper arm and forearm capsules; never the
  // hand, the held object or the Cartesian queries).
  CollisionKind sceneHit(const fcl::CollisionGeometryd* g, const fcl::Transform3d& tf, bool with_arm_only = false) const {
    const fcl::Transform3d id = fcl::Transform3d::Identity();
    if (table && collide(g, tf, table.get(), id)) return CollisionKind::kTable;
    for (std::size_t i = 0; i < scene.size(); ++i)
      if (collide(g, tf, scene[i].geom.get(), scene[i].tf))
        return i < scene_boxes ? CollisionKind::kStaticBox : CollisionKind::kStaticSphere;
    if (with_arm_only)
      for (const Placed& b : arm_only)
        if (collide(g, tf, b.geom.get(), b.tf)) return CollisionKind::kArmOnlyBox;
    if (tree && collide(g, tf, tree.get(), id)) return CollisionKind::kMap;
    return CollisionKind::kNone;
  }
};

FclArmChecker::FclArmChecker(const kinematics::ArmModel& arm, const ArmCollisionConfig& config,
                             const OccupancyMap* map)
    : impl_(std::make_unique<Impl>(arm)) {
  config.validate();
  impl_->config = config;
  if (map) {
    impl_->tree = std::make_shared<fcl::OcTreed>(map->sharedOctree());
    impl_->tree->computeLocalAABB();
  }
  const auto caps = armCapsules(arm, config, JointVector::Zero(arm.dof()));
  for (int p = 0; p < kNumArmParts; ++p) {
    impl_->capsules[p] = std::make_shared<fcl::Capsuled>(caps[p].radius, (caps[p].b - caps[p].a).norm());
    impl_->capsules[p]->computeLocalAABB();
  }
  impl_->body = {placedBox(config.torso)};
  if (config.has_head) impl_->body.push_back(placedSphere(config.head));
  if (config.has_other_shoulder) impl_->body.push_back(placedSphere(config.other_shoulder));
  for (const Box& b : config.static_boxes) impl_->scene.push_back(placedBox(b));
  impl_->scene_boxes = impl_->scene.size();
  for (const Sphere& s : config.static_spheres) impl_->scene.push_back(placedSphere(s));
  for (const Box& b : config.arm_only_boxes) impl_->arm_only.push_back(placedBox(b));
  if (config.held.attached) {
    impl_->held = std::make_shared<fcl::Boxd>(2 * config.held.half_extents);
    impl_->held->computeLocalAABB();
  }
  for (const HeldObject& h : config.hand_solids) {
    impl_->hand_solids.push_back(std::make_shared<fcl::Boxd>(2 * (h.half_extents + Vec3::Constant(config.safety_margin_m))));
    impl_->hand_solids.back()->computeLocalAABB();
  }
  if (config.has_table) {
    impl_->table = std::make_shared<fcl::Halfspaced>(config.table.normal, config.table.offset);
    impl_->table->computeLocalAABB();
  }
}

FclArmChecker::~FclArmChecker() = default;
FclArmChecker::FclArmChecker(FclArmChecker&&) noexcept = default;
FclArmChecker& FclArmChecker::operator=(FclArmChecker&&) noexcept = default;

std::uint64_t FclArmChecker::checkCount() const { return impl_->checks.load(std::memory_order_relaxed); }

CollisionKind FclArmChecker::check(const JointVector& q, unsigned parts) const {
  const Impl& m = *impl_;
  m.checks.fetch_add(1, std::memory_order_relaxed);
  auto tested = [&](int p) { return (parts >> p) & 1u; };
  kinematics::ArmData data(m.arm);
  std::array<Capsule, kNumArmParts> caps;
  armCapsules(m.arm, m.config, q, data, caps);
  std::array<fcl::Transform3d, kNumArmParts> tf;
  for (int p = 0; p < kNumArmParts; ++p) tf[p] = capsuleTransform(caps[p]);
  if (m.config.self_collision)
    for (int p = 0; p < kNumArmParts; ++p)
      for (const Placed& b : m.body)
        if (tested(p) && collide(m.capsules[p].get(), tf[p], b.geom.get(), b.tf)) return CollisionKind::kSelf;
  for (int p = kNumArmParts - 1; p >= 0; --p) {
    if (!tested(p)) continue;
    const CollisionKind k = m.sceneHit(m.capsules[p].get(), tf[p], p != static_cast<int>(ArmPart::kHand));
    if (k != CollisionKind::kNone) return k;
  }
  if (!tested(kNumArmParts)) return CollisionKind::kNone;
  const Pose& T_hand = data.T_torso_link[static_cast<int>(kinematics::ArmLink::kHand)];
  auto boxHit = [&](const fcl::Boxd* g, const HeldObject& h) {
    const fcl::Transform3d t = toFcl(heldBox(h, T_hand).T_torso_box);
    if (m.config.self_collision)
      for (const Placed& body : m.body)
        if (collide(g, t, body.geom.get(), body.tf)) return CollisionKind::kSelf;
    return m.sceneHit(g, t);
  };
  if (m.held) {
    const CollisionKind k = boxHit(m.held.get(), m.config.held);
    if (k != CollisionKind::kNone) return k;
  }
  for (std::size_t i = 0; i < m.hand_solids.size(); ++i) {
    const CollisionKind k = boxHit(m.hand_solids[i].get(), m.config.hand_solids[i]);
    if (k != CollisionKind::kNone) return k;
  }
  return CollisionKind::kNone;
}

bool FclArmChecker::capsuleHitsMap(const Capsule& c) const {
  if (!impl_->tree) return false;
  const fcl::Capsuled g(c.radius, (c.b - c.a).norm());
  return collide(&g, capsuleTransform(c), impl_->tree.get(), fcl::Transform3d::Identity());
}

bool FclArmChecker::sphereFree(const Vec3& center, double radius) const {
  fcl::Sphered g(radius);
  g.computeLocalAABB();
  fcl::Transform3d t = fcl::Transform3d::Identity();
  t.translation() = center;
  return impl_->sceneHit(&g, t) == CollisionKind::kNone;
}

bool FclArmChecker::capsuleFree(const Capsule& c) const {
  fcl::Capsuled g(c.radius, (c.b - c.a).norm());
  g.computeLocalAABB();
  return impl_->sceneHit(&g, capsuleTransform(c)) == CollisionKind::kNone;
}

double FclArmChecker::mapDistance(const JointVector& q) const {
  const Impl& m = *impl_;
  if (!m.tree) return std::numeric_limits<double>::infinity();
  kinematics::ArmData data(m.arm);
  std::array<Capsule, kNumArmParts> caps;
  armCapsules(m.arm, m.config, q, data, caps);
  double best = std::numeric_limits<double>::infinity();
  for (int p = 0; p < kNumArmParts; ++p) {
    fcl::DistanceRequestd req;
    fcl::DistanceResultd res;
    const double d = fcl::distance(m.capsules[p].get(), capsuleTransform(caps[p]), m.tree.get(),
                                   fcl::Transform3d::Identity(), req, res);
    best = std::min(best, d);
  }
  return best;
}

}  // namespace naograsp::mapping
