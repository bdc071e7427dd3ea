#include "naograsp/grasp/base_move.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <vector>

#include "naograsp/kinematics/inverse.hpp"

namespace naograsp::grasp {
namespace {

/// Values are kept at the resolution naoqi() prints (1 mm, 1 mrad), so the move checked is the move sent.
double round3(double v) {
  const double r = std::round(v * 1000.0) / 1000.0;
  return r == 0.0 ? 0.0 : r;  // no "-0"
}

std::string mm(double m) { return std::to_string(std::lround(m * 1000.0)); }

/// `v` with 3 decimals, trailing zeros dropped down to `min_decimals`.
std::string trimmed(double v, int min_decimals) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", round3(v));
  std::string s(buf);
  const std::size_t dot = s.find('.');
  while (s.size() > dot + 1 + std::size_t(min_decimals) && s.back() == '0') s.pop_back();
  return s;
}

struct GridMove {
  double dx, dy, dtheta, cost;
};

/// Every point of the grid (steps `step_m`, `turn_rad`) within the ranges, the zero move left out, cheaper
/// than `below` (strictly), sorted by cost, then by less turning; ties keep the generation order.
std::vector<GridMove> gridMoves(const BaseMoveParams& p, double step_m, double turn_rad, double below) {
  const int ni = int(std::floor(p.max_shift_m / step_m + 1e-9));
  const int nk = int(std::floor(p.max_turn_rad / turn_rad + 1e-9));
  std::vector<GridMove> out;
  for (int k = -nk; k <= nk; ++k)
    for (int i = -ni; i <= ni; ++i)
      for (int j = -ni; j <= ni; ++j) {
        if (i == 0 && j == 0 && k == 0) continue;
        GridMove m{round3(i * step_m), round3(j * step_m), round3(k * turn_rad), 0.0};
        m.cost = baseMoveCost(m.dx, m.dy, m.dtheta, p);
        if (m.cost < below) out.push_back(m);
      }
  std::stable_sort(out.begin(), out.end(), [](const GridMove& a, const GridMove& b) {
    if (a.cost != b.cost) return a.cost < b.cost;
    return std::abs(a.dtheta) < std::abs(b.dtheta);
  });
  return out;
}

/// A candidate moved rigidly with its object (generateCandidates uses only the object's frame).
GraspCandidate movedCandidate(const GraspCandidate& g, const Pose& T_new_old) {
  GraspCandidate m = g;
  const Mat3 R = T_new_old.linear();
  m.grasp_point = T_new_old * g.grasp_point;
  m.contact_point = T_new_old * g.contact_point;
  m.pregrasp = T_new_old * g.pregrasp;
  m.lift = T_new_old * g.lift;
  m.approach = R * g.approach;
  m.closing_axis = R * g.closing_axis;
  return m;
}

/// The candidate settings as seen after the move: the known solids (the table) move with the world.
CandidateParams movedParams(const CandidateParams& p, const Pose& T_new_old) {
  CandidateParams m = p;
  for (auto& b : m.known_solids) b.T_torso_box = T_new_old * b.T_torso_box;
  return m;
}

enum class Verdict { kPass, kFail, kHandRejected };

/// The reach tests that need no checkCandidates, cheapest first.
class MarginTester {
 public:
  MarginTester(const kinematics::ArmModel& arm, const CandidateParams& cparams, const BaseMoveParams& params)
      : arm_(arm), cparams_(cparams), params_(params), seed_(arm.clampToLimits(JointVector::Zero(arm.dof()))),
        shoulder_(arm.shoulderPosition()), reach_(arm.maxReach()),
        grasp_ball_(sphere(params.reach_margin_m)), waypoint_ball_(sphere(params.waypoint_margin_m)) {}

  /// The 6 axis points and the 8 cube diagonals at distance r.
  static std::array<Vec3, 14> sphere(double r) {
    std::array<Vec3, 14> out;
    const double d = r / std::sqrt(3.0);
    int n = 0;
    for (int a = 0; a < 3; ++a)
      for (double s : {-1.0, 1.0}) out[std::size_t(n++)] = s * r * Vec3::Unit(a);
    for (int c = 0; c < 8; ++c) out[std::size_t(n++)] = Vec3(c & 1 ? d : -d, c & 2 ? d : -d, c & 4 ? d : -d);
    return out;
  }

