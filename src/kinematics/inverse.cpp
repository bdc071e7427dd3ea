#include "naograsp/kinematics/inverse.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "naograsp/kinematics/forward.hpp"

namespace naograsp::kinematics {

namespace {

// The IK works in the URDF form of the chain, which the D-H rows reproduce exactly (checked in the tests):
// T_torso_hand = T(S) Ry(q1) Rz(q2) T(e) Rx(q3) Rz(q4) T(L,0,0) Rx(q5) T(hw).

inline Mat3 rotY(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 R;
  R << c, 0, s, 0, 1, 0, -s, 0, c;
  return R;
}
inline Mat3 rotZ(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 R;
  R << c, -s, 0, s, c, 0, 0, 0, 1;
  return R;
}

// Wraps to (-pi, pi] for angles within a few turns (cheaper than std::remainder, which dominated profiles).
inline double wrapPi(double a) {
  while (a > kPi) a -= 2.0 * kPi;
  while (a <= -kPi) a += 2.0 * kPi;
  return a;
}

// asin/acos of values that may exceed [-1, 1] by rounding; returns false if clearly outside.
inline bool clampUnit(double& x, double slack = 1e-12) {
  if (x > 1.0 + slack || x < -1.0 - slack) return false;
  x = std::clamp(x, -1.0, 1.0);
  return true;
}

// Rotation angle between two rotation matrices, accurate near zero (||R1 - R2||_F = 2 sqrt(2) sin(theta/2)).
inline double rotationDistance(const Mat3& a, const Mat3& b) {
  const double f = (a - b).norm() / (2.0 * std::sqrt(2.0));
  return 2.0 * std::asin(std::min(1.0, f));
}

std::string describeLimit(const ArmModel& model, const JointVector& q) {
  for (int i = 0; i < model.dof(); ++i) {
    if (q[i] < model.lowerLimits()[i] - 1e-9 || q[i] > model.upperLimits()[i] + 1e-9) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "%s = %.2f deg outside [%.2f, %.2f]", model.jointNames()[i].c_str(),
                    radToDeg(q[i]), radToDeg(model.lowerLimits()[i]), radToDeg(model.upperLimits()[i]));
      return buf;
    }
  }
  return "";
}

// Shoulder roll and pitch that rotate the vector v (in the shoulder link frame) onto d (torso frame, from the
// shoulder): Ry(q1) Rz(q2) v = d. Writes up to 2 (q1, q2) pairs; returns how many.
int solveShoulder(const Vec3& v, const Vec3& d, double q1[2], double q2[2]) {
  const double rho = std::hypot(v.x(), v.y());
  if (rho < 1e-12) return 0;
  double sy = d.y() / rho;
  if (!clampUnit(sy, 1e-9)) return 0;
  const double psi = std::atan2(v.y(), v.x());
  const double base = std::asin(sy);
  const double cand[2] = {base - psi, kPi - base - psi};
  int n = 0;
  for (int k = 0; k < 2; ++k) {
    if (k == 1 && std::abs(std::cos(base)) < 1e-15) break;  // double root
    const double c2 = std::cos(cand[k]), s2 = std::sin(cand[k]);
    const double a = v.x() * c2 - v.y() * s2;
    const double c = v.z();
    if (std::hypot(a, c) < 1e-12) continue;  // v along the pitch axis: pitch undefined
    q2[n] = cand[k];
    q1[n] = std::atan2(c, a) - std::atan2(d.z(), d.x());
    ++n;
  }
  return n;
}

inline void fastSinCos(double x, double& s, double& c);

// Hand point of q in the URDF form of the chain (same as forwardKinematics, checked in the tests; a fraction of
// its cost): S + Ry(q1) Rz(q2) (e + Rx(q3) Rz(q4) (T(L,0,0) + Rx(q5) hw)).
Vec3 handPointUrdf(const ArmModel& model, const JointVector& q) {
  double s[5] = {0, 0, 0, 0, 0}, c[5] = {1, 1, 1, 1, 1};
  for (int i = 0; i < model.dof(); ++i) fastSinCos(q[i], s[i], c[i]);
  const Vec3 hw = model.handOffsetFromWrist();
  Vec3 v(model.dimensions().lower_arm_length_m + hw.x(), c[4] * hw.y() - s[4] * hw.z(), s[4] * hw.y() + c[4] * hw.z());
  v = Vec3(c[3] * v.x() - s[3] * v.y(), s[3] * v.x() + c[3] * v.y(), v.z());  // Rz(q4)
  v = Vec3(v.x(), c[2] * v.y() - s[2] * v.z(), s[2] * v.y() + c[2] * v.z());  // Rx(q3)
  v += model.elbowOffset();
  v = Vec3(c[1] * v.x() - s[1] * v.y(), s[1] * v.x() + c[1] * v.y(), v.z());  // Rz(q2)
  v = Vec3(c[0] * v.x() + s[0] * v.z(), v.y(), -s[0] * v.x() + c[0] * v.z());  // Ry(q1)
  return model.shoulderPosition() + v;
}

