// The brute-force grasp oracle, the scene generator and the sent-motion truth of grasp_scenes_bench (see
// grasp_oracle.hpp for what the oracle may and may not use).
#include "grasp_oracle.hpp"

#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <random>
#include <stdexcept>
#include <sstream>

#include "naograsp/core/timer.hpp"
#include "naograsp/grasp/hand_model.hpp"
#include "naograsp/grasp/trajectory.hpp"
#include "naograsp/kinematics/dynamics.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "naograsp/kinematics/inverse.hpp"
#include "naograsp/mapping/arm_collision.hpp"
#include "naograsp/peers/ompl_runner.hpp"
#include "naograsp/planning/scenario.hpp"

namespace naograsp::benchgrasp {

namespace {

constexpr double kTableTopZ = -0.02;
/// The object's centre stays this far short of the open fingertips along the approach (they reach past it).
constexpr double kTipMarginM = 0.005;
/// The palm may press this far into the target's true solid at the grasp (the hand model's palm front is the
/// fingers' base joints; NAO's hand pushes an object against it when the fingers close round it).
constexpr double kPalmContactM = 0.003;
const Vec3 kUp = Vec3::UnitZ();

std::string f3(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3f", v);
  return b;
}
std::string mm(double m) { return std::to_string(std::lround(m * 1000)); }
double deg(double r) { return r * 180.0 / M_PI; }

Pose poseAt(const Vec3& c, double yaw) {
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, kUp).toRotationMatrix();
  T.translation() = c;
  return T;
}

// ---- True solids -------------------------------------------------------------------------------------

struct Solid {
  perception::Shape shape = perception::Shape::kBox;
  Pose T = Pose::Identity();
  Vec3 size = Vec3::Zero();
};

Solid solidOf(const perception::SceneObject& o) { return {o.shape, o.T_torso_object, o.size_m}; }

/// Horizontal extent across the horizontal unit `u` (objects stand upright).
double widthAcross(const Solid& s, const Vec3& u) {
  if (s.shape != perception::Shape::kBox) return s.size.x();
  const Mat3 R = s.T.linear();
  return std::abs(u.dot(R.col(0))) * s.size.x() + std::abs(u.dot(R.col(1))) * s.size.y();
}
double narrowest(const Solid& s) { return s.shape == perception::Shape::kBox ? std::min(s.size.x(), s.size.y()) : s.size.x(); }

/// Signed distance from p to the solid (negative inside).
double signedDistance(const Solid& s, const Vec3& p) {
  const Vec3 l = s.T.linear().transpose() * (p - s.T.translation());
  if (s.shape == perception::Shape::kBox) {
    const Vec3 q = l.cwiseAbs() - 0.5 * s.size;
    const double out = q.cwiseMax(0.0).norm();
    return out > 0 ? out : q.maxCoeff();
  }
  if (s.shape == perception::Shape::kSphere) return l.norm() - 0.5 * s.size.x();
  const double radial = std::hypot(l.x(), l.y()) - 0.5 * s.size.x();
  const double axial = std::abs(l.z()) - 0.5 * s.size.z();
  if (radial <= 0 && axial <= 0) return std::max(radial, axial);
  return std::hypot(std::max(radial, 0.0), std::max(axial, 0.0));
}

double segmentDistance(const Solid& s, const Vec3& a, const Vec3& b) {
  double d = 1e9;
  for (int i = 0; i <= 20; ++i) d = std::min(d, signedDistance(s, a + (b - a) * (i / 20.0)));
  return d;
}

// ---- FCL world -----------------------------------------------------------------------------------------

using Geom = std::shared_ptr<fcl::CollisionGeometryd>;

fcl::Transform3d toFcl(const Pose& p) {
  fcl::Transform3d t = fcl::Transform3d::Identity();
  t.linear() = p.linear();
  t.translation() = p.translation();
  return t;
}

/// A capsule's FCL placement (FCL: centred, axis z).
fcl::Transform3d capsuleTf(const Vec3& a, const Vec3& b) {
  fcl::Transform3d t = fcl::Transform3d::Identity();
  const Vec3 d = b - a;
  const double len = d.norm();
  if (len > 0) t.linear() = Eigen::Quaterniond::FromTwoVectors(kUp, d / len).toRotationMatrix();
  t.translation() = 0.5 * (a + b);
  return t;
}

Geom geomOf(perception::Shape shape, const Vec3& size) {
  Geom g;
  if (shape == perception::Shape::kBox) g = std::make_shared<fcl::Boxd>(size);
  else if (shape == perception::Shape::kCylinder) g = std::make_shared<fcl::Cylinderd>(0.5 * size.x(), size.z());
  else g = std::make_shared<fcl::Sphered>(0.5 * size.x());
  g->computeLocalAABB();
  return g;
}

bool collide(const fcl::CollisionGeometryd* a, const fcl::Transform3d& ta, const fcl::CollisionGeometryd* b,
             const fcl::Transform3d& tb) {
  fcl::CollisionRequestd req;
  fcl::CollisionResultd res;
  return fcl::collide(a, ta, b, tb, req, res) > 0;
}

struct WorldObj {
  Geom g;
  fcl::Transform3d tf;
  Vec3 c;
  double r = 0;  ///< Bounding sphere.
  bool target = false;
  bool table = false;
  std::string name;
};

/// One arm piece at a state.
struct Piece {
  const fcl::CollisionGeometryd* g;
  fcl::Transform3d tf;
  Vec3 c;
  double r;
  bool hand;  ///< Palm or digit (the target's margin differs on the final approach).
};

/// How the arm is checked in one phase.
struct Phase {
  double h = 1.0;             ///< Hand value (1 open).
  bool target_obstacle = true;  ///< The target is an obstacle (until the fingers close).
  bool held = false;          ///< The target moves with the hand (T_hand_obj).
  Pose T_hand_obj = Pose::Identity();
};

class World {
 public:
  World(const perception::Scene& scene, const OracleParams& p)
      : arm_(kinematics::ArmModel::nao(kinematics::Side::kRight, 4)),
        hand_(grasp::HandModel::nao(kinematics::Side::kRight)),
        data_(arm_),
        p_(p) {
    for (const auto& o : scene.objects) {
      WorldObj w;
      w.g = geomOf(o.shape, o.size_m);
      w.tf = toFcl(o.T_torso_object);
      w.c = o.T_torso_object.translation();
      w.r = 0.5 * o.size_m.norm();
      w.target = o.target;
      w.table = o.role == "table";
      w.name = o.name;
      objs_.push_back(w);
      if (o.target) {
        target_ = solidOf(o);
        // The held object 1 mm smaller all round: it stands on the table when the fingers close.
        held_geom_ = geomOf(o.shape, (o.size_m - Vec3::Constant(0.002)).cwiseMax(0.001));
      }
    }
    const auto body = mapping::defaultArmCollisionConfig(kinematics::Side::kRight);
    auto addBody = [&](Geom g, const Vec3& c, double r, const char* name) {
      g->computeLocalAABB();
      WorldObj w;
      w.g = std::move(g);
      w.tf = fcl::Transform3d::Identity();
      w.tf.translation() = c;
      w.c = c;
      w.r = r;
      w.name = name;
      objs_.push_back(w);
    };
    addBody(std::make_shared<fcl::Boxd>(2 * body.torso.half_extents), body.torso.T_torso_box.translation(),
            body.torso.half_extents.norm(), "torso");
    addBody(std::make_shared<fcl::Sphered>(body.head.radius), body.head.center, body.head.radius, "head");
    addBody(std::make_shared<fcl::Sphered>(body.other_shoulder.radius), body.other_shoulder.center,
            body.other_shoulder.radius, "other shoulder");
    const double m = p_.margin_m, mt = p_.target_hand_margin_m;
    upper_len_ = arm_.elbowOffset().norm();
    fore_len_ = arm_.dimensions().lower_arm_length_m;
    upper_ = std::make_shared<fcl::Capsuled>(body.upper_arm_radius_m + m, upper_len_);
    fore_ = std::make_shared<fcl::Capsuled>(body.forearm_radius_m + m, fore_len_);
    for (auto* g : {upper_.get(), fore_.get()}) g->computeLocalAABB();
    const auto open = hand_.solidsAt(1.0);
    phal_len_ = (open.phalanges[0].b - open.phalanges[0].a).norm();
    const double pr = open.phalanges[0].radius;
    for (int k = 0; k < 2; ++k) {
      const double mk = k == 0 ? m : mt;
      phal_[k] = std::make_shared<fcl::Capsuled>(pr + mk, phal_len_);
      // Against the target the palm's front face is set back by kPalmContactM (contact allowed).
      const Vec3 half = open.palm.half_extents + Vec3::Constant(mk) - (k == 1 ? Vec3(0.5 * kPalmContactM, 0, 0) : Vec3::Zero());
      palm_[k] = std::make_shared<fcl::Boxd>(2 * half);
      phal_[k]->computeLocalAABB();
      palm_[k]->computeLocalAABB();
    }
    palm_r_ = open.palm.half_extents.norm() + m;
  }