  /// Distances from the shoulder against the arm's reach less the margin, then the approach cone's necessary
  /// condition.
  bool cheapPass(const GraspCandidate& g, const char** why) const {
    if ((g.grasp_point - shoulder_).norm() > reach_ - params_.reach_margin_m)
      return fail(why, "grasp point beyond the arm's reach less the margin");
    if ((g.pregrasp - shoulder_).norm() > reach_ - params_.waypoint_margin_m)
      return fail(why, "pre-grasp beyond the arm's reach less the margin");
    if ((g.lift - shoulder_).norm() > reach_ - params_.waypoint_margin_m)
      return fail(why, "lift beyond the arm's reach less the margin");
    if (!approachMayPass(arm_, g.grasp_point, g.approach, cparams_.approach_cone_rad))
      return fail(why, "the forearm cannot meet the approach there");
    return true;
  }

  /// Position IK at the grasp point, the pre-grasp and the lift, then on the margin spheres round them.
  bool ikPass(const GraspCandidate& g, const char** why) const {
    if (!reachable(g.grasp_point)) return fail(why, "grasp point not reached by the position IK");
    if (!reachable(g.pregrasp)) return fail(why, "pre-grasp not reached by the position IK");
    if (!reachable(g.lift)) return fail(why, "lift not reached by the position IK");
    for (const Vec3& o : grasp_ball_)
      if (!reachable(g.grasp_point + o)) return fail(why, "grasp point less than the margin inside the reachable set");
    if (params_.waypoint_margin_m > 0) {
      for (const Vec3& o : waypoint_ball_)
        if (!reachable(g.pregrasp + o)) return fail(why, "pre-grasp less than the margin inside the reachable set");
      for (const Vec3& o : waypoint_ball_)
        if (!reachable(g.lift + o)) return fail(why, "lift less than the margin inside the reachable set");
    }
    return true;
  }

  /// Every test, checkCandidates last (its sweep of the IK family is the expensive part).
  Verdict judge(const GraspCandidate& g, const ObjectShape& shape, const HandReach& hand, const CandidateParams& cparams,
                const char** why) const {
    if (!cheapPass(g, why) || !ikPass(g, why)) return Verdict::kFail;
    std::vector<GraspCandidate> one{g};
    checkCandidates(one, shape, hand, arm_, cparams);
    if (one[0].feasible) return Verdict::kPass;
    if (why) *why = nullptr;
    // The grasp point is reached with margin, so an arm-side rejection carries the joints of its best
    // approach; without them the hand refused it (width, fingers), which no move changes.
    return one[0].approach_joints.size() == 0 ? Verdict::kHandRejected : Verdict::kFail;
  }

 private:
  static bool fail(const char** why, const char* text) {
    if (why) *why = text;
    return false;
  }
  bool reachable(const Vec3& p) const { return kinematics::solvePositionIk(arm_, p, seed_).ok(); }

  const kinematics::ArmModel& arm_;
  const CandidateParams& cparams_;
  const BaseMoveParams& params_;
  JointVector seed_;
  Vec3 shoulder_;
  double reach_;
  std::array<Vec3, 14> grasp_ball_, waypoint_ball_;
};

/// The search state: the candidates generated once at the current stance, and those the hand refuses.
struct Search {
  const ObjectShape& shape;
  const HandReach& hand;
  const kinematics::ArmModel& arm;
  const CandidateParams& cparams;
  const BaseMoveParams& params;
  MarginTester tester;
  std::vector<GraspCandidate> here;
  std::vector<char> hand_rejected;
  int checked = 0;

  /// True when some candidate is reachable with margin after `m` (the transformed candidates).
  bool feasible(const GridMove& m) {
    ++checked;
    const Pose T = baseMoveTransform(m.dx, m.dy, m.dtheta);
    ObjectShape moved = shape;
    moved.T_torso_object = T * shape.T_torso_object;
    if (!objectInFront(moved, params)) return false;
    const CandidateParams cp = movedParams(cparams, T);
    for (std::size_t i = 0; i < here.size(); ++i) {
      if (hand_rejected[i]) continue;
      const GraspCandidate g = movedCandidate(here[i], T);
      const Verdict v = tester.judge(g, moved, hand, cp, nullptr);
      // The arm where it stands must be clear of the known solids after the walk (the table comes nearer).
      if (v == Verdict::kPass) return !params.start_clear || params.start_clear(T);
      if (v == Verdict::kHandRejected) hand_rejected[i] = 1;
    }
    return false;
  }

  /// The re-check at the move's exact value on candidates generated afresh from the moved shape: the best
  /// ranked one that passes, or -1.
  int bestAfter(const GridMove& m) const {
    const Pose T = baseMoveTransform(m.dx, m.dy, m.dtheta);
    ObjectShape moved = shape;
    moved.T_torso_object = T * shape.T_torso_object;
    if (!objectInFront(moved, params)) return -1;
    if (params.start_clear && !params.start_clear(T)) return -1;
    const CandidateParams cp = movedParams(cparams, T);
    std::vector<GraspCandidate> cands = generateCandidates(moved, hand, cp);
    checkCandidates(cands, moved, hand, arm, cp);
    std::vector<GraspCandidate> passing;
    for (const auto& g : cands)
      if (g.feasible && tester.cheapPass(g, nullptr) && tester.ikPass(g, nullptr)) passing.push_back(g);
    if (passing.empty()) return -1;
    return rankCandidates(std::move(passing), moved).front().index;
  }