double jointDistance2(const JointVector& a, const JointVector& b, const JointVector& w) {
  double s = 0.0;
  for (int i = 0; i < a.size(); ++i) {
    const double d = a[i] - b[i];  // not wrapped: a joint moves through its range, never across +-pi
    s += (w.size() == a.size() ? w[i] : 1.0) * d * d;
  }
  return s;
}

}  // namespace

int PoseIkResult::validCount() const {
  int n = 0;
  for (int i = 0; i < count; ++i) n += solutions[i].within_limits ? 1 : 0;
  return n;
}

PoseIkResult solvePoseIk(const ArmModel& model, const Pose& T_torso_hand, const PoseIkOptions& options) {
  PoseIkResult res;
  const Mat3 R = T_torso_hand.linear();
  const Vec3 p = T_torso_hand.translation();
  if (!R.allFinite() || !p.allFinite()) {
    res.status = Status::kInvalidInput;
    res.message = "target pose is not finite";
    return res;
  }
  const int n = model.dof();
  const Vec3 S = model.shoulderPosition();
  const Vec3 e = model.elbowOffset();
  const double L = model.dimensions().lower_arm_length_m;
  // Wrist and elbow centres follow from the hand frame: the hand offset is fixed in the wrist frame (which
  // has the hand's orientation) and the forearm runs along the hand's x axis.
  const Vec3 W = p - R * model.handOffsetFromWrist();
  const Vec3 E = W - L * R.col(0);
  const Vec3 d = E - S;
  const double upper = e.norm();
  if (std::abs(d.norm() - upper) > options.position_tolerance_m) {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "hand pose out of reach: its elbow would be %.4f m from the shoulder (upper arm is %.4f m)",
                  d.norm(), upper);
    res.status = Status::kUnreachable;
    res.message = buf;
    return res;
  }
  double q1[2], q2[2];
  const int ns = solveShoulder(e, d, q1, q2);
  bool any_singular_shoulder = ns == 0;
  ArmData data(model);
  int reaching_rejected = 0;
  double best_rejected_err = 1e300;
  for (int k = 0; k < ns; ++k) {
    const Mat3 M = (rotY(q1[k]) * rotZ(q2[k])).transpose() * R;  // = Rx(q3) Rz(q4) [Rx(q5)]
    JointVector cands[2];
    bool sing[2] = {false, false};
    int nc = 0;
    if (n == 4) {
      JointVector q(4);
      q << q1[k], q2[k], std::atan2(-M(1, 2), M(2, 2)), std::atan2(-M(0, 1), M(0, 0));
      sing[0] = std::abs(std::sin(q[3])) < 1e-7;  // stretched arm: position Jacobian loses rank
      cands[nc++] = q;
    } else {
      const double c4 = std::clamp(M(0, 0), -1.0, 1.0);
      const double s4abs = std::sqrt(std::max(0.0, 1.0 - c4 * c4));
      if (s4abs < 1e-9) {
        // Wrist yaw and elbow yaw share an axis: choose wrist yaw 0 (only their sum is defined).
        JointVector q(5);
        q << q1[k], q2[k], std::atan2(-M(1, 2), M(2, 2)), std::atan2(-M(0, 1), M(0, 0)), 0.0;
        sing[0] = true;
        cands[nc++] = q;
      } else {
        for (double s4 : {s4abs, -s4abs}) {
          JointVector q(5);
          q << q1[k], q2[k], std::atan2(M(2, 0) / s4, M(1, 0) / s4), std::atan2(s4, c4),
              std::atan2(M(0, 2) / s4, -M(0, 1) / s4);
          sing[nc] = s4abs < 1e-7;
          cands[nc++] = q;
        }
      }
    }
    for (int c = 0; c < nc; ++c) {
      JointVector& q = cands[c];
      for (int i = 0; i < n; ++i) q[i] = wrapPi(q[i]);
      forwardKinematics(model, q, data);
      const Pose& H = data.T_torso_link[static_cast<int>(ArmLink::kHand)];
      IkSolution sol;
      sol.q = q;
      sol.position_error_m = (H.translation() - p).norm();
      sol.rotation_error_rad = rotationDistance(H.linear(), R);
      sol.singular = sing[c];
      sol.within_limits = model.withinLimits(q, 1e-9);
      if (sol.position_error_m > options.position_tolerance_m || sol.rotation_error_rad > options.rotation_tolerance_rad) {
        ++reaching_rejected;
        best_rejected_err = std::min(best_rejected_err, sol.rotation_error_rad);
        continue;
      }
      if (res.count < static_cast<int>(res.solutions.size())) res.solutions[res.count++] = sol;
    }
  }
  // Within-limit solutions first, keeping the branch order otherwise.
  std::stable_partition(res.solutions.begin(), res.solutions.begin() + res.count,
                        [](const IkSolution& s) { return s.within_limits; });
  if (res.count == 0) {
    res.status = any_singular_shoulder ? Status::kSingular : Status::kUnreachable;
    if (any_singular_shoulder) {
      res.message = "shoulder singularity: the upper arm lies on the shoulder pitch axis";
    } else {
      char buf[200];
      std::snprintf(buf, sizeof buf, "orientation not attainable by the %d-DOF arm (closest candidate off by %.3g rad)",
                    n, reaching_rejected ? best_rejected_err : 0.0);
      res.message = buf;
    }
    return res;
  }
  if (res.validCount() > 0) {
    res.status = Status::kOk;
    return res;
  }
  bool all_singular = true;
  for (int i = 0; i < res.count; ++i) all_singular = all_singular && res.solutions[i].singular;
  res.status = all_singular ? Status::kSingular : Status::kUnreachable;
  res.message = std::string(all_singular ? "singular pose (stretched arm); " : "") + std::to_string(res.count) +
                " solution(s) reach the pose but violate joint limits: " + describeLimit(model, res.solutions[0].q);
  return res;
}