  const kinematics::ArmModel& arm() const { return arm_; }
  const grasp::HandModel& hand() const { return hand_; }
  const Solid& target() const { return target_; }

  /// Hand frame at q (torso).
  Pose handPose(const JointVector& q) const {
    kinematics::forwardKinematics(arm_, q, data_);
    return data_.T_torso_link[int(kinematics::ArmLink::kHand)];
  }

  /// True if q (within limits) is clear of every solid in `ph`.
  bool free(const JointVector& q, const Phase& ph) const { return hit(q, ph).empty(); }
  /// What q meets in `ph` ("" when free): "<arm piece> x <solid>".
  std::string hit(const JointVector& q, const Phase& ph) const {
    if (!arm_.withinLimits(q, 1e-9)) return "joint limits";
    kinematics::forwardKinematics(arm_, q, data_);
    const Vec3 S = arm_.shoulderPosition(), E = data_.T_torso_link[1].translation(),
               W = data_.T_torso_link[2].translation();
    const Pose H = data_.T_torso_link[3];
    // Upper arm and forearm.
    Piece pieces[16];
    int n = 0;
    pieces[n++] = {upper_.get(), capsuleTf(S, E), 0.5 * (S + E), 0.5 * upper_len_ + upper_->radius, false};
    pieces[n++] = {fore_.get(), capsuleTf(E, W), 0.5 * (E + W), 0.5 * fore_len_ + fore_->radius, false};
    const auto solids = grasp::placed(hand_.solidsAt(ph.h), H);
    const int first_hand = n;
    pieces[n++] = {palm_[0].get(), toFcl(solids.palm.T_torso_box), solids.palm.T_torso_box.translation(), palm_r_, true};
    Pose palm_target = solids.palm.T_torso_box;
    palm_target.translation() -= (0.5 * kPalmContactM) * H.linear().col(0);
    const fcl::Transform3d palm_target_tf = toFcl(palm_target);
    for (const auto& c : solids.phalanges)
      pieces[n++] = {phal_[0].get(), capsuleTf(c.a, c.b), 0.5 * (c.a + c.b), 0.5 * phal_len_ + phal_[0]->radius, true};
    for (int i = 0; i < n; ++i) {
      const Piece& pc = pieces[i];
      for (const auto& o : objs_) {
        if (o.target && !ph.target_obstacle) continue;
        if ((pc.c - o.c).norm() > pc.r + o.r) continue;
        const fcl::CollisionGeometryd* g = pc.g;
        const fcl::Transform3d* tf = &pc.tf;
        if (o.target && pc.hand) {
          g = i == first_hand ? static_cast<const fcl::CollisionGeometryd*>(palm_[1].get()) : phal_[1].get();
          if (i == first_hand) tf = &palm_target_tf;
        }
        if (collide(g, *tf, o.g.get(), o.tf)) return pieceName(i) + " x " + o.name;
      }
    }
    if (ph.held) {
      const Pose T = H * ph.T_hand_obj;
      const fcl::Transform3d tf = toFcl(T);
      const Vec3 c = T.translation();
      const double r = 0.5 * target_.size.norm();
      for (const auto& o : objs_) {
        if (o.target) continue;
        if ((c - o.c).norm() > r + o.r) continue;
        if (collide(held_geom_.get(), tf, o.g.get(), o.tf)) return "held object x " + o.name;
      }
      // The held object against the upper arm and forearm.
      for (int i = 0; i < first_hand; ++i)
        if ((pieces[i].c - c).norm() <= pieces[i].r + r && collide(held_geom_.get(), tf, pieces[i].g, pieces[i].tf))
          return "held object x " + pieceName(i);
    }
    return "";
  }
  static std::string pieceName(int i) {
    static const char* const names[] = {"upper arm", "forearm", "palm", "finger1 proximal", "finger1 middle",
                                        "finger1 distal", "finger2 proximal", "finger2 middle", "finger2 distal",
                                        "thumb proximal", "thumb distal"};
    return names[i];
  }

