// The certified roots and delay margins of an arm of n joints (LinearDelaySystemX): against the
// closed-form two-joint functions, against an independent determinant (Eigen's LU in long double)
// and winding count, against spectra assembled from known blocks, and on the three-link preset.
#include <random>

#include <Eigen/LU>

#include "helpers.hpp"
#include "mskstab/stability/analyses.hpp"
#include "mskstab/stability/delay_margins.hpp"
#include "reference_spectra.hpp"
#include "setups.hpp"

namespace mskstab::stability {
namespace {

using Mat = model::JointMatrix<double>;
using LComplex = std::complex<long double>;

// det Delta(s) by LU in long double: independent of the Laplace expansion under test.
LComplex reference_det(const LinearDelaySystemX& y, LComplex s) {
  const int n = y.joints();
  Eigen::Matrix<LComplex, Eigen::Dynamic, Eigen::Dynamic> A(n, n);
  const LComplex e = std::exp(-s * static_cast<long double>(y.T));
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      A(i, j) = s * s * static_cast<long double>(y.M(i, j)) + s * static_cast<long double>(y.D(i, j)) +
                static_cast<long double>(y.K(i, j)) +
                e * (s * static_cast<long double>(y.Bv(i, j)) + static_cast<long double>(y.Bp(i, j)));
  return A.partialPivLu().determinant();
}
// f'(s) = f(s) tr(Delta^-1 Delta') by LU in long double.
Complex reference_slope(const LinearDelaySystemX& y, Complex s0) {
  const int n = y.joints();
  const LComplex s(s0.real(), s0.imag());
  const long double T = y.T;
  const LComplex e = std::exp(-s * T);
  Eigen::Matrix<LComplex, Eigen::Dynamic, Eigen::Dynamic> A(n, n), A1(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const long double m = y.M(i, j), d = y.D(i, j), k = y.K(i, j), bv = y.Bv(i, j), bp = y.Bp(i, j);
      A(i, j) = s * s * m + s * d + k + e * (s * bv + bp);
      A1(i, j) = 2.0L * s * m + d + e * (bv - T * (s * bv + bp));
    }
  const auto lu = A.partialPivLu();
  const LComplex f1 = lu.determinant() * lu.solve(A1).trace();
  return {static_cast<double>(f1.real()), static_cast<double>(f1.imag())};
}

Complex reference_det(const LinearDelaySystemX& y, Complex s) {
  const LComplex d = reference_det(y, LComplex(s.real(), s.imag()));
  return {static_cast<double>(d.real()), static_cast<double>(d.imag())};
}

// The scale of det Delta(s)'s terms: ||[|Delta_ij(s)|]||_F^n.
double scale_of(const LinearDelaySystemX& y, Complex s) {
  const double r = std::abs(s), e = std::exp(-s.real() * y.T);
  const Mat A =
      r * r * y.M.cwiseAbs() + r * y.D.cwiseAbs() + y.K.cwiseAbs() + e * (r * y.Bv.cwiseAbs() + y.Bp.cwiseAbs());
  return std::pow(A.norm(), y.joints());
}

// A random system shaped like an arm's linearisation: M symmetric positive definite, D diagonal
// positive, K symmetric, Bv = J^T Kv J and Bp = J^T Kp J with J of size 2 x n (rank 2 at most).
LinearDelaySystemX random_system(int n, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1), T(0.05, 1.2), pos(0.2, 1), gain(1, 80);
  auto rnd = [&](int r, int c) {
    Eigen::MatrixXd A(r, c);
    for (int i = 0; i < r; ++i)
      for (int j = 0; j < c; ++j) A(i, j) = u(rng);
    return A;
  };
  LinearDelaySystemX y;
  const Eigen::MatrixXd L = rnd(n, n);
  y.M = 0.05 * L * L.transpose() + 0.01 * Eigen::MatrixXd::Identity(n, n);
  y.D = Eigen::VectorXd::NullaryExpr(n, [&] { return 0.3 * pos(rng); }).asDiagonal();
  const Eigen::MatrixXd k = rnd(n, n), K2 = k * k.transpose();
  y.K = 5 * K2 + 0.5 * Eigen::MatrixXd::Identity(n, n);
  const Eigen::MatrixXd J = 0.4 * rnd(2, n);
  const Eigen::Vector2d kp(gain(rng), gain(rng)), kv(0.1 * gain(rng), 0.1 * gain(rng));
  y.Bv = J.transpose() * kv.asDiagonal() * J;
  y.Bp = J.transpose() * kp.asDiagonal() * J;
  y.T = T(rng);
  y.delayed_rank = std::min(n, 2);  // as linearize(PlanarArm, ...) says of J^T K J
  return y;
}

// Two joints: the n-joint functions give the closed form's numbers.
TEST(RootsN, TwoJointsAgreeWithTheClosedForm) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> re(-3, 2), im(0, 40);
  int margins = 0;
  for (const auto& c : test::random_arm_cases(24, 314)) {
    const LinearDelaySystemX x = to_dynamic(c.sys);
    const CharacteristicFunction f2(c.sys);
    const CharacteristicFunctionX fx(x);
    for (int k = 0; k < 20; ++k) {
      const Complex s(re(rng), im(rng));
      Complex a0, a1, a2, b0, b1, b2;
      f2.derivatives(s, a0, a1, a2);
      fx.derivatives(s, b0, b1, b2);
      const double scale = f2.derivative_bound(std::abs(s), s.real());
      EXPECT_LE(std::abs(a0 - b0), 2 * (f2.rounding_bound(s) + fx.rounding_bound(s)));
      EXPECT_LE(std::abs(a1 - b1), 1e-12 * scale);
      EXPECT_NEAR(fx.derivative_bound(std::abs(s), s.real()), scale, 1e-12 * scale);
      EXPECT_NEAR(fx.second_derivative_bound(std::abs(s), s.real()), f2.second_derivative_bound(std::abs(s), s.real()),
                  1e-12 * f2.second_derivative_bound(std::abs(s), s.real()));
      EXPECT_NEAR(std::abs(fx.delay_derivative(s) - f2.delay_derivative(s)), 0,
                  1e-12 * (std::abs(f2.delay_derivative(s)) + scale));
    }
    const Roots r2 = characteristic_roots(c.sys), rx = characteristic_roots(x);
    ASSERT_EQ(r2.verdict, rx.verdict);
    EXPECT_EQ(r2.unstable_count, rx.unstable_count);
    ASSERT_EQ(r2.roots.size(), rx.roots.size());
    for (std::size_t i = 0; i < r2.roots.size(); ++i)
      EXPECT_LE(std::abs(r2.roots[i] - rx.roots[i]), 1e-8 * (1 + std::abs(r2.roots[i])));
    const DelayMargins d2 = delay_margins(c.sys, 2.0), dx = delay_margins(x, 2.0);
    ASSERT_EQ(d2.crossing_frequencies.size(), dx.crossing_frequencies.size());
    for (std::size_t i = 0; i < d2.crossing_frequencies.size(); ++i)
      EXPECT_NEAR(d2.crossing_frequencies[i], dx.crossing_frequencies[i], 1e-9 * d2.crossing_frequencies[i]);
    ASSERT_EQ(d2.delay_margin.has_value(), dx.delay_margin.has_value());
    if (d2.delay_margin) {
      EXPECT_NEAR(*d2.delay_margin, *dx.delay_margin, 1e-9 * (1 + *d2.delay_margin));
      ++margins;
    }
    EXPECT_EQ(d2.intervals.size(), dx.intervals.size());
  }
  EXPECT_GT(margins, 5);
}