int positionIkAtElbowYaw(const ArmModel& model, const Vec3& target_torso_m, double elbow_yaw_rad, double wrist_yaw_rad,
                         std::array<JointVector, 4>& out) {
  const int n = model.dof();
  const Vec3 e = model.elbowOffset();
  const double L = model.dimensions().lower_arm_length_m;
  const Vec3 hw = model.handOffsetFromWrist();
  const double q5 = n == 5 ? wrist_yaw_rad : 0.0;
  const double c5 = std::cos(q5), s5 = std::sin(q5);
  // Hand point in the elbow link frame before elbow roll: (L,0,0) + Rx(q5) hw.
  const Vec3 h(L + hw.x(), c5 * hw.y() - s5 * hw.z(), s5 * hw.y() + c5 * hw.z());
  const Vec3 d = target_torso_m - model.shoulderPosition();
  const double K = 0.5 * (d.squaredNorm() - e.squaredNorm() - h.squaredNorm());
  const double c3 = std::cos(elbow_yaw_rad), s3 = std::sin(elbow_yaw_rad);
  // Generalised law of cosines: e . Rx(q3) Rz(q4) h = K, i.e. A cos q4 + B sin q4 = C.
  const double A = e.x() * h.x() + e.y() * c3 * h.y();
  const double B = e.y() * c3 * h.x() - e.x() * h.y();
  const double C = K + e.y() * s3 * h.z();
  const double rho = std::hypot(A, B);
  if (rho < 1e-15) return 0;
  double ratio = C / rho;
  if (!clampUnit(ratio, 1e-10)) return 0;
  const double phi = std::atan2(B, A);
  const double delta = std::acos(ratio);
  int count = 0;
  const int n4 = delta < 1e-15 ? 1 : 2;
  for (int b = 0; b < n4; ++b) {
    const double q4 = phi + (b == 0 ? delta : -delta);
    const double c4 = std::cos(q4), s4 = std::sin(q4);
    const Vec3 r4(h.x() * c4 - h.y() * s4, h.x() * s4 + h.y() * c4, h.z());
    const Vec3 v = e + Vec3(r4.x(), c3 * r4.y() - s3 * r4.z(), s3 * r4.y() + c3 * r4.z());
    double q1[2], q2[2];
    const int ns = solveShoulder(v, d, q1, q2);
    for (int k = 0; k < ns; ++k) {
      JointVector q(n);
      q[0] = wrapPi(q1[k]);
      q[1] = wrapPi(q2[k]);
      q[2] = wrapPi(elbow_yaw_rad);
      q[3] = wrapPi(q4);
      if (n == 5) q[4] = wrapPi(q5);
      out[count++] = q;
    }
  }
  return count;
}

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
constexpr double kLimitSlack = 1e-10;  // margin (about rad) accepted as within the limits; clamped afterwards
constexpr double kPhiTol = 1e-10;

// The swivel evaluation is written once for "lanes": one swivel angle (double) or two at a time (two doubles in
// an SSE2 register, GCC/Clang vector extensions), so that the uniform samples of an arc are evaluated in pairs.
// The evaluation is a long dependent chain (square roots, divisions, the atan2s), so two independent chains in
// one instruction stream cost little more than one. Both use the same operations in the same order: a swivel
// angle gives bit-identical results in either.
struct OneLane {
  using D = double;
  using M = bool;
  static constexpr int kLanes = 1;
  static D sel(M m, D a, D b) { return m ? a : b; }
  static D sqrt(D x) { return std::sqrt(x); }
  static D max(D a, D b) { return std::max(a, b); }  // (a < b) ? b : a
  static D min(D a, D b) { return std::min(a, b); }  // (b < a) ? b : a
  static D lane(D x, int) { return x; }
  static bool lane(M m, int) { return m; }
};

