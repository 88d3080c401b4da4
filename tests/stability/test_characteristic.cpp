#include "mskstab/stability/characteristic.hpp"

#include <random>

#include "helpers.hpp"
#include "reference_spectra.hpp"

namespace mskstab::stability {
namespace {

// det Delta in long double, for the rounding bound.
std::complex<long double> det_long(const LinearDelaySystem& y, Complex s0) {
  using L = long double;
  using C = std::complex<L>;
  const C s(s0.real(), s0.imag()), e = std::exp(-s * L(y.T));
  auto at = [&](int i, int j) {
    return s * s * L(y.M(i, j)) + s * L(y.D(i, j)) + L(y.K(i, j)) + e * (s * L(y.Bv(i, j)) + L(y.Bp(i, j)));
  };
  return at(0, 0) * at(1, 1) - at(0, 1) * at(1, 0);
}

std::vector<Complex> sample_points(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> re(-5, 3), im(-120, 120);
  std::vector<Complex> out;
  for (int i = 0; i < n; ++i) out.emplace_back(re(rng), im(rng));
  return out;
}

TEST(CharacteristicFunction, DerivativesMatchCentralDifferences) {
  for (const auto& c : test::random_arm_cases(20, 7)) {
    const CharacteristicFunction f(c.sys);
    for (const Complex& s : sample_points(20, 11)) {
      Complex f0, f1, f2, g0, g1;
      f.derivatives(s, f0, f1, f2);
      f.value_and_slope(s, g0, g1);
      EXPECT_EQ(f0, g0);
      EXPECT_EQ(f1, g1);
      EXPECT_LE(std::abs(f0 - f(s)), 1e-13 * (1 + std::abs(f0)));
      const double h = 1e-5 * (1 + std::abs(s));
      Complex a0, a1, a2, b0, b1, b2;
      f.derivatives(s + h, a0, a1, a2);
      f.derivatives(s - h, b0, b1, b2);
      EXPECT_LE(std::abs((a0 - b0) / (2 * h) - f1), 1e-6 * (std::abs(f1) + std::abs(f0) / (1 + std::abs(s))));
      EXPECT_LE(std::abs((a1 - b1) / (2 * h) - f2), 1e-6 * (std::abs(f2) + std::abs(f1) / (1 + std::abs(s))));
    }
  }
}

TEST(CharacteristicFunction, BoundsHoldAtRandomPoints) {
  for (const auto& c : test::random_arm_cases(20, 8)) {
    const CharacteristicFunction f(c.sys);
    for (const Complex& s : sample_points(50, 12)) {
      Complex f0, f1, f2;
      f.derivatives(s, f0, f1, f2);
      // Rounding: against long double.
      const auto exact = det_long(c.sys, s);
      const double err = std::abs(std::complex<long double>(f0.real(), f0.imag()) - exact);
      EXPECT_LE(err, f.rounding_bound(s)) << "s = " << s;
      // |f'| and |f''| at s are within the bounds for |s| <= |s|, Re >= Re s.
      EXPECT_LE(std::abs(f1), f.derivative_bound(std::abs(s), s.real()));
      EXPECT_LE(std::abs(f2), f.second_derivative_bound(std::abs(s), s.real()));
      EXPECT_LE(f.slope_rounding_bound(s), 1e-11 * f.derivative_bound(std::abs(s), s.real()));
    }
  }
}

TEST(CharacteristicFunction, RelativeResidualIsScaleFree) {
  const auto c = test::random_arm_cases(1, 9)[0];
  LinearDelaySystem scaled = c.sys;
  for (Mat2* X : {&scaled.M, &scaled.D, &scaled.K, &scaled.Bv, &scaled.Bp}) *X *= 1e3;
  const Complex s(-1.3, 7.2);
  EXPECT_NEAR(CharacteristicFunction(c.sys).relative_residual(s), CharacteristicFunction(scaled).relative_residual(s),
              1e-12);
}

}  // namespace
}  // namespace mskstab::stability
