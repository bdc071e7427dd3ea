// The IK's own elementary functions (src/kinematics/ik_fast_math.hpp, after Cephes) against the C library:
// within a few ulp over the ranges the IK uses, and the two-lane (SSE2) forms bit-identical to the one-lane ones.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>

#include "../src/kinematics/ik_fast_math.hpp"

namespace naograsp::kinematics::ik {
namespace {

// Distance in units in the last place between two finite doubles of the same sign (0 for equal values).
double ulps(double a, double b) {
  if (a == b) return 0.0;
  const double scale = std::max(std::abs(b), std::numeric_limits<double>::min());
  return std::abs(a - b) / (std::nextafter(scale, INFINITY) - scale);
}

std::uint64_t bits(double x) {
  std::uint64_t u;
  std::memcpy(&u, &x, sizeof u);
  return u;
}

TEST(IkFastMath, Atan2IsWithinTwoUlpsOfTheCLibrary) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-2.0, 2.0), e(-12.0, 3.0);
  double worst = 0.0;
  for (int k = 0; k < 200000; ++k) {
    // Magnitudes over many decades, both signs, and the octant boundaries (|y| = |x|, one of them 0).
    const double y = std::copysign(std::pow(10.0, e(rng)), u(rng)), x = std::copysign(std::pow(10.0, e(rng)), u(rng));
    worst = std::max(worst, ulps(fastAtan2(y, x), std::atan2(y, x)));
    ASSERT_LE(ulps(fastAtan2(y, y), std::atan2(y, y)), 2.0) << y;
    ASSERT_LE(ulps(fastAtan2(y, -y), std::atan2(y, -y)), 2.0) << y;
  }
  EXPECT_EQ(fastAtan2(0.0, 1.0), 0.0);
  EXPECT_EQ(fastAtan2(1.0, 0.0), std::atan2(1.0, 0.0));
  EXPECT_EQ(fastAtan2(0.0, 0.0), 0.0);
  EXPECT_LE(worst, 2.0);
}

TEST(IkFastMath, SinCosIsWithinTwoUlpsOfTheCLibraryOverAFewTurns) {
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> u(-4.0 * kPi, 4.0 * kPi);
  double worst = 0.0;
  for (int k = 0; k < 200000; ++k) {
    const double x = u(rng);
    double s, c;
    fastSinCos(x, s, c);
    // Near a zero of sin or cos the relative error of any double evaluation is unbounded; compare there in
    // absolute terms (1e-16), elsewhere in ulps.
    if (std::abs(std::sin(x)) > 1e-3) worst = std::max(worst, ulps(s, std::sin(x)));
    else ASSERT_NEAR(s, std::sin(x), 1e-16) << x;
    if (std::abs(std::cos(x)) > 1e-3) worst = std::max(worst, ulps(c, std::cos(x)));
    else ASSERT_NEAR(c, std::cos(x), 1e-16) << x;
  }
  EXPECT_LE(worst, 2.0);
}

#if NAOGRASP_SWIVEL_PAIRS
TEST(IkFastMath, TheTwoLaneAtan2IsBitIdenticalToTheOneLane) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int k = 0; k < 100000; ++k) {
    const double y0 = u(rng), x0 = u(rng), y1 = k % 7 == 0 ? 0.0 : u(rng), x1 = k % 11 == 0 ? 0.0 : u(rng);
    const TwoLanes::D y = {y0, y1}, x = {x0, x1};
    const TwoLanes::D a = atan2T<TwoLanes>(y, x);
    ASSERT_EQ(bits(a[0]), bits(atan2T<OneLane>(y0, x0))) << y0 << " " << x0;
    ASSERT_EQ(bits(a[1]), bits(atan2T<OneLane>(y1, x1))) << y1 << " " << x1;
    ASSERT_EQ(bits(atan2T<OneLane>(y0, x0)), bits(fastAtan2(y0, x0))) << y0 << " " << x0;
  }
}
#endif

}  // namespace
}  // namespace naograsp::kinematics::ik