#if defined(__GNUC__) && defined(__SSE2__)  // GCC and Clang
#define NAOGRASP_SWIVEL_PAIRS 1
struct TwoLanes {
  typedef double D __attribute__((vector_size(16)));
  using M = decltype(D{} < D{});  // the comparison result: 64-bit lanes, -1 or 0
  static constexpr int kLanes = 2;
  static D sel(M m, D a, D b) { return m ? a : b; }
  static D sqrt(D x) { return _mm_sqrt_pd(x); }
  static D max(D a, D b) { return a < b ? b : a; }
  static D min(D a, D b) { return b < a ? b : a; }
  static double lane(D x, int i) { return x[i]; }
  static bool lane(M m, int i) { return m[i] != 0; }
};
#else
#define NAOGRASP_SWIVEL_PAIRS 0
#endif

template <class O>
inline typename O::D absT(typename O::D x) {
  return O::sel(x < 0.0, -x, x);
}

// Elementary functions after Cephes (S. L. Moshier), full double precision in the ranges used here and several
// times cheaper than glibc's correctly rounded ones, which dominated the profile.
// atan(x) + base for the reduced argument |x| <= tan(pi/8) + a little (Cephes atan's rational approximation).
template <class D>
inline D atanReduced(D x, D base, D more) {
  const D z = x * x;
  const D p = (((-8.750608600031904122785e-1 * z - 1.615753718733365076637e1) * z - 7.500855792314704667340e1) * z -
               1.228866684490136173410e2) * z - 6.485021904942025371773e1;
  const D q = ((((z + 2.485846490142306297962e1) * z + 1.650270098316988542046e2) * z +
                4.328810604912902668951e2) * z + 4.853903996359136964868e2) * z + 1.945506571482613964425e2;
  return base + (x * (z * p / q) + x + more);
}
constexpr double kPiOver4Low = 0.5 * 6.123233995736765886130e-17;  // pi/4 - double(pi/4)

// atan2: atan(lo / hi) in [0, pi/4]; above 0.66 as pi/4 + atan((lo - hi) / (lo + hi)), one division either way.
inline double fastAtan2(double y, double x) {
  const double ax = std::abs(x), ay = std::abs(y);
  const double hi = std::max(ax, ay), lo = std::min(ax, ay);
  if (!(hi > 0.0)) return 0.0;
  double a = lo > 0.66 * hi ? atanReduced((lo - hi) / (lo + hi), kPi / 4, kPiOver4Low) : atanReduced(lo / hi, 0.0, 0.0);
  if (ay > ax) a = kPi / 2 - a;
  if (x < 0.0) a = kPi - a;
  return y < 0.0 ? -a : a;
}

// fastAtan2 for lanes, by selects instead of jumps (the same operations, so the same results for finite input).
template <class O>
inline typename O::D atan2T(typename O::D y, typename O::D x) {
  using D = typename O::D;
  const D ax = absT<O>(x), ay = absT<O>(y);
  const D hi = O::max(ax, ay), lo = O::min(ax, ay);
  const auto big = lo > 0.66 * hi;
  const D num = O::sel(big, lo - hi, lo);
  const D den = O::sel(big, lo + hi, hi);
  const D t = num / O::sel(den > 0.0, den, D{} + 1.0);  // atan2(0, 0) = 0
  D a = atanReduced<D>(t, O::sel(big, D{} + kPi / 4, D{}), O::sel(big, D{} + kPiOver4Low, D{}));
  a = O::sel(ay > ax, kPi / 2 - a, a);
  a = O::sel(x < 0.0, kPi - a, a);
  return O::sel(y < 0.0, -a, a);
}

// sin and cos of |x| <= a few turns.
inline void fastSinCos(double x, double& s, double& c) {
  const double ax = std::abs(x);
  double y = std::floor(ax * (4.0 / kPi));
  int j = static_cast<int>(y);
  if (j & 1) {
    ++j;
    y += 1.0;
  }
  j &= 7;
  const double z = ((ax - y * 7.85398125648498535156e-1) - y * 3.77489470793079817668e-8) -
                   y * 2.69515142907905952645e-15;
  const double zz = z * z;
  const double sp = z + z * zz *
                            (((((1.58962301576546568060e-10 * zz - 2.50507477628578072866e-8) * zz +
                                2.75573136213857245213e-6) * zz - 1.98412698295895385996e-4) * zz +
                              8.33333333332211858878e-3) * zz - 1.66666666666666307295e-1);
  const double cp = 1.0 - 0.5 * zz +
                    zz * zz *
                        (((((-1.13585365213876817300e-11 * zz + 2.08757008419747316778e-9) * zz -
                            2.75573141792967388112e-7) * zz + 2.48015872888517045348e-5) * zz -
                          1.38888888888730564116e-3) * zz + 4.16666666666665929218e-2);
  switch (j) {
    case 0: s = sp; c = cp; break;
    case 2: s = cp; c = -sp; break;
    case 4: s = -sp; c = -cp; break;
    default: s = -cp; c = sp; break;
  }
  if (x < 0.0) s = -s;
}

