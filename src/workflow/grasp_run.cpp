#include "naograsp/workflow/grasp_run.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <sstream>

#include "naograsp/core/rng.hpp"
#include "naograsp/core/sampling.hpp"
#include "naograsp/core/budget.hpp"
#include "naograsp/core/validate.hpp"
#include "naograsp/core/timer.hpp"
#include "naograsp/grasp/base_move.hpp"
#include "naograsp/grasp/hand_model.hpp"
#include "naograsp/kinematics/dynamics.hpp"
#include "naograsp/grasp/hand_space.hpp"
#include "naograsp/workflow/frames.hpp"
#include "naograsp/workflow/scene_checks.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "naograsp/kinematics/inverse.hpp"
#include "naograsp/kinematics/workspace.hpp"
#include "naograsp/mapping/arm_collision.hpp"
#include "naograsp/planning/planner.hpp"

namespace naograsp::workflow {

using grasp::GraspPlannerConfig;
using grasp::HandIkMap;
using grasp::HandSpaceChecker;
using grasp::PlanningSpace;
namespace {

std::string fmt(const Vec3& p) {
  std::ostringstream s;
  s.precision(4);
  s << std::fixed << "(" << p.x() << ", " << p.y() << ", " << p.z() << ")";
  return s.str();
}

/// What a collision kind means in the grasp run, where the table is the first static box.
std::string collisionName(mapping::CollisionKind kind) {
  if (kind == mapping::CollisionKind::kStaticBox) return "static_box: the table top or a configured box";
  return mapping::toString(kind);
}

/// Which solid and which part of the arm a state `q` hits under `collision` (for messages): the parts in
/// order (upper arm, forearm, hand capsule, the hand's own solids or the held object), and for a static box
/// whether it is the table's solid (`table`), the target's (`target`) or another configured box.
std::string collisionDetail(const kinematics::ArmModel& arm, const mapping::ArmCollisionConfig& collision,
                            const mapping::OccupancyMap* map, const mapping::Box* table, const mapping::Box* target,
                            const JointVector& q) {
  static const char* const kParts[] = {"upper arm", "forearm", "hand capsule", "hand's digits, palm or held object"};
  const mapping::FclArmChecker all(arm, collision, map);
  for (int p = 0; p <= mapping::kNumArmParts; ++p) {
    const auto kind = all.check(q, 1u << p);
    if (kind == mapping::CollisionKind::kNone) continue;
    std::string what = mapping::toString(kind);
    if (kind == mapping::CollisionKind::kStaticBox) {
      auto hits = [&](const mapping::Box* b) {
        if (!b) return false;
        mapping::ArmCollisionConfig one = collision;
        one.static_boxes = {*b};
        one.static_spheres.clear();
        return mapping::FclArmChecker(arm, one, nullptr).check(q, 1u << p) == mapping::CollisionKind::kStaticBox;
      };
      what = hits(table) ? "the table" : hits(target) ? "the target's solid" : "a configured box";
    }
    return what + ", " + kParts[p];
  }
  return "none";
}

JointVector asState(const Vec3& p) {
  JointVector s(3);
  s << p.x(), p.y(), p.z();
  return s;
}

Vec3 asPoint(const JointVector& s) { return Vec3(s[0], s[1], s[2]); }

double polylineLength(const std::vector<Vec3>& path) {
  double l = 0;
  for (std::size_t i = 1; i < path.size(); ++i) l += (path[i] - path[i - 1]).norm();
  return l;
}

/// Points every `spacing` along the polyline, both ends and every vertex included; nullopt when a piece
/// cannot be sampled that finely (edgePieces).
std::optional<std::vector<Vec3>> resample(const std::vector<Vec3>& path, double spacing) {
  std::vector<Vec3> out;
  if (path.empty()) return out;
  out.push_back(path.front());
  for (std::size_t i = 1; i < path.size(); ++i) {
    const Vec3 a = path[i - 1], b = path[i];
    const auto n = edgePieces((b - a).norm(), spacing);
    if (!n) return std::nullopt;
    for (std::int64_t k = 1; k <= *n; ++k) out.push_back(a + (b - a) * (static_cast<double>(k) / *n));
  }
  return out;
}

/// Runs the configured planner in the space given by `checker`.
planning::PlanResult runPlanner(const GraspPlannerConfig& pc, const planning::PlanProblem& problem,
                                const planning::StateChecker& checker, double step, Rng& rng,
                                const CancelFn& cancel, bool greedy_shortcut) {
  planning::StopCondition stop;
  stop.max_iterations = pc.iterations;
  stop.max_time_s = pc.time_s;
  stop.cancel = cancel;
  planning::PlannerSettings s;
  s.step = step;
  s.stop_at_first = pc.stop_at_first;
  // No direct bridges here: they win the arm scenario's anytime race (first path and early cost), but the
  // grasp run keeps its first hand-space path and shortcuts it, and the bridged first paths cost it more
  // shortcutting (grasp_bench, obstacle scene: the run is slower with bridges).
  s.bridge = false;
  // In hand space every edge check solves IK at each 4 mm sample: the greedy shortcut's few checks instead
  // of 100 random ones (grasp_bench, obstacle scene: planning takes about half the time, for paths about
  // 10 % longer than the random shortcut's).
  s.shortcut_greedy = greedy_shortcut;
  return planning::plan(pc.kind, problem, checker, s, rng, stop);
}

struct Stages {
  std::vector<StageTime>& out;
  Stopwatch sw;
  void mark(const std::string& stage) {
    out.push_back({stage, sw.elapsedMs()});
    sw.restart();
  }
};

using SegR = Result<SegmentResult>;

/// The checkers of one phase of the run (the arm alone, or the arm holding the object): FCL alone
/// (mapping::CheckMode::kExact, nothing to build) until a planner is needed, then fast-then-exact, whose
/// distance field is built once (the carrying phase shares the free phase's) and used from there on. The
/// two modes give every state and motion the same verdict (the fast checker answers only what its sphere
/// cover certifies, FCL the rest), so when the field is built changes the cost, never a result: a scene
/// whose segments are all straight never pays for the field.
class Phase {
 public:
  struct Set {
    std::unique_ptr<mapping::ArmStateChecker> joints;
    std::unique_ptr<HandIkMap> ik;
    std::unique_ptr<HandSpaceChecker> hand;
  };
  /// A phase with the arm alone against `collision`'s solids and the map.
  /// `cancel` is polled inside the checkers' long motion checks too (see StateChecker::setCancel).
  Phase(const kinematics::ArmModel& arm, const GraspConfig& config, const mapping::ArmCollisionConfig& collision,
        std::shared_ptr<const mapping::OccupancyMap> map, CancelFn cancel)
      : arm_(arm), config_(config), collision_(collision), map_(std::move(map)), cancel_(std::move(cancel)) {
    exact_ = make(std::make_unique<mapping::ArmStateChecker>(arm_, collision_, map_, mapping::CheckMode::kExact));
  }
  /// The same arm and map as `base` against other solids (`collision`: the same arm geometry); its planning
  /// checker shares `base`'s distance field over the map (which must outlive it).
  Phase(Phase& base, const mapping::ArmCollisionConfig& collision)
      : Phase(base.arm_, base.config_, collision, base.map_, base.cancel_) {
    field_base_ = &base;
  }
  /// The carrying phase over `base` (which must outlive it), the hand's own solids `hand_solids`.
  Phase(Phase& base, const mapping::HeldObject& held, std::vector<mapping::HeldObject> hand_solids = {})
      : arm_(base.arm_), config_(base.config_), collision_(base.collision_), map_(base.map_), cancel_(base.cancel_),
        base_(&base), held_(held), hand_solids_(std::move(hand_solids)) {
    exact_ = make(std::make_unique<mapping::ArmStateChecker>(*base.exact_.joints, held_, hand_solids_));
    if (base.fast_.joints)
      fast_ = make(std::make_unique<mapping::ArmStateChecker>(*base.fast_.joints, held_, hand_solids_));
  }
  /// FCL state checks made by this phase's checkers so far.
  std::uint64_t exactChecks() const {
    std::uint64_t n = 0;
    for (const Set* s : {&exact_, &fast_})
      if (s->joints && s->joints->exact()) n += s->joints->exact()->checkCount();
    return n;
  }
  /// The checkers to use now: fast-then-exact once built, else exact.
  const Set& current() const { return fast_.joints ? fast_ : exact_; }
  /// The fast-then-exact checkers, built on first use (for planners, which check many states).
  const Set& planning() {
    if (!fast_.joints) {
      if (base_)
        fast_ = make(std::make_unique<mapping::ArmStateChecker>(*base_->planning().joints, held_, hand_solids_));
      else if (field_base_)  // the same map: one distance field for both
        fast_ = make(std::make_unique<mapping::ArmStateChecker>(*field_base_->planning().joints, collision_));
      else
        fast_ = make(std::make_unique<mapping::ArmStateChecker>(arm_, collision_, map_,
                                                                mapping::CheckMode::kFastThenExact));
    }
    return fast_;
  }

