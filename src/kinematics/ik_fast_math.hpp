#pragma once
// Private to the kinematics module: the elementary functions of the IK after Cephes (atan2, sincos), several times
// cheaper than glibc's and full double precision in the ranges used, written once for "lanes" (one double, or
// two in an SSE2 register) so that the swivel search can evaluate two angles at a time bit-identically.
#include <algorithm>
#include <cmath>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "naograsp/core/types.hpp"

namespace naograsp::kinematics::ik {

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

}  // namespace naograsp::kinematics::ik