struct SwivelProblem {
  Vec3 P;               // target - shoulder
  Vec3 c, u, v;         // elbow circle (relative to the shoulder): c + r (cos phi u + sin phi v)
  double r = 0.0;
  Vec3 ru, rv;          // r u, r v
  Vec3 J1;              // shoulder pitch column of the position Jacobian, y x P (the same at every swivel angle)
  Vec3 h;               // hand point in the elbow link frame before elbow roll (wrist yaw applied)
  double a = 0.0, inv_a = 0.0;  // |e|, 1 / |e|
  double psi = 0.0, cos_psi = 1.0, sin_psi = 0.0;  // e = a (cos psi, sin psi, 0)
  double rho_h = 0.0, inv_rho_h = 0.0, gamma = 0.0, cos_gamma = 1.0, sin_gamma = 0.0;  // (h.x, h.y) = rho_h (cos, sin) gamma
  double lo[4], hi[4], w[4], s[4];
};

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

// One branch at one swivel angle. Trivially constructible (arrays of them live on the stack per query).
struct SwivelPoint {
  double phi;
  bool exists;     // false past the stretched / folded elbow
  double q[4];
  double cost;     // weighted squared joint distance to the seed (4 joints); infinite if !exists
  double dcost;    // d cost / d phi
  double g;        // margin of the sampled limits (elbow yaw, elbow roll when active); -1 if !exists
  double dg;       // its derivative in phi (0: unknown)
  bool feasible() const { return exists && g >= -kLimitSlack; }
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

struct SwivelBest {
  bool near_stretched = false;  // the family comes near the stretched elbow (denser sampling)
  bool roll_binds = false;      // the elbow-roll limits cut some branch's range
  double cost = std::numeric_limits<double>::infinity();
  double q[4] = {0, 0, 0, 0};
  int evals = 0;
  double near_margin = -std::numeric_limits<double>::infinity();  // the least infeasible point offered
  double near_q[4] = {0, 0, 0, 0};
  void offer(const SwivelPoint& p) {
    if (p.exists && p.g > near_margin) {
      near_margin = p.g;
      std::copy(p.q, p.q + 4, near_q);
    }
    if (p.feasible() && p.cost < cost) {
      cost = p.cost;
      std::copy(p.q, p.q + 4, q);
    }
  }
};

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

// The closed form per swivel angle is exact up to rounding, which near a singular arm (nearly stretched
// elbow, shoulder near its pitch axis) grows to about 2e-11 m. An answer that misses by more than the
// tolerance but less than kPolishBelowM is polished by minimum-norm Gauss-Newton steps on the four arm
// joints (the wrist yaw kept), which move the joints least. The nearest answer often has a joint at a
// limit: a joint the step would push out is held where it is and the step re-solved with the other three
// (a second such joint ends the polish: two joints cannot meet three equations). A step that does not
// reduce the miss ends it too.
constexpr double kPolishBelowM = 1e-6;
void polishPosition(const ArmModel& model, const Vec3& target, double tolerance_m, JointVector& q, double& err) {
  ArmData data(model);
  for (int it = 0; it < 4 && err > tolerance_m; ++it) {
    computeJacobian(model, q, data);
    Eigen::Matrix<double, 3, 4> J = data.jacobian.topLeftCorner<3, 4>();
    const Vec3 e = target - handPointUrdf(model, q);
    JointVector next = q;
    int held = 0;
    for (;;) {
      const Eigen::LDLT<Eigen::Matrix3d> ldlt(J * J.transpose());
      if (ldlt.info() != Eigen::Success) return;
      const Eigen::Vector4d dq = J.transpose() * ldlt.solve(e);
      if (!dq.allFinite()) return;
      int out = -1;
      for (int i = 0; i < 4; ++i) {
        next[i] = q[i] + dq[i];
        if (out < 0 && (next[i] < model.lowerLimits()[i] || next[i] > model.upperLimits()[i])) out = i;
      }
      if (out < 0) break;
      if (++held == 2) return;
      J.col(out).setZero();
    }
    const double next_err = (handPointUrdf(model, next) - target).norm();
    if (!(next_err < err)) return;
    q = next;
    err = next_err;
  }
}

}  // namespace