  /// Every state of the straight joint motion a -> b at 0.01 rad (max-norm), by bisection order.
  bool motionFree(const JointVector& a, const JointVector& b, const Phase& ph, bool ends = true) const {
    if (ends && (!free(a, ph) || !free(b, ph))) return false;
    const int n = std::max(1, int(std::ceil((b - a).cwiseAbs().maxCoeff() / 0.01)));
    // Bisection order over 1..n-1.
    std::vector<std::pair<int, int>> stack{{0, n}};
    while (!stack.empty()) {
      auto [lo, hi] = stack.back();
      stack.pop_back();
      if (hi - lo < 2) continue;
      const int mid = (lo + hi) / 2;
      if (!free(a + (b - a) * (double(mid) / n), ph)) return false;
      stack.push_back({lo, mid});
      stack.push_back({mid, hi});
    }
    return true;
  }

 private:
  kinematics::ArmModel arm_;
  grasp::HandModel hand_;
  mutable kinematics::ArmData data_;
  OracleParams p_;
  std::vector<WorldObj> objs_;
  Solid target_;
  Geom held_geom_;
  std::shared_ptr<fcl::Capsuled> upper_, fore_;
  std::array<std::shared_ptr<fcl::Capsuled>, 2> phal_;
  std::array<std::shared_ptr<fcl::Boxd>, 2> palm_;
  double upper_len_ = 0, fore_len_ = 0, phal_len_ = 0, palm_r_ = 0;
};

/// OMPL's view of one phase.
class PhaseChecker final : public StateChecker {
 public:
  PhaseChecker(const World& w, const Phase& ph) : w_(w), ph_(ph) {}
  bool isValid(const JointVector& q) const override { return w_.free(q, ph_); }
  bool isMotionValid(const JointVector& a, const JointVector& b) const override { return w_.motionFree(a, b, ph_); }
  bool isMotionValidBetweenValid(const JointVector& a, const JointVector& b) const override {
    return w_.motionFree(a, b, ph_, false);
  }