// n = 3..6: the expansion against LU in long double, its derivatives against central differences,
// and the bounds the argument principle relies on.
TEST(RootsN, TheExpansionItsDerivativesAndItsBoundsHold) {
  std::mt19937 rng(2025);
  std::uniform_real_distribution<double> re(-2, 1), im(0, 30), unit(0, 1);
  double worst_rounding = 0, worst_slope = 0;  // largest |f - reference| / rounding_bound seen, and of f'

  for (int n = 1; n <= model::kMaxJoints; ++n)
    for (int trial = 0; trial < 12; ++trial) {
      const LinearDelaySystemX y = random_system(n, rng);
      const CharacteristicFunctionX f(y);
      for (int k = 0; k < 10; ++k) {
        const Complex s(re(rng), im(rng));
        Complex f0, f1, f2;
        f.derivatives(s, f0, f1, f2);
        const Complex ref = reference_det(y, s);
        const double bound = f.rounding_bound(s);
        EXPECT_LE(std::abs(f0 - ref), bound) << "n = " << n << ", s = " << s;
        if (bound > 0) worst_rounding = std::max(worst_rounding, std::abs(f0 - ref) / bound);
        EXPECT_EQ(f0, f(s));
        Complex g0, g1;
        f.value_and_slope(s, g0, g1);
        const double slope_bound = f.slope_rounding_bound(s);
        EXPECT_LE(std::abs(g1 - reference_slope(y, s)), slope_bound) << "n = " << n << ", s = " << s;
        if (slope_bound > 0) worst_slope = std::max(worst_slope, std::abs(g1 - reference_slope(y, s)) / slope_bound);
        // Central differences in long double (its rounding is far below their truncation error).
        const LComplex ls(s.real(), s.imag());
        const long double h1 = 1e-6L * (1 + std::abs(s)), h2 = 1e-4L * (1 + std::abs(s));
        const LComplex l1 = (reference_det(y, ls + h1) - reference_det(y, ls - h1)) / (2 * h1);
        const LComplex l2 =
            (reference_det(y, ls + h2) - 2.0L * reference_det(y, ls) + reference_det(y, ls - h2)) / (h2 * h2);
        const Complex d1(static_cast<double>(l1.real()), static_cast<double>(l1.imag()));
        const Complex d2(static_cast<double>(l2.real()), static_cast<double>(l2.imag()));
        const double D1 = f.derivative_bound(std::abs(s), s.real()),
                     D2 = f.second_derivative_bound(std::abs(s), s.real());
        EXPECT_LE(std::abs(f1 - d1), 1e-6 * D1 + 1e-6 * std::abs(f1)) << "n = " << n;
        EXPECT_LE(std::abs(f2 - d2), 1e-3 * D2 + 1e-4 * std::abs(f2)) << "n = " << n;
        EXPECT_LE(std::abs(f1), D1);
        EXPECT_LE(std::abs(f2), D2);
        // dF/dT against a central difference in the delay.
        LinearDelaySystemX a = y, b = y;
        const double dT = 1e-6;
        a.T += dT;
        b.T -= dT;
        const Complex dfdT = (reference_det(a, s) - reference_det(b, s)) / (2 * dT);
        EXPECT_LE(std::abs(f.delay_derivative(s) - dfdT), 1e-6 * (std::abs(dfdT) + D1)) << "n = " << n;
        // Bounds over a set: the modulus bound at a larger |s| and a smaller Re s covers s.
        const double r_max = std::abs(s) * (1 + unit(rng)), re_min = s.real() - unit(rng);
        EXPECT_LE(std::abs(f1), f.derivative_bound(r_max, re_min));
        EXPECT_LE(std::abs(f2), f.second_derivative_bound(r_max, re_min));
      }
    }
  RecordProperty("worst_rounding_ratio", std::to_string(worst_rounding));
  RecordProperty("worst_slope_rounding_ratio", std::to_string(worst_slope));
  EXPECT_LT(worst_rounding, 1.0);
  EXPECT_LT(worst_slope, 1.0);
}