Result<JointVector> solvePositionIk(const ArmModel& model, const Vec3& target_torso_m, const JointVector& seed,
                                    const PositionIkOptions& options) {
  const int n = model.dof();
  if (seed.size() != n)
    return Result<JointVector>::failure(Status::kInvalidInput, "seed has " + std::to_string(seed.size()) +
                                                                   " joints (expected " + std::to_string(n) + ")");
  if (!seed.allFinite() || !target_torso_m.allFinite())
    return Result<JointVector>::failure(Status::kInvalidInput, "seed or target is not finite");
  const JointVector& w = options.weights;
  const Vec3 P = target_torso_m - model.shoulderPosition();
  const double dist = P.norm();
  if (dist > model.maxReach() + 1e-12) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "target is %.4f m from the shoulder (arm reaches at most %.4f m)", dist,
                  model.maxReach());
    return Result<JointVector>::failure(Status::kUnreachable, buf);
  }
  const double q5 = n == 5 ? std::clamp(seed[4], model.lowerLimits()[4], model.upperLimits()[4]) : 0.0;
  JointVector best(n);
  if (options.elbow_yaw_rad) {
    // The redundancy fixed by the caller: the nearest in-limits branch at that elbow yaw.
    std::array<JointVector, 4> sols;
    const int ns = positionIkAtElbowYaw(model, target_torso_m, *options.elbow_yaw_rad, q5, sols);
    double best_cost = std::numeric_limits<double>::infinity();
    for (int i = 0; i < ns; ++i) {
      if (!model.withinLimits(sols[i], 1e-10)) continue;
      const JointVector q = model.clampToLimits(sols[i]);
      const double c = jointDistance2(q, seed, w);
      if (c < best_cost) {
        best_cost = c;
        best = q;
      }
    }
    if (!std::isfinite(best_cost))
      return Result<JointVector>::failure(Status::kUnreachable,
                                          "no solution within the joint limits reaches the target at this elbow yaw");
  } else {
    SwivelProblem pb;
    const Vec3 e = model.elbowOffset();
    const double L = model.dimensions().lower_arm_length_m;
    const Vec3 hw = model.handOffsetFromWrist();
    double c5, s5;
    fastSinCos(q5, s5, c5);
    pb.h = Vec3(L + hw.x(), c5 * hw.y() - s5 * hw.z(), s5 * hw.y() + c5 * hw.z());
    pb.a = e.norm();
    pb.cos_psi = e.x() / pb.a;
    pb.sin_psi = e.y() / pb.a;
    pb.rho_h = std::sqrt(pb.h.x() * pb.h.x() + pb.h.y() * pb.h.y());
    pb.inv_rho_h = 1.0 / pb.rho_h;
    pb.inv_a = 1.0 / pb.a;
    pb.gamma = fastAtan2(pb.h.y(), pb.h.x());
    pb.cos_gamma = pb.h.x() / pb.rho_h;
    pb.sin_gamma = pb.h.y() / pb.rho_h;
    pb.psi = fastAtan2(e.y(), e.x());
    pb.P = P;
    for (int i = 0; i < 4; ++i) {
      pb.lo[i] = model.lowerLimits()[i];
      pb.hi[i] = model.upperLimits()[i];
      pb.w[i] = w.size() == n ? w[i] : 1.0;
      pb.s[i] = seed[i];
    }
    // Elbow circle: |D| = a, |P - D| = |h|.
    const double b = pb.h.norm();
    if (dist < 1e-12)
      return Result<JointVector>::failure(Status::kUnreachable, "target is at the shoulder centre");
    const Vec3 nrm = P / dist;
    const double x0 = (pb.a * pb.a - b * b + dist * dist) / (2.0 * dist);
    const double r2 = pb.a * pb.a - x0 * x0;
    if (r2 < -1e-12) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "target is %.4f m from the shoulder (arm reaches %.4f to %.4f m)", dist,
                    std::abs(pb.a - b), pb.a + b);
      return Result<JointVector>::failure(Status::kUnreachable, buf);
    }
    pb.r = std::sqrt(std::max(0.0, r2));
    pb.c = x0 * nrm;
    // Swivel 0 = elbow towards -z (as elbowSwivelAngle measures it), or towards -x for a vertical axis.
    Vec3 ref = Vec3(0.0, 0.0, -1.0) + nrm.z() * nrm;
    if (ref.norm() < 1e-6) ref = Vec3(-1.0, 0.0, 0.0) + nrm.x() * nrm;
    pb.u = ref.normalized();
    pb.v = nrm.cross(pb.u);
    pb.ru = pb.r * pb.u;
    pb.rv = pb.r * pb.v;
    pb.J1 = Vec3(P.z(), 0.0, -P.x());
    SwivelBest sb;
    const bool swivel_ok = solveSwivel(pb, sb);
    // The in-limit members at the two elbow-yaw limits, in closed form, where they beat `best_cost`. A family
    // can touch the limits at isolated points (the elbow-yaw and elbow-roll limits at once, near the
    // stretched elbow) that the sampled swivel search does not see.
    double best_cost = std::numeric_limits<double>::infinity();
    auto atYawLimits = [&] {
      bool found = false;
      for (double q3 : {pb.lo[2], pb.hi[2]}) {
        std::array<JointVector, 4> sols;
        const int ns = positionIkAtElbowYaw(model, target_torso_m, q3, q5, sols);
        for (int i = 0; i < ns; ++i) {
          if (!model.withinLimits(sols[i], kLimitSlack)) continue;
          const JointVector q = model.clampToLimits(sols[i]);
          const double c = jointDistance2(q, seed, w);
          if (c < best_cost) {
            best_cost = c;
            best = q;
            found = true;
          }
        }
      }
      return found;
    };
    if (swivel_ok) {
      for (int i = 0; i < 4; ++i) best[i] = std::clamp(sb.q[i], pb.lo[i], pb.hi[i]);
      if (n == 5) best[4] = q5;
      if (sb.near_stretched && sb.roll_binds) {
        best_cost = jointDistance2(best, seed, w);
        atYawLimits();
      }
    } else {
      // Last resort for targets whose in-limits family degenerates to a corner of the limits (hand points of
      // configurations with several joints exactly at a limit): the elbow-yaw limits in closed form, then the
      // numerical IK with its active set from the least infeasible swivel sample and from the seed.
      bool found = atYawLimits();
      NumericalIkOptions no;
      no.tolerance_m = std::min(options.tolerance_m, 1e-10);
      for (int attempt = 0; attempt < 2 && !found; ++attempt) {
        if (attempt == 0 && !std::isfinite(sb.near_margin)) continue;
        JointVector start = seed;
        if (attempt == 0)
          for (int i = 0; i < 4; ++i) start[i] = sb.near_q[i];
        start = model.clampToLimits(start);
        if (n == 5) start[4] = q5;
        const auto r = solveNumericalIk(model, target_torso_m, start, no, nullptr);
        found = r.ok() && model.withinLimits(r->q) && (n == 4 || r->q[4] == q5);
        if (found) best = r->q;
      }
      if (!found)
        return Result<JointVector>::failure(Status::kUnreachable,
                                            "no solution within the joint limits reaches the target");
    }
  }
  double err = (handPointUrdf(model, best) - target_torso_m).norm();
  if (err > options.tolerance_m && err < kPolishBelowM) polishPosition(model, target_torso_m, options.tolerance_m, best, err);
  if (err > options.tolerance_m) {
    char buf[120];
    std::snprintf(buf, sizeof buf, "best solution misses the target by %.3g m", err);
    return Result<JointVector>::failure(Status::kUnreachable, buf);
  }
  return best;
}