 private:
  const World& w_;
  Phase ph_;
};

/// RRTConnect in joint space; straight first.
bool planJoint(const World& w, const Phase& ph, const JointVector& a, const JointVector& b, double time_s,
               std::vector<JointVector>* path) {
  if (w.motionFree(a, b, ph)) {
    if (path) *path = {a, b};
    return true;
  }
  PhaseChecker checker(w, ph);
  planning::Scenario s;
  s.name = "oracle";
  s.problem.low = w.arm().lowerLimits();
  s.problem.high = w.arm().upperLimits();
  s.problem.start = a;
  s.problem.goal = b;
  s.problem.goal_radius = 1e-3;
  s.step = 0.3;
  planning::StopCondition stop;
  stop.max_iterations = std::uint64_t(1) << 40;
  stop.max_time_s = time_s;
  const auto r = peers::runOmplPlanner("OMPL RRTConnect", s, checker, stop);
  if (r.path.empty()) return false;
  auto p = r.path;
  if ((p.back() - b).norm() > 1e-12) {
    if (!w.motionFree(p.back(), b, ph)) return false;
    p.push_back(b);
  }
  if (path) *path = std::move(p);
  return true;
}

/// The in-limits IK solutions at elbow yaw `ey` for hand point p.
int ikAt(const kinematics::ArmModel& arm, const Vec3& p, double ey, std::array<JointVector, 4>& out) {
  std::array<JointVector, 4> all;
  const int n = kinematics::positionIkAtElbowYaw(arm, p, ey, 0.0, all);
  int k = 0;
  for (int i = 0; i < n; ++i)
    if (arm.withinLimits(all[i], 1e-9) && (kinematics::handPosition(arm, all[i]) - p).norm() < 1e-6) out[k++] = all[i];
  return k;
}

/// The IK solution at `ey` for p nearest to `near`.
std::optional<JointVector> ikNear(const kinematics::ArmModel& arm, const Vec3& p, double ey, const JointVector& near) {
  std::array<JointVector, 4> s;
  const int n = ikAt(arm, p, ey, s);
  std::optional<JointVector> best;
  for (int i = 0; i < n; ++i)
    if (!best || (s[i] - near).squaredNorm() < (*best - near).squaredNorm()) best = s[i];
  return best;
}

double angleBetween(const Vec3& a, const Vec3& b) { return std::acos(std::clamp(a.dot(b), -1.0, 1.0)); }

struct GridGrasp {
  int kind = 0;  ///< 0 top, 1 side, 2 oblique (45 deg down).
  Vec3 a, c, P;  ///< Approach, closing axis (horizontal), contact point.
};

const char* kindName(int k) { return k == 0 ? "top" : k == 1 ? "side" : "oblique"; }

std::vector<GridGrasp> grid(const Solid& s) {
  std::vector<GridGrasp> g;
  const Vec3 c0 = s.T.translation();
  const double h = s.size.z(), bottom = c0.z() - 0.5 * h, top = c0.z() + 0.5 * h;
  // Top: 18 closing axes over 180 deg, fingers closing 10-40 mm below the top.
  for (int k = 0; k < 18; ++k) {
    const double yaw = k * M_PI / 18;
    for (double d : {0.010, 0.020, 0.030, 0.040}) {
      if (d > h - 0.005 && d > 0.010) continue;
      g.push_back({0, -kUp, Vec3(std::cos(yaw), std::sin(yaw), 0), Vec3(c0.x(), c0.y(), top - std::min(d, 0.5 * h))});
    }
  }
  // Side (horizontal) and oblique (45 deg down) from 24 azimuths, at heights every 15 mm.
  for (int k = 0; k < 24; ++k) {
    const double az = 2 * M_PI * k / 24;
    const Vec3 u(std::cos(az), std::sin(az), 0);  // from the axis to the hand
    const Vec3 c = kUp.cross(u).normalized();
    std::vector<double> depths = {0.0};
    if (s.shape == perception::Shape::kBox) depths.push_back(0.3 * 0.5 * widthAcross(s, u));
    for (int e = 0; e < 2; ++e) {
      const double el = e == 0 ? 0.0 : M_PI / 4;
      const Vec3 a = -(std::cos(el) * u + std::sin(el) * kUp);
      for (double z = bottom + 0.015; z <= top - 0.008 + 1e-9; z += 0.015)
        for (double dpt : depths) g.push_back({e == 0 ? 1 : 2, a, c, Vec3(c0.x(), c0.y(), z) + dpt * u});
      if (h < 0.023) g.push_back({e == 0 ? 1 : 2, a, c, Vec3(c0.x(), c0.y(), c0.z())});
    }
  }
  return g;
}

struct Option {
  int grasp = 0;
  double err = 0, ey = 0, h = 1, width = 0;
  JointVector q;
  Vec3 p = Vec3::Zero();  ///< Hand point.
  double depth = 0;       ///< The object's centre along the hand's x (m).
};

}  // namespace

const char* toString(Verdict v) {
  switch (v) {
    case Verdict::kFeasible: return "feasible";
    case Verdict::kTooWide: return "too_wide";
    case Verdict::kTooNarrow: return "too_narrow";
    case Verdict::kTooHeavy: return "too_heavy";
    case Verdict::kOutOfReach: return "out_of_reach";
    case Verdict::kNoFreeApproach: return "no_free_approach";
    case Verdict::kStartBlocked: return "start_blocked";
  }
  return "?";
}