TEST(RootsN, AnEmptyOrMisshapenSystemIsRefused) {
  test::ExpectInputError([] { characteristic_roots(LinearDelaySystemX{}); }, {"0 joints"});
  LinearDelaySystemX y;
  y.M = Mat::Identity(3, 3);
  test::ExpectInputError([&] { delay_margins(y, 1.0); }, {"0 x 0 matrix"});
}

// One joint: s^2 + e^{-s} has the roots of the two-joint diag(s^2 + e^{-s}, s^2 + e^{-s}), single.
TEST(RootsN, OneJointHasTheSpectrumOfItsDoubledTwoJointSystem) {
  LinearDelaySystemX one;
  one.M = Mat::Identity(1, 1);
  one.D = one.K = one.Bv = Mat::Zero(1, 1);
  one.Bp = Mat::Identity(1, 1);
  one.T = 1;
  LinearDelaySystem two;
  two.M = two.Bp = Mat2::Identity();
  two.T = 1;
  const Roots r1 = characteristic_roots(one), r2 = characteristic_roots(two);
  EXPECT_TRUE(r1.complete);
  EXPECT_EQ(r1.verdict, Verdict::Unstable);
  EXPECT_EQ(r2.verdict, Verdict::Unstable);
  ASSERT_TRUE(r1.unstable_count && r2.unstable_count);
  EXPECT_EQ(2 * *r1.unstable_count, *r2.unstable_count);
  EXPECT_NEAR(r1.spectral_abscissa, r2.spectral_abscissa, 1e-7);
}

