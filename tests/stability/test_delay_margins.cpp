#include "mskstab/stability/delay_margins.hpp"

#include <random>
#include <tuple>

#include "helpers.hpp"
#include "reference_spectra.hpp"
#include "setups.hpp"

namespace mskstab::stability {
namespace {

using test::ControllerKind;
constexpr ControllerKind kFbFf = ControllerKind::FbFf, kFf = ControllerKind::Ff, kFb = ControllerKind::Fb;

LinearDelaySystem paper(ControllerKind controller, std::initializer_list<test::Change> more = {}) {
  scenario::Setup s = test::setup_of(more);
  s.set_controller(controller);
  const simulation::Scenario sc = scenario::build_scenario(s);
  return linearize(sc.model, sc.controller);
}

// No delay the scan calls stable may be certified unstable by the roots there (and the reverse),
// at several delays inside every interval.
void expect_intervals_agree_with_roots(const LinearDelaySystem& y, const DelayMargins& dm, int per_interval = 3) {
  for (const DelayInterval& iv : dm.intervals) {
    if (iv.verdict == Verdict::Undecided) continue;
    for (int k = 1; k <= per_interval; ++k) {
      LinearDelaySystem at = y;
      at.T = iv.from + (iv.to - iv.from) * k / (per_interval + 1);
      const Roots r = characteristic_roots(at);
      if (r.verdict == Verdict::Undecided) continue;
      EXPECT_EQ(r.verdict, iv.verdict) << "T = " << at.T << " in (" << iv.from << ", " << iv.to << ")";
    }
  }
}

TEST(DelayMargins, FbLosesStabilityAtARootOnTheImaginaryAxis) {
  const LinearDelaySystem y = paper(kFb);
  const DelayMargins dm = delay_margins(y, 2.0);
  ASSERT_TRUE(dm.stable_at_zero);
  ASSERT_TRUE(dm.delay_margin.has_value());
  EXPECT_GT(*dm.delay_margin, 0.0);
  EXPECT_LT(*dm.delay_margin, 0.3);
  ASSERT_FALSE(dm.crossings.empty());
  const Crossing& c = dm.crossings.front();
  LinearDelaySystem at = y;
  at.T = c.delay;
  EXPECT_LE(relative_residual(at, Complex(0, c.omega)), 1e-10);
  at.T = *dm.delay_margin - 1e-4;
  EXPECT_LT(characteristic_roots(at).spectral_abscissa, 0.0);
  at.T = *dm.delay_margin + 1e-4;
  EXPECT_GT(characteristic_roots(at).spectral_abscissa, 0.0);
}

TEST(DelayMargins, FeedforwardOnlyIsDelayIndependent) {
  const DelayMargins dm = delay_margins(paper(kFf), 2.0);
  EXPECT_TRUE(dm.delay_independent);
  EXPECT_FALSE(dm.delay_margin.has_value());
  ASSERT_EQ(dm.stable_intervals.size(), 1u);
}

// FB+FF at the paper's gains has no crossing at all: stable for every delay, however far the scan
// reaches (a count at T = 5e307 used to run out of evaluations and report the margin as 0).
TEST(DelayMargins, NoCrossingMeansTheVerdictAtZeroForEveryDelay) {
  for (double t_max : {3.0, 1e6, 1e308}) {
    const DelayMargins dm = delay_margins(paper(kFbFf), t_max);
    EXPECT_TRUE(dm.delay_independent) << t_max;
    EXPECT_FALSE(dm.delay_margin.has_value()) << t_max;
    EXPECT_TRUE(dm.margin_certified) << t_max;
    EXPECT_EQ(dm.certified_up_to, t_max);
    ASSERT_EQ(dm.intervals.size(), 1u) << t_max;
    EXPECT_EQ(dm.intervals[0].verdict, Verdict::Stable) << t_max;
    EXPECT_EQ(dm.intervals[0].unstable_count, 0) << t_max;
    ASSERT_EQ(dm.stable_intervals.size(), 1u);
    EXPECT_EQ(dm.stable_intervals[0].second, t_max);
  }
}

TEST(DelayMargins, StabilitySwitchesAreReportedAsIntervals) {
  // A system that is stable, loses stability and regains it as T grows cannot come from every
  // gain; but the intervals must agree with the roots at sample delays in any case.
  const LinearDelaySystem y = paper(kFb, {test::gains(kFb, 20, 4)});
  const DelayMargins dm = delay_margins(y, 2.0);
  for (double T = 0.02; T < 2.0; T += 0.0731) {
    LinearDelaySystem at = y;
    at.T = T;
    bool in = false;
    for (const auto& [a, b] : dm.stable_intervals) in = in || (T > a && T < b);
    EXPECT_EQ(in, characteristic_roots(at).spectral_abscissa < 0) << "T = " << T;
  }
}

// When a budget ends the scan, what follows is one undecided interval, the limit that ended it is
// named, and what was certified before it still agrees with the roots.
TEST(DelayMargins, ABudgetEndsTheScanWithOneUndecidedTailAndNamesTheLimit) {
  const LinearDelaySystem y = paper(kFb, {test::gains(kFb, 200, 30)});
  for (const auto& [crossings, evaluations, limit] :
       {std::tuple{std::size_t{5}, std::size_t{20000}, ScanLimit::MaxCrossings},
        std::tuple{std::size_t{10000}, std::size_t{100}, ScanLimit::MaxContourEvaluations}}) {
    RootOptions o;
    o.max_crossings = crossings;
    o.max_contour_evaluations = evaluations;
    const DelayMargins dm = delay_margins(y, 3.0, o);
    EXPECT_EQ(dm.limited_by, limit);
    EXPECT_LT(dm.certified_up_to, 3.0);
    ASSERT_FALSE(dm.intervals.empty());
    EXPECT_EQ(dm.intervals.back().verdict, Verdict::Undecided);
    EXPECT_EQ(dm.intervals.back().to, 3.0);
    for (std::size_t i = 0; i + 1 < dm.intervals.size(); ++i) {
      EXPECT_EQ(dm.intervals[i].to, dm.intervals[i + 1].from);
      EXPECT_FALSE(dm.intervals[i].verdict == Verdict::Undecided && dm.intervals[i + 1].verdict == Verdict::Undecided)
          << "two neighbouring undecided intervals at " << dm.intervals[i].to;
    }
    expect_intervals_agree_with_roots(y, dm, 2);
  }
}

TEST(DelayMargins, CrossingFrequenciesMatchAnIndependentScanAndTheBound) {
  auto scan = [](const LinearDelaySystem& y, double wmax) {
    // Sign changes of |z| - 1 for both roots z of det(P(w) + z Q(w)) on a fine grid.
    std::vector<double> found;
    auto g = [&](double w, int k) {
      const Complex iw(0, w);
      const Eigen::Matrix2cd P = (-w * w) * y.M.cast<Complex>() + iw * y.D.cast<Complex>() + y.K.cast<Complex>();
      const Eigen::Matrix2cd Q = iw * y.Bv.cast<Complex>() + y.Bp.cast<Complex>();
      const Complex a0 = P.determinant(), a2 = Q.determinant();
      const Complex a1 = P(0, 0) * Q(1, 1) + Q(0, 0) * P(1, 1) - P(0, 1) * Q(1, 0) - Q(0, 1) * P(1, 0);
      const Complex d = std::sqrt(a1 * a1 - 4.0 * a2 * a0);
      Complex z1 = (-a1 + d) / (2.0 * a2), z2 = (-a1 - d) / (2.0 * a2);
      if (std::abs(z1) > std::abs(z2)) std::swap(z1, z2);
      return std::abs(k == 0 ? z1 : z2) - 1.0;
    };
    const int n = 200000;
    for (int k = 0; k < 2; ++k)
      for (int i = 1; i < n; ++i) {
        const double a = wmax * i / n, b = wmax * (i + 1) / n;
        if ((g(a, k) < 0) != (g(b, k) < 0)) found.push_back(0.5 * (a + b));
      }
    std::sort(found.begin(), found.end());
    return found;
  };
  std::vector<LinearDelaySystem> systems{paper(kFb), paper(kFbFf, {test::gains(kFbFf, 150, 30)})};
  for (const auto& c : test::random_arm_cases(10, 5)) systems.push_back(c.sys);
  for (const auto& y : systems) {
    const DelayMargins dm = delay_margins(y, 3.0);
    for (double w : dm.crossing_frequencies) EXPECT_LE(w, dm.omega_bound);
    const auto ref = scan(y, 1.5 * dm.omega_bound);
    ASSERT_EQ(ref.size(), dm.crossing_frequencies.size());
    for (std::size_t i = 0; i < ref.size(); ++i) EXPECT_NEAR(dm.crossing_frequencies[i], ref[i], 1e-4 * dm.omega_bound);
    for (const Crossing& c : dm.crossings) {
      LinearDelaySystem at = y;
      at.T = c.delay;
      EXPECT_LE(relative_residual(at, Complex(0, c.omega)), 1e-10);
    }
  }
}

TEST(DelayMargins, EveryIntervalVerdictAgreesWithTheCertifiedRootsAtSampleDelays) {
  for (const auto& c : test::random_arm_cases(12, 77)) {
    const DelayMargins dm = delay_margins(c.sys, 2.0);
    const std::size_t stride = std::max<std::size_t>(1, dm.intervals.size() / 6);  // about six per case
    for (std::size_t k = 0; k < dm.intervals.size(); k += stride) {
      const DelayInterval& iv = dm.intervals[k];
      if (iv.to - iv.from < 1e-6) continue;
      LinearDelaySystem at = c.sys;
      at.T = iv.from + 0.37 * (iv.to - iv.from);
      const Roots r = characteristic_roots(at);
      if (r.verdict == Verdict::Undecided) continue;
      EXPECT_EQ(r.verdict, iv.verdict) << "T = " << at.T;
    }
  }
}

// Review finding F1: with D = Bv = 0, P and Q are real and both roots z of det(P + z Q) lie on the
// unit circle at the same frequency; each gives its own sequence of crossing delays.
TEST(DelayMargins, BothUnitRootsAtOneFrequencyGiveCrossings) {
  std::mt19937 g(2);
  std::uniform_real_distribution<double> U(-1, 1);
  int with_two = 0;
  for (int trial = 0; trial < 30; ++trial) {
    LinearDelaySystem y;
    Mat2 A, B;
    A << U(g), U(g), U(g), U(g);
    B << U(g), U(g), U(g), U(g);
    y.K = 3 * A * A.transpose() + Mat2::Identity();
    y.Bp = 0.8 * B;
    const DelayMargins dm = delay_margins(y, 6.0);
    ASSERT_TRUE(dm.frequencies_complete);
    std::size_t phases = 0;
    for (double w : dm.crossing_frequencies)
      phases +=
          std::count_if(dm.crossings.begin(), dm.crossings.end(), [&](const Crossing& c) { return c.omega == w; }) > 0;
    with_two += dm.crossings.size() > phases;
    expect_intervals_agree_with_roots(y, dm, 2);
  }
  EXPECT_GT(with_two, 0);
}

// Review finding F2: a badly scaled system (K = diag(1, 1e12)) whose low crossing frequencies the
// companion-matrix method lost. The scan may say "undecided", never "stable" where it is not.
TEST(DelayMargins, BadlyScaledSystemIsNeverWronglyStable) {
  for (double c : {0.0, 0.3}) {
    const double k2 = c == 0 ? 1e12 : 1e10;
    LinearDelaySystem y;
    y.D = Mat2(Vec2(0.2, std::sqrt(k2)).asDiagonal());
    y.K << 1, c, c, k2;
    y.Bp = Mat2(Vec2(0.5, 0).asDiagonal());
    const DelayMargins dm = delay_margins(y, 10.0);
    LinearDelaySystem at = y;
    at.T = 1.0;
    ASSERT_EQ(characteristic_roots(at).verdict, Verdict::Unstable);
    for (const auto& [a, b] : dm.stable_intervals) EXPECT_FALSE(a < 1.0 && 1.0 < b) << "c = " << c;
    EXPECT_FALSE(dm.delay_independent);
    expect_intervals_agree_with_roots(y, dm, 2);
  }
}

// Review finding F3: Q nearly singular; the crossing delay comes from the polished (w, T), not
// from a quadratic formula that cancels.
TEST(DelayMargins, NearlySingularDelayedTermKeepsThePolishedDelay) {
  LinearDelaySystem y;
  y.D = Mat2(Vec2(0.2, 5).asDiagonal());
  y.K = Mat2(Vec2(1, 4).asDiagonal());
  y.Bp = Mat2(Vec2(0.5, 1e-13).asDiagonal());
  y.Bv = Mat2(Vec2(0, 1e-13).asDiagonal());
  const DelayMargins dm = delay_margins(y, 8.0);
  for (double T : {3.9440, 3.9445, 3.9450}) {
    LinearDelaySystem at = y;
    at.T = T;
    ASSERT_EQ(characteristic_roots(at).verdict, Verdict::Unstable) << T;
    for (const auto& [a, b] : dm.stable_intervals) EXPECT_FALSE(a < T && T < b) << "T = " << T;
  }
  expect_intervals_agree_with_roots(y, dm, 3);
}

TEST(DelayMargins, CrossingFrequenciesOfADecoupledCaseInClosedForm) {
  // Two damped oscillators s^2 + d s + k + b e^{-sT}: a crossing where |k - w^2 + i w d| = b, i.e.
  // w^4 + (d^2 - 2k) w^2 + k^2 - b^2 = 0.
  const Vec2 k(4, 9), d(0.5, 0.2), b(1.5, 2.0);
  LinearDelaySystem y;
  y.K = Mat2(k.asDiagonal());
  y.D = Mat2(d.asDiagonal());
  y.Bp = Mat2(b.asDiagonal());
  std::vector<double> expected;
  for (int j = 0; j < 2; ++j) {
    const double p = d[j] * d[j] - 2 * k[j], q = k[j] * k[j] - b[j] * b[j], disc = p * p / 4 - q;
    for (double sgn : {-1.0, 1.0})
      if (const double w2 = -p / 2 + sgn * std::sqrt(disc); w2 > 0) expected.push_back(std::sqrt(w2));
  }
  std::sort(expected.begin(), expected.end());
  const auto w = crossing_frequencies(y, root_modulus_bound(y, 0));
  ASSERT_TRUE(w.has_value());
  std::vector<double> found;  // the genuine ones (S also vanishes where z1 conj(z2) = 1)
  for (const CandidateFrequency& c : *w) {
    const Complex s(0, c.omega);
    const double r1 = std::abs(std::abs(k[0] - c.omega * c.omega + Complex(0, c.omega * d[0])) - b[0]);
    const double r2 = std::abs(std::abs(k[1] - c.omega * c.omega + Complex(0, c.omega * d[1])) - b[1]);
    if (std::min(r1, r2) < 1e-9) found.push_back(c.omega);
    EXPECT_TRUE(c.isolated);
  }
  ASSERT_EQ(found.size(), expected.size());
  for (std::size_t i = 0; i < found.size(); ++i) EXPECT_NEAR(found[i], expected[i], 1e-12 * expected[i]);
}

// Issue 24: FB 0.1 um inside the reach. det Bp = det(J)^2 det Kp nearly vanishes (3.2e-6 against
// terms of 6.6), so the resultant has zeros near w = 0 (one at 4.5e-7 rad/s) far below the rounding
// of its double-precision coefficients; the isolation ran out and the margin read 0.0 ("unstable
// without delay") beside a certified "stable at zero". Isolated again in quadruple precision: the
// crossing at w = 5.025 rad/s, T = 0.235746 s.
TEST(DelayMargins, ANearlySingularTargetIsIsolatedInQuadruplePrecision) {
  const LinearDelaySystem y =
      paper(kFb, {test::delay(0.05), test::target(Vec2(0.5489999, 0.0)), test::gains(kFb, 20.0, 2.0)});
  const DelayMargins dm = delay_margins(y, 3.0);
  EXPECT_TRUE(dm.frequencies_complete);
  EXPECT_EQ(dm.limited_by, ScanLimit::None);
  EXPECT_TRUE(dm.stable_at_zero);
  ASSERT_TRUE(dm.delay_margin.has_value());
  EXPECT_TRUE(dm.margin_certified);
  EXPECT_TRUE(dm.margin_reason.empty());
  EXPECT_NEAR(*dm.delay_margin, 0.235746, 1e-6);
  ASSERT_FALSE(dm.crossings.empty());
  EXPECT_NEAR(dm.crossings.front().omega, 5.02505, 1e-4);
  LinearDelaySystem at = y;
  for (const double T : {*dm.delay_margin - 1e-3, *dm.delay_margin + 1e-3}) {
    at.T = T;
    EXPECT_EQ(characteristic_roots(at).verdict, T < *dm.delay_margin ? Verdict::Stable : Verdict::Unstable) << T;
  }
  expect_intervals_agree_with_roots(y, dm, 2);
}

// A margin that is not proven is no number: empty, with its reason and what is proven. Two
// identical decoupled oscillators s^2 + 0.5 s + 4 + 1.5 e^{-sT}: S = (|q|^2 - |p|^2)^4 has only
// multiple zeros, which the isolation cannot resolve, so a window around each crossing delay stays
// undecided: stable below it, unstable above it, the margin in between, not certified. With the
// second oscillator too weak to cross, the same first crossing is isolated and the margin certified.
// A root at s = 0 for every delay (K = 0, Bp singular) leaves the count at T = 0 undecided.
TEST(DelayMargins, AnUncertifiedMarginIsEmptyWithItsReasonAndWhatIsProven) {
  LinearDelaySystem twin;
  twin.D = Mat2(Vec2(0.5, 0.5).asDiagonal());
  twin.K = Mat2(Vec2(4, 4).asDiagonal());
  twin.Bp = Mat2(Vec2(1.5, 1.5).asDiagonal());
  LinearDelaySystem single = twin;
  single.Bp(1, 1) = 0.1;
  const DelayMargins certified = delay_margins(single, 6.0);
  ASSERT_TRUE(certified.delay_margin.has_value());
  EXPECT_TRUE(certified.margin_certified);
  const DelayMargins dm = delay_margins(twin, 6.0);
  EXPECT_TRUE(dm.stable_at_zero);
  EXPECT_FALSE(dm.margin_certified);
  EXPECT_FALSE(dm.delay_margin.has_value());
  ASSERT_TRUE(dm.stable_below.has_value());
  ASSERT_TRUE(dm.unstable_from.has_value());
  EXPECT_LE(*dm.stable_below, *certified.delay_margin);
  EXPECT_GE(*dm.unstable_from, *certified.delay_margin);
  EXPECT_LT(*dm.unstable_from - *dm.stable_below, 1e-4);
  EXPECT_EQ(dm.margin_reason.rfind("not certified: stable on [0, ", 0), 0u) << dm.margin_reason;
  for (const DelayInterval& iv : dm.intervals)
    if (iv.from < *dm.stable_below) { EXPECT_EQ(iv.verdict, Verdict::Stable) << iv.from; }
  expect_intervals_agree_with_roots(twin, dm, 2);

  LinearDelaySystem zero;  // det Delta(0) = det Bp = 0 whatever T is
  zero.D = Mat2::Identity();
  zero.Bp << 1, 1, 1, 1;
  const DelayMargins z = delay_margins(zero, 2.0);
  EXPECT_EQ(z.at_zero, Verdict::Undecided);
  EXPECT_FALSE(z.margin_certified);
  EXPECT_FALSE(z.delay_margin.has_value());
  EXPECT_FALSE(z.stable_below.has_value());
  EXPECT_EQ(z.margin_reason.rfind("not certified: the count at T = 0 failed", 0), 0u) << z.margin_reason;
}

}  // namespace
}  // namespace mskstab::stability
