// The two-lane sine/cosine kernel of the right-hand side against long double references.
#include "mskstab/model/internal/sincos.hpp"

#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "mskstab/model/arm.hpp"

namespace mskstab::model {
namespace {

// Error of `got` in units in the last place of the correctly rounded double of `ref`.
double ulp_error(double got, long double ref) {
  const double r = static_cast<double>(ref);
  const double ulp = r == 0 ? std::numeric_limits<double>::denorm_min()
                            : std::nextafter(std::abs(r), std::numeric_limits<double>::infinity()) - std::abs(r);
  return static_cast<double>(std::fabs(static_cast<long double>(got) - ref) / ulp);
}

struct Worst {
  double sin = 0, cos = 0;
  void add(double x, double s, double c) {
    sin = std::max(sin, ulp_error(s, sinl(static_cast<long double>(x))));
    cos = std::max(cos, ulp_error(c, cosl(static_cast<long double>(x))));
  }
};

class SinCosRange : public ::testing::TestWithParam<double> {};

// fdlibm's kernels are below one ulp; so must be the vector version, on both lanes, over the whole
// range where the fast reduction is used (the last range reaches 2^19 pi/2).
TEST_P(SinCosRange, BelowOneUlpOnBothLanesAndScalar) {
  const double range = GetParam();
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-range, range);
  Worst lanes, scalar;
  for (int i = 0; i < 100000; ++i) {
    const double x[2] = {u(rng), u(rng)};
    double s[2], c[2];
    sincos2(x, s, c);
    lanes.add(x[0], s[0], c[0]);
    lanes.add(x[1], s[1], c[1]);
    double s1, c1;
    sincos1(x[0], s1, c1);
    scalar.add(x[0], s1, c1);
    ASSERT_EQ(s1, s[0]) << "scalar and vector paths differ at x = " << x[0];
    ASSERT_EQ(c1, c[0]) << "scalar and vector paths differ at x = " << x[0];
  }
  EXPECT_LT(lanes.sin, 1.0) << "range " << range;
  EXPECT_LT(lanes.cos, 1.0) << "range " << range;
  EXPECT_LT(scalar.sin, 1.0);
  EXPECT_LT(scalar.cos, 1.0);
}

INSTANTIATE_TEST_SUITE_P(Ranges, SinCosRange, ::testing::Values(0.78, 3.2, 20.0, 1.0e3, 8.2e5));

// Near multiples of pi/2 the result is tiny and the reduction must keep its relative accuracy;
// this is where a two-part pi/2 fails.
TEST(SinCos, RelativeAccuracyNearMultiplesOfHalfPi) {
  Worst w;
  for (int k = -20000; k <= 20000; ++k) {
    const double x0 = k * (M_PI / 2);
    for (const double x : {std::nextafter(x0, -1e9), x0, std::nextafter(x0, 1e9)}) {
      double s, c;
      sincos1(x, s, c);
      w.add(x, s, c);
    }
  }
  EXPECT_LT(w.sin, 1.0);
  EXPECT_LT(w.cos, 1.0);
}

TEST(SinCos, SignedZeroNonFiniteAndHugeArgumentsFollowTheCLibrary) {
  double s, c;
  sincos1(-0.0, s, c);
  EXPECT_EQ(s, 0.0);
  EXPECT_TRUE(std::signbit(s)) << "sin(-0) must be -0";
  EXPECT_EQ(c, 1.0);
  for (const double x : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                         -std::numeric_limits<double>::infinity()}) {
    sincos1(x, s, c);
    EXPECT_TRUE(std::isnan(s) && std::isnan(c)) << x;
  }
  for (const double x : {std::nextafter(detail::kMediumRange, 1e300), 1e7, -3.3e12, 1e300}) {
    sincos1(x, s, c);
    EXPECT_EQ(s, std::sin(x)) << x;
    EXPECT_EQ(c, std::cos(x)) << x;
  }
  // One lane out of range sends both to the C library; the in-range lane stays correct.
  const double x[2] = {0.7, 1e9};
  double s2[2], c2[2];
  sincos2(x, s2, c2);
  EXPECT_EQ(s2[1], std::sin(1e9));
  EXPECT_LT(ulp_error(s2[0], sinl(0.7L)), 1.0);
  EXPECT_LT(ulp_error(c2[0], cosl(0.7L)), 1.0);
}

TEST(SinCos, TrigOfTheSumAgreesWithTheLibrary) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-4.0, 4.0);
  for (int i = 0; i < 10000; ++i) {
    const Vec2 th(u(rng), u(rng));
    const Trig t(th);
    EXPECT_NEAR(t.s12, std::sin(th[0] + th[1]), 1e-15);
    EXPECT_NEAR(t.c12, std::cos(th[0] + th[1]), 1e-15);
  }
}

}  // namespace
}  // namespace mskstab::model