Result<JointVector> solvePositionIkBySweep(const ArmModel& model, const Vec3& target_torso_m, const JointVector& seed,
                                           int samples) {
  if (seed.size() != model.dof() || !seed.allFinite() || !target_torso_m.allFinite() || samples < 2)
    return Result<JointVector>::failure(Status::kInvalidInput, "bad seed, target or sample count");
  const double lo = model.lowerLimits()[2], hi = model.upperLimits()[2];
  const double q5 = model.dof() == 5 ? seed[4] : 0.0;
  double best_cost = std::numeric_limits<double>::infinity(), best_q3 = 0.0;
  JointVector best(model.dof());
  std::array<JointVector, 4> sols;
  auto scan = [&](double a, double b, int count) {
    for (int i = 0; i <= count; ++i) {
      const double q3 = a + (b - a) * i / count;
      if (q3 < lo || q3 > hi) continue;
      const int ns = positionIkAtElbowYaw(model, target_torso_m, q3, q5, sols);
      for (int k = 0; k < ns; ++k) {
        if (!model.withinLimits(sols[k], 0.0)) continue;
        const double c = (sols[k] - seed).squaredNorm();
        if (c < best_cost) {
          best_cost = c;
          best = sols[k];
          best_q3 = q3;
        }
      }
    }
  };
  scan(lo, hi, samples);
  if (!std::isfinite(best_cost))
    return Result<JointVector>::failure(Status::kUnreachable, "no swept elbow yaw reaches the target in limits");
  double step = (hi - lo) / samples;
  for (int level = 0; level < 3; ++level) {
    scan(best_q3 - 2.0 * step, best_q3 + 2.0 * step, 400);
    step *= 4.0 / 400.0;
  }
  return best;
}

double elbowSwivelAngle(const ArmModel& model, const JointVector& q) {
  ArmData data(model);
  forwardKinematics(model, q, data);
  const Vec3 S = model.shoulderPosition();
  const Vec3 H = data.T_torso_link[static_cast<int>(ArmLink::kHand)].translation();
  const Vec3 E = data.T_torso_link[static_cast<int>(ArmLink::kElbow)].translation();
  const Vec3 axis = H - S;
  if (axis.norm() < 1e-12) return 0.0;
  const Vec3 u = axis.normalized();
  const Vec3 v = (E - S) - (E - S).dot(u) * u;
  const Vec3 down(0.0, 0.0, -1.0);
  const Vec3 r = down - down.dot(u) * u;
  if (r.norm() < 1e-9 || v.norm() < 1e-12) return 0.0;
  return std::atan2(u.dot(r.cross(v)), r.dot(v));
}

namespace {

struct LmError {
  Eigen::Matrix<double, 6, 1> e;
  int rows;
  double pos;
  double rot;
};

void lmError(const ArmData& data, const Pose& target, const NumericalIkOptions& o, LmError& out) {
  const Pose& H = data.T_torso_link[static_cast<int>(ArmLink::kHand)];
  out.e.head<3>() = target.translation() - H.translation();
  out.pos = out.e.head<3>().norm();
  out.rows = 3;
  out.rot = 0.0;
  if (!o.position_only) {
    const Eigen::AngleAxisd aa(target.linear() * H.linear().transpose());
    const Vec3 w = aa.axis() * aa.angle();
    out.e.tail<3>() = o.rotation_weight_m * w;
    out.rot = std::abs(aa.angle());
    out.rows = 6;
  }
}

}  // namespace