OracleResult runOracle(const perception::Scene& scene, double payload_kg, const JointVector& start,
                       const OracleParams& P) {
  Stopwatch sw;
  OracleResult r;
  peers::seedOmpl(1);
  const World w(scene, P);
  const auto& arm = w.arm();
  const auto& hand = w.hand();
  const Solid& t = w.target();
  r.narrowest_m = narrowest(t);
  const auto g = grid(t);
  r.grid = int(g.size());
  const double ey_lo = arm.lowerLimits()[2], ey_hi = arm.upperLimits()[2];
  const Vec3 shoulder = arm.shoulderPosition();
  const double tip_x = hand.tip(grasp::Digit::kFinger1, 1.0).x();
  const double palm_front = hand.palm().T_torso_box.translation().x() + hand.palm().half_extents.x();
  std::vector<Option> options;
  int too_wide = 0, too_narrow = 0;
  double best_err = 1e9;
  for (int gi = 0; gi < int(g.size()); ++gi) {
    const GridGrasp& gg = g[gi];
    const double width0 = widthAcross(t, gg.c);
    if (width0 > hand.maxUsableOpening()) { ++too_wide; continue; }
    if (width0 < hand.minWidth()) { ++too_narrow; continue; }
    ++r.width_ok;
    const Vec3 gc0 = hand.graspCenter(*hand.closingFor(width0));
    // How deep the object's centre sits in the hand (hand-frame x): at the pinch point graspCenter(h), or,
    // side and oblique grasps, deeper towards the fingertips (the fingers wrap round it; the palm must not
    // enter it, which FCL decides), at most tip_margin short of the open fingertips, and with the palm's
    // front face at most 9 mm from the object along the approach: in the physics rehearsal of the run's
    // grasps the object was held in 7 of 10 runs with the palm 5 mm from it, 6 of 9 at 9 mm, none of 8 at
    // 13 mm (it slips out of the fingertips).
    std::vector<double> depths = {gc0.x()};
    if (gg.kind != 0) {
      const Vec3 u = Vec3(-gg.a.x(), -gg.a.y(), 0.0).normalized();  // from the axis towards the hand
      const Vec3 axis_at(t.T.translation().x(), t.T.translation().y(), gg.P.z());
      const double side = 0.5 * widthAcross(t, u) - (gg.P - axis_at).dot(u);
      const double top = t.T.translation().z() + 0.5 * t.size.z() - gg.P.z();
      const double el = std::asin(std::clamp(-gg.a.z(), -1.0, 1.0));
      const double exit = el < 1e-6 ? side : std::min(side / std::cos(el), top / std::sin(el));
      const double deepest = std::min(tip_x - kTipMarginM, std::max(gc0.x(), exit + palm_front + 0.009));
      for (double d = gc0.x() + 0.004; d <= deepest + 1e-9; d += 0.004) depths.push_back(d);
    }
    std::vector<Option> mine;
    bool any_in_cone = false;
    for (double depth : depths) {
    mine.clear();
    const Vec3 p0 = gg.P - depth * gg.a;  // the hand point, ignoring the small offset across the approach
    if ((p0 - shoulder).norm() > arm.maxReach() + 0.03) continue;
    for (int k = 0; k < P.elbow_yaw_samples; ++k) {
      const double ey = ey_lo + (ey_hi - ey_lo) * k / (P.elbow_yaw_samples - 1);
      std::array<JointVector, 4> sols;
      const int n = ikAt(arm, p0, ey, sols);
      for (int b = 0; b < n; ++b) {
        Pose H = w.handPose(sols[b]);
        const double coarse = std::max(angleBetween(H.linear().col(0), gg.a),
                                       std::acos(std::min(1.0, std::abs(H.linear().col(2).dot(gg.c)))));
        best_err = std::min(best_err, coarse);
        if (coarse > P.cone_rad + degToRad(10)) continue;
        // Refine: the fingers' actual closing point on the contact, the width across the actual closing axis.
        JointVector q = sols[b];
        bool ok = true;
        double width = width0, hv = 1.0;
        Vec3 p = p0;
        for (int it = 0; it < 5 && ok; ++it) {
          H = w.handPose(q);
          Vec3 cz = H.linear().col(2);
          cz.z() = 0;
          if (cz.norm() < 0.3) { ok = false; break; }
          width = widthAcross(t, cz.normalized());
          const auto hc = hand.closingFor(width);
          if (!hc) { ok = false; break; }
          hv = *hc;
          Vec3 gc = hand.graspCenter(hv);
          gc.x() = std::max(gc.x(), depth);
          p = gg.P - H.linear() * gc;
          const auto qn = ikNear(arm, p, ey, q);
          if (!qn) { ok = false; break; }
          q = *qn;
        }
        if (!ok) continue;
        H = w.handPose(q);
        Vec3 gc = hand.graspCenter(hv);
        gc.x() = std::max(gc.x(), depth);
        if ((H * gc - gg.P).norm() > 0.001) continue;
        const double err = std::max(angleBetween(H.linear().col(0), gg.a),
                                    std::acos(std::min(1.0, std::abs(H.linear().col(2).dot(gg.c)))));
        best_err = std::min(best_err, err);
        if (err > P.cone_rad) continue;
        mine.push_back({gi, err, ey, hv, width, q, H.translation(), std::max(gc.x(), depth)});
      }
    }
    if (mine.empty()) continue;
    any_in_cone = true;
    // Up to two per grasp and depth: the best aligned, then another at least 15 deg of elbow yaw apart.
    std::sort(mine.begin(), mine.end(), [](const Option& x, const Option& y) { return x.err < y.err; });
    std::vector<Option> kept;
    for (const auto& o : mine) {
      bool far = true;
      for (const auto& k : kept) far = far && std::abs(k.ey - o.ey) >= degToRad(15);
      if (far) kept.push_back(o);
      if (kept.size() >= 2) break;
    }
    options.insert(options.end(), kept.begin(), kept.end());
    }
    if (any_in_cone) ++r.in_cone;
  }
  auto finish = [&](Verdict v, std::string detail) {
    r.verdict = v;
    r.detail = std::move(detail);
    r.ms = sw.elapsedMs();
    return r;
  };
  if (r.width_ok == 0)
    return too_wide > 0 ? finish(Verdict::kTooWide, "narrowest " + mm(r.narrowest_m) + " mm, the hand holds " +
                                                        mm(hand.maxUsableOpening()) + " mm")
                        : finish(Verdict::kTooNarrow, "widest below " + mm(hand.minWidth()) + " mm");
  if (options.empty())
    return finish(Verdict::kOutOfReach,
                  "no grasp of " + std::to_string(r.width_ok) + " the hand holds is reached within the cone (" +
                      (best_err < 10 ? "best " + std::to_string(std::lround(deg(best_err))) + " deg"
                                     : std::string("no hand point within reach")) +
                      ")");
  // Top and side grasps (the kinds the run generates) before the oblique ones, each best aligned first: a
  // scene feasible only by an oblique grasp is told apart.
  std::stable_sort(options.begin(), options.end(), [&](const Option& x, const Option& y) {
    const bool ox = g[x.grasp].kind == 2, oy = g[y.grasp].kind == 2;
    return ox != oy ? oy : x.err < y.err;
  });
  if (!w.free(start, Phase{}))
    return finish(Verdict::kStartBlocked, "the arm at its start pose meets " + w.hit(start, Phase{}));

  const Phase free_phase;  // open hand, the target an obstacle
  // The final approach and the grasp: the target stops the whole arm and the open hand (its digits and palm
  // within target_hand_margin_m, the palm's front face allowed kPalmContactM into it); only the closing is
  // exempt (issue #25 item 0).
  const Phase near_phase;
  const JointVector& q0 = start;
  int grasp_coll = 0, approach_coll = 0, lift_coll = 0, no_place = 0, plan_fail = 0, heavy = 0;
  double heavy_ratio = 0;
  std::string first_grasp_hit;
  std::map<std::string, int> hits;
  const JointVector effort = kinematics::effortLimits(arm);
  for (const Option& o : options) {
    if (r.planned >= P.max_plans) break;
    const GridGrasp& gg = g[o.grasp];
    if (const std::string why = w.hit(o.q, near_phase); !why.empty()) {
      if (grasp_coll++ == 0) first_grasp_hit = std::string(kindName(gg.kind)) + ": " + why;
      ++hits[std::string(kindName(gg.kind)) + ": " + why];
      continue;
    }
    // The straight final approach, hand orientation held by the elbow yaw.
    std::optional<JointVector> q_pre;
    for (double dist : {P.approach_distance_m, 0.03}) {
      JointVector q = o.q;
      bool ok = true;
      for (int i = 1; i <= 6 && ok; ++i) {
        const auto qn = ikNear(arm, o.p - (dist * i / 6.0) * gg.a, o.ey, q);
        if (!qn || !w.motionFree(q, *qn, near_phase)) ok = false;
        else q = *qn;
      }
      if (ok && w.free(q, free_phase)) { q_pre = q; break; }
    }
    if (!q_pre) { ++approach_coll; continue; }
    // The lift, carrying the target.
    Phase carry;
    carry.h = o.h;
    carry.target_obstacle = false;
    carry.held = true;
    carry.T_hand_obj = w.handPose(o.q).inverse() * t.T;
    std::vector<JointVector> carry_path{o.q};
    bool ok = true;
    for (int i = 1; i <= 4 && ok; ++i) {
      const auto qn = ikNear(arm, o.p + (P.lift_height_m * i / 4.0) * kUp, o.ey, carry_path.back());
      if (!qn || !w.motionFree(carry_path.back(), *qn, carry)) ok = false;
      else carry_path.push_back(*qn);
    }
    if (!ok) { ++lift_coll; continue; }
    ++r.pose_free;
    // The place: the hand as high above the table as at the grasp plus the clearance.
    const Vec3 place(P.place_m.x(), P.place_m.y(), o.p.z() + P.place_clearance_m);
    std::vector<JointVector> places;
    for (int k = 0; k < 61; ++k) {
      std::array<JointVector, 4> s;
      const int n = ikAt(arm, place, ey_lo + (ey_hi - ey_lo) * k / 60.0, s);
      for (int b = 0; b < n; ++b)
        if (w.free(s[b], carry)) places.push_back(s[b]);
    }
    if (places.empty()) { ++no_place; continue; }
    const JointVector q_lift = carry_path.back();
    std::sort(places.begin(), places.end(), [&](const JointVector& x, const JointVector& y) {
      return (x - q_lift).squaredNorm() < (y - q_lift).squaredNorm();
    });
    ++r.planned;
    std::vector<JointVector> to_pre, to_place;
    if (!planJoint(w, free_phase, q0, *q_pre, P.rrt_time_s, &to_pre)) { ++plan_fail; continue; }
    bool placed = false;
    for (std::size_t k = 0; k < std::min<std::size_t>(3, places.size()) && !placed; ++k)
      placed = planJoint(w, carry, q_lift, places[k], P.rrt_time_s, &to_place);
    if (!placed) { ++plan_fail; continue; }
    ++r.path_found;
    // Payload torque along the carried motion.
    std::vector<JointVector> all = carry_path;
    all.insert(all.end(), to_place.begin() + 1, to_place.end());
    double ratio = 0;
    for (std::size_t i = 1; i < all.size(); ++i) {
      const int n = std::max(1, int(std::ceil((all[i] - all[i - 1]).cwiseAbs().maxCoeff() / 0.05)));
      for (int k = 0; k <= n; ++k) {
        const JointVector q = all[i - 1] + (all[i] - all[i - 1]) * (double(k) / n);
        const JointVector tau = kinematics::gravityTorques(arm, q, payload_kg);
        for (int j = 0; j < arm.dof(); ++j) ratio = std::max(ratio, std::abs(tau[j]) / effort[j]);
      }
    }
    r.worst_torque_ratio = ratio;
    if (ratio > 1.0) {
      ++heavy;
      heavy_ratio = heavy_ratio == 0 ? ratio : std::min(heavy_ratio, ratio);
      continue;
    }
    std::ostringstream d;
    d << kindName(gg.kind) << " grasp " << mm(o.width) << " mm across at " << mm(gg.P.z() - kTableTopZ)
      << " mm up, azimuth " << std::lround(deg(std::atan2(-gg.a.y(), -gg.a.x()))) << " deg, depth " << mm(o.depth)
      << " mm, cone " << std::lround(deg(o.err)) << " deg, torque " << std::lround(100 * ratio) << " % of effort";
    r.grasp_kind = kindName(gg.kind);
    return finish(Verdict::kFeasible, d.str());
  }
  if (heavy > 0)
    return finish(Verdict::kTooHeavy, "payload " + f3(payload_kg) + " kg: the lightest planned motion needs " +
                                          std::to_string(std::lround(100 * heavy_ratio)) + " % of a joint's effort");
  std::ostringstream d;
  d << options.size() << " arm poses in the cone (" << r.in_cone << " grasps): grasp pose in collision " << grasp_coll
    << ", approach blocked " << approach_coll << ", lift blocked " << lift_coll << ", no free place pose " << no_place
    << ", RRTConnect failed " << plan_fail;
  if (!first_grasp_hit.empty()) {
    d << "; best-aligned grasp pose: " << first_grasp_hit << "; grasp poses meet:";
    std::vector<std::pair<int, std::string>> v;
    for (const auto& [k, n] : hits) v.push_back({-n, k});
    std::sort(v.begin(), v.end());
    for (std::size_t i = 0; i < std::min<std::size_t>(3, v.size()); ++i) d << " " << -v[i].first << " x " << v[i].second << ";";
  }
  return finish(Verdict::kNoFreeApproach, d.str());
}