// Block diagonal: an arm's two-joint linearisation beside a damped oscillator without delayed
// term. The spectrum is the union, the verdict and unstable count the two-joint one's, the delay
// margin and crossings those of the two-joint block alone.
TEST(RootsN, ABlockDiagonalSystemHasTheSpectrumOfItsBlocks) {
  int compared = 0;
  for (const auto& c : test::random_arm_cases(10, 2718)) {
    LinearDelaySystemX y;
    auto block = [](const Mat2& A, double a) {
      Mat B = Mat::Zero(3, 3);
      B.topLeftCorner(2, 2) = A;
      B(2, 2) = a;
      return B;
    };
    y.M = block(c.sys.M, 0.02);
    y.D = block(c.sys.D, 0.05);  // 0.02 s^2 + 0.05 s + 3: roots -1.25 +- 12.18 i
    y.K = block(c.sys.K, 3.0);
    y.Bv = block(c.sys.Bv, 0);
    y.Bp = block(c.sys.Bp, 0);
    y.T = c.sys.T;
    const Roots r2 = characteristic_roots(c.sys), r3 = characteristic_roots(y);
    ASSERT_EQ(r2.verdict, r3.verdict);
    EXPECT_EQ(r2.unstable_count, r3.unstable_count);
    const double oscillator = -1.25;
    EXPECT_NEAR(r3.spectral_abscissa, std::max(r2.spectral_abscissa, oscillator),
                1e-8 * (1 + std::abs(r3.spectral_abscissa)));
    const DelayMargins d2 = delay_margins(c.sys, 2.0), d3 = delay_margins(y, 2.0);
    ASSERT_EQ(d2.crossing_frequencies.size(), d3.crossing_frequencies.size());
    for (std::size_t i = 0; i < d2.crossing_frequencies.size(); ++i)
      EXPECT_NEAR(d2.crossing_frequencies[i], d3.crossing_frequencies[i], 1e-8 * d2.crossing_frequencies[i]);
    ASSERT_EQ(d2.delay_margin.has_value(), d3.delay_margin.has_value());
    if (d2.delay_margin) { EXPECT_NEAR(*d2.delay_margin, *d3.delay_margin, 1e-8 * (1 + *d2.delay_margin)); }
    ++compared;
  }
  EXPECT_EQ(compared, 10);
}

