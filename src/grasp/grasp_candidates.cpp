#include "naograsp/grasp/grasp_candidates.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>

#include <Eigen/Dense>

#include "naograsp/core/parallel.hpp"
#include "naograsp/grasp/base_move.hpp"
#include "naograsp/grasp/hand_model.hpp"
#include "naograsp/kinematics/dynamics.hpp"
#include "naograsp/kinematics/forward.hpp"
#include "naograsp/kinematics/inverse.hpp"

namespace naograsp::grasp {
namespace {

std::string mm(double m) {
  std::ostringstream s;
  s << std::lround(m * 1000.0);
  return s.str();
}

/// Distance in the plane from `p` (object-frame x, y) to the rectangle's boundary |x| = hx, |y| = hy.
double rectangleBoundaryDistance(double x, double y, double hx, double hy) {
  const double dx = std::abs(x) - hx, dy = std::abs(y) - hy;
  if (dx > 0 || dy > 0) return std::hypot(std::max(dx, 0.0), std::max(dy, 0.0));
  return std::min(-dx, -dy);
}

}  // namespace

HandReach handReach(const HandModel& hand) {
  HandReach r;
  r.max_width_m = hand.maxUsableOpening();
  r.min_width_m = hand.minWidth();
  r.finger_length_m = hand.tip(Digit::kFinger1, 1.0).x();
  r.palm_front_m = hand.palm().T_torso_box.translation().x() + hand.palm().half_extents.x();
  r.grasp_center = [hand](double w) {
    const auto h = hand.closingFor(std::clamp(w, hand.minWidth(), hand.maxUsableOpening()));
    return hand.graspCenter(h ? *h : 1.0);
  };
  r.squeeze_depth = [centre = r.grasp_center](double w) { return centre(w).x(); };
  r.open_solids = hand.approachSolids();
  r.carry_solids = [hand](double w) { return hand.carrySolids(w); };
  return r;
}

double ObjectShape::signedDistance(const Vec3& p) const {
  // R^T (p - t) without forming the inverse; sqrt rather than hypot (no overflow at these scales, and
  // hypot dominated the open hand's clearance checks).
  const Vec3 l = T_torso_object.linear().transpose() * (p - T_torso_object.translation());
  const double hz = 0.5 * size_m.z();
  if (model == Model::kCylinder) {
    const double dr = std::sqrt(l.x() * l.x() + l.y() * l.y()) - radius(), dz = std::abs(l.z()) - hz;
    const double ex = std::max(dr, 0.0), ez = std::max(dz, 0.0);
    return std::sqrt(ex * ex + ez * ez) + std::min(std::max(dr, dz), 0.0);
  }
  const Vec3 q = l.cwiseAbs() - 0.5 * size_m;
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

namespace {

/// handClearance, lowered from `d`: a solid whose bounding sphere keeps it at least `d` from the object
/// (signedDistance is 1-Lipschitz) is skipped, so the answer is min(d, handClearance) exactly.
double handClearanceBelow(const HandSolids& solids, const ObjectShape& shape, double d) {
  for (const auto& c : solids.phalanges) {
    const Vec3 mid = 0.5 * (c.a + c.b);
    if (shape.signedDistance(mid) - 0.5 * (c.b - c.a).norm() - c.radius >= d) continue;
    const int n = std::max(1, int(std::ceil((c.b - c.a).norm() / 0.001)));
    for (int i = 0; i <= n; ++i) d = std::min(d, shape.signedDistance(c.a + (c.b - c.a) * (double(i) / n)) - c.radius);
  }
  const auto& palm = solids.palm;
  if (shape.signedDistance(palm.T_torso_box.translation()) - palm.half_extents.norm() >= d) return d;
  constexpr int kGrid = 6;
  for (int axis = 0; axis < 3; ++axis)
    for (int side : {-1, 1})
      for (int i = 0; i < kGrid; ++i)
        for (int j = 0; j < kGrid; ++j) {
          Vec3 l;
          l[axis] = side * palm.half_extents[axis];
          l[(axis + 1) % 3] = palm.half_extents[(axis + 1) % 3] * (2.0 * i / (kGrid - 1) - 1.0);
          l[(axis + 2) % 3] = palm.half_extents[(axis + 2) % 3] * (2.0 * j / (kGrid - 1) - 1.0);
          d = std::min(d, shape.signedDistance(palm.T_torso_box * l));
        }
  return d;
}

}  // namespace

double handClearance(const HandSolids& solids, const ObjectShape& shape) {
  return handClearanceBelow(solids, shape, std::numeric_limits<double>::infinity());
}

const char* toString(GraspCandidate::Kind k) { return enumName(k); }

double ObjectShape::widthAcross(const Vec3& u) const {
  if (model == Model::kCylinder) return size_m.x();
  const Mat3 R = T_torso_object.linear();
  return std::abs(u.dot(R.col(0))) * size_m.x() + std::abs(u.dot(R.col(1))) * size_m.y();
}

double narrowestWidth(const ObjectShape& shape) {
  return shape.model == ObjectShape::Model::kCylinder ? shape.size_m.x() : std::min(shape.size_m.x(), shape.size_m.y());
}

ObjectShape fitObjectShape(const std::vector<Vec3>& points_torso, const mapping::Box& box_torso, const Vec3& up_in) {
  ObjectShape s;
  const Vec3 up = up_in.normalized();
  // The box's frame with z turned to `up` (perception's third axis is the plane normal).
  const Mat3 Rb = box_torso.T_torso_box.linear();
  int k_up = 0;
  for (int k = 1; k < 3; ++k)
    if (std::abs(Rb.col(k).dot(up)) > std::abs(Rb.col(k_up).dot(up))) k_up = k;
  const int kx = (k_up + 1) % 3, ky = (k_up + 2) % 3;
  Vec3 x = Rb.col(kx) - up * up.dot(Rb.col(kx));
  x.normalize();
  const Vec3 y = up.cross(x);
  Mat3 R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = up;
  const Vec3 c = box_torso.T_torso_box.translation();
  const Vec3 he(box_torso.half_extents[kx], box_torso.half_extents[ky], box_torso.half_extents[k_up]);
  s.T_torso_object = Pose::Identity();
  s.T_torso_object.linear() = R;
  s.T_torso_object.translation() = c;
  s.size_m = 2.0 * he;
  s.model = ObjectShape::Model::kBox;
  // Top view: the points in the object frame's x-y plane.
  std::vector<Eigen::Vector2d> xy;
  xy.reserve(points_torso.size());
  // The sides only: points of the top face (seen from above) lie inside the circle and pull it in.
  for (const Vec3& p : points_torso) {
    const Vec3 l = R.transpose() * (p - c);
    if (he.z() > 0.02 && l.z() > he.z() - 0.015) continue;
    xy.emplace_back(l.x(), l.y());
  }
  if (xy.size() < 10) {
    s.reason = "box: too few points (" + std::to_string(xy.size()) + ") to fit a cylinder";
    return s;
  }
  double sb = 0;
  for (const auto& q : xy) {
    const double d = rectangleBoundaryDistance(q.x(), q.y(), he.x(), he.y());
    sb += d * d;
  }
  s.rms_box_m = std::sqrt(sb / double(xy.size()));
  // Algebraic (Kasa) circle fit: x^2 + y^2 + D x + E y + F = 0, least squares.
  Eigen::MatrixXd A(xy.size(), 3);
  Eigen::VectorXd b(xy.size());
  for (std::size_t i = 0; i < xy.size(); ++i) {
    A(Eigen::Index(i), 0) = xy[i].x();
    A(Eigen::Index(i), 1) = xy[i].y();
    A(Eigen::Index(i), 2) = 1.0;
    b[Eigen::Index(i)] = -(xy[i].squaredNorm());
  }
  const Eigen::Vector3d sol = A.colPivHouseholderQr().solve(b);
  Eigen::Vector2d cc(-0.5 * sol[0], -0.5 * sol[1]);
  const double r2 = cc.squaredNorm() - sol[2];
  if (!(r2 > 0) || !std::isfinite(r2)) {
    s.reason = "box: no circle fits the points seen from above";
    return s;
  }
  double r = std::sqrt(r2);
  // Gauss-Newton on the geometric distances: the algebraic fit shrinks a circle seen over half its arc.
  Eigen::Vector2d cc_g = cc;
  for (int it = 0; it < 20; ++it) {
    Eigen::Matrix3d JtJ = Eigen::Matrix3d::Zero();
    Eigen::Vector3d Jtr = Eigen::Vector3d::Zero();
    for (const auto& q : xy) {
      const Eigen::Vector2d d = q - cc_g;
      const double n = d.norm();
      if (n < 1e-12) continue;
      const Eigen::Vector3d J(-d.x() / n, -d.y() / n, -1.0);
      const double res = n - r;
      JtJ += J * J.transpose();
      Jtr += J * res;
    }
    const Eigen::Vector3d step = JtJ.ldlt().solve(-Jtr);
    if (!step.allFinite()) break;
    cc_g += step.head<2>();
    r += step[2];
    if (step.norm() < 1e-9) break;
  }
  if (r > 0 && std::isfinite(r) && cc_g.allFinite()) cc = cc_g;
  else r = std::sqrt(r2);
  double sc = 0;
  for (const auto& q : xy) {
    const double d = (q - cc).norm() - r;
    sc += d * d;
  }
  s.rms_cylinder_m = std::sqrt(sc / double(xy.size()));
  const bool inside = std::abs(cc.x()) <= he.x() && std::abs(cc.y()) <= he.y() && r <= 1.25 * std::max(he.x(), he.y());
  const std::string figures = "rms " + mm(s.rms_cylinder_m) + " mm to the circle (r " + mm(r) + " mm), " +
                              mm(s.rms_box_m) + " mm to the box's sides";
  if (inside && s.rms_cylinder_m <= kCylinderRmsShare * s.rms_box_m) {
    s.model = ObjectShape::Model::kCylinder;
    s.T_torso_object.translation() = c + R * Vec3(cc.x(), cc.y(), 0.0);
    s.size_m = Vec3(2 * r, 2 * r, 2 * he.z());
    s.reason = "cylinder: " + figures;
  } else {
    s.reason = std::string("box: ") + figures + (inside ? "" : "; the circle leaves the box's footprint");
  }
  return s;
}

namespace {

/// A side (horizontal) or oblique (45 deg down) candidate from object-frame azimuth `a` (from the axis to
/// the hand) at height `z` above the bottom, closing horizontally across the axis; no pre-grasp or lift yet.
GraspCandidate sideCandidate(const ObjectShape& shape, const HandReach& hand, bool oblique, double a, double z) {
  const Mat3 R = shape.T_torso_object.linear();
  const Vec3 up = R.col(2);
  const double h = shape.height();
  const Vec3 bottom = shape.center() - 0.5 * h * up;
  const double el = oblique ? M_PI / 4 : 0.0;
  const Vec3 out_dir = std::cos(a) * R.col(0) + std::sin(a) * R.col(1);
  GraspCandidate g;
  g.kind = oblique ? GraspCandidate::Kind::kOblique : GraspCandidate::Kind::kSide;
  g.approach = -(std::cos(el) * out_dir + std::sin(el) * up);
  g.closing_axis = up.cross(out_dir).normalized();
  g.azimuth_rad = a;
  g.height_m = z;
  // The fingers squeeze at the object's axis; the palm must stay clear of the surface where the approach
  // line leaves the object (its side, or for an oblique grasp possibly its top).
  g.contact_point = bottom + z * up;
  g.width_m = shape.widthAcross(g.closing_axis);
  const double side_exit = 0.5 * shape.widthAcross(out_dir) / std::cos(el);
  const double exit = oblique ? std::min(side_exit, (h - z) / std::sin(el)) : side_exit;
  const double back = std::max(hand.squeezeDepth(g.width_m), exit + hand.palm_front_m + hand.palm_clearance_m);
  g.grasp_point = g.contact_point - g.approach * back;
  g.surface_distance_m = back - exit;
  return g;
}

/// The generated pre-grasp (back along the approach) and lift (up the object's axis) of `g`.
void setPregraspAndLift(GraspCandidate& g, const ObjectShape& shape, const CandidateParams& p) {
  g.pregrasp = g.grasp_point - p.approach_distance_m * g.approach;
  g.lift = g.grasp_point + p.lift_height_m * shape.up();
}

}  // namespace

std::vector<GraspCandidate> generateCandidates(const ObjectShape& shape, const HandReach& hand,
                                               const CandidateParams& p) {
  std::vector<GraspCandidate> out;
  const Mat3 R = shape.T_torso_object.linear();
  const Vec3 up = R.col(2), c = shape.center();
  const double h = shape.height();
  const Vec3 bottom = c - 0.5 * h * up;
  const int n_az = std::max(1, p.azimuths);
  auto finish = [&](GraspCandidate g) {
    g.index = int(out.size());
    setPregraspAndLift(g, shape, p);
    out.push_back(g);
  };
  // Top grasps: down the object's axis, the hand point top_depth below the top, closing across.
  {
    const int n_axes = shape.model == ObjectShape::Model::kBox ? 2 : std::max(1, n_az / 2);
    for (int i = 0; i < n_axes; ++i) {
      const double a = shape.model == ObjectShape::Model::kBox ? i * M_PI / 2 : i * M_PI / n_axes;
      GraspCandidate g;
      g.kind = GraspCandidate::Kind::kTop;
      g.closing_axis = std::cos(a) * R.col(0) + std::sin(a) * R.col(1);
      g.approach = -up;
      g.azimuth_rad = a;
      // The palm clear of the top; the fingers squeeze the top part of the sides (not below the bottom
      // clearance).
      g.width_m = shape.widthAcross(g.closing_axis);
      g.grasp_point = bottom + (h + hand.palm_front_m + hand.palm_clearance_m) * up;
      const double squeeze = h + hand.palm_front_m + hand.palm_clearance_m - hand.squeezeDepth(g.width_m);
      g.contact_point = bottom + std::clamp(squeeze, std::min(p.bottom_clearance_m, h), h) * up;
      g.surface_distance_m = hand.palm_front_m + hand.palm_clearance_m;
      g.height_m = (g.contact_point - bottom).dot(up);
      finish(g);
    }
  }
  // Side grasps (horizontal) and oblique ones (45 deg down): toward the axis from n_az directions, at
  // `heights` heights, closing horizontally across the axis.
  const int n_h = std::max(1, p.heights);
  const double lo = std::min(p.bottom_clearance_m, 0.5 * h), hi = std::max(lo, h - 0.01);
  for (const bool oblique : {false, true}) {
    if (oblique && !p.oblique) break;
    for (int j = 0; j < n_h; ++j) {
      const double z = n_h == 1 ? 0.5 * (lo + hi) : lo + (hi - lo) * j / (n_h - 1);
      for (int i = 0; i < n_az; ++i) finish(sideCandidate(shape, hand, oblique, 2 * M_PI * i / n_az, z));
    }
  }
  return out;
}

double armClearance(const kinematics::ArmModel& arm, const mapping::ArmCollisionConfig& geometry, const JointVector& q,
                    const std::vector<mapping::Box>& solids, int* part) {
  double d = std::numeric_limits<double>::infinity();
  if (solids.empty()) return d;
  const auto caps = mapping::armCapsules(arm, geometry, q);
  for (int k = 0; k < mapping::kNumArmParts; ++k) {
    const auto& c = caps[std::size_t(k)];
    const int n = std::max(1, int(std::ceil((c.b - c.a).norm() / 0.002)));
    for (int i = 0; i <= n; ++i) {
      const Vec3 x = c.a + (c.b - c.a) * (double(i) / n);
      for (const auto& b : solids) {
        const double e = mapping::distancePointBox(x, b) - c.radius;
        if (e < d) {
          d = e;
          if (part) *part = k;
        }
      }
    }
  }
  return d;
}

namespace {

/// The rejection of an open hand that comes within `f` (m) of the object, `where` it was measured.
std::string misfitReason(double width_m, double f, double clearance_m, const char* where) {
  return "the open hand does not fit round the object " + mm(width_m) + " mm across: " + where +
         "its digits or palm come " + (f < 0 ? mm(-f) + " mm inside it" : "within " + mm(f) + " mm of it") +
         " (clearance " + mm(clearance_m) + " mm)";
}

/// The rejection of an arm whose capsule `part` goes `depth_m` into a known solid `where`.
std::string knownSolidReason(const char* where, int part, double depth_m) {
  static const char* const kPart[] = {"upper arm", "forearm", "wrist and hand", "open hand's digits or palm",
                                      "closed hand's digits or palm"};
  return std::string("the arm meets a known solid (the table) ") + where + ": its " + kPart[part] + " " + mm(depth_m) +
         " mm deep";
}

/// checkCandidates for one candidate (see there); `deeper` says whether a rejection may be helped by the hand
/// point farther out (set false for rejections no depth changes: width, the fingers' reach).
void checkOne(GraspCandidate& g, const ObjectShape& shape, const HandReach& hand, const kinematics::ArmModel& arm,
              const CandidateParams& params, kinematics::ArmData& data, bool& deeper) {
  std::array<JointVector, 4> sols;
  const double lo = arm.lowerLimits()[2], hi = arm.upperLimits()[2];
  const double wrist = 0.0;  // the run holds the wrist yaw at 0: the hand's z must meet the closing axis
  deeper = false;
  g.feasible = true;
  g.reason.clear();
  g.approach_joints = JointVector();
  if (g.width_m > hand.max_width_m) {
    g.feasible = false;
    g.reason = "object " + mm(g.width_m) + " mm across the closing axis, the hand opens " + mm(hand.max_width_m) + " mm";
    return;
  }
  if (g.width_m < hand.min_width_m) {
    g.feasible = false;
    g.reason = "object " + mm(g.width_m) + " mm across, below the " + mm(hand.min_width_m) + " mm the fingers hold";
    return;
  }
  // The fingers must reach from the hand point to where they close (the object's axis for a side grasp).
  const double needed = (g.contact_point - g.grasp_point).dot(g.approach) + hand.tip_margin_m;
  if (needed > hand.finger_length_m + 1e-9) {
    g.feasible = false;
    g.reason = "the fingers (" + mm(hand.finger_length_m) + " mm) do not reach round the object: " + mm(needed) +
               " mm from the palm to beyond its axis";
    return;
  }
  // Beyond the arm's reach (and the hand point's offset from the wrist): no IK solution; skip the sweep. The
  // hand point farther out helps only where that brings it nearer the shoulder.
  const double beyond = (g.grasp_point - arm.shoulderPosition()).norm() - arm.maxReach();
  if (beyond > 1e-9) {
    deeper = g.kind != GraspCandidate::Kind::kTop && g.approach.dot(g.grasp_point - arm.shoulderPosition()) > 0;
    g.feasible = false;
    g.reason = "grasp point out of the arm's reach";
    g.approach_error_rad = M_PI;
    return;
  }
  // A necessary condition first (base_move.hpp): where the elbow cannot be placed for a forearm within the
  // cone, no sweep is needed.
  if (!approachMayPass(arm, g.grasp_point, g.approach, params.approach_cone_rad)) {
    g.feasible = false;
    g.approach_error_rad = M_PI;
    g.reason = "the arm cannot approach from there: no elbow position gives a forearm within the cone (" +
               std::to_string(std::lround(params.approach_cone_rad * 180 / M_PI)) + " deg)";
    return;
  }
  // The forearm (hand x axis) over the position-IK family at the grasp point, elbow yaw swept. `sign`
  // 0: the closing axis either way round; +-1: the hand's z along sign * closing_axis (the thumb's side
  // kept once the hand point was placed for it).
  double best = M_PI;
  bool any = false;
  Pose best_hand = Pose::Identity();
  auto sweep = [&](const Vec3& point, int sign) {
    best = M_PI;
    any = false;
    double best_yaw = lo;
    auto at = [&](double yaw) {
      const int n = kinematics::positionIkAtElbowYaw(arm, point, yaw, wrist, sols);
      for (int s = 0; s < n; ++s) {
        if (!arm.withinLimits(sols[std::size_t(s)], 1e-9)) continue;
        kinematics::forwardKinematics(arm, sols[std::size_t(s)], data);
        const Pose& H = data.T_torso_link[int(kinematics::ArmLink::kHand)];
        if ((H.translation() - point).norm() > 1e-6) continue;
        any = true;
        const double zc = H.linear().col(2).dot(g.closing_axis);
        const double err = std::max(std::acos(std::clamp(H.linear().col(0).dot(g.approach), -1.0, 1.0)),
                                    std::acos(std::clamp(sign == 0 ? std::abs(zc) : sign * zc, -1.0, 1.0)));
        if (err < best) {
          best = err;
          best_yaw = yaw;
          best_hand = H;
          g.approach_joints = sols[std::size_t(s)];
        }
      }
    };
    // A coarse sweep of the elbow yaw (about 4 deg steps), then a fine one (0.27 deg) round the best sample:
    // the alignment varies smoothly along each branch.
    constexpr int kCoarse = 60, kFine = 30;
    const double step = (hi - lo) / kCoarse;
    for (int k = 0; k <= kCoarse; ++k) at(lo + step * k);
    if (any) {
      const double c = best_yaw;
      for (int k = -kFine / 2; k <= kFine / 2; ++k) at(std::clamp(c + step * k / (kFine / 2.0), lo, hi));
    }
  };
  sweep(g.grasp_point, 0);
  // The object's axis goes where the hand holds an object of this width: graspCenter's offset along the
  // hand's z (the closing axis; the fingers sit above the hand point, the thumb below), which turns with
  // the arm's solution: the hand point moves and the sweep is repeated, the thumb's side kept.
  const Vec3 gc = hand.graspCenter(g.width_m);
  if (any && best <= params.approach_cone_rad && std::abs(gc.z()) > 1e-9) {
    // Fixed-point steps at the chosen solution's elbow yaw (the nearest branch each time), so the hand turns
    // only as much as the small move of its point makes it: the offset converges to well under a millimetre.
    // The object's axis point (contact_point) goes to (depth, 0, graspCenter's z) in the hand frame, the depth
    // the generator chose along the approach: so it sits between the digits however the forearm deviates
    // from the nominal approach within the cone.
    const double depth = (g.contact_point - g.grasp_point).dot(g.approach);
    const int sign = best_hand.linear().col(2).dot(g.closing_axis) >= 0 ? 1 : -1;
    const double yaw = g.approach_joints[2];
    bool ok = true;
    for (int it = 0; it < 6 && ok; ++it) {
      const Vec3 point = g.contact_point - best_hand.linear() * Vec3(depth, 0.0, gc.z());
      const int n = kinematics::positionIkAtElbowYaw(arm, point, yaw, wrist, sols);
      double nearest = std::numeric_limits<double>::infinity();
      JointVector q_best;
      for (int k = 0; k < n; ++k) {
        const JointVector& q = sols[std::size_t(k)];
        if (!arm.withinLimits(q, 1e-9)) continue;
        const double dq = (q - g.approach_joints).cwiseAbs().maxCoeff();
        if (dq < nearest) {
          nearest = dq;
          q_best = q;
        }
      }
      if (!std::isfinite(nearest)) {
        ok = false;
        break;
      }
      kinematics::forwardKinematics(arm, q_best, data);
      best_hand = data.T_torso_link[int(kinematics::ArmLink::kHand)];
      g.approach_joints = arm.clampToLimits(q_best);
      g.lift += point - g.grasp_point;
      g.grasp_point = point;
    }
    if (ok) {
      const double zc = sign * best_hand.linear().col(2).dot(g.closing_axis);
      best = std::max(std::acos(std::clamp(best_hand.linear().col(0).dot(g.approach), -1.0, 1.0)),
                      std::acos(std::clamp(zc, -1.0, 1.0)));
    } else {
      any = false;  // the point that puts the object between the digits is out of reach at that swivel
    }
  }
  g.approach_error_rad = best;
  if (!any) {
    g.feasible = false;
    g.reason = "grasp point out of the arm's reach";
    return;
  }
  if (best > params.approach_cone_rad) {
    g.feasible = false;
    g.reason = "the arm cannot approach from there: its forearm and closing axis come within " +
               std::to_string(std::lround(best * 180 / M_PI)) + " deg of the approach at best (cone " +
               std::to_string(std::lround(params.approach_cone_rad * 180 / M_PI)) + " deg)";
    return;
  }
  // The arm's capsules clear of the known solids (the table): at a state of the approach, the grasp or the
  // lift.
  const bool solids = params.arm_geometry && !params.known_solids.empty();
  // The hand's boxes `boxes` (hand frame; the open hand's, or the closed hand's at the grasp and the lift),
  // grown by the margin, against `against`: the largest overlap (m; <= 0 clear).
  const double grow = params.arm_geometry ? params.arm_geometry->safety_margin_m : 0.0;
  auto boxesOverlap = [&](const JointVector& q, const std::vector<mapping::Box>& boxes,
                          const std::vector<mapping::Box>& against) {
    double worst = -std::numeric_limits<double>::infinity();
    if (boxes.empty() || against.empty()) return worst;
    kinematics::forwardKinematics(arm, q, data);
    const Pose& H = data.T_torso_link[int(kinematics::ArmLink::kHand)];
    for (const auto& b : boxes) {
      const mapping::Box placed_box{H * b.T_torso_box, b.half_extents + Vec3::Constant(grow)};
      for (const auto& s : against) worst = std::max(worst, mapping::boxOverlap(placed_box, s));
    }
    return worst;
  };
  // The closed hand's boxes, made when first needed (most candidates are refused before).
  std::optional<std::vector<mapping::Box>> closed_boxes;
  auto closedBoxes = [&]() -> const std::vector<mapping::Box>& {
    if (!closed_boxes) {
      closed_boxes.emplace();
      if (hand.carry_solids)
        if (const auto closed = hand.carry_solids(g.width_m)) *closed_boxes = boundingBoxes(*closed);
    }
    return *closed_boxes;
  };
  // The arm's capsules, then the hand's boxes (`open`: the open hand's; else the closed hand's).
  auto armMeets = [&](const JointVector& q, double* depth_m, int* part, bool open = true) {
    if (!solids) return false;
    const double d = armClearance(arm, *params.arm_geometry, q, params.known_solids, part);
    if (d < 0) {
      *depth_m = std::max(*depth_m, -d);
      return true;
    }
    const double o = boxesOverlap(q, open ? params.open_hand_boxes : closedBoxes(), params.known_solids);
    if (o <= 0) return false;
    *depth_m = std::max(*depth_m, o);
    *part = open ? 3 : 4;
    return true;
  };
  // From here a rejection (the arm at a known solid, the open hand's fit, the pre-grasp, the lift) may be
  // helped by the hand point farther out; the approach's alignment hardly changes with it.
  deeper = g.kind != GraspCandidate::Kind::kTop;
  double solid_depth = 0.0;
  int solid_part = 0;
  if (armMeets(g.approach_joints, &solid_depth, &solid_part) ||
      armMeets(g.approach_joints, &solid_depth, &solid_part, false)) {
    g.feasible = false;
    g.reason = knownSolidReason("at the grasp", solid_part, solid_depth);
    return;
  }
  // The open hand round the object at the grasp itself (the last state of every approach below): a cheap
  // test that spares the approach chains of a hand that does not fit.
  if (hand.open_solids) {
    const double f = handClearance(placed(*hand.open_solids, best_hand), shape);
    if (f < params.open_hand_clearance_m) {
      g.feasible = false;
      g.reason = misfitReason(g.width_m, f, params.open_hand_clearance_m, "at the grasp ");
      return;
    }
  }
  // The pre-grasp and the lift must be reachable near that pose (the run plans to them from it). Near
  // the shoulder the arm cannot fold back far enough for the full approach distance: it is shortened to
  // 3/4 and 1/2 (never below 2 cm) before the candidate is dropped.
  bool pre_ok = false, reachable = false, blocked = false, pre_at_target = false;
  const mapping::Box target_box{shape.T_torso_object, 0.5 * shape.size_m};
  double fit = -std::numeric_limits<double>::infinity();
  // A pre-grasp is taken when the arm reaches it and follows the straight approach from it to the grasp
  // as the run does (approachChain) with the open hand clear of the object all the way and the arm clear of
  // the known solids.
  auto tryChain = [&](const Vec3& pre, bool hold) {
    const auto chain = approachChain(arm, pre, g.grasp_point, g.approach_joints, 0.002, 0.2, hold);
    if (chain.empty()) return false;
    reachable = true;
    const double f = hand.open_solids ? chainClearance(arm, chain, *hand.open_solids, shape)
                                      : std::numeric_limits<double>::infinity();
    fit = std::max(fit, f);
    if (f < params.open_hand_clearance_m) return false;
    for (const auto& q : chain)
      if (armMeets(q, &solid_depth, &solid_part)) {
        blocked = true;
        return false;
      }
    // Up to the pre-grasp the object is an obstacle as its box, for the open hand grown by the margin.
    if (boxesOverlap(chain.front(), params.open_hand_boxes, {target_box}) > 0) {
      pre_at_target = true;
      return false;
    }
    g.pregrasp = pre;
    g.hold_elbow_yaw = hold;
    return true;
  };
  // The hand kept as near the grasp's orientation as the arm allows, else the elbow yaw held.
  auto tryPre = [&](const Vec3& pre) {
    if (!kinematics::solvePositionIk(arm, pre, g.approach_joints)) return false;
    return tryChain(pre, false) || tryChain(pre, true);
  };
  // The open fingers reach finger_length_m ahead of the hand point: at the pre-grasp their tips must be
  // tip_clearance_m short of the object's near surface.
  const double d_min = hand.finger_length_m - g.surface_distance_m + params.tip_clearance_m;
  // First with the fingertips short of the object, then (straddling_pregrasp) past its near surface.
  double tried[6];
  int n_tried = 0;
  for (int pass = 0; pass < (params.straddling_pregrasp ? 2 : 1) && !pre_ok; ++pass)
    for (double f : {1.0, 0.75, 0.5}) {
      const double d = pass == 0 ? std::max(f * params.approach_distance_m, d_min) : f * params.approach_distance_m;
      if (f < 1.0 && d < 0.02) break;
      if (std::find(tried, tried + n_tried, d) != tried + n_tried) continue;
      tried[n_tried++] = d;
      // Backing off along the hand's own x (the open fingers slide along themselves, not across).
      if ((pre_ok = tryPre(g.grasp_point - d * best_hand.linear().col(0)))) break;
    }
  // A side grasp may also come down from above the object's top (the open fingers straddle it, the
  // closing axis horizontal): where backing off along the approach would fold the arm too far.
  if (!pre_ok && g.kind == GraspCandidate::Kind::kSide) {
    const Vec3 up = shape.up();
    const double over_top = shape.height() - g.height_m + 0.03;
    // Up and back at 30 and 60 deg in the plane of the hand's x and the object's axis (the fingers slide
    // along the object, the tips clear of it behind its near surface or above its top), then straight down
    // from above.
    const Vec3 x = best_hand.linear().col(0);
    Vec3 v_up = up - x * x.dot(up);
    if (v_up.norm() > 0.5) {
      v_up.normalize();
      const double back = std::max(params.approach_distance_m, d_min);
      for (double th : {M_PI / 6, M_PI / 3}) {
        const double d = std::min(back / std::cos(th), over_top / std::sin(th));
        if ((pre_ok = tryPre(g.grasp_point + d * (std::sin(th) * v_up - std::cos(th) * x)))) break;
      }
    }
    if (!pre_ok && (pre_ok = tryPre(g.grasp_point + up * over_top))) g.from_above = true;
  }
  if (!pre_ok && !reachable) {
    g.feasible = false;
    g.reason = "pre-grasp point out of the arm's reach (also at half the approach distance)";
  } else if (!pre_ok && blocked) {
    g.feasible = false;
    g.reason = knownSolidReason("on the final approach", solid_part, solid_depth);
  } else if (!pre_ok && pre_at_target) {
    g.feasible = false;
    g.reason = "at the pre-grasp the open hand comes within " + mm(grow) + " mm of the object's box";
  } else if (!pre_ok) {
    g.feasible = false;
    g.reason = misfitReason(g.width_m, fit, params.open_hand_clearance_m, "");
  } else {
    const auto q_lift = kinematics::solvePositionIk(arm, g.lift, g.approach_joints);
    if (!q_lift) {
      g.feasible = false;
      g.reason = "lift point out of the arm's reach";
    } else if (armMeets(q_lift.value(), &solid_depth, &solid_part, false)) {
      g.feasible = false;
      g.reason = knownSolidReason("at the lift", solid_part, solid_depth);
    } else if (params.payload_kg >= 0) {
      // The payload's static torque at the grasp and the lift within every joint's URDF effort.
      const JointVector effort = kinematics::effortLimits(arm);
      auto tooHeavy = [&](const JointVector& q, const char* where) {
        const JointVector tau = kinematics::gravityTorques(arm, q, params.payload_kg);
        for (int j = 0; j < arm.dof(); ++j)
          if (std::abs(tau[j]) > effort[j]) {
            std::ostringstream r;
            r << "payload " << params.payload_kg << " kg needs " << std::lround(std::abs(tau[j]) * 100) / 100.0
              << " N m at " << arm.jointNames()[std::size_t(j)] << " " << where << ", limit " << effort[j]
              << " N m (URDF effort)";
            g.reason = r.str();
            return true;
          }
        return false;
      };
      if (tooHeavy(g.approach_joints, "at the grasp") || tooHeavy(q_lift.value(), "at the lift")) {
        g.feasible = false;
        deeper = false;
      }
    }
  }
}

}  // namespace

void checkCandidates(std::vector<GraspCandidate>& candidates, const ObjectShape& shape, const HandReach& hand,
                     const kinematics::ArmModel& arm, const CandidateParams& params) {
  // One candidate at its generated depth, then (rejected) with the hand point farther out along the approach
  // (the object nearer the fingertips, the palm farther from it) while the fingers reach round the axis.
  auto check = [&](GraspCandidate& g, kinematics::ArmData& data) {
    const GraspCandidate generated = g;
    bool deeper = false;
    checkOne(g, shape, hand, arm, params, data, deeper);
    for (int k = 1; !g.feasible && deeper && k <= params.deeper_steps; ++k) {
      GraspCandidate t = generated;
      const Vec3 back = -g.approach * (params.deeper_step_m * k);
      t.grasp_point += back;
      t.pregrasp += back;
      t.lift += back;
      t.surface_distance_m += params.deeper_step_m * k;
      t.deeper_m = params.deeper_step_m * k;
      checkOne(t, shape, hand, arm, params, data, deeper);
      if (t.feasible) g = t;
    }
  };
  // Each candidate is decided on its own (on innerThreads() threads, each with its own arm scratch): the same
  // verdicts as one after the other.
  parallelFor(candidates.size(), [&](std::size_t i) {
    kinematics::ArmData data(arm);
    check(candidates[i], data);
  });
  kinematics::ArmData data(arm);
  const Mat3 R = shape.T_torso_object.linear();
  const Vec3 up = R.col(2);
  for (auto& g : candidates) {
    // A side or oblique candidate the arm meets only turned (its forearm off the approach's azimuth: the
    // candidates are azimuths_ apart) is tried again from the azimuth the forearm came from, at the same height.
    if (!(params.azimuth_snap_window_rad >= 0) || g.feasible || g.kind == GraspCandidate::Kind::kTop || g.approach_joints.size() != arm.dof() ||
        g.approach_error_rad > params.approach_cone_rad + params.azimuth_snap_window_rad ||
        g.approach_error_rad < degToRad(1.0))
      continue;
    kinematics::forwardKinematics(arm, g.approach_joints, data);
    const Vec3 f = data.T_torso_link[int(kinematics::ArmLink::kHand)].linear().col(0);
    const Vec3 u = -(f - up * up.dot(f));
    if (u.norm() < 0.3) continue;
    const double a = std::atan2(u.dot(R.col(1)), u.dot(R.col(0)));
    if (std::abs(std::remainder(a - g.azimuth_rad, 2 * M_PI)) < degToRad(0.5)) continue;
    GraspCandidate t = sideCandidate(shape, hand, g.kind == GraspCandidate::Kind::kOblique, a, g.height_m);
    t.index = g.index;
    setPregraspAndLift(t, shape, params);
    check(t, data);
    if (t.feasible) g = t;
  }
}

std::vector<JointVector> approachChain(const kinematics::ArmModel& arm, const Vec3& pre, const Vec3& grasp,
                                       const JointVector& q_grasp, double step_m, double max_jump_rad,
                                       bool hold_elbow_yaw) {
  // Each point's arm: of the position-IK family (the elbow yaw swept near the next point's), the one whose
  // hand turns least from the grasp's orientation (a 4-joint arm cannot keep it exactly), within the limits
  // and the largest joint step.
  const int n = std::max(1, int(std::ceil((grasp - pre).norm() / step_m)));
  std::vector<JointVector> chain(std::size_t(n) + 1);
  chain[std::size_t(n)] = q_grasp;
  kinematics::ArmData data(arm);
  kinematics::forwardKinematics(arm, q_grasp, data);
  const Mat3 R_grasp = data.T_torso_link[int(kinematics::ArmLink::kHand)].linear();
  std::array<JointVector, 4> sols;
  constexpr int kYaws = 24;
  const double yaw_window = std::min(max_jump_rad, 0.15);
  for (int k = n - 1; k >= 0; --k) {
    const Vec3 p = pre + (grasp - pre) * (double(k) / n);
    const JointVector& next = chain[std::size_t(k) + 1];
    double best = std::numeric_limits<double>::infinity();
    for (int y = 0; y <= (hold_elbow_yaw ? 0 : kYaws); ++y) {
      const double yaw = hold_elbow_yaw ? q_grasp[2] : next[2] + yaw_window * (2.0 * y / kYaws - 1.0);
      const int m = kinematics::positionIkAtElbowYaw(arm, p, yaw, 0.0, sols);
      for (int i = 0; i < m; ++i) {
        const JointVector& q = sols[std::size_t(i)];
        if (!arm.withinLimits(q, 1e-9) || (q - next).cwiseAbs().maxCoeff() > max_jump_rad) continue;
        kinematics::forwardKinematics(arm, q, data);
        const Mat3 dR = R_grasp.transpose() * data.T_torso_link[int(kinematics::ArmLink::kHand)].linear();
        const double turn = std::acos(std::clamp(0.5 * (dR.trace() - 1.0), -1.0, 1.0));
        const double cost = hold_elbow_yaw ? (q - next).cwiseAbs().maxCoeff() : turn;
        if (cost < best) {
          best = cost;
          chain[std::size_t(k)] = arm.clampToLimits(q);
        }
      }
    }
    if (!std::isfinite(best)) return {};
  }
  return chain;
}

double chainClearance(const kinematics::ArmModel& arm, const std::vector<JointVector>& chain, const HandSolids& open,
                      const ObjectShape& shape) {
  kinematics::ArmData data(arm);
  double d = std::numeric_limits<double>::infinity();
  for (const auto& q : chain) {
    kinematics::forwardKinematics(arm, q, data);
    d = handClearanceBelow(placed(open, data.T_torso_link[int(kinematics::ArmLink::kHand)]), shape, d);
  }
  return d;
}

std::vector<GraspCandidate> rankCandidates(std::vector<GraspCandidate> c, const ObjectShape& shape) {
  const double h = std::max(shape.height(), 1e-6);
  for (auto& g : c) {
    if (!g.feasible) {
      g.score = -1.0;
      continue;
    }
    // Alignment dominates (1 at a perfect approach, 0 at the cone's edge and beyond), then a grasp near the
    // middle of a side (stabler), then a small preference for top grasps of short objects.
    const double align = std::max(0.0, std::cos(g.approach_error_rad));
    const double middle = 1.0 - std::abs(g.height_m / h - 0.5);
    const double top_bonus = g.kind == GraspCandidate::Kind::kTop && h < 0.08 ? 0.05 : 0.0;
    g.score = align + 0.1 * middle + top_bonus;
  }
  std::stable_sort(c.begin(), c.end(), [](const GraspCandidate& a, const GraspCandidate& b) {
    if (a.feasible != b.feasible) return a.feasible;
    return a.score > b.score;
  });
  return c;
}

}  // namespace naograsp::grasp