  bool allHandRejected() const { return std::all_of(hand_rejected.begin(), hand_rejected.end(), [](char c) { return c != 0; }); }
};

}  // namespace

std::string BaseMove::naoqi() const {
  return "ALMotion.moveTo(" + trimmed(dx, 2) + ", " + trimmed(dy, 2) + ", " + trimmed(dtheta, 1) + ")";
}

double baseMoveCost(double dx, double dy, double dtheta, const BaseMoveParams& p) {
  return std::hypot(dx, dy) + p.turn_weight * p.turn_lever_m * std::abs(dtheta);
}

Pose baseMoveTransform(double dx, double dy, double dtheta) {
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(-dtheta, Vec3::UnitZ()).toRotationMatrix();
  T.translation() = -(T.linear() * Vec3(dx, dy, 0.0));
  return T;
}

ObjectShape moveShape(const ObjectShape& shape, double dx, double dy, double dtheta) {
  ObjectShape s = shape;
  s.T_torso_object = baseMoveTransform(dx, dy, dtheta) * shape.T_torso_object;
  return s;
}

bool objectInFront(const ObjectShape& shape, const BaseMoveParams& params) {
  const Vec3 c = shape.center();
  return c.x() > 0.0 && std::abs(std::atan2(c.y(), c.x())) <= params.max_bearing_rad;
}

bool approachMayPass(const kinematics::ArmModel& arm, const Vec3& p, const Vec3& approach, double cone_rad) {
  const Vec3 h = arm.handOffsetFromElbow();  // (L, 0, -HandOffsetZ) in the forearm's frame
  const double L = h.x(), hz = std::abs(h.z());
  const double upper = arm.elbowOffset().norm();
  const double dev = 2.0 * std::sin(0.5 * std::clamp(cone_rad, 0.0, kPi));
  const double d = (p - L * approach - arm.shoulderPosition()).norm();
  return std::abs(d - upper) <= L * dev + hz + 1e-9;
}

bool candidateReachableWithMargin(const GraspCandidate& g, const ObjectShape& shape, const HandReach& hand,
                                  const kinematics::ArmModel& arm, const CandidateParams& cparams,
                                  const BaseMoveParams& params, std::string* why) {
  const MarginTester tester(arm, cparams, params);
  std::vector<GraspCandidate> one{g};
  checkCandidates(one, shape, hand, arm, cparams);
  if (!one[0].feasible) {
    if (why) *why = one[0].reason;
    return false;
  }
  const char* text = nullptr;
  const bool ok = tester.cheapPass(g, &text) && tester.ikPass(g, &text);
  if (why) *why = ok || !text ? "" : text;
  return ok;
}

bool needsBaseMove(const ObjectShape& shape, const HandReach& hand, const kinematics::ArmModel& arm,
                   const CandidateParams& cparams) {
  std::vector<GraspCandidate> cands = generateCandidates(shape, hand, cparams);
  checkCandidates(cands, shape, hand, arm, cparams);
  return std::none_of(cands.begin(), cands.end(), [](const GraspCandidate& g) { return g.feasible; });
}