 private:
  Set make(std::unique_ptr<mapping::ArmStateChecker> joints) const {
    Set s;
    joints->setCancel(cancel_);
    s.ik = std::make_unique<HandIkMap>(arm_, config_.start_joints, joints.get());
    s.hand = std::make_unique<HandSpaceChecker>(*s.ik, *joints, config_.planner.resolution_m,
                                                config_.planner.max_joint_jump_rad);
    s.hand->setCancel(cancel_);
    s.joints = std::move(joints);
    return s;
  }
  kinematics::ArmModel arm_;
  const GraspConfig& config_;
  mapping::ArmCollisionConfig collision_;
  std::shared_ptr<const mapping::OccupancyMap> map_;
  CancelFn cancel_;
  Phase* base_ = nullptr;
  Phase* field_base_ = nullptr;
  mapping::HeldObject held_;
  std::vector<mapping::HeldObject> hand_solids_;
  Set exact_, fast_;
};

/// A planner result that is not a path, as the run's status: the planner's refusal of its input stays
/// kInvalidInput (with the planner's reason), a spent budget is kTimeout.
SegR plannerFailure(const SegmentResult& seg, const std::string& space) {
  const auto& p = seg.plan;
  if (p.status == Status::kCancelled) return SegR::failure(Status::kCancelled, "cancelled while planning");
  if (p.status == Status::kInvalidInput)
    return SegR::failure(Status::kInvalidInput, "planning " + seg.from + " -> " + seg.to + " in " + space +
                                                    " space: " + p.message);
  if (p.status == Status::kTimeout || p.status == Status::kOk)
    return SegR::failure(Status::kTimeout, "no collision-free path " + seg.from + " -> " + seg.to + " in " + space +
                                               " space within the budget (" + std::to_string(p.iterations) +
                                               " iterations, " + fmtNumber(p.time_s) + " s): " + p.message);
  return SegR::failure(p.status, "planning " + seg.from + " -> " + seg.to + ": " + p.message);
}

/// A segment in joint space from qa to qb: straight where free, else planned; densified so that keyframes
/// are close together.
SegR jointSegment(const std::string& from, const std::string& to, const JointVector& qa, const JointVector& qb,
                  const kinematics::ArmModel& arm, Phase& ph, const GraspConfig& config, Rng& rng,
                  const CancelFn& cancel) {
  SegmentResult seg;
  seg.from = from;
  seg.to = to;
  planning::PlanProblem problem;
  problem.low = arm.lowerLimits();
  problem.high = arm.upperLimits();
  problem.start = qa;
  problem.goal = qb;
  problem.goal_radius = config.planner.goal_radius_rad;
  seg.straight_free = ph.current().joints->isMotionValid(qa, qb);
  std::vector<JointVector> jpath{qa, qb};
  if (!seg.straight_free) {
    seg.planned = true;
    seg.planner = planning::toString(config.planner.kind);
    const mapping::ArmStateChecker& joints = *ph.planning().joints;
    seg.plan = runPlanner(config.planner, problem, joints, config.planner.step_rad, rng, cancel, false);
    if (!seg.plan.solved()) return plannerFailure(seg, "joint");
    jpath = seg.plan.path;
    if ((jpath.back() - qb).norm() > 1e-12) {
      if (!joints.isMotionValid(jpath.back(), qb))
        return SegR::failure(Status::kTimeout, "joint path " + from + " -> " + to + " cannot be joined to its goal");
      jpath.push_back(qb);
    }
    seg.plan.path.clear();
    seg.plan.trees.clear();
  }
  for (std::size_t i = 1; i < jpath.size(); ++i) {
    const auto n = edgePieces((jpath[i] - jpath[i - 1]).cwiseAbs().maxCoeff(), 0.05);
    if (!n) return SegR::failure(Status::kFailed, "joint path " + from + " -> " + to + " cannot be densified");
    for (std::int64_t k = 1; k <= *n; ++k)
      seg.joints.push_back(jpath[i - 1] + (jpath[i] - jpath[i - 1]) * (double(k) / *n));
  }
  seg.hand_path.push_back(kinematics::handPosition(arm, qa));
  for (const auto& qq : seg.joints) seg.hand_path.push_back(kinematics::handPosition(arm, qq));
  return seg;
}

/// The final approach of a candidate: the hand point on the straight line from `pre` to `grasp`, the arm from
/// `q_grasp` (the candidate's pose) backwards by position IK each nearest to the next (2 mm apart), so the
/// hand keeps nearly the grasp's orientation on the way in (a straight joint motion from the pre-grasp pose
/// would swing the open fingers round the object). Every piece is checked with `ph`'s checker.
/// `q_pre` gets the arm at `pre` (the chain's first state; the segment's joints start after it).
SegR approachSegment(const std::string& from, const std::string& to, const Vec3& pre, const Vec3& grasp,
                     const JointVector& q_grasp, const kinematics::ArmModel& arm, Phase& ph, const GraspConfig& config,
                     const std::function<std::string(const JointVector&)>& detail, JointVector& q_pre,
                     bool hold_elbow_yaw) {
  SegmentResult seg;
  seg.from = from;
  seg.to = to;
  const auto chain =
      grasp::approachChain(arm, pre, grasp, q_grasp, 0.002, config.planner.max_joint_jump_rad, hold_elbow_yaw);
  if (chain.empty())
    return SegR::failure(Status::kFailed, "the straight approach " + from + " -> " + to + " cannot be followed by the arm");
  const int n = int(chain.size()) - 1;
  const auto& joints = *ph.current().joints;
  for (int k = 1; k <= n; ++k)
    if (!joints.isMotionValid(chain[std::size_t(k) - 1], chain[std::size_t(k)]))
      return SegR::failure(Status::kInvalidInput, "the straight approach " + from + " -> " + to + " is in collision (" + detail(chain[std::size_t(k)]) + ")");
  seg.straight_free = true;
  q_pre = chain.front();
  seg.joints.assign(chain.begin() + 1, chain.end());
  seg.hand_path.push_back(pre);
  for (const auto& q : seg.joints) seg.hand_path.push_back(kinematics::handPosition(arm, q));
  return seg;
}

/// A segment in hand space from a to b (the arm at qa): straight where free, else planned by the
/// configured planner; then IK with continuity along the resampled hand path.
SegR handSegment(const std::string& from, const std::string& to, const Vec3& a, const Vec3& b, const JointVector& qa,
                 const kinematics::ArmModel& arm, Phase& phase, const GraspConfig& config, Rng& rng,
                 const CancelFn& cancel) {
  SegmentResult seg;
  seg.from = from;
  seg.to = to;
  seg.straight_free = phase.current().hand->isMotionValid(asState(a), asState(b));
  if (seg.straight_free) {
    seg.hand_path = {a, b};
  } else {
    const Vec3 shoulder = arm.shoulderPosition();
    const double reach_m = arm.maxReach() + 0.01;
    planning::PlanProblem problem;
    problem.low = asState(shoulder - Vec3::Constant(reach_m));
    problem.high = asState(shoulder + Vec3::Constant(reach_m));
    problem.start = asState(a);
    problem.goal = asState(b);
    problem.goal_radius = config.planner.goal_radius_m;
    seg.planned = true;
    seg.planner = planning::toString(config.planner.kind);
    const HandSpaceChecker& hand = *phase.planning().hand;
    seg.plan = runPlanner(config.planner, problem, hand, config.planner.step_m, rng, cancel, true);
    if (!seg.plan.solved()) return plannerFailure(seg, "hand");
    for (const auto& st : seg.plan.path) seg.hand_path.push_back(asPoint(st));
    if ((seg.hand_path.back() - b).norm() > 1e-12) {
      if (!hand.isMotionValid(asState(seg.hand_path.back()), asState(b)))
        return SegR::failure(Status::kTimeout, "path " + from + " -> " + to + " ends " +
                                                   fmtNumber((seg.hand_path.back() - b).norm()) +
                                                   " m from the waypoint and cannot be joined to it");
      seg.hand_path.push_back(b);
    }
    seg.plan.path.clear();
    seg.plan.trees.clear();
  }
  // IK conversion with continuity. On a straight segment first the reference map's solution where the hand
  // checker has already found the joint motion to it valid (the edge's own samples, so nothing is checked
  // twice; on the first step, where the arm's joints are not the map's, it is checked). Else the solution
  // nearest to the previous sample, and where that branch is blocked or jumps, the reference map the
  // planner validated. Every step within the jump limit and with a valid joint motion, whichever is taken.
  struct {
    const mapping::ArmStateChecker& joints;
    const HandIkMap& ik;
    const HandSpaceChecker& hand;  // over `joints`: its edge checks' valid joint motions are remembered
  } ph{*phase.current().joints, *phase.current().ik, *phase.current().hand};
  const auto dense = resample(seg.hand_path, config.planner.resolution_m);
  if (!dense) return SegR::failure(Status::kFailed, "hand path " + from + " -> " + to + " cannot be resampled");
  // After the first step both ends of every joint motion come from the IK map, which returns only states
  // its checker (the phase's joint checker) passed: those ends are not checked again.
  JointVector q = qa;
  const bool ik_checked = ph.ik.checker() == &ph.joints;
  // On planned paths the reference map's solutions move the joints more than the nearest ones (obstacle
  // scene: 1385 instead of 1108 states for the independent check), on straight segments about as much (1148;
  // clear scene 461 instead of 460) while the conversion's FCL states fall (clear scene 773 -> 436).
  const bool prefer_reference = !seg.planned;
  for (std::size_t i = 1; i < dense->size(); ++i) {
    const Vec3& p = (*dense)[i];
    // A motion the hand checker already found valid (the straight or planned edge's own samples, when the
    // conversion picks the same solutions) is not checked again: the same checker, the same verdict.
    auto motion = [&](const JointVector& x) {
      if (ph.hand.knownValidMotion(q, x)) return true;
      return ik_checked && i > 1 ? ph.joints.isMotionValidBetweenValid(q, x) : ph.joints.isMotionValid(q, x);
    };
    std::optional<JointVector> next;
    if (prefer_reference) {
      next = ph.ik.solve(p);
      if (next && ((*next - q).cwiseAbs().maxCoeff() > config.planner.max_joint_jump_rad ||
                   !(ph.hand.knownValidMotion(q, *next) || (i == 1 && motion(*next)))))
        next.reset();
    }
    if (!next) next = ph.ik.solveNear(p, q);
    if (!next || (*next - q).cwiseAbs().maxCoeff() > config.planner.max_joint_jump_rad || !motion(*next))
      next = ph.ik.solve(p);
    if (!next || (*next - q).cwiseAbs().maxCoeff() > config.planner.max_joint_jump_rad || !motion(*next))
      return SegR::failure(Status::kFailed, "IK conversion of " + from + " -> " + to + " failed at " + fmt(p) + " m");
    q = *next;
    seg.joints.push_back(q);
  }
  return seg;
}

/// The waypoint's IK through the phase's map, or why there is none.
Result<JointVector> waypointJoints(const Waypoint& w, const Phase& phase, const HandIkMap& reach_ik, const char* who) {
  const Phase::Set& ph = phase.current();
  if (auto q = ph.ik->solve(w.position)) return *q;
  const auto any = reach_ik.solve(w.position);
  const std::string why = any ? collisionName(ph.joints->explain(*any)) : "no in-limits solution found";
  return Result<JointVector>::failure(Status::kInvalidInput, "waypoint " + w.label + " " + fmt(w.position) + " m: every arm configuration reaching it " + who +
                                                                 "is in collision (nearest to the start: " + why + ")");
}

/// Corner `c` (0..7) of `box`, in the frame the box is placed in.
Vec3 boxCorner(const mapping::Box& box, int c) {
  return box.T_torso_box * Vec3(c & 1 ? 1 : -1, c & 2 ? 1 : -1, c & 4 ? 1 : -1).cwiseProduct(box.half_extents);
}

/// With candidates the hand capsule shrinks to this radius round the wrist-hand axis (m): the hand's own
/// solids from the URDF (the palm box and a box per phalanx, ArmCollisionConfig::hand_solids) stand for the
/// hand instead of a 28 mm capsule that is fatter than NAO's palm (37 x 37 mm) and misses the open thumb.
constexpr double kWristCapsuleM = 0.015;

/// Half the open hand's height across its closing plane (the largest |y| of its solids' boxes, hand frame):
/// what a side grasp keeps above the table below the hand point.
double openHandHalfHeight(const grasp::HandSolids& open) {
  double y = 0.0;
  for (const mapping::Box& b : grasp::boundingBoxes(open))
    for (int c = 0; c < 8; ++c) y = std::max(y, std::abs(boxCorner(b, c).y()));
  return y;
}

std::vector<mapping::HeldObject> handSolidsOutsideCapsule(const grasp::HandSolids& solids,
                                                         const kinematics::ArmModel& arm,
                                                         const mapping::ArmCollisionConfig& collision);

grasp::CandidateParams candidateParams(const GraspConfig& config, const grasp::HandSolids& open) {
  grasp::CandidateParams p;
  p.azimuths = config.grasp.azimuths;
  p.heights = config.grasp.heights;
  p.approach_distance_m = config.approach_distance_m;
  p.lift_height_m = config.lift_height_m;
  p.approach_cone_rad = config.grasp.approach_cone_rad;
  // The hand's solids (the wrist capsule, the palm and the digits, grown by the margin) must clear the table
  // by 5 mm.
  p.bottom_clearance_m = std::max(kWristCapsuleM, openHandHalfHeight(open)) + config.collision.safety_margin_m + 0.005;
  // At the pre-grasp the open fingertips' boxes (half a digit beyond the tips, grown by the margin) stop 2 mm
  // short of the object.
  p.tip_clearance_m = open.phalanges[0].radius + config.collision.safety_margin_m + 0.002;
  // The known solids (the table's box and any configured box) against the arm's capsules, the hand's shrunk
  // to the wrist capsule as the run's checkers have it.
  p.known_solids = config.collision.static_boxes;
  p.arm_geometry = config.collision;
  p.arm_geometry->hand_radius_m = std::min(p.arm_geometry->hand_radius_m, kWristCapsuleM);
  p.arm_geometry->static_boxes.clear();
  for (const auto& b : handSolidsOutsideCapsule(open, kinematics::ArmModel::nao(config.side, 4), *p.arm_geometry))
    p.open_hand_boxes.push_back({b.T_hand_object, b.half_extents});
  p.payload_kg = config.grasp.payload_kg;
  return p;
}

std::string mmText(double m) { return std::to_string(std::lround(m * 1000.0)); }

std::string candidateName(const grasp::GraspCandidate& g) {
  std::ostringstream s;
  s << grasp::toString(g.kind) << " grasp #" << g.index << " (azimuth " << std::lround(g.azimuth_rad * 180 / M_PI)
    << " deg, " << mmText(g.height_m) << " mm up, " << mmText(g.width_m) << " mm across)";
  return s.str();
}

/// Why no candidate is left: the measured cause that every one shares, or the best-ranked's.
std::string noCandidateMessage(const GraspRun& run, const grasp::HandReach& hand, const grasp::CandidateParams& p) {
  const double narrow = grasp::narrowestWidth(run.shape);
  const std::string model = enumName(run.shape.model);
  if (narrow > hand.max_width_m)
    return "no grasp the hand can make: object (" + model + ") " + mmText(narrow) +
           " mm across its narrowest graspable extent, the hand opens " + mmText(hand.max_width_m) + " mm";
  if (std::max(run.shape.size_m.x(), run.shape.size_m.y()) < hand.min_width_m)
    return "no grasp the hand can make: object " + mmText(narrow) + " mm across, below the " +
           mmText(hand.min_width_m) + " mm the fingers hold";
  // The causes, counted (the text before any measured figure), and the best-aligned candidate.
  std::map<std::string, int> causes;
  const grasp::GraspCandidate* best = nullptr;
  bool any_reach = false;
  for (const auto& g : run.candidates) {
    const std::string cause = g.reason.substr(0, g.reason.find(':'));
    ++causes[cause.substr(0, cause.find(" ("))];
    if (g.reason != "grasp point out of the arm's reach") {
      any_reach = true;
      if (!best || g.approach_error_rad < best->approach_error_rad) best = &g;
    }
  }
  if (!any_reach)
    return "out of reach: no grasp candidate's hand point is within the arm's reach from here (object centre " +
           fmt(run.shape.center()) + " m)";
  std::string list;
  for (const auto& [cause, n] : causes) list += (list.empty() ? "" : "; ") + std::to_string(n) + " x " + cause;
  return "no grasp the arm can make here: " + std::to_string(run.candidates.size()) + " candidates (" + list +
         "); the best aligned (" + candidateName(*best) + ") has its forearm and closing axis within " +
         std::to_string(std::lround(best->approach_error_rad * 180 / M_PI)) + " deg of its approach (cone " +
         std::to_string(std::lround(p.approach_cone_rad * 180 / M_PI)) + " deg)";
}

/// The shape as the solid the arm is kept clear of (a cylinder by its bounding box).
mapping::Box shapeBox(const grasp::ObjectShape& shape) {
  mapping::Box b;
  b.T_torso_box = shape.T_torso_object;
  b.half_extents = 0.5 * shape.size_m;
  return b;
}

/// Height of the table plane at (x, y) (torso z).
double tableZ(const TableSolid& t, double x, double y) {
  return std::abs(t.normal.z()) > 1e-9 ? (t.offset - t.normal.x() * x - t.normal.y() * y) / t.normal.z() : t.offset;
}

/// The waypoints of a candidate: p0 the hand at the capture pose, p1 its pre-grasp, p2 its grasp, p3 its lift,
/// p4 the place point (with place_on_table, at the height that puts the object's bottom place_clearance_m
/// above the table, as it stood at p2). Reachability as checkWaypoints decides it.
Result<std::vector<Waypoint>> candidateWaypoints(const grasp::GraspCandidate& g, const GraspRun& run,
                                                 const GraspConfig& config, const kinematics::ArmModel& arm,
                                                 const HandIkMap& reach_ik) {
  Vec3 p4 = config.place_m;
  if (config.place_on_table) {
    const double above = g.grasp_point.z() - tableZ(run.table, g.grasp_point.x(), g.grasp_point.y());
    p4.z() = tableZ(run.table, p4.x(), p4.y()) + above + config.place_clearance_m;
  }
  std::vector<Waypoint> w = {{label(WaypointId::kStart), kinematics::handPosition(arm, config.start_joints)},
                             {label(WaypointId::kPreGrasp), g.pregrasp},
                             {label(WaypointId::kGrasp), g.grasp_point},
                             {label(WaypointId::kLift), g.lift},
                             {label(WaypointId::kPlace), p4}};
  for (const auto& wp : w)
    if (!reach_ik.reachable(wp.position))
      return Result<std::vector<Waypoint>>::failure(Status::kUnreachable, "waypoint " + wp.label + " " + fmt(wp.position) +
                                                                              " m (torso) is out of the arm's reach");
  return w;
}

/// The object held from the grasp on: `box` (torso frame at the grasp) fixed in the hand frame, without its
/// bottom layer (twice the table band: the plane's noise), which touches the table solid when the fingers
/// close (MoveIt's "support surface" touch): only that much of it may ever meet the table or the map.
mapping::HeldObject heldObject(const GraspRun& run, const kinematics::ArmModel& arm, const JointVector& q_grasp,
                               mapping::Box box) {
  kinematics::ArmData data(arm);
  kinematics::forwardKinematics(arm, q_grasp, data);
  const Pose T_hand = data.T_torso_link[static_cast<int>(kinematics::ArmLink::kHand)];
  const Mat3 axes = box.T_torso_box.linear();
  int up = 0;
  for (int k = 1; k < 3; ++k)
    if (std::abs(axes.col(k).dot(run.table.normal)) > std::abs(axes.col(up).dot(run.table.normal))) up = k;
  const double sign = axes.col(up).dot(run.table.normal) >= 0 ? 1.0 : -1.0;
  const double cut = std::min(2 * kTableBandM, box.half_extents[up]);
  box.half_extents[up] -= 0.5 * cut;
  box.T_torso_box.translation() += axes.col(up) * (sign * 0.5 * cut);
  mapping::HeldObject held;
  held.attached = true;
  held.T_hand_object = T_hand.inverse() * box.T_torso_box;
  held.half_extents = box.half_extents;
  return held;
}

/// Stage 5, convert and time: keyframes every keyframe_spacing_m of hand travel (a dense sample is dropped
/// only when the joint motion across it is itself valid), timed under the velocity limits; the wrist held at
/// the model's value (the arm waits for it), the hand opened before the approach, closed at p2, opened at p4.
JointTrajectory convertAndTime(const GraspRun& run, const GraspConfig& config, const RobotState& current,
                               const mapping::ArmStateChecker& joints, const mapping::ArmStateChecker& near_joints,
                               const mapping::ArmStateChecker& carry_joints) {
  const auto arm = kinematics::ArmModel::nao(config.side, 4);
  JointTrajectory traj;
  traj.joint_names = arm.jointNames();
  const std::string prefix = config.side == kinematics::Side::kRight ? "R" : "L";
  traj.wrist_name = prefix + "WristYaw";
  traj.hand_name = prefix + "Hand";
  traj.wrist_yaw_rad = 0.0;
  const auto wrist = kinematics::ArmModel::nao(config.side, 5);
  const double wrist_vmax = config.trajectory.velocity_fraction * wrist.velocityLimits()[4];
  const double wrist_move = current.wrist_yaw_rad ? std::abs(*current.wrist_yaw_rad - traj.wrist_yaw_rad)
                                                  : std::max(std::abs(wrist.lowerLimits()[4]), std::abs(wrist.upperLimits()[4]));
  traj.wrist_first_s = std::max(config.trajectory.min_segment_s, wrist_move / wrist_vmax);
  double t = 0.0;
  JointVector q_cur = run.start_joints;
  auto hold = [&](double until, const std::string& label, bool carrying, bool near = false) {
    traj.times_s.push_back(until);
    traj.joints.push_back(q_cur);
    traj.labels.push_back(label);
    traj.carrying.push_back(carrying);
    traj.near_target.push_back(near);
    t = until;
  };
  // The arm waits for the wrist to reach the model's value when it has to move (or its value is unknown).
  double first = wrist_move > 1e-9 ? traj.wrist_first_s : 0.0;
  // Without the current joints the robot's first move (NAOqi and a ROS controller interpolate from wherever
  // the arm is to the first key) cannot be checked: its time allows a move from any pose within the limits
  // at the velocity fraction, so at least it never exceeds the velocity limits.
  if (run.current_joints_assumed)
    for (Eigen::Index i = 0; i < arm.dof(); ++i) {
      const double span = std::max(run.start_joints[i] - arm.lowerLimits()[i], arm.upperLimits()[i] - run.start_joints[i]);
      first = std::max(first, span / (config.trajectory.velocity_fraction * arm.velocityLimits()[i]));
    }
  if (first > 0) hold(std::max(first, config.trajectory.min_segment_s), run.current_joints_assumed ? "first_move" : "wrist_set", false);
  traj.hand_keys.push_back({config.trajectory.hand_open_s, 1.0});
  traj.hand_events.push_back({0.0, "open", "start"});
  bool carrying = false;
  for (const auto& seg : run.segments) {
    const bool near = seg.to == label(WaypointId::kGrasp);  // the final approach: the target stops the arm but not the open hand
    const mapping::ArmStateChecker& chk = carrying ? carry_joints : (near ? near_joints : joints);
    if (near && t < config.trajectory.hand_open_s) hold(config.trajectory.hand_open_s, seg.from + "_hand_open", false);
    // Keyframes are executed as joint-space interpolations, so a dense sample is skipped only when the
    // joint segment from the last keyframe to the next kept one is itself valid.
    std::vector<JointVector> keys;
    JointVector last = q_cur;
    Vec3 last_hand = kinematics::handPosition(arm, q_cur);
    for (std::size_t i = 0; i < seg.joints.size(); ++i) {
      const bool final_sample = i + 1 == seg.joints.size();
      const Vec3 next_hand =
          final_sample ? Vec3::Constant(1e9) : kinematics::handPosition(arm, seg.joints[i + 1]);
      const bool next_too_far = (next_hand - last_hand).norm() > config.trajectory.keyframe_spacing_m + 1e-12;
      if (final_sample || next_too_far || !chk.isMotionValid(last, seg.joints[i + 1])) {
        keys.push_back(seg.joints[i]);
        last = seg.joints[i];
        last_hand = kinematics::handPosition(arm, last);
      }
    }
    t = appendTimed(traj, arm, q_cur, t, keys, config.trajectory.velocity_fraction, config.trajectory.min_segment_s,
                    seg.to);
    traj.carrying.resize(traj.size(), carrying);
    traj.near_target.resize(traj.size(), near);
    if (!keys.empty()) q_cur = keys.back();
    if (near) {
      // The hand is interpolated between its keys like every joint: without the key "still open on
      // arrival" it would start closing as soon as it was open, during the approach.
      if (t > traj.hand_keys.back().time_s) traj.hand_keys.push_back({t, 1.0});
      traj.hand_events.push_back({t, "close", label(WaypointId::kGrasp)});
      hold(t + config.trajectory.hand_close_s, "p2_closed", false, true);
      traj.hand_keys.push_back({t, 0.0});  // closed when the arm leaves p2
      carrying = true;
    }
  }
  traj.hand_events.push_back({t, "open", label(WaypointId::kPlace)});
  if (t > traj.hand_keys.back().time_s) traj.hand_keys.push_back({t, 0.0});  // still closed on arrival at p4
  traj.hand_keys.push_back({t + config.trajectory.hand_open_s, 1.0});
  hold(t + config.trajectory.hand_open_s, "p4_open", true);
  return traj;
}

/// The boxes of the hand's `solids` (hand frame) that leave the hand capsule of `collision` (the configured
/// hand radius round the capsule's axis, placed in the hand frame): as ArmCollisionConfig::hand_solids.
std::vector<mapping::HeldObject> handSolidsOutsideCapsule(const grasp::HandSolids& solids,
                                                         const kinematics::ArmModel& arm,
                                                         const mapping::ArmCollisionConfig& collision) {
  const JointVector q0 = JointVector::Zero(arm.dof());
  kinematics::ArmData data(arm);
  kinematics::forwardKinematics(arm, q0, data);
  const Pose T_hand_torso = data.T_torso_link[int(kinematics::ArmLink::kHand)].inverse();
  const auto caps = mapping::armCapsules(arm, collision, q0);
  const auto& cap = caps[std::size_t(mapping::ArmPart::kHand)];
  const Vec3 a = T_hand_torso * cap.a, b = T_hand_torso * cap.b;
  std::vector<mapping::HeldObject> out;
  for (const mapping::Box& box : grasp::boundingBoxes(solids)) {
    bool inside = true;
    for (int c = 0; c < 8 && inside; ++c)
      inside = mapping::distancePointSegment(boxCorner(box, c), a, b) <= collision.hand_radius_m;
    if (!inside) out.push_back({true, box.T_torso_box, box.half_extents});
  }
  return out;
}

/// The smallest clearance of the open hand's solids from the target's shape along the sent motion on the
/// final approach (the keyframe intervals marked near_target), sampled every 2 ms (m; +inf when none).
double finalApproachClearance(const GraspRun& run, const kinematics::ArmModel& arm, const grasp::HandSolids& open) {
  const auto& traj = run.trajectory;
  const auto tangents = grasp::sentTangents(traj, run.start_joints);
  kinematics::ArmData data(arm);
  double d = std::numeric_limits<double>::infinity();
  JointVector q, dq;
  for (std::size_t k = 0; k < traj.size(); ++k) {
    if (!traj.near_target[k]) continue;
    const double t0 = k ? traj.times_s[k - 1] : 0.0, t1 = traj.times_s[k];
    const int n = std::max(1, int(std::ceil((t1 - t0) / 0.002)));
    for (int i = 0; i <= n; ++i) {
      grasp::interpolate(traj, run.start_joints, tangents, t0 + (t1 - t0) * i / n, q, dq);
      kinematics::forwardKinematics(arm, q, data);
      d = std::min(d, grasp::handClearance(grasp::placed(open, data.T_torso_link[int(kinematics::ArmLink::kHand)]),
                                           run.shape));
    }
  }
  return d;
}

/// Stage 6, verify: limits, velocities, exact FCL collision along every keyframe interval (straight and as
/// sent), the held object with the arm while carried. It uses half the planning margin: planning validated
/// states at discrete steps with the full margin, so the robot's continuous motion between them stays clear
/// of the other half.
/// With candidates the target's solid is in `far` (the whole arm) and in `near` (the upper arm and forearm:
/// the final approach; null: the same as far), and the object is carried without it.
TrajectoryCheck verify(const GraspRun& run, const GraspConfig& config, const mapping::ArmCollisionConfig& far,
                       const mapping::ArmCollisionConfig* near, const mapping::ArmCollisionConfig& carry) {
  const auto arm = kinematics::ArmModel::nao(config.side, 4);
  auto halved = [](mapping::ArmCollisionConfig c) {
    c.safety_margin_m *= 0.5;
    return c;
  };
  const mapping::FclArmChecker exact(arm, halved(far), run.map.get());
  std::optional<mapping::FclArmChecker> near_exact;
  if (near) near_exact.emplace(arm, halved(*near), run.map.get());
  mapping::ArmCollisionConfig carry_collision = halved(carry);
  carry_collision.held = run.held;
  carry_collision.hand_solids = run.carry_hand_solids;
  const mapping::FclArmChecker carry_exact(arm, carry_collision, run.map.get());
  return grasp::checkTrajectory(run.trajectory, run.start_joints, arm, exact, config.check.resolution_rad, &carry_exact,
                                near_exact ? &*near_exact : nullptr);
}

}  // namespace

const char* label(WaypointId id) {
  static const char* const kLabels[kNumWaypoints] = {"p0", "p1", "p2", "p3", "p4"};
  return kLabels[int(id)];
}

Result<PerceivedTarget> perceiveTarget(const perception::Cloud& capture, const calibration::Similarity& T_torso_camera,
                                       const perception::PerceptionConfig& config) {
  auto perceived = perception::runPipeline(capture, config);
  if (!perceived.ok()) return Result<PerceivedTarget>::failure(perceived.status(), "perception: " + perceived.message());
  PerceivedTarget t;
  t.perception = std::move(perceived).value();
  const auto& target = t.perception.target;
  t.center_camera = target.center;
  t.center_torso = T_torso_camera.apply(target.center);
  t.centroid_torso = T_torso_camera.apply(target.centroid);
  t.box_torso = boxToTorso(target.box, T_torso_camera);
  t.table = tableSolid(capture, t.perception.plane, T_torso_camera);
  return t;
}

Result<ObstacleMap> buildObstacleMap(const perception::Cloud& capture, const calibration::Similarity& T_torso_camera,
                                     const PerceivedTarget& target, const GraspConfig& config,
                                     const CancelFn& cancel) {
  using R = Result<ObstacleMap>;
  const auto arm = kinematics::ArmModel::nao(config.side, 4);
  const std::string& msrc = config.map_source;
  const mapping::MapConfig& mc = config.map;
  const TableSolid& table = target.table;
  const Vec3 origin = T_torso_camera.translation;
  std::vector<Vec3> points;
  points.reserve(capture.size());
  for (const auto& p : capture.xyz)
    if (p.finite()) points.push_back(T_torso_camera.apply(p.vec()));
  const std::size_t finite = points.size();

  // Settings that would leave the map hollow are refused before any ray is cast: a threshold one capture
  // cannot reach (no voxel occupied at all), a range that cuts off points within the arm's reach.
  if (auto why = occupancyUnreachable(mc, 1, msrc)) return R::failure(Status::kInvalidInput, *why);
  const auto region = mapping::armFieldRegion(arm, config.collision, mc.resolution_m);
  const Vec3 shoulder = arm.shoulderPosition();
  const double reach_r = (region.max_m - shoulder).maxCoeff();
  auto inReach = [&](const Vec3& p) { return (p - shoulder).squaredNorm() <= reach_r * reach_r; };
  if (mc.max_range_m > 0) {
    std::size_t in_reach = 0, cut = 0;
    double farthest = 0;
    for (const Vec3& p : points) {
      if (!inReach(p)) continue;
      ++in_reach;
      const double r = (p - origin).norm();
      if (r > mc.max_range_m) {
        ++cut;
        farthest = std::max(farthest, r);
      }
    }
    if (cut > 0)
      return R::failure(Status::kInvalidInput,
                        msrc + ": max_range_m = " + fmtNumber(mc.max_range_m) + " leaves " + std::to_string(cut) +
                            " of the capture's " + std::to_string(in_reach) +
                            " points within the arm's reach out of the map (they are up to " + fmtNumber(farthest) +
                            " m from the camera): they would not be obstacles; use at least " +
                            fmtNumber(std::ceil(farthest * 100) / 100) + " m, or 0 for no limit");
  }

  // What is left out: the target's box grown by the margin, but never the table band under it; the arm's
  // solids at the capture pose grown by the margin, but only where the capture shows the arm there.
  ObstacleMap m;
  mapping::ExclusionRegions target_region;
  target_region.boxes.push_back(target.box_torso);
  target_region.margin_m = mc.exclude_margin_m;
  const auto capsules = mapping::armCapsules(arm, config.collision, config.start_joints);
  mapping::ExclusionRegions arm_region;
  arm_region.capsules.assign(capsules.begin(), capsules.end());
  arm_region.margin_m = mc.exclude_margin_m;
  // The table top itself is the table solid (its fitted plane, exact, instead of voxels up to a cell above
  // it), so its band's points inside the solid's extent are not inserted; every other point is.
  std::vector<Vec3> kept, above_band;
  kept.reserve(points.size());
  const Pose T_table_torso = table.box.T_torso_box.inverse();
  const Vec3 extent = table.box.half_extents;
  for (const Vec3& p : points) {
    const double h = table.height(p);
    if (h > kTableBandM) {
      above_band.push_back(p);
      continue;
    }
    const Vec3 local = T_table_torso * p;
    if (h >= -kTableBandM && std::abs(local.x()) <= extent.x() && std::abs(local.y()) <= extent.y()) {
      ++m.table_points;
      continue;
    }
    kept.push_back(p);
  }
  std::size_t n_target = 0, n_arm = 0;
  above_band = mapping::excludePoints(above_band, target_region, &n_target);
  std::vector<Vec3> no_arm = mapping::excludePoints(above_band, arm_region, &n_arm);
  m.excluded_target = n_target;
  // The evidence matters only where the arm's solids hold capture points (a depth image of the capture).
  if (n_arm > 0) m.arm = armEvidence(capture, T_torso_camera, {capsules.begin(), capsules.end()});
  else m.arm.summary = "no capture point inside its solids at that pose";
  if (m.arm.confirmed) {
    // The table band's points may lie in the arm's solids too (the arm resting on the table).
    std::size_t n_band = 0;
    kept = mapping::excludePoints(kept, arm_region, &n_band);
    m.excluded_arm = n_arm + n_band;
    above_band = std::move(no_arm);
  } else {
    m.arm_points_kept = n_arm;
  }
  kept.insert(kept.end(), above_band.begin(), above_band.end());
  m.excluded = m.excluded_target + m.excluded_arm;  // the table band is not excluded: the solid stands for it
  if (finite > 0 && double(m.excluded) > kMaxExcludedShare * double(finite))
    return R::failure(Status::kInvalidInput,
                      msrc + ": exclude_margin_m = " + fmtNumber(mc.exclude_margin_m) + " leaves out " +
                          std::to_string(m.excluded) + " of the capture's " + std::to_string(finite) +
                          " points as target or arm (more than " + fmtNumber(100 * kMaxExcludedShare) +
                          " %): the map would lose the scene around them");
  points = std::move(kept);
  m.points = points.size();
  m.map = std::make_shared<mapping::OccupancyMap>(mc);
  const auto est = m.map->estimateInsert(points, origin);
  const std::string what = "map.resolution_m = " + fmtNumber(mc.resolution_m) + " with map.max_range_m = " +
                           fmtNumber(mc.max_range_m);
  const std::string hint = " (coarser map.resolution_m or shorter map.max_range_m; ";
  const double budget = mapping::rayStepBudget();
  if (est.ray_steps > budget)
    return R::failure(Status::kInvalidInput, what + " needs about " + fmtNumber(est.ray_steps) +
                                                 " voxel steps, above the budget of " + fmtNumber(budget) + hint +
                                                 "NAOGRASP_MAX_RAY_STEPS allows more)");
  if (est.bytes() > double(memoryBudgetBytes()))
    return R::failure(Status::kInvalidInput, what + " needs about " + std::to_string(std::llround(est.bytes() / 1e6)) +
                                                 " MB for its cells, above the memory budget of " +
                                                 std::to_string(std::llround(double(memoryBudgetBytes()) / 1e6)) +
                                                 " MB" + hint + "NAOGRASP_MAX_MEMORY_BYTES allows more)");
  if (m.map->insertScan(points, origin, mapping::InsertMethod::kFast, cancel).cancelled)
    return R::failure(Status::kCancelled, "cancelled while mapping");
  // The map must hold what the capture shows above the table near the arm.
  for (const Vec3& p : points) {
    if (!inReach(p) || table.height(p) < kMinObstacleHeightM) continue;
    ++m.above_table;
    if (m.map->isOccupied(p)) ++m.above_table_occupied;
  }
  if (m.above_table > 0 && double(m.above_table_occupied) < kMinOccupiedShare * double(m.above_table))
    return R::failure(Status::kInvalidInput,
                      msrc + ": the map holds only " + std::to_string(m.above_table_occupied) + " of the " +
                          std::to_string(m.above_table) +
                          " capture points above the table within the arm's reach as occupied voxels (prob_hit = " +
                          fmtNumber(mc.prob_hit) + ", occupancy_threshold = " + fmtNumber(mc.occupancy_threshold) +
                          ", resolution_m = " + fmtNumber(mc.resolution_m) + "): obstacles would be missing");
  return m;
}

Result<std::vector<Waypoint>> checkWaypoints(const Vec3& target_center_torso, const GraspConfig& config,
                                             double* reach_distance_m) {
  using R = Result<std::vector<Waypoint>>;
  const auto arm = kinematics::ArmModel::nao(config.side, 4);
  const Vec3 p0 = kinematics::handPosition(arm, config.start_joints);
  const Vec3 p2 = target_center_torso + config.grasp_offset_m;
  const Vec3 p1 = p2 + config.approach_distance_m * config.approach_direction;
  const Vec3 p3 = p2 + Vec3(0, 0, config.lift_height_m);
  const Vec3 p4 = config.place_m;
  std::vector<Waypoint> w = {{label(WaypointId::kStart), p0}, {label(WaypointId::kPreGrasp), p1},
                             {label(WaypointId::kGrasp), p2}, {label(WaypointId::kLift), p3},
                             {label(WaypointId::kPlace), p4}};
  // Exact IK decides reachability; an unreachable waypoint's distance to the reachable set comes from a
  // certified branch and bound (milliseconds): a lower bound, with the nearest reachable point beside it.
  const HandIkMap reach_ik(arm, config.start_joints);
  for (const auto& wp : w) {
    if (reach_ik.reachable(wp.position)) continue;
    const auto d = kinematics::distanceToReachable(arm, wp.position);
    if (wp.label == label(WaypointId::kGrasp) && reach_distance_m) *reach_distance_m = d.lower_bound_m;
    return R::failure(Status::kUnreachable,
                      (wp.label == label(WaypointId::kGrasp) ? "grasp point p2 " : "waypoint " + wp.label + " ") + fmt(wp.position) +
                          " m (torso) is unreachable for the " + kinematics::toString(config.side) + " arm: at least " +
                          fmtNumber(d.lower_bound_m) + " m from its reachable set (nearest reachable point " +
                          fmt(d.nearest_point) + " m, " + fmtNumber(d.upper_bound_m) + " m away)");
  }
  return w;
}

grasp::ObjectShape targetShape(const perception::PerceptionResult& perception, const mapping::Box& box_torso,
                               const Vec3& up, const perception::Cloud& capture,
                               const calibration::Similarity& T_torso_camera) {
  std::vector<Vec3> pts;
  pts.reserve(perception.target.indices.size());
  for (int i : perception.target.indices) pts.push_back(T_torso_camera.apply(capture.xyz[std::size_t(i)].vec()));
  return grasp::fitObjectShape(pts, box_torso, up);
}

namespace {

std::vector<grasp::GraspCandidate> rankedCandidates(const grasp::ObjectShape& shape, const grasp::HandReach& hand,
                                                    const kinematics::ArmModel& arm, const grasp::CandidateParams& cp) {
  auto cands = grasp::generateCandidates(shape, hand, cp);
  grasp::checkCandidates(cands, shape, hand, arm, cp);
  return grasp::rankCandidates(std::move(cands), shape);
}

}  // namespace

std::vector<grasp::GraspCandidate> rankedCandidates(const grasp::ObjectShape& shape, const GraspConfig& config) {
  const grasp::HandReach hand = grasp::handReach(grasp::HandModel::nao(config.side));
  return rankedCandidates(shape, hand, kinematics::ArmModel::nao(config.side, 4),
                          candidateParams(config, *hand.open_solids));
}

Result<GraspRun> runGrasp(const perception::Cloud& capture, const calibration::Similarity& T_torso_camera,
                          const GraspConfig& config_in, const RobotState& current, const CancelFn& cancel) {
  using R = Result<GraspRun>;
  Stopwatch total;
  GraspRun run;
  // The run's own copy: the table found in the capture joins the collision model's solids below.
  GraspConfig config = config_in;
  run.capture_pose_source = current.capture_pose_source;
  Stages stages{run.timing, {}};
  const auto arm = kinematics::ArmModel::nao(config.side, 4);
  run.current_joints_assumed = !current.arm.has_value();
  run.wrist_yaw_assumed = !current.wrist_yaw_rad.has_value();
  run.start_joints = current.arm ? *current.arm : config.start_joints;
  if (run.start_joints.size() != arm.dof() || !arm.withinLimits(run.start_joints, 1e-9))
    return R::failure(Status::kInvalidInput, "current joints are outside the arm's joint limits");

  // 1. Target in the camera frame, then in the torso frame.
  auto target = perceiveTarget(capture, T_torso_camera, config.perception);
  if (!target) return R::failure(target.status(), target.message());
  run.perception = std::move(target->perception);
  run.target_center_camera = target->center_camera;
  run.target_center_torso = target->center_torso;
  run.target_centroid_torso = target->centroid_torso;
  run.target_box_torso = target->box_torso;
  run.table = target->table;
  // The calibration must put the scene where a table in front of the robot can be (whatever made it).
  if (auto why = implausibleScene(run.table, run.target_center_torso, current.calibration_source))
    return R::failure(Status::kInvalidInput, *why);
  // The table plane is an obstacle whatever the map holds (a hollow map, an exclusion cutting into it).
  config.collision.static_boxes.push_back(run.table.box);
  stages.mark("perception");

  // 2. The grasp: the paper's at the object's centre, or candidates from the object's shape (checked without
  // the map: the hand's opening, the arm's approach), and the waypoints of the first to try. Both need only
  // the target, so an unreachable or ungraspable one is reported before any map is built.
  const bool use_candidates = config.grasp.mode == grasp::GraspMode::kCandidates;
  const HandIkMap reach_ik(arm, config.start_joints);
  const grasp::HandModel hand_model = grasp::HandModel::nao(config.side);
  const grasp::HandReach hand = grasp::handReach(hand_model);
  std::vector<std::size_t> order;  // candidates to plan, in rank order
  if (use_candidates) {
    run.shape = targetShape(run.perception, run.target_box_torso, run.table.normal, capture, T_torso_camera);
    const grasp::CandidateParams cp = candidateParams(config, *hand.open_solids);
    run.candidates = rankedCandidates(run.shape, hand, arm, cp);
    for (std::size_t i = 0; i < run.candidates.size() && int(order.size()) < config.grasp.max_attempts; ++i)
      if (run.candidates[i].feasible) order.push_back(i);
    if (order.empty()) {
      // Out of reach from here: where to stand (NAO walks; the Kinect does not move with it).
      // The search checks the candidates at many grid points: at most 8 azimuths and 3 heights there (the run
      // after the walk checks the configured set again).
      grasp::CandidateParams search = cp;
      search.azimuths = std::min(search.azimuths, 8);
      search.heights = std::min(search.heights, 3);
      search.azimuth_snap_window_rad = degToRad(10.0);  // the 8 azimuths are 45 deg apart
      // The start pose after the walk must pass the run's own start check (FCL: the arm's capsules and the
      // open hand's solids grown by the margin) against the known solids and the target as moved: the table
      // comes nearer.
      mapping::ArmCollisionConfig here = config.collision;
      here.static_boxes.push_back(shapeBox(run.shape));  // the target too, an obstacle until the grasp
      here.hand_radius_m = std::min(here.hand_radius_m, kWristCapsuleM);
      here.hand_solids = handSolidsOutsideCapsule(*hand.open_solids, arm, here);
      const bool start_in_limits = arm.withinLimits(config.start_joints);
      grasp::BaseMoveParams move_params;
      move_params.start_clear = [&](const Pose& T_new_old) {
        if (!start_in_limits) return false;
        mapping::ArmCollisionConfig moved = here;
        for (auto& b : moved.static_boxes) b.T_torso_box = T_new_old * b.T_torso_box;
        return mapping::FclArmChecker(arm, moved, nullptr).check(config.start_joints) == mapping::CollisionKind::kNone;
      };
      // A move is taken only when the whole run plans after it: the same capture, the calibration moved
      // with the robot (the world stays where it is), the map and every check as the run after the walk
      // will have them (but for the capture's noise and the walk's error).
      move_params.verify = [&](const Pose& T_new_old) -> std::string {
        GraspConfig after = config_in;
        after.grasp.suggest_moves = false;
        const auto T_move = calibration::Similarity::fromParts(1.0, Mat3(T_new_old.linear()), Vec3(T_new_old.translation()));
        const auto r = runGrasp(capture, T_move * T_torso_camera, after, current, cancel);
        return r.ok() ? std::string() : r.message();
      };
      const auto move = config.grasp.suggest_moves ? grasp::suggestBaseMove(run.shape, hand, arm, search, move_params)
                                                   : grasp::BaseMove{};
      if (move.found && move.needed)
        return R::failure(Status::kUnreachable,
                          "out of reach from here: " + move.naoqi() +
                              " then capture again (the Kinect does not move with the robot: redo the capture and "
                              "the calibration after the walk); " + noCandidateMessage(run, hand, cp));
      std::string message = noCandidateMessage(run, hand, cp);
      if (!move.verify_failure.empty()) message += "; walking does not help: " + move.reason;
      return R::failure(Status::kInvalidInput, message);
    }
    run.reach_distance_m = 0.0;
  } else {
    auto waypoints = checkWaypoints(run.target_center_torso, config, &run.reach_distance_m);
    if (!waypoints) return R::failure(waypoints.status(), waypoints.message());
    run.waypoints = std::move(waypoints).value();
    order.push_back(0);
  }
  stages.mark("reachability");
  // Every later failure still says how far the grasp point is from the reachable set (0: within reach).
  auto reachNote = [&] {
    if (use_candidates) return std::string(" (") + std::to_string(order.size()) + " grasp candidate(s) within reach)";
    return " (grasp point p2 " + fmt(waypoint(run.waypoints, WaypointId::kGrasp).position) + " m is within reach: " +
           fmtNumber(run.reach_distance_m) + " m from the arm's reachable set)";
  };
  const std::string reach_note = reachNote();

  // The start states against everything but the map (self, table, boxes: FCL checks those before the map,
  // so a collision found here is the one the full check reports), before the map is built: a folded arm is
  // refused without mapping the scene.
  auto refuseStart = [&](const mapping::ArmCollisionConfig& collision,
                         const mapping::OccupancyMap* with_map) -> std::optional<R> {
    const mapping::FclArmChecker exact(arm, collision, with_map);
    auto explain = [&](const JointVector& q) {
      if (q.size() != arm.dof() || !arm.withinLimits(q)) return mapping::CollisionKind::kJointLimits;
      return exact.check(q);
    };
    // What the arm meets and whether it only comes within the safety margin (it is there: it cannot be in
    // the table, but the margin stops every motion that starts there).
    auto why = [&](const JointVector& q, mapping::CollisionKind kind) {
      if (kind == mapping::CollisionKind::kJointLimits || kind == mapping::CollisionKind::kSelf)
        return collisionName(kind);
      std::string text = collisionDetail(arm, collision, with_map, &run.table.box,
                                         use_candidates ? &run.target_solid : nullptr, q);
      mapping::ArmCollisionConfig bare = collision;
      bare.safety_margin_m = 0.0;
      if (mapping::FclArmChecker(arm, bare, with_map).check(q) == mapping::CollisionKind::kNone)
        text += "; clear of it without the " + mmText(collision.safety_margin_m) +
                " mm safety margin: move the arm a little away from it before the capture";
      return text;
    };
    const auto start_kind = explain(config.start_joints);
    if (start_kind != mapping::CollisionKind::kNone)
      return R::failure(Status::kInvalidInput, std::string("start configuration is in collision (start_joints_deg: ") +
                                                   why(config.start_joints, start_kind) + ")" + reach_note);
    const auto now_kind = explain(run.start_joints);
    if (now_kind != mapping::CollisionKind::kNone)
      return R::failure(Status::kInvalidInput, std::string("current configuration is in collision (--joints-deg: ") +
                                                   why(run.start_joints, now_kind) + ")" + reach_note);
    return std::nullopt;
  };
  // With candidates the target is an obstacle until the fingers close on it: a solid for the whole arm and
  // the open hand up to the pre-grasp, for the upper arm and forearm on the final approach (the open
  // fingers straddle it there, the hand's own solids are the candidate's).
  mapping::ArmCollisionConfig far_collision = config.collision, near_collision = config.collision,
                              plain_collision = config.collision;
  if (use_candidates) {
    run.target_solid = shapeBox(run.shape);
    far_collision.static_boxes.push_back(run.target_solid);
    near_collision.arm_only_boxes.push_back(run.target_solid);
    // The open hand's digits and palm where they leave the hand capsule (the open thumb reaches about 50 mm
    // from its axis, the fingertips 61 mm ahead of the hand point), fixed in the hand frame, until the fingers
    // close: against the map, the table and the body everywhere, against the target until the final approach
    // (there, held-like, they skip the arm-only target; the open hand's fit round the target is checked on
    // its exact shape instead).
    for (auto* c : {&far_collision, &near_collision, &plain_collision})
      c->hand_radius_m = std::min(c->hand_radius_m, kWristCapsuleM);
    run.open_hand_solids = handSolidsOutsideCapsule(*hand.open_solids, arm, far_collision);
    far_collision.hand_solids = run.open_hand_solids;
    near_collision.hand_solids = run.open_hand_solids;
  }
  if (auto refused = refuseStart(far_collision, nullptr)) return std::move(*refused);

  // 3. Occupancy map from the same capture, without the target and without the arm at its capture state.
  auto obstacles = buildObstacleMap(capture, T_torso_camera, *target, config, cancel);
  if (!obstacles) return R::failure(obstacles.status(), obstacles.message());
  run.map = obstacles->map;
  run.map_points = obstacles->points;
  run.excluded_points = obstacles->excluded;
  run.excluded_target = obstacles->excluded_target;
  run.excluded_arm = obstacles->excluded_arm;
  run.table_points = obstacles->table_points;
  run.arm_points_kept = obstacles->arm_points_kept;
  run.arm_evidence = obstacles->arm;
  run.above_table_points = obstacles->above_table;
  run.above_table_occupied = obstacles->above_table_occupied;
  const auto& map = run.map;
  stages.mark("map");
  if (cancel && cancel()) return R::failure(Status::kCancelled, "cancelled after mapping");

  // 4. The capture-time and the current state must be free (decided by FCL, as ArmStateChecker::explain
  // does, before the distance field is built), then the arm checkers over the map.
  if (auto refused = refuseStart(far_collision, map.get())) return std::move(*refused);
  Phase free_phase(arm, config, far_collision, map, cancel);
  std::optional<Phase> near_storage, plain_storage;
  if (use_candidates) {
    near_storage.emplace(free_phase, near_collision);
    plain_storage.emplace(free_phase, plain_collision);  // carrying: the target moves with the hand
  }
  Phase& near_phase = use_candidates ? *near_storage : free_phase;
  Phase& plain_phase = use_candidates ? *plain_storage : free_phase;
  if (!use_candidates)
    for (WaypointId id : {WaypointId::kPreGrasp, WaypointId::kGrasp}) {
      const auto q = waypointJoints(waypoint(run.waypoints, id), free_phase, reach_ik, "");
      if (!q) return R::failure(q.status(), q.message());
    }
  stages.mark("checker");

  // 5. Segments, per grasp in rank order until one plans. The move from the current joints to p0 in joint
  // space; p0 -> p1 and p3 -> p4 in hand space unless joint space is asked for (a hand-space path whose IK
  // conversion fails is planned again in joint space); with candidates the final approach and the lift in
  // joint space to the candidate's arm pose (its forearm along the approach); from p2 on with the object
  // attached to the hand.
  std::optional<Phase> carry_storage;
  std::string first_failure;
  Status first_status = Status::kOk;
  int planned_attempts = 0;
  for (std::size_t attempt = 0; attempt < order.size(); ++attempt) {
    grasp::GraspCandidate* cand = use_candidates ? &run.candidates[order[attempt]] : nullptr;
    run.segments.clear();
    run.held = {};
    carry_storage.reset();
    ++planned_attempts;
    // One attempt: every failure is its status and message; the loop decides whether to try the next.
    auto tryGrasp = [&]() -> std::optional<R> {
      Rng rng(config.planner.seed);
      JointVector q_pre, q_grasp, q_lift;
      std::optional<SegR> approach;  // candidates: the final approach, made before the move to its start
      if (cand) {
        auto w = candidateWaypoints(*cand, run, config, arm, reach_ik);
        if (!w) return R::failure(w.status(), w.message());
        run.waypoints = std::move(w).value();
        // The candidate's arm pose at the grasp, and the pre-grasp and lift nearest to it.
        q_grasp = cand->approach_joints;
        auto near_pose = [&](const Vec3& p, const char* what) -> Result<JointVector> {
          auto q = kinematics::solvePositionIk(arm, p, q_grasp);
          if (!q) return Result<JointVector>::failure(Status::kUnreachable, std::string(what) + " " + fmt(p) +
                                                                                 " m is out of reach near the grasp pose");
          return q;
        };
        approach = approachSegment(
            label(WaypointId::kPreGrasp), label(WaypointId::kGrasp), cand->pregrasp, cand->grasp_point, q_grasp, arm,
            near_phase, config,
            [&](const JointVector& q) {
              return collisionDetail(arm, near_collision, map.get(), &run.table.box, &run.target_solid, q);
            },
            q_pre, cand->hold_elbow_yaw);
        if (!*approach) return R::failure(approach->status(), approach->message());
        auto ql = near_pose(cand->lift, "lift");
        if (!ql) return R::failure(ql.status(), ql.message());
        q_lift = *ql;
        if (const auto k = free_phase.current().joints->explain(q_pre); k != mapping::CollisionKind::kNone)
          return R::failure(Status::kInvalidInput, "the pre-grasp pose is in collision (" +
                                                       collisionDetail(arm, far_collision, map.get(), &run.table.box,
                                                                       &run.target_solid, q_pre) + ")");
        if (const auto k = near_phase.current().joints->explain(q_grasp); k != mapping::CollisionKind::kNone)
          return R::failure(Status::kInvalidInput, "the grasp pose is in collision (" +
                                                       collisionDetail(arm, near_collision, map.get(), &run.table.box,
                                                                       &run.target_solid, q_grasp) + ")");
      }
      JointVector q_prev = run.start_joints;
      auto add = [&](SegR seg, Stopwatch& sw) -> std::optional<R> {
        // A stop request makes the checkers answer "not valid" (StateChecker::setCancel): whatever a segment
        // reports after one is a consequence of the stop, not of the scene.
        if (cancel && cancel()) return R::failure(Status::kCancelled, "cancelled while planning");
        if (!seg) return R::failure(seg.status(), seg.message());
        seg->length_m = polylineLength(seg->hand_path);
        if (!seg->joints.empty()) q_prev = seg->joints.back();
        seg->time_ms = sw.elapsedMs();
        run.segments.push_back(std::move(seg).value());
        return std::nullopt;
      };
      auto joint = [&](const char* from, const char* to, const JointVector& qb, Phase& ph) -> std::optional<R> {
        Stopwatch sw;
        return add(jointSegment(from, to, q_prev, qb, arm, ph, config, rng, cancel), sw);
      };
      auto leg = [&](WaypointId ia, WaypointId ib, Phase& ph) -> std::optional<R> {
        Stopwatch sw;
        const auto& wa = waypoint(run.waypoints, ia);
        const auto& wb = waypoint(run.waypoints, ib);
        if (config.planner.space == PlanningSpace::kCartesian) {
          auto seg = handSegment(wa.label, wb.label, wa.position, wb.position, q_prev, arm, ph, config, rng, cancel);
          // With candidates a hand path the IK conversion cannot follow, or none found within the budget, is
          // planned again in joint space (no IK continuity to keep there).
          if (!(cand && !seg && (seg.status() == Status::kFailed || seg.status() == Status::kTimeout)))
            return add(std::move(seg), sw);
        }
        const auto qb = waypointJoints(wb, ph, reach_ik, int(ib) >= int(WaypointId::kLift) ? "with the held object " : "");
        if (!qb) return R::failure(qb.status(), qb.message());
        return add(jointSegment(wa.label, wb.label, q_prev, *qb, arm, ph, config, rng, cancel), sw);
      };
      if ((run.start_joints - config.start_joints).cwiseAbs().maxCoeff() > 1e-9)
        if (auto fail = joint("current", label(WaypointId::kStart), config.start_joints, free_phase)) return fail;
      if (cand) {
        // To the candidate's pre-grasp pose in joint space (a hand-space path would end in whichever arm pose
        // its IK continuity gives at p1, not the one whose forearm meets the approach), then the approach.
        if (auto fail = joint(label(WaypointId::kStart), label(WaypointId::kPreGrasp), q_pre, free_phase)) return fail;
        {
          Stopwatch sw;
          if (auto fail = add(std::move(*approach), sw)) return fail;
        }
        // The open hand round the target along the approach as the joints move between the chain's states
        // (0.005 rad steps), on the target's shape.
        const auto& js = run.segments.back().joints;
        std::vector<JointVector> dense(js.begin(), js.begin() + std::min<std::size_t>(js.size(), 1));
        for (std::size_t i = 1; i < js.size(); ++i) {
          const int n = std::max(1, int(std::ceil((js[i] - js[i - 1]).cwiseAbs().maxCoeff() / 0.005)));
          for (int k = 1; k <= n; ++k) dense.push_back(js[i - 1] + (js[i] - js[i - 1]) * (double(k) / n));
        }
        const double fit = grasp::chainClearance(arm, dense, *hand.open_solids, run.shape);
        if (fit < 0.0)
          return R::failure(Status::kInvalidInput, "the open hand meets the object on the final approach (" +
                                                       fmtNumber(std::round(-fit * 1e4) / 10) + " mm inside it)");
      } else {
        if (auto fail = leg(WaypointId::kStart, WaypointId::kPreGrasp, free_phase)) return fail;
        if (auto fail = leg(WaypointId::kPreGrasp, WaypointId::kGrasp, free_phase)) return fail;
      }
      // The object is held from p2 on: its solid, fixed in the hand frame at p2, moves with the hand.
      run.held = heldObject(run, arm, q_prev, cand ? run.target_solid : run.target_box_torso);
      run.carry_hand_solids.clear();
      if (cand)
        if (const auto closed = hand_model.carrySolids(cand->width_m))
          run.carry_hand_solids = handSolidsOutsideCapsule(*closed, arm, plain_collision);
      carry_storage.emplace(plain_phase, run.held, run.carry_hand_solids);
      Phase& carry_phase = *carry_storage;
      const auto grasp_kind = carry_phase.current().joints->explain(q_prev);
      if (grasp_kind != mapping::CollisionKind::kNone)
        return R::failure(Status::kInvalidInput, std::string("the closed hand or the held object's box at the grasp is in collision (") +
                                                     collisionName(grasp_kind) + ")");
      for (WaypointId id : {WaypointId::kLift, WaypointId::kPlace}) {
        const auto q = waypointJoints(waypoint(run.waypoints, id), carry_phase, reach_ik, "with the held object ");
        if (!q) return R::failure(q.status(), q.message());
      }
      if (cand) {
        if (auto fail = joint(label(WaypointId::kGrasp), label(WaypointId::kLift), q_lift, carry_phase)) return fail;
      } else if (auto fail = leg(WaypointId::kGrasp, WaypointId::kLift, carry_phase)) {
        return fail;
      }
      if (auto fail = leg(WaypointId::kLift, WaypointId::kPlace, carry_phase)) return fail;
      return std::nullopt;
    };
    auto failed = tryGrasp();
    if (!failed) {
      if (cand) {
        run.chosen = int(order[attempt]);
        cand->reason.clear();
      }
      break;
    }
    if (!cand || failed->status() == Status::kCancelled) return std::move(*failed);
    cand->planned = true;
    cand->reason = "planning: " + failed->message();
    if (first_failure.empty()) {
      first_failure = failed->message();
      first_status = failed->status();
    }
  }
  if (use_candidates && run.chosen < 0) {
    // Every candidate tried failed: exit 3 when one of them ran out of the planner's budget (a larger budget
    // may find its path; the message names that one), else 2 with the best-ranked one's cause.
    for (std::size_t a = 0; a < std::size_t(planned_attempts) && a < order.size(); ++a) {
      const auto& g = run.candidates[order[a]];
      if (g.reason.find("no collision-free path") != std::string::npos)
        return R::failure(Status::kTimeout, "none of the " + std::to_string(planned_attempts) +
                                                " grasp candidates tried gave a checked motion; " + candidateName(g) +
                                                ": " + g.reason.substr(std::string("planning: ").size()));
    }
    return R::failure(first_status == Status::kFailed ? Status::kInvalidInput : first_status,
                      "none of the " + std::to_string(planned_attempts) +
                          " grasp candidates tried gave a checked motion; the best-ranked (" +
                          candidateName(run.candidates[order[0]]) + "): " + first_failure);
  }
  Phase& carry_phase = *carry_storage;
  stages.mark("planning");

  // 6. Keyframes, timing, wrist and hand.
  run.trajectory = convertAndTime(run, config, current, *free_phase.current().joints, *near_phase.current().joints,
                                  *carry_phase.current().joints);
  run.first_move_checked = !run.current_joints_assumed;
  run.first_move_s = run.trajectory.size() ? run.trajectory.times_s.front() : 0.0;
  run.exact_checks = free_phase.exactChecks() + carry_phase.exactChecks() +
                     (use_candidates ? near_phase.exactChecks() + plain_phase.exactChecks() : 0);
  stages.mark("trajectory");

  // 7. The independent check, and the hand at the grasp point.
  run.check = verify(run, config, far_collision, use_candidates ? &near_collision : nullptr, plain_collision);
  // The open hand round the target on the final approach, as sent, on the target's own shape (the one
  // contact the solids above leave to the grasp): it may not enter it.
  if (use_candidates) {
    run.final_approach_clearance_m = finalApproachClearance(run, arm, *hand.open_solids);
    if (run.check.ok() && run.final_approach_clearance_m < 0.0) {
      run.check.collision_free = false;
      run.check.first_problem = "the open hand enters the target on the final approach (" +
                                fmtNumber(std::round(-run.final_approach_clearance_m * 1e4) / 10) + " mm inside its " +
                                std::string(enumName(run.shape.model)) + ")";
    }
  }
  const Vec3 p2 = waypoint(run.waypoints, WaypointId::kGrasp).position;
  const JointTrajectory& traj = run.trajectory;
  for (std::size_t k = 0; k < traj.size(); ++k)
    if (traj.labels[k] == label(WaypointId::kGrasp)) run.final_hand_error_m = (kinematics::handPosition(arm, traj.joints[k]) - p2).norm();
  // The payload's static torque at every joint along the sent motion while it is carried (and the arm's own
  // weight throughout): above the URDF effort it is refused, the time above the motors' nominal torque is
  // reported.
  {
    std::vector<kinematics::TimedJointState> carried;
    const auto tangents = grasp::sentTangents(traj, run.start_joints);
    JointVector q, dq;
    std::size_t k = 0;  // the keyframe whose interval holds t
    for (double t = 0.0; t <= traj.duration() + 1e-12; t += 0.02) {
      while (k < traj.size() && traj.times_s[k] < t) ++k;
      if (k >= traj.size() || !traj.carrying[k]) continue;
      grasp::interpolate(traj, run.start_joints, tangents, std::min(t, traj.duration()), q, dq);
      carried.push_back({t, q});
    }
    if (!carried.empty()) {
      run.torque = kinematics::payloadTorqueReport(arm, carried, config.grasp.payload_kg);
      run.torque_checked = true;
      if (run.torque.any_exceeds_effort) {
        const int j = run.torque.worst_joint;
        return R::failure(Status::kInvalidInput,
                          "payload " + fmtNumber(config.grasp.payload_kg) + " kg needs " +
                              fmtNumber(std::round(run.torque.peak_abs_torque_Nm[j] * 100) / 100) + " N m at " +
                              arm.jointNames()[std::size_t(j)] + ", limit " +
                              fmtNumber(run.torque.effort_limit_Nm[j]) + " N m (URDF effort; grasp.payload_kg)");
      }
    }
  }
  stages.mark("check");
  run.total_ms = total.elapsedMs();
  if (!run.check.ok())
    return R::failure(Status::kFailed, "independent trajectory check failed: " + run.check.first_problem);
  if (run.final_hand_error_m > config.check.final_tolerance_m)
    return R::failure(Status::kFailed, "hand ends " + fmtNumber(run.final_hand_error_m) +
                                           " m from the grasp point (tolerance " +
                                           fmtNumber(config.check.final_tolerance_m) + " m)");
  return run;
}

}  // namespace naograsp::workflow