Result<NumericalIkSolution> solveNumericalIk(const ArmModel& model, const Pose& T_torso_hand, const JointVector& seed,
                                             const NumericalIkOptions& o, Rng* rng) {
  const int n = model.dof();
  using Res = Result<NumericalIkSolution>;
  if (seed.size() != n)
    return Res::failure(Status::kInvalidInput,
                        "seed has " + std::to_string(seed.size()) + " joints (expected " + std::to_string(n) + ")");
  if (!seed.allFinite() || !T_torso_hand.matrix().allFinite())
    return Res::failure(Status::kInvalidInput, "seed or target is not finite");
  ArmData data(model);
  NumericalIkSolution out;
  double best_err = std::numeric_limits<double>::infinity();
  const int attempts = 1 + (rng ? std::max(0, o.max_restarts) : 0);
  LmError err, err_new;
  Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, 7> J(6, n);
  for (int attempt = 0; attempt < attempts; ++attempt) {
    JointVector q(n);
    if (attempt == 0) {
      q = model.clampToLimits(seed);
    } else {
      for (int i = 0; i < n; ++i) q[i] = rng->uniform(model.lowerLimits()[i], model.upperLimits()[i]);
      ++out.restarts;
    }
    computeJacobian(model, q, data);
    lmError(data, T_torso_hand, o, err);
    double lambda = o.initial_damping;
    for (int it = 0; it < o.max_iterations; ++it) {
      if (err.pos <= o.tolerance_m && (o.position_only || err.rot <= o.tolerance_rad)) break;
      ++out.iterations;
      J.topRows<3>() = data.jacobian.topRows<3>();
      if (!o.position_only) J.bottomRows<3>() = o.rotation_weight_m * data.jacobian.bottomRows<3>();
      const auto Jr = J.topRows(err.rows);
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 7, 7> A = Jr.transpose() * Jr;
      const Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 7, 1> g = Jr.transpose() * err.e.head(err.rows);
      bool improved = false;
      for (int tries = 0; tries < 12 && !improved; ++tries) {
        Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 7, 7> Ad = A;
        for (int i = 0; i < n; ++i) Ad(i, i) += lambda * (A(i, i) + 1e-6);
        Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 7, 1> dq = Ad.ldlt().solve(g);
        // Active set: a joint at a limit that the step pushes outward is frozen and the step re-solved, so
        // the other joints still make progress (plain clamping stalls there).
        bool frozen[7] = {false, false, false, false, false, false, false};
        for (int pass = 0; pass < n; ++pass) {
          bool changed = false;
          for (int i = 0; i < n; ++i) {
            if (frozen[i]) continue;
            const bool at_lo = q[i] <= model.lowerLimits()[i] + 1e-12 && dq[i] < 0.0;
            const bool at_hi = q[i] >= model.upperLimits()[i] - 1e-12 && dq[i] > 0.0;
            if (at_lo || at_hi) frozen[i] = changed = true;
          }
          if (!changed) break;
          Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 7, 7> Af = Ad;
          Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 7, 1> gf = g;
          for (int i = 0; i < n; ++i) {
            if (!frozen[i]) continue;
            Af.row(i).setZero();
            Af.col(i).setZero();
            Af(i, i) = 1.0;
            gf[i] = 0.0;
          }
          dq = Af.ldlt().solve(gf);
        }
        const JointVector q_new = model.clampToLimits(q + dq);
        computeJacobian(model, q_new, data);
        lmError(data, T_torso_hand, o, err_new);
        const double cost_old = err.e.head(err.rows).squaredNorm();
        const double cost_new = err_new.e.head(err_new.rows).squaredNorm();
        if (cost_new < cost_old) {
          q = q_new;
          err = err_new;
          lambda = std::max(lambda / 3.0, 1e-12);
          improved = true;
        } else {
          lambda *= 4.0;
        }
      }
      if (!improved) {
        computeJacobian(model, q, data);  // restore data for q (stuck at a limit or a local minimum)
        break;
      }
    }
    const double total = err.pos + (o.position_only ? 0.0 : o.rotation_weight_m * err.rot);
    if (total < best_err) {
      best_err = total;
      out.position_error_m = err.pos;
      out.rotation_error_rad = err.rot;
    }
    if (err.pos <= o.tolerance_m && (o.position_only || err.rot <= o.tolerance_rad)) {
      out.q = q;
      out.position_error_m = err.pos;
      out.rotation_error_rad = err.rot;
      return out;
    }
  }
  char buf[200];
  std::snprintf(buf, sizeof buf, "no convergence after %d attempt(s): best position error %.3g m, rotation %.3g rad",
                attempts, out.position_error_m, out.rotation_error_rad);
  return Res::failure(Status::kTimeout, buf);
}

Result<NumericalIkSolution> solveNumericalIk(const ArmModel& model, const Vec3& target_torso_m,
                                             const JointVector& seed, NumericalIkOptions options, Rng* rng) {
  options.position_only = true;
  Pose T = Pose::Identity();
  T.translation() = target_torso_m;
  return solveNumericalIk(model, T, seed, options, rng);
}

}  // namespace naograsp::kinematics