// ---- Scenes ----------------------------------------------------------------------------------------------

BenchScene makeScene(std::uint64_t seed, const JointVector& start_joints) {
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + 12345);
  auto U = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  const auto arm = kinematics::ArmModel::nao(kinematics::Side::kRight, 4);
  const Vec3 shoulder = arm.shoulderPosition();
  for (int attempt = 0;; ++attempt) {
    // A start pose no draw clears would loop for ever.
    if (attempt >= 10000) throw std::runtime_error("makeScene: no draw of 10000 has the start pose clear");
    BenchScene b;
    b.seed = seed;
    perception::Scene& s = b.scene;
    s.name = "bench_" + std::to_string(seed);
    perception::SceneObject table;
    table.name = "table";
    table.role = "table";
    table.shape = perception::Shape::kBox;
    table.T_torso_object = poseAt(Vec3(0.25, -0.10, kTableTopZ - 0.025), 0);
    table.size_m = Vec3(0.34, 0.70, 0.05);
    table.rgb = {205, 200, 190};
    s.objects.push_back(table);
    perception::SceneObject t;
    t.name = "target";
    t.target = true;
    t.rgb = {200, 30, 30};
    t.shape = U(0, 1) < 0.5 ? perception::Shape::kBox : perception::Shape::kCylinder;
    const double narrow = U(0, 1) < 0.7 ? U(0.02, 0.055) : U(0.055, 0.12);
    const double height = U(0.03, 0.15);
    const double yaw = U(0, 2 * M_PI);
    if (t.shape == perception::Shape::kBox) {
      const double other = U(narrow, 0.12);
      t.size_m = U(0, 1) < 0.5 ? Vec3(narrow, other, height) : Vec3(other, narrow, height);
    } else {
      t.size_m = Vec3(narrow, narrow, height);
    }
    const double bearing = degToRad(U(-100, 20));
    const double rho = U(0, 1) < 0.65 ? U(0.10, 0.26) : U(0.26, 0.36);
    const Vec3 c(shoulder.x() + rho * std::cos(bearing), shoulder.y() + rho * std::sin(bearing), kTableTopZ + 0.5 * height);
    t.T_torso_object = poseAt(c, yaw);
    const double foot = 0.5 * std::hypot(t.size_m.x(), t.size_m.y());
    // On the table, clear of the table's near edge (x 0.08) by 1 cm.
    if (c.x() - foot < 0.09 || c.x() + foot > 0.42 || c.y() - foot < -0.45 || c.y() + foot > 0.25) continue;
    s.objects.push_back(t);
    b.has_obstacle = U(0, 1) < 0.5;
    std::string obstacle_text = "no obstacle";
    if (b.has_obstacle) {
      perception::SceneObject o;
      o.name = "block";
      o.role = "obstacle";
      o.shape = perception::Shape::kBox;
      o.rgb = {95, 100, 115};
      o.size_m = Vec3(U(0.02, 0.06), U(0.02, 0.06), U(0.05, 0.15));
      const double psi = U(0, 2 * M_PI), gap = U(0.02, 0.08);
      const double ofoot = 0.5 * std::hypot(o.size_m.x(), o.size_m.y());
      const Vec3 oc = c + (foot + gap + ofoot) * Vec3(std::cos(psi), std::sin(psi), 0);
      if (oc.x() - ofoot < 0.085 || oc.x() + ofoot > 0.42 || oc.y() - ofoot < -0.45 || oc.y() + ofoot > 0.25) continue;
      o.T_torso_object = poseAt(Vec3(oc.x(), oc.y(), kTableTopZ + 0.5 * o.size_m.z()), U(0, 2 * M_PI));
      s.objects.push_back(o);
      std::ostringstream ot;
      ot << "obstacle " << mm(o.size_m.x()) << "x" << mm(o.size_m.y()) << "x" << mm(o.size_m.z()) << " mm at ("
         << f3(oc.x()) << ", " << f3(oc.y()) << ")";
      obstacle_text = ot.str();
    }
    b.payload_kg = U(0, 1) < 0.75 ? U(0.02, 0.15) : U(0.15, 0.6);
    const Vec3 cam = Vec3(0.80, -0.10, 0.40) + Vec3(U(-0.03, 0.03), U(-0.03, 0.03), U(-0.03, 0.03));
    s.T_torso_camera = perception::lookAtCamera(cam, Vec3(c.x(), c.y(), kTableTopZ));
    // The arm where it stands must be clear of every solid by the run's safety margin (the run refuses a
    // start within it; else the scene says nothing about grasping). The bundled start pose's open hand is
    // 10-15 mm from the table's near edge, so a perceived edge a few millimetres off the true one can still
    // make the run refuse the start.
    OracleParams start_check;
    start_check.margin_m = 0.010;
    start_check.target_hand_margin_m = 0.010;  // the open hand from the target too (not the 1 mm of the grasp)
    if (!World(s, start_check).free(start_joints, Phase{})) continue;
    std::ostringstream d;
    d << toString(t.shape) << " " << mm(t.size_m.x()) << "x" << mm(t.size_m.y()) << "x" << mm(t.size_m.z())
      << " mm yaw " << std::lround(deg(yaw)) % 360 << " deg at (" << f3(c.x()) << ", " << f3(c.y()) << "), "
      << obstacle_text << ", payload " << f3(b.payload_kg) << " kg";
    b.description = d.str();
    return b;
  }
}