BaseMove suggestBaseMove(const ObjectShape& shape, const HandReach& hand, const kinematics::ArmModel& arm,
                         const CandidateParams& cparams, const BaseMoveParams& params) {
  BaseMove out;
  // From here: the run's own check decides (no margin: the robot does not walk).
  std::vector<GraspCandidate> here = generateCandidates(shape, hand, cparams);
  {
    std::vector<GraspCandidate> checked = here;
    checkCandidates(checked, shape, hand, arm, cparams);
    if (std::any_of(checked.begin(), checked.end(), [](const GraspCandidate& g) { return g.feasible; })) {
      out.found = true;
      out.needed = false;
      out.candidate = rankCandidates(std::move(checked), shape).front().index;
      return out;
    }
  }
  const double narrowest = narrowestWidth(shape);
  if (narrowest > hand.max_width_m) {
    out.reason = "object " + mm(narrowest) + " mm across its narrowest graspable extent, the hand opens " +
                 mm(hand.max_width_m) + " mm: no base move helps";
    return out;
  }
  if (!(params.coarse_step_m > 0 && params.fine_step_m > 0 && params.coarse_turn_rad > 0 && params.fine_turn_rad > 0 &&
        params.max_shift_m >= 0 && params.max_turn_rad >= 0)) {
    out.reason = "base-move search: grid steps must be > 0 and ranges >= 0";
    return out;
  }
  Search s{shape, hand, arm, cparams, params, MarginTester(arm, cparams, params), here,
           std::vector<char>(here.size(), 0), 0};
  // Width refusals do not depend on where the robot stands.
  for (std::size_t i = 0; i < here.size(); ++i)
    if (here[i].width_m > hand.max_width_m || here[i].width_m < hand.min_width_m) s.hand_rejected[i] = 1;

  // params.verify on move `m` (counted, capped; the first failure kept): true when the run plans after it.
  std::set<std::array<double, 3>> did_not_plan;  // not asked twice
  auto verified = [&](const GridMove& m) {
    if (!params.verify) return true;
    if (did_not_plan.count({m.dx, m.dy, m.dtheta}) || out.verified >= params.max_verifications) return false;
    ++out.verified;
    const std::string why = params.verify(baseMoveTransform(m.dx, m.dy, m.dtheta));
    if (why.empty()) return true;
    did_not_plan.insert({m.dx, m.dy, m.dtheta});
    if (out.verify_failure.empty())
      out.verify_failure = "after a walk of dx " + trimmed(m.dx, 2) + " m, dy " + trimmed(m.dy, 2) + " m, dtheta " +
                           trimmed(m.dtheta, 3) + " rad: " + why;
    return false;
  };
  auto take = [&](const GridMove& m, int best) {
    out.found = true;
    out.dx = m.dx;
    out.dy = m.dy;
    out.dtheta = m.dtheta;
    out.cost = m.cost;
    out.candidate = best;
  };
  // The first point of a cost-ordered list, from index `from`, whose re-check passes (and, with `verify`,
  // that plans); its index in `at` and its candidate in `best`.
  // `verify`: at most `cap` runs in all (out.verified) before giving up.
  auto firstFeasible = [&](const std::vector<GridMove>& moves, std::size_t from, bool verify, std::size_t* at,
                           int* best, int cap = 0) {
    for (std::size_t i = from; i < moves.size(); ++i) {
      const GridMove& m = moves[i];
      if (s.allHandRejected()) return false;
      if (verify && out.verified >= cap) return false;
      if (!s.feasible(m)) continue;
      const int b = s.bestAfter(m);
      if (b < 0) continue;
      if (verify && !verified(m)) continue;
      *at = i;
      *best = b;
      return true;
    }
    return false;
  };
  const double inf = std::numeric_limits<double>::infinity();
  // The coarse grid's cheapest feasible point, then the fine grid only under its cost (searching all of it
  // when the coarse grid has no feasible point took seconds: most points pass the cheap tests and fail in
  // the IK). With params.verify the fine point is planned first and the coarse one only when no cheaper fine
  // point plans (one run saved in the common case); a coarse point that does not plan gives way to the next.
  const auto coarse = gridMoves(params, params.coarse_step_m, params.coarse_turn_rad, inf);
  std::size_t ci = 0, fi = 0;
  int best = -1;
  while (!out.found && firstFeasible(coarse, ci, false, &ci, &best)) {
    const GridMove c = coarse[ci];
    const int c_best = best;
    const auto fine = gridMoves(params, params.fine_step_m, params.fine_turn_rad, c.cost);
    // The cheapest fine point only, then the coarse point itself: the budget goes to coarse points that
    // differ (fine points near one that does not plan rarely do).
    if (firstFeasible(fine, 0, true, &fi, &best, std::min(out.verified + 1, params.max_verifications - 1))) {
      take(fine[fi], best);
    } else if (verified(c)) {
      take(c, c_best);
    } else if (params.verify && out.verified >= params.max_verifications) {
      break;
    }
    ++ci;
  }
  out.moves_checked = s.checked;
  if (out.found) return out;
  if (s.allHandRejected()) {
    out.reason = "no candidate fits the hand";
    for (const auto& g : [&] {
           std::vector<GraspCandidate> c = here;
           checkCandidates(c, shape, hand, arm, cparams);
           return c;
         }())
      if (!g.feasible && !g.reason.empty()) {
        out.reason += " (e.g. " + std::string(toString(g.kind)) + " grasp: " + g.reason + ")";
        break;
      }
    out.reason += ": no base move helps";
    return out;
  }
  char buf[200];
  std::snprintf(buf, sizeof buf,
                "no base move within +-%.2f m and +-%.0f deg brings a candidate within reach with a %.0f mm margin "
                "and the object in front",
                params.max_shift_m, radToDeg(params.max_turn_rad), params.reach_margin_m * 1000.0);
  out.reason = buf;
  if (!out.verify_failure.empty())
    out.reason += " and plans: the " + std::to_string(out.verified) + " cheapest that pass the other checks do not (" +
                  out.verify_failure + ")";
  return out;
}

}  // namespace naograsp::grasp
