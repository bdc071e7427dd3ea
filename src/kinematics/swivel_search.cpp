// The position IK's search over the elbow swivel: closed form per swivel angle, a 1-D search for the nearest
// in-limits member per branch.
#include "swivel_search.hpp"

#include <array>

namespace naograsp::kinematics::ik {

namespace {

// ---- Position IK over the elbow swivel (closed form per swivel angle, 1-D search for the nearest) ----
//
// With the wrist yaw fixed, the elbow centre E lies on a circle: |E - S| = |e| (upper arm with its offset) and
// |H - E| = |h| (elbow to hand point). Parametrising that circle by the swivel angle phi, every joint follows in
// closed form: shoulder roll from E_y (asin), shoulder pitch from E_x/E_z, elbow roll from the forearm's
// component along the upper arm (acos), elbow yaw from the rest (atan2). Branches: b = 2 * shoulder + elbow.
// The idea of the swivel parametrisation is Tolani, Goswami and Badler, "Real-time inverse kinematics
// techniques for anthropomorphic limbs" (Graphical Models 62, 2000).
//
// The nearest in-limits member is a 1-D problem on the circle, solved per branch:
// - Shoulder pitch and roll limits in closed form: E_y is a sinusoid in phi (roll = asin(E_y / |e|) - psi), and
//   the pitch limits are half-planes in (E_x, E_z), also sinusoids; their in-limit sets are arcs.
// - The elbow roll moves little along the circle (|forearm . upper-arm axis - k0| <= |sin psi| r |P| / |e|):
//   a branch whose whole elbow-roll range is inside (outside) the limits needs no check (is dropped).
// - The remaining limits (elbow yaw, and elbow roll when needed) as smooth margins cos(q - centre) - cos(half
//   width), sampled on the in-limit arcs; boundaries by safeguarded Newton steps on their analytic derivatives.
// - The cost (weighted squared distance to the seed) with its analytic derivative (null space of the position
//   Jacobian): Illinois root solves of the derivative where it changes sign, cubic Hermite models elsewhere.
// - The uniform samples and the refinement midpoints are evaluated two at a time (SSE2 lanes; the same operations
//   as one at a time, so the results are bit-identical).

constexpr double kSwivelStep = 2.0 * kPi / 8.0;  // rad of swivel between uniform samples of an arc
constexpr int kMaxPoints = 40;                    // samples per arc, with refinement where joints move fast
constexpr double kMaxJointStep = 1.0;
constexpr double kNearStretchedRad = 0.35;  // elbow roll (from straight) below which these are used instead:
constexpr double kSwivelStepNearStretched = 2.0 * kPi / 24.0;
constexpr double kMaxJointStepNearStretched = 0.6;             // rad between neighbouring samples before refining
constexpr int kBranches = 4;
constexpr double kPhiTol = 1e-10;


// A joint's limits as a smooth margin: q in [lo, hi] iff cos(q - centre) - cos(half width) >= 0.
struct Wedge {
  double cc = 1.0, sc = 0.0, cos_half = -1.0;
  Wedge() = default;
  Wedge(double lo, double hi) {
    const double centre = 0.5 * (lo + hi), half = 0.5 * (hi - lo);
    fastSinCos(centre, sc, cc);
    double s_half;
    fastSinCos(half, s_half, cos_half);
  }
  template <class D>
  D margin(D cq, D sq) const {
    return cq * cc + sq * sc - cos_half;
  }
  template <class D>
  D slope(D cq, D sq) const {  // d margin / dq = -sin(q - centre)
    return cq * sc - sq * cc;
  }
};


// The branch's constants for one query.
struct SwivelBranch {
  const SwivelProblem* pb;
  int shoulder, elbow;
  bool check_roll;  // elbow-roll limits may bind somewhere on the circle
  Wedge yaw, roll;
};

template <class D>
struct V3 {
  D x, y, z;
};
template <class D>
inline V3<D> cross(const V3<D>& a, const V3<D>& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
template <class D>
inline D dot(const V3<D>& a, const V3<D>& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}

// Joints, cost, margin and their derivatives of one branch at the swivel angles phi (cos, sin given), one per
// lane, written to o[0 .. kLanes).
template <class O>
void swivelEvalT(const SwivelBranch& br, typename O::D phi, typename O::D cphi, typename O::D sphi, SwivelPoint* o) {
  using D = typename O::D;
  const SwivelProblem& pb = *br.pb;
  const V3<D> D_{pb.c.x() + cphi * pb.ru.x() + sphi * pb.rv.x(), pb.c.y() + cphi * pb.ru.y() + sphi * pb.rv.y(),
                 pb.c.z() + cphi * pb.ru.z() + sphi * pb.rv.z()};  // E - S
  const V3<D> G{pb.P.x() - D_.x, pb.P.y() - D_.y, pb.P.z() - D_.z};   // H - E
  const V3<D> T{cphi * pb.rv.x() - sphi * pb.ru.x(), cphi * pb.rv.y() - sphi * pb.ru.y(),
                cphi * pb.rv.z() - sphi * pb.ru.z()};  // dE / dphi
  const D sb = O::min(O::max(D_.y * pb.inv_a, D{} - 1.0), D{} + 1.0);  // D_y = a sin(q2 + psi)
  const D cb0 = O::sqrt(O::max(D{}, (1.0 - sb) * (1.0 + sb)));
  const D cb = br.shoulder ? -cb0 : cb0;
  const D m = pb.a * cb;  // (Rz(q2) e)_x
  auto exists = !(absT<O>(m) < 1e-12);  // else the elbow is on the pitch axis: pitch undefined
  const D c2 = cb * pb.cos_psi + sb * pb.sin_psi, s2 = sb * pb.cos_psi - cb * pb.sin_psi;
  const D inv_m = 1.0 / O::sel(exists, m, D{} + 1.0);
  const D c1 = D_.x * inv_m, s1 = -D_.z * inv_m;  // Ry(q1)^T D = (m, D_y, 0)
  // Forearm in the shoulder link frame: w = Rz(q2)^T Ry(q1)^T G = Rx(q3) Rz(q4) h.
  const D gx = c1 * G.x - s1 * G.z, gy = G.y, gz = s1 * G.x + c1 * G.z;
  const D wx = c2 * gx + s2 * gy, wy = -s2 * gx + c2 * gy, wz = gz;
  const D ca = wx * pb.inv_rho_h;
  exists = exists && !(ca > 1.0 + 1e-12 || ca < -1.0 - 1e-12);  // past the stretched or folded elbow
  const D cac = O::min(O::max(ca, D{} - 1.0), D{} + 1.0);
  const D sa = O::sqrt(O::max(D{}, (1.0 - cac) * (1.0 + cac)));
  const double sgn = br.elbow ? -1.0 : 1.0;
  // cos/sin(q4) for q4 = +-alpha - gamma.
  const D c4 = cac * pb.cos_gamma + sgn * sa * pb.sin_gamma;
  const D s4 = sgn * sa * pb.cos_gamma - cac * pb.sin_gamma;
  const D ty = s4 * pb.h.x() + c4 * pb.h.y(), tz = D{} + pb.h.z();
  const D t2 = ty * ty + tz * tz;
  exists = exists && !(t2 < 1e-24);
  // Rx(q3) (ty, tz) = (wy, wz).
  const D cr = ty * wz - tz * wy, dt = ty * wy + tz * wz;
  const D inv_t2 = 1.0 / O::sel(exists, t2, D{} + 1.0);
  const D c3 = dt * inv_t2, s3 = cr * inv_t2;
  const D q[4] = {atan2T<O>(s1, c1), atan2T<O>(s2, c2), atan2T<O>(cr, dt), atan2T<O>(s4, c4)};
  D cost = D{};
  for (int i = 0; i < 4; ++i) {
    const D d = q[i] - pb.s[i];
    cost += pb.w[i] * d * d;
  }
  // Joint velocity along the family: the null vector of the 3x4 position Jacobian (generalised cross
  // product), scaled so that the elbow moves along the circle at dE/dphi. Joint axes z1 = y, z2 = (s1, 0, c1),
  // z3, z4, with their zero components written out.
  const V3<D> z3{c1 * c2, s2, -s1 * c2};
  // z4 = Ry(q1) Rz(q2) (0, -s3, c3).
  const D ax = s2 * s3, ay = -c2 * s3, az = c3;
  const V3<D> z4{c1 * ax + s1 * az, ay, -s1 * ax + c1 * az};
  const V3<D> P{D{} + pb.P.x(), D{} + pb.P.y(), D{} + pb.P.z()};
  const V3<D> J1{D{} + pb.J1.x(), D{}, D{} + pb.J1.z()};
  const V3<D> J2{-c1 * P.y, c1 * P.x - s1 * P.z, s1 * P.y};
  const V3<D> J3 = cross(z3, G), J4 = cross(z4, G);
  // The four 3x3 minors from two cross products: det(a, b, c) = a . (b x c) = (a x b) . c.
  const V3<D> X34 = cross(J3, J4), X12 = cross(J1, J2);
  const D n1 = dot(J2, X34), n2 = -dot(J1, X34), n3 = dot(X12, J4), n4 = -dot(X12, J3);
  const V3<D> Ed{n1 * D_.z - n2 * c1 * D_.y, n2 * (c1 * D_.x - s1 * D_.z), n2 * s1 * D_.y - n1 * D_.x};
  const D e2 = dot(Ed, Ed);
  const auto moves = e2 > 1e-30;
  const D lambda = O::sel(moves, dot(T, Ed) / O::sel(moves, e2, D{} + 1.0), D{});
  const D dq[4] = {lambda * n1, lambda * n2, lambda * n3, lambda * n4};
  D dcost = D{};
  for (int i = 0; i < 4; ++i) dcost += 2.0 * pb.w[i] * (q[i] - pb.s[i]) * dq[i];
  D g = br.yaw.margin(c3, s3);
  D dg = br.yaw.slope(c3, s3) * dq[2];
  if (br.check_roll) {
    const D g4 = br.roll.margin(c4, s4);
    const auto lower = g4 < g;
    g = O::sel(lower, g4, g);
    dg = O::sel(lower, br.roll.slope(c4, s4) * dq[3], dg);
  }
  for (int l = 0; l < O::kLanes; ++l) {
    SwivelPoint& p = o[l];
    p.phi = O::lane(phi, l);
    p.exists = O::lane(exists, l);
    if (!p.exists) {
      p.q[0] = p.q[1] = p.q[2] = p.q[3] = 0.0;
      p.cost = std::numeric_limits<double>::infinity();
      p.dcost = p.dg = 0.0;
      p.g = -1.0;
      continue;
    }
    for (int i = 0; i < 4; ++i) p.q[i] = O::lane(q[i], l);
    p.cost = O::lane(cost, l);
    p.dcost = O::lane(dcost, l);
    p.g = O::lane(g, l);
    p.dg = O::lane(dg, l);
  }
}

inline void swivelEval(const SwivelBranch& br, double phi, double cphi, double sphi, SwivelPoint& o) {
  swivelEvalT<OneLane>(br, phi, cphi, sphi, &o);
}

inline void swivelAt(const SwivelBranch& br, double phi, SwivelPoint& out) {
  double s, c;
  fastSinCos(phi, s, c);
  swivelEval(br, phi, c, s, out);
}

// Two swivel angles of one branch evaluated together (in two lanes where available), written to out[0], out[1].
inline void swivelPair(const SwivelBranch& br, double p0, double p1, SwivelPoint* out) {
#if NAOGRASP_SWIVEL_PAIRS
  double s0, c0, s1, c1;
  fastSinCos(p0, s0, c0);
  fastSinCos(p1, s1, c1);
  swivelEvalT<TwoLanes>(br, TwoLanes::D{p0, p1}, TwoLanes::D{c0, c1}, TwoLanes::D{s0, s1}, out);
#else
  swivelAt(br, p0, out[0]);
  swivelAt(br, p1, out[1]);
#endif
}

// Sets of swivel angles: sorted disjoint intervals within [-pi, pi].
struct ArcSet {
  static constexpr int kCap = 8;
  int n = 0;
  double a[kCap], b[kCap];
  void add(double x, double y) {
    if (n < kCap && y >= x) {
      a[n] = x;
      b[n] = y;
      ++n;
    }
  }
  static ArcSet full() {
    ArcSet s;
    s.add(-kPi, kPi);
    return s;
  }
};

// The arc {phi : C + A cos phi + B sin phi >= 0}.
ArcSet sinusoidArc(double C, double A, double B) {
  ArcSet s;
  const double R = std::sqrt(A * A + B * B);
  if (C >= R) return ArcSet::full();
  // A tangent sinusoid (C = -R up to rounding) still gives its single point: families touching a limit.
  if (C < -R - 1e-14 * (R + std::abs(C))) return s;
  C = std::max(C, -R);
  const double centre = fastAtan2(B, A);
  const double half = fastAtan2(std::sqrt(std::max(0.0, (R - C) * (R + C))), -C);  // acos(-C / R)
  double lo = centre - half;
  if (lo < -kPi) lo += 2.0 * kPi;
  const double hi = lo + 2.0 * half;
  if (hi <= kPi) {
    s.add(lo, hi);
  } else {
    s.add(-kPi, hi - 2.0 * kPi);
    s.add(lo, kPi);
  }
  return s;
}

ArcSet intersect(const ArcSet& x, const ArcSet& y) {
  ArcSet s;
  int i = 0, j = 0;
  while (i < x.n && j < y.n) {
    const double lo = std::max(x.a[i], y.a[j]), hi = std::min(x.b[i], y.b[j]);
    if (lo <= hi + 1e-12) s.add(lo, std::max(lo, hi));  // touching arcs keep their common point
    if (x.b[i] < y.b[j]) ++i;
    else ++j;
  }
  return s;
}

ArcSet unite(const ArcSet& x, const ArcSet& y) {
  ArcSet all;
  double a[2 * ArcSet::kCap], b[2 * ArcSet::kCap];
  int n = 0;
  for (int i = 0; i < x.n; ++i, ++n) a[n] = x.a[i], b[n] = x.b[i];
  for (int i = 0; i < y.n; ++i, ++n) a[n] = y.a[i], b[n] = y.b[i];
  int idx[2 * ArcSet::kCap];
  for (int i = 0; i < n; ++i) idx[i] = i;
  std::sort(idx, idx + n, [&](int p, int q) { return a[p] < a[q]; });
  for (int k = 0; k < n; ++k) {
    const int i = idx[k];
    if (all.n > 0 && a[i] <= all.b[all.n - 1]) all.b[all.n - 1] = std::max(all.b[all.n - 1], b[i]);
    else all.add(a[i], b[i]);
  }
  return all;
}

// Linear function k . D(phi) of the elbow as a sinusoid (C, A, B).
inline void alongElbow(const SwivelProblem& pb, const Vec3& k, double offset, double& C, double& A, double& B) {
  C = k.dot(pb.c) + offset;
  A = pb.r * k.dot(pb.u);
  B = pb.r * k.dot(pb.v);
}

// Swivel angles where the shoulder joints of a shoulder branch are within their limits (closed form).
ArcSet shoulderArcs(const SwivelProblem& pb, int shoulder) {
  // Roll: beta = q2 + psi (branch 0) or pi - psi - q2 (branch 1) in [-pi/2, pi/2], D_y = a sin(beta).
  const double b0 = shoulder ? kPi - pb.psi - pb.hi[1] : pb.lo[1] + pb.psi;
  const double b1 = shoulder ? kPi - pb.psi - pb.lo[1] : pb.hi[1] + pb.psi;
  ArcSet roll;
  for (double k : {-2.0 * kPi, 0.0, 2.0 * kPi}) {
    const double lo = std::max(b0 + k, -kPi / 2), hi = std::min(b1 + k, kPi / 2);
    if (lo > hi) continue;
    double C, A, B;
    double s_lo, s_hi, unused;
    fastSinCos(lo, s_lo, unused);
    fastSinCos(hi, s_hi, unused);
    alongElbow(pb, Vec3::UnitY(), -pb.a * s_lo, C, A, B);
    const ArcSet above = sinusoidArc(C, A, B);
    alongElbow(pb, -Vec3::UnitY(), pb.a * s_hi, C, A, B);
    roll = unite(roll, intersect(above, sinusoidArc(C, A, B)));
  }
  if (roll.n == 0) return roll;  // e.g. the NAO's second shoulder branch: its roll range is outside the limits
  // Pitch: theta = atan2(-D_z, D_x) = q1 - shoulder pi in [lo - shoulder pi, hi - shoulder pi]. The half-plane
  // cross(dir(l), (D_x, -D_z)) >= 0 is theta in [l, l + pi].
  const double width = pb.hi[0] - pb.lo[0];
  if (width >= 2.0 * kPi) return roll;
  const double l0 = pb.lo[0] - shoulder * kPi, l1 = pb.hi[0] - shoulder * kPi;
  auto halfPlane = [&](double l, double sign) {
    double C, A, B;
    double sl, cl;
    fastSinCos(l, sl, cl);
    alongElbow(pb, sign * Vec3(-sl, 0.0, -cl), 0.0, C, A, B);
    return sinusoidArc(C, A, B);
  };
  // Narrow range: both half-planes; wide range: the complement of the excluded wedge (hi, lo + 2 pi).
  const ArcSet pitch = width < kPi ? intersect(halfPlane(l0, 1.0), halfPlane(l1, -1.0))
                                   : unite(halfPlane(l1, -1.0), halfPlane(l0, 1.0));
  ArcSet out = intersect(roll, pitch);
  return out;
}

// Root of g(phi) on the bracket [a, b] (g(a), g(b) of opposite signs) by the Illinois variant of regula
// falsi, one branch evaluated per step. Returns the final bracket end whose g has the sign of g(a) when
// `keep_a_side`, else the last iterate; `evals` counts branch evaluations.
template <class Fn, class Stop>
SwivelPoint illinois(const SwivelBranch& br, SwivelPoint A, SwivelPoint B, const Fn& g, double tol,
                     bool keep_a_side, int& evals, const Stop& stop) {
  double ga = g(A), gb = g(B);
  SwivelPoint last = A;
  int side = 0;
  for (int it = 0; it < 64 && std::abs(B.phi - A.phi) > tol; ++it) {
    double x = ga != gb ? (A.phi * gb - B.phi * ga) / (gb - ga) : 0.5 * (A.phi + B.phi);
    const double lo = std::min(A.phi, B.phi), hi = std::max(A.phi, B.phi);
    if (!(x > lo && x < hi)) x = 0.5 * (A.phi + B.phi);
    SwivelPoint X;
    swivelAt(br, x, X);
    ++evals;
    const double gx = g(X);
    const double step = std::abs(x - last.phi);
    last = X;
    if (gx == 0.0 || stop(X)) return X;
    if ((gx < 0.0) == (ga < 0.0)) {
      A = X;
      ga = gx;
      if (side == -1) gb *= 0.5;
      side = -1;
    } else {
      B = X;
      gb = gx;
      if (side == 1) ga *= 0.5;
      side = 1;
    }
    if (step < 0.01 * tol) break;
  }
  return keep_a_side ? A : last;
}

template <class Fn>
SwivelPoint illinois(const SwivelBranch& br, const SwivelPoint& A, const SwivelPoint& B, const Fn& g, double tol,
                     bool keep_a_side, int& evals) {
  return illinois(br, A, B, g, tol, keep_a_side, evals, [](const SwivelPoint&) { return false; });
}


double dmarginOf(const SwivelPoint& p) { return p.exists ? p.dg : 0.0; }

// Cubic Hermite model of the cost between two points: f(t), t in [0, 1], from the costs and derivatives at the
// ends. Writes the model's interior local minimum (t, value); false if it has none inside.
// The model's error grows with the segment (fourth power of its length): kModelTrust of the model's depth below
// the lower end is allowed as error when deciding whether the segment can beat the best so far.
constexpr double kModelTrust = 0.5;
bool hermiteMinimum(const SwivelPoint& L, const SwivelPoint& R, double& t, double& fm) {
  const double h = R.phi - L.phi;
  const double d0 = h * L.dcost, d1 = h * R.dcost, f0 = L.cost, f1 = R.cost;
  // f'(t) = 3 A t^2 + 2 B t + d0 with A = d0 + d1 + 2 (f0 - f1), B = 3 (f1 - f0) - 2 d0 - d1.
  const double A = d0 + d1 + 2.0 * (f0 - f1), B = 3.0 * (f1 - f0) - 2.0 * d0 - d1;
  // The roots of f' are (-B +- sq) / (3 A), sq = sqrt(B^2 - 3 A d0), with f'' = +-2 sq there: the local minimum
  // is the + root, written without cancellation (and valid as A -> 0).
  const double disc = B * B - 3.0 * A * d0;
  if (disc <= 0.0) return false;
  const double sq = std::sqrt(disc);
  if (B >= 0.0) t = -d0 / (B + sq);
  else t = (sq - B) / (3.0 * A);
  if (!(t > 0.0 && t < 1.0)) return false;
  fm = f0 + t * (d0 + t * (B + t * A));
  fm -= kModelTrust * std::max(0.0, std::min(f0, f1) - fm);
  return true;
}

// Zero of the cost's derivative inside the bracket (lo, hi) (derivative < 0 at lo, > 0 at hi) by secant steps
// from the points a (latest) and b, bisection when a step leaves the bracket. Every iterate is offered.
void secantMinimum(const SwivelBranch& br, SwivelPoint a, SwivelPoint b, double lo, double hi, SwivelBest& best) {
  for (int it = 0; it < 40; ++it) {
    const double denom = a.dcost - b.dcost;
    double x = denom != 0.0 ? a.phi - a.dcost * (a.phi - b.phi) / denom : 0.5 * (lo + hi);
    if (!(x > lo && x < hi)) x = 0.5 * (lo + hi);
    SwivelPoint X;
    swivelAt(br, x, X);
    best.offer(X);
    if (!X.exists) return;
    if (X.dcost < 0.0) lo = x;
    else hi = x;
    const double step = std::abs(x - a.phi);
    b = a;
    a = X;
    // Superlinear: after a step below 1e-6 rad the iterate is within about 1e-10 rad.
    if (step < 1e-6 || X.dcost == 0.0 || hi - lo < 1e-12) return;
  }
}

// Minimum over a feasible swivel interval [L, R] (both ends feasible, no limit crossed in between as far as the
// samples tell): the ends, and, when the cubic Hermite model of the cost has an interior minimum below the best
// so far, the derivative's zero next to it (secant steps started at the model's minimum).
void minimiseInterval(const SwivelBranch& br, const SwivelPoint& L, const SwivelPoint& R, SwivelBest& best) {
  best.offer(L);
  best.offer(R);
  double t, fm;
  if (!hermiteMinimum(L, R, t, fm) || fm >= best.cost) return;
  SwivelPoint X;
  swivelAt(br, L.phi + t * (R.phi - L.phi), X);
  ++best.evals;
  if (!X.feasible()) return;
  best.offer(X);
  const double lo = std::min(L.phi, R.phi), hi = std::max(L.phi, R.phi);
  const bool increasing = R.phi > L.phi;  // the derivative's sign along +phi
  const SwivelPoint& left = increasing ? L : R;
  const SwivelPoint& right = increasing ? R : L;
  if (X.dcost < 0.0 && right.dcost > 0.0) secantMinimum(br, X, right, X.phi, hi, best);
  else if (left.dcost < 0.0 && X.dcost > 0.0) secantMinimum(br, X, left, lo, X.phi, best);
}

// Limit boundary between a feasible and an infeasible swivel angle: Newton steps on the margin (its analytic
// derivative) kept inside the bracket, regula falsi or bisection otherwise; returns a feasible point.
SwivelPoint boundary(const SwivelBranch& br, const SwivelPoint& feasible, const SwivelPoint& outside, int& evals) {
  if (feasible.g <= 0.0) return feasible;
  SwivelPoint in = feasible, out = outside, last = feasible;
  for (int it = 0; it < 60; ++it) {
    const double lo = std::min(in.phi, out.phi), hi = std::max(in.phi, out.phi);
    if (hi - lo <= kPhiTol) break;
    double x = last.dg != 0.0 ? last.phi - last.g / last.dg : lo - 1.0;
    if (!(x > lo && x < hi) && out.exists && out.g != in.g) x = (in.phi * out.g - out.phi * in.g) / (out.g - in.g);
    if (!(x > lo && x < hi)) x = 0.5 * (lo + hi);
    SwivelPoint X;
    swivelAt(br, x, X);
    const double step = std::abs(x - last.phi);
    (X.feasible() ? in : out) = X;
    last = X;
    if (step < 1e-5 && X.feasible()) break;  // quadratic: the iterate is within about 1e-10 rad
  }
  return in;
}

// Whether the margin can cross zero between two samples where it has an extremum (sign +1: a maximum between
// two infeasible samples, -1: a minimum between two feasible ones): the tangents at both ends meet beyond
// -kSlack on the far side of zero (the slack covers curvature).
bool crossingPossible(const SwivelPoint& A, const SwivelPoint& B, double sign) {
  constexpr double kSlack = 0.02;
  const double slope = A.dg - B.dg;
  if (slope == 0.0) return false;
  const double t = (B.g - A.g + B.dg * (A.phi - B.phi)) / slope;  // phi - A.phi of the crossing
  const double h = B.phi - A.phi;
  const double peak = t <= 0.0 ? A.g : (t >= h ? B.g : A.g + A.dg * t);
  return sign * peak > -kSlack;
}

struct Interval {
  SwivelPoint L, R;
  const SwivelBranch* br;
};
constexpr int kMaxIntervals = 2;

// Feasible pieces between two neighbouring samples of one branch.
void feasiblePieces(const SwivelBranch& br, const SwivelPoint& A, const SwivelPoint& B, Interval* out, int& ni,
                    int& evals) {
  if (ni + 2 > kMaxIntervals) return;
  const bool fa = A.feasible(), fb = B.feasible();
  if (A.exists != B.exists && !fa && !fb) {
    // One end past the stretched elbow, where the two elbow-roll branches meet: the part of a branch next to
    // that end can be within the limits although the sample is not (a sliver of elbow roll beyond the other
    // branch's limit). Bisection for the end of the branch (the derivatives degenerate there), then the
    // boundary between it and the existing sample.
    SwivelPoint in = A.exists ? A : B, gone = A.exists ? B : A;
    for (int it = 0; it < 40 && std::abs(gone.phi - in.phi) > kPhiTol; ++it) {
      SwivelPoint M;
      swivelAt(br, 0.5 * (in.phi + gone.phi), M);
      ++evals;
      (M.exists ? in : gone) = M;
    }
    if (!in.feasible()) return;
    const SwivelPoint& X = A.exists ? A : B;
    // The analytic derivatives degenerate at the stretched elbow: secant slopes just inside the end instead.
    SwivelPoint near;
    swivelAt(br, in.phi + (X.phi < in.phi ? -1e-6 : 1e-6), near);
    ++evals;
    if (near.exists && near.phi != in.phi) {
      in.dg = (in.g - near.g) / (in.phi - near.phi);
      in.dcost = (in.cost - near.cost) / (in.phi - near.phi);
    }
    const SwivelPoint Bd = boundary(br, in, X, evals);
    if (A.exists) out[ni++] = {Bd, in, &br};
    else out[ni++] = {in, Bd, &br};
    return;
  }
  if (fa && fb) {
    // The margin may dip below zero between two feasible samples (a joint passes its limit and returns).
    if (A.dg < 0.0 && B.dg > 0.0 && crossingPossible(A, B, -1.0)) {
      const SwivelPoint X = illinois(br, A, B, dmarginOf, 1e-9, false, evals,
                                     [](const SwivelPoint& p) { return !p.feasible(); });
      if (!X.feasible()) {
        out[ni++] = {A, boundary(br, A, X, evals), &br};
        out[ni++] = {boundary(br, B, X, evals), B, &br};
        return;
      }
    }
    out[ni++] = {A, B, &br};
  } else if (fa != fb) {
    const SwivelPoint Bd = boundary(br, fa ? A : B, fa ? B : A, evals);
    if (fa) out[ni++] = {A, Bd, &br};
    else out[ni++] = {Bd, B, &br};
  } else if (A.exists && B.exists && A.dg > 0.0 && B.dg < 0.0 && crossingPossible(A, B, 1.0)) {
    // A feasible island narrower than the sampling: the margin's maximum between two infeasible samples.
    const SwivelPoint X = illinois(br, A, B, dmarginOf, 1e-9, false, evals,
                                   [](const SwivelPoint& p) { return p.feasible(); });
    if (X.feasible()) {
      out[ni++] = {boundary(br, X, A, evals), X, &br};
      out[ni++] = {X, boundary(br, X, B, evals), &br};
    }
  }
}

// Nearest in-limits member of the swivel family to the seed, over all branches. Returns false if no swivel
// angle of any branch is within the limits (as far as the arcs, samples and margin searches can tell).
}  // namespace

bool solveSwivel(const SwivelProblem& pb, SwivelBest& best) {
  const Vec3 n = pb.P.normalized();
  const double dist = pb.P.norm();
  // Elbow roll along the circle: cos(q4 + gamma) = (forearm . upper-arm axis) / rho_h within k0 +- eps.
  const double k0 = pb.cos_psi * (pb.c.dot(n) * dist - pb.a * pb.a) / pb.a;
  const double eps = std::abs(pb.sin_psi) * pb.r * dist / pb.a + 1e-12;
  const double ca_lo = (k0 - eps) / pb.rho_h, ca_hi = (k0 + eps) / pb.rho_h;
  auto acosOf = [](double x) {
    x = std::clamp(x, -1.0, 1.0);
    return fastAtan2(std::sqrt(std::max(0.0, (1.0 - x) * (1.0 + x))), x);
  };
  const double alpha_lo = acosOf(ca_hi), alpha_hi = acosOf(ca_lo);
  // Near the stretched elbow the elbow yaw swings fast along the circle and the in-limit pieces are narrow:
  // denser samples and refinement everywhere there.
  const bool near_stretched = alpha_lo < kNearStretchedRad;
  best.near_stretched = near_stretched;
  const double swivel_step = near_stretched ? kSwivelStepNearStretched : kSwivelStep;
  const double max_joint_step = near_stretched ? kMaxJointStepNearStretched : kMaxJointStep;
  const double refine_floor = near_stretched ? -1e9 : -0.25;
  struct Segment {
    int a;  // pool[a], pool[a + 1]
    const SwivelBranch* br;
    double estimate;  // minimum of the cost's Hermite model over the segment (limits not considered)
  };
  constexpr int kMaxSegments = 96;
  Segment segments[kMaxSegments];
  int nseg = 0;
  // Every arc's samples, in order, one arc after the other (segments refer to them, no copies).
  constexpr int kPool = kMaxSegments + kMaxPoints;
  SwivelPoint pool[kPool];
  int used = 0;
  SwivelBranch branches[kBranches];
  const Wedge yaw(pb.lo[2], pb.hi[2]), roll(pb.lo[3], pb.hi[3]);
  for (int b = 0; b < kBranches; ++b) {
    SwivelBranch& br = branches[b];
    br = SwivelBranch{&pb, b >> 1, b & 1, true, yaw, roll};
    // Elbow-roll range of this branch: q4 = +-alpha - gamma, an interval of length alpha_hi - alpha_lo.
    const double len = alpha_hi - alpha_lo;
    const double q4_start = wrapPi(br.elbow ? -alpha_hi - pb.gamma : alpha_lo - pb.gamma);
    bool overlaps = false;
    for (double k : {-2.0 * kPi, 0.0, 2.0 * kPi})
      overlaps = overlaps || (q4_start + k <= pb.hi[3] + kLimitSlack && q4_start + k + len >= pb.lo[3] - kLimitSlack);
    if (!overlaps) continue;
    br.check_roll = !(q4_start >= pb.lo[3] && q4_start + len <= pb.hi[3]);
    best.roll_binds = best.roll_binds || br.check_roll;
    ArcSet arcs = shoulderArcs(pb, br.shoulder);
    // Join the pieces cut at +-pi.
    if (arcs.n >= 2 && arcs.a[0] == -kPi && arcs.b[arcs.n - 1] == kPi) {
      arcs.b[arcs.n - 1] = arcs.b[0] + 2.0 * kPi;
      for (int i = 1; i < arcs.n; ++i) arcs.a[i - 1] = arcs.a[i], arcs.b[i - 1] = arcs.b[i];
      --arcs.n;
    }
    for (int k = 0; k < arcs.n && used + kMaxPoints <= kPool; ++k) {
      SwivelPoint* pts = pool + used;
      const double a = arcs.a[k], len_arc = arcs.b[k] - arcs.a[k];
      const int segs = std::clamp(static_cast<int>(std::ceil(len_arc / swivel_step)), 1, kMaxPoints / 2);
      int np = 0;
      const bool whole = len_arc >= 2.0 * kPi;  // the last sample is the first one again
      const int count = segs + (whole ? 0 : 1);
      auto sample = [&](int j) { return a + len_arc * j / segs; };
      for (; np + 1 < count; np += 2) swivelPair(br, sample(np), sample(np + 1), pts + np);
      if (np < count) {
        swivelAt(br, sample(np), pts[np]);
        ++np;
      }
      best.evals += np;
      if (whole) {
        pts[np] = pts[0];
        pts[np++].phi += 2.0 * kPi;
      }
      // Refine where some joint moves by more than kMaxJointStep between samples (the shoulder swings fast
      // near its singularity, and features narrower than the sampling hide there): every such neighbour pair
      // gets its midpoint, round after round (the midpoints of a round evaluated in pairs).
      auto needsMidpoint = [&](const SwivelPoint& A, const SwivelPoint& B) {
        double jump = 0.0;
        // Not deep outside the limits (there the margin's tangents still reveal an island).
        if (A.exists && B.exists && std::max(A.g, B.g) > refine_floor)
          for (int i = 0; i < 4; ++i) jump = std::max(jump, std::abs(A.q[i] - B.q[i]));
        return jump > max_joint_step && B.phi - A.phi > 1e-3;
      };
      // Pairs to look at: all at first, then those next to the latest midpoints (ascending).
      int cand[2 * kMaxPoints];
      int nc = 0;
      for (int i = 0; i + 1 < np; ++i) cand[nc++] = i;
      while (np < kMaxPoints) {
        int need[kMaxPoints];
        int nn = 0;
        for (int c = 0; c < nc && np + nn < kMaxPoints; ++c) {
          const int i = cand[c];
          if ((nn == 0 || need[nn - 1] != i) && needsMidpoint(pts[i], pts[i + 1])) need[nn++] = i;
        }
        if (nn == 0) break;
        SwivelPoint mids[kMaxPoints];
        auto midpoint = [&](int k) { return 0.5 * (pts[need[k]].phi + pts[need[k] + 1].phi); };
        int i = 0;
        for (; i + 1 < nn; i += 2) swivelPair(br, midpoint(i), midpoint(i + 1), mids + i);
        if (i < nn) swivelAt(br, midpoint(i), mids[i]);
        best.evals += nn;
        // Merge from the back: mids[i] goes after pts[need[i]], and lands at need[i] + i + 1.
        int w = np + nn - 1, r = np - 1;
        for (i = nn - 1; i >= 0; --i) {
          while (r > need[i]) pts[w--] = pts[r--];
          pts[w--] = mids[i];
        }
        np += nn;
        nc = 0;
        for (i = 0; i < nn; ++i) {
          cand[nc++] = need[i] + i;
          cand[nc++] = need[i] + i + 1;
        }
      }
      for (int j = 0; j < np; ++j) best.offer(pts[j]);
      for (int j = 0; j + 1 < np && nseg < kMaxSegments; ++j) {
        Segment& sg = segments[nseg++];
        sg = {used + j, &br, -std::numeric_limits<double>::infinity()};
        const SwivelPoint &A = pts[j], &B = pts[j + 1];
        if (A.exists != B.exists) {
          // No model past the end of the branch: the existing end's tangent over the segment.
          const SwivelPoint& X = A.exists ? A : B;
          sg.estimate = X.cost - std::abs(X.dcost) * (B.phi - A.phi);
        } else if (A.exists && B.exists) {
          double t, fm;
          sg.estimate = std::min(A.cost, B.cost);
          if (hermiteMinimum(A, B, t, fm)) sg.estimate = std::min(sg.estimate, fm);
        }
      }
      used += np;
    }
  }
  // Segments in the order of their model's minimum, each split into its feasible pieces and minimised only while
  // the model says it can beat the best so far (boundaries are solved only for those).
  int order[kMaxSegments];
  for (int i = 0; i < nseg; ++i) order[i] = i;
  std::sort(order, order + nseg, [&](int x, int y) { return segments[x].estimate < segments[y].estimate; });
  for (int i = 0; i < nseg; ++i) {
    const Segment& sg = segments[order[i]];
    if (sg.estimate >= best.cost) break;
    Interval pieces[2];
    int np = 0;
    feasiblePieces(*sg.br, pool[sg.a], pool[sg.a + 1], pieces, np, best.evals);
    for (int k = 0; k < np; ++k) minimiseInterval(*sg.br, pieces[k].L, pieces[k].R, best);
  }
  return std::isfinite(best.cost);
}

}  // namespace naograsp::kinematics::ik