perception::Scene moveScene(const perception::Scene& scene, double dx, double dy, double dtheta) {
  Pose T = Pose::Identity();  // T_new_old
  T.linear() = Eigen::AngleAxisd(-dtheta, kUp).toRotationMatrix();
  T.translation() = -(T.linear() * Vec3(dx, dy, 0));
  perception::Scene s = scene;
  s.T_torso_camera = T * scene.T_torso_camera;
  for (auto& o : s.objects) o.T_torso_object = T * o.T_torso_object;
  return s;
}

MotionTruth measureSentMotion(const workflow::GraspRun& run, const perception::Scene& scene) {
  MotionTruth m;
  const auto arm = kinematics::ArmModel::nao(kinematics::Side::kRight, 4);
  double t1 = -1, t2 = -1;
  for (std::size_t k = 0; k < run.trajectory.size(); ++k) {
    if (run.trajectory.labels[k] == "p1" && t1 < 0) t1 = run.trajectory.times_s[k];
    if (run.trajectory.labels[k] == "p2" && t2 < 0) t2 = run.trajectory.times_s[k];
  }
  const auto tangents = grasp::sentTangents(run.trajectory, run.start_joints);
  kinematics::ArmData data(arm);
  const auto open = grasp::HandModel::nao(kinematics::Side::kRight).solidsAt(1.0);
  JointVector q, dq;
  for (double t = 0; t <= run.trajectory.duration(); t += 0.002) {
    grasp::interpolate(run.trajectory, run.start_joints, tangents, t, q, dq);
    kinematics::forwardKinematics(arm, q, data);
    const Pose& H = data.T_torso_link[3];
    const Vec3 pts[5] = {arm.shoulderPosition(), data.T_torso_link[1].translation(), data.T_torso_link[2].translation(),
                         H.translation(), H * Vec3(0.054, 0, 0)};
    for (const auto& o : scene.objects) {
      const Solid s = solidOf(o);
      double axis = 1e9;
      for (int k = 0; k < 3; ++k) axis = std::min(axis, segmentDistance(s, pts[k], pts[k + 1]));
      if (o.target) {
        if (t <= t2) m.target_before_grasp_m = std::min(m.target_before_grasp_m, axis);
        if (t <= t1) m.fingers_before_pregrasp_m = std::min(m.fingers_before_pregrasp_m, segmentDistance(s, pts[3], pts[4]));
        if (t >= t1 && t <= t2) {
          const auto digits = grasp::placed(open, H);
          for (const auto& c : digits.phalanges)
            m.digits_final_approach_m = std::min(m.digits_final_approach_m, segmentDistance(s, c.a, c.b) - c.radius);
        }
      } else if (o.role == "table") {
        m.table_m = std::min(m.table_m, axis);
      } else {
        m.obstacles_m = std::min(m.obstacles_m, axis);
      }
    }
  }
  return m;
}

}  // namespace naograsp::benchgrasp