// n = 3..6: the certified unstable count against a plain winding count of the LU determinant (no
// derivative bounds); every crossing a zero of det Delta; every delay interval's verdict against the
// certified roots inside it. Per n: the scan completes on every case and finds crossings and margins.
TEST(RootsN, CountsAndDelayIntervalsAgreeWithIndependentChecks) {
  std::mt19937 rng(99);
  for (int n : {3, 4, 5, 6}) {
    int counted = 0, intervals = 0, crossings = 0, margins = 0;
    for (int trial = 0; trial < 6; ++trial) {
      LinearDelaySystemX y = random_system(n, rng);
      if (trial % 2) {  // lower gains: stable at small delays, so that the margin is found
        y.Bv *= 0.05;
        y.Bp *= 0.05;
      }
      const Roots r = characteristic_roots(y);
      if (r.complete && r.unstable_count) {
        const double H = 1.25 * root_modulus_bound(y, 0.0) + 1;
        // The plain count: sample each side, bisect where arg f jumps.
        const std::optional<int> plain = test::winding_count_of([&](Complex s) { return reference_det(y, s); },
                                                                {{0, -H}, {H, -H}, {H, H}, {0, H}}, 4096);
        if (plain) {
          EXPECT_EQ(*r.unstable_count, *plain) << "n = " << n;
          ++counted;
        }
      }
      const DelayMargins dm = delay_margins(y, 2.0);
      EXPECT_TRUE(dm.frequencies_complete) << "n = " << n << ", trial " << trial;
      crossings += static_cast<int>(dm.crossings.size());
      margins += dm.delay_margin && *dm.delay_margin > 0;
      for (const Crossing& c : dm.crossings) {
        LinearDelaySystemX at = y;
        at.T = c.delay;
        EXPECT_LE(std::abs(reference_det(at, Complex(0, c.omega))), 1e-8 * scale_of(at, Complex(0, c.omega)));
      }
      const std::size_t stride = std::max<std::size_t>(1, dm.intervals.size() / 4);  // about four per case
      for (std::size_t k = 0; k < dm.intervals.size(); k += stride) {
        const DelayInterval& iv = dm.intervals[k];
        if (iv.verdict == Verdict::Undecided || iv.to - iv.from < 1e-6) continue;
        LinearDelaySystemX at = y;
        at.T = iv.from + 0.37 * (iv.to - iv.from);
        const Roots ri = characteristic_roots(at);
        if (ri.verdict == Verdict::Undecided) continue;
        EXPECT_EQ(ri.verdict, iv.verdict) << "n = " << n << ", T = " << at.T;
        ++intervals;
      }
    }
    EXPECT_GE(counted, 4) << "n = " << n;
    EXPECT_GE(intervals, 10) << "n = " << n;
    EXPECT_GE(crossings, 4) << "n = " << n;
    EXPECT_GE(margins, 1) << "n = " << n;
  }
}

// The three-link preset: at the paper's gains no crossing for any delay; at kp = 300 N/m and
// kv = 30 N s/m a margin of 0.0188 s (the nonlinear arm settles at T = 0.012 s and not at 0.026 s,
// docs/arms.md), its crossings zeros of det Delta and its intervals' verdicts the roots'.
TEST(RootsN, TheThreeLinkPresetIsCertified) {
  scenario::Setup setup = test::setup_of();
  setup.arm_preset = model::ArmPreset::ThreeLinkTen;
  const RootsAnalysis a = roots_analysis(setup, AnalysisOptions{});
  EXPECT_EQ(a.linearization.joints(), 3);
  EXPECT_TRUE(a.roots.complete);
  EXPECT_EQ(a.roots.verdict, Verdict::Stable);
  EXPECT_TRUE(a.margins.frequencies_complete);
  for (const Crossing& c : a.margins.crossings) {
    LinearDelaySystemX at = a.linearization;
    at.T = c.delay;
    EXPECT_LE(std::abs(reference_det(at, Complex(0, c.omega))), 1e-8 * scale_of(at, Complex(0, c.omega)));
  }
  EXPECT_TRUE(a.margins.delay_independent);
  setup.controller.fbff.kp = Vec2::Constant(300);
  setup.controller.fbff.kv = Vec2::Constant(30);
  const RootsAnalysis b = roots_analysis(setup, AnalysisOptions{});
  EXPECT_EQ(b.roots.verdict, Verdict::Unstable);
  ASSERT_TRUE(b.margins.delay_margin);
  EXPECT_NEAR(*b.margins.delay_margin, 0.0187771, 1e-6);
  EXPECT_FALSE(b.margins.crossings.empty());
  for (const Crossing& c : b.margins.crossings) {
    LinearDelaySystemX at = b.linearization;
    at.T = c.delay;
    EXPECT_LE(std::abs(reference_det(at, Complex(0, c.omega))), 1e-8 * scale_of(at, Complex(0, c.omega)));
  }
  for (std::size_t k = 0; k < b.margins.intervals.size(); k += 4) {
    const DelayInterval& iv = b.margins.intervals[k];
    LinearDelaySystemX at = b.linearization;
    at.T = 0.5 * (iv.from + iv.to);
    const Roots r = characteristic_roots(at);
    ASSERT_NE(r.verdict, Verdict::Undecided);
    EXPECT_EQ(r.verdict, iv.verdict) << "T = " << at.T;
    EXPECT_EQ(r.unstable_count, std::optional<int>(iv.unstable_count));
  }
}

}  // namespace
}  // namespace mskstab::stability
