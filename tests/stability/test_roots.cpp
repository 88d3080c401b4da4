#include "mskstab/stability/roots.hpp"

#include "mskstab/stability/delay_margins.hpp"

#include <Eigen/Eigenvalues>

#include "helpers.hpp"
#include "mskstab/simulation/simulator.hpp"
#include "mskstab/stability/linearization.hpp"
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

// The FB+FF cases of issue 9: delay, target and (kp, kv, gamma).
LinearDelaySystem issue_case(double T, Vec2 x_d, double kp, double kv, double gamma) {
  return paper(kFbFf, {test::delay(T), test::target(x_d), test::gains(kFbFf, kp, kv, gamma)});
}

TEST(Roots, EveryReportedRootSatisfiesTheCharacteristicEquation) {
  for (ControllerKind c : {kFbFf, kFf, kFb}) {
    const Roots r = characteristic_roots(paper(c));
    ASSERT_FALSE(r.roots.empty()) << to_string(c);
    for (std::size_t i = 0; i < r.roots.size(); ++i)
      EXPECT_LE(r.residuals[i], 1e-10) << to_string(c) << " root " << r.roots[i];
    for (std::size_t i = 1; i < r.roots.size(); ++i) EXPECT_GE(r.roots[i - 1].real(), r.roots[i].real());
  }
}

TEST(Roots, AtZeroDelayTheyAreTheEigenvaluesOfTheUndelayedSystem) {
  LinearDelaySystem y = paper(kFbFf);
  y.T = 0;
  const Roots r = characteristic_roots(y);
  Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
  const Mat2 Mi = y.M.inverse();
  A.block<2, 2>(0, 2).setIdentity();
  A.block<2, 2>(2, 0) = -Mi * (y.K + y.Bp);
  A.block<2, 2>(2, 2) = -Mi * (y.D + y.Bv);
  const Eigen::Vector4cd ev = Eigen::EigenSolver<Eigen::Matrix4d>(A).eigenvalues();
  ASSERT_EQ(r.roots.size(), 4u);
  for (const Complex& s : r.roots) {
    double best = 1e300;
    for (int i = 0; i < 4; ++i) best = std::min(best, std::abs(ev[i] - s));
    EXPECT_LT(best, 1e-10 * (1 + std::abs(s)));
  }
}

TEST(Roots, DoubleRootsOfSSquaredPlusExpMinusS) {
  LinearDelaySystem y;  // M = I, D = K = Bv = 0, Bp = I, T = 1: det = (s^2 + e^{-s})^2
  y.Bp = Mat2::Identity();
  y.T = 1.0;
  const Roots r = characteristic_roots(y);
  ASSERT_GE(r.roots.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(r.roots[i].real(), 0.3252, 5e-5);
    EXPECT_NEAR(std::abs(r.roots[i].imag()), 0.7853, 5e-5);
    EXPECT_LE(std::abs(r.roots[i] * r.roots[i] + std::exp(-r.roots[i])), 1e-12);
  }
  EXPECT_EQ(r.unstable_count, 4);  // two double roots
  EXPECT_TRUE(r.complete);
  EXPECT_EQ(r.verdict, Verdict::Unstable);
}

TEST(Roots, RightmostRootsDoNotDependOnTheDiscretisationSize) {
  for (ControllerKind c : {kFbFf, kFb}) {
    RootOptions a, b;
    a.collocation_points = 12;
    b.collocation_points = 24;
    const Roots ra = characteristic_roots(paper(c), a), rb = characteristic_roots(paper(c), b);
    for (int i = 0; i < 4; ++i)
      EXPECT_LT(std::abs(ra.roots[i] - rb.roots[i]), 1e-9) << to_string(c) << " " << ra.roots[i] << " " << rb.roots[i];
  }
}

TEST(Roots, FbIsUnstableAndFbFfStableAtThePaperDelay) {
  const Roots fb = characteristic_roots(paper(kFb));
  const Roots fbff = characteristic_roots(paper(kFbFf));
  EXPECT_GT(fb.spectral_abscissa, 0.0);
  EXPECT_GE(fb.unstable_count, 2);
  EXPECT_LT(fbff.spectral_abscissa, 0.0);
  EXPECT_EQ(fbff.unstable_count, 0);
  EXPECT_EQ(fb.verdict, Verdict::Unstable);
  EXPECT_EQ(fbff.verdict, Verdict::Stable);
  EXPECT_TRUE(fb.complete && fbff.complete);
}

TEST(Roots, HighGainReconstructionIsUnstableForBoth) {  // docs/model.md's warning about Table V
  EXPECT_GT(characteristic_roots(paper(kFbFf, {test::gains(kFbFf, 100, 10)})).spectral_abscissa, 0.0);
  EXPECT_GT(characteristic_roots(paper(kFb, {test::gains(kFb, 100, 10)})).spectral_abscissa, 0.0);
}

// The nonlinear simulator, started 1 mm from the target, decays on the stable side of the exact
// boundary and grows on the unstable side.
TEST(Roots, NonlinearSimulationAgreesOnBothSidesOfTheExactBoundary) {
  auto sa = [](double kp) {
    return characteristic_roots(paper(kFbFf, {test::gains(kFbFf, kp, 2.5)})).spectral_abscissa;
  };
  double lo = 12, hi = 150;  // stable at 12, unstable at 150 (kv = 2.5)
  ASSERT_LT(sa(lo), 0);
  ASSERT_GT(sa(hi), 0);
  for (int i = 0; i < 60; ++i) {
    const double m = 0.5 * (lo + hi);
    (sa(m) < 0 ? lo : hi) = m;
  }
  const double kp_star = lo;
  for (double factor : {0.9, 1.1}) {
    const double kp = kp_star * factor;
    const double rate = sa(kp);
    simulation::Simulator sim;
    const simulation::Scenario s = test::scenario_of(
        {test::gains(kFbFf, kp, 2.5), test::start(Vec2(-0.2, 0.201)), test::t_final(15), test::rk4_step(0.005)});
    const simulation::Outcome o = sim.run(s);
    if (factor < 1) {
      EXPECT_LT(rate, 0);
      EXPECT_LT(o.max_error_last_half_second, 0.3e-3) << "kp = " << kp << ", rate " << rate;
    } else {
      EXPECT_GT(rate, 0);
      EXPECT_GT(o.max_error_last_half_second, 3e-3) << "kp = " << kp << ", rate " << rate;
    }
  }
}

// ---- certified completeness ----------------------------------------------------------------

// (s + 5)(s + e^{-s}) and (s + 3)(s + 2 e^{-s}) on the diagonal: the roots are -5, -3 and the
// Lambert values W_k(-1), W_k(-2) (x' = -x(t - 1) and x' = -2 x(t - 1)).
TEST(CertifiedRoots, LambertSpectrumIsFoundCompletely) {
  LinearDelaySystem y;
  y.M = Mat2::Identity();
  y.D = Mat2(Vec2(5, 3).asDiagonal());
  y.Bv = Mat2(Vec2(1, 2).asDiagonal());
  y.Bp = Mat2(Vec2(5, 6).asDiagonal());
  y.T = 1;
  RootOptions o;
  o.count = 1000;
  const Roots r = characteristic_roots(y, o);
  ASSERT_TRUE(r.complete);
  EXPECT_EQ(r.verdict, Verdict::Unstable);  // a = 2 > pi / 2
  std::vector<Complex> expected;
  for (double a : {1.0, 2.0})
    for (int k = -40; k <= 40; ++k) {
      const Complex w = test::lambert_w(Complex(-a, 0), k);
      ASSERT_LT(std::abs(w * std::exp(w) + a), 1e-12 * a);
      if (w.real() >= r.region.sigma) expected.push_back(w);
    }
  for (double x : {-5.0, -3.0})
    if (x >= r.region.sigma) expected.emplace_back(x, 0);
  EXPECT_EQ(static_cast<int>(expected.size()), r.count_in_region);
  for (const Complex& w : expected) {
    double best = 1e300;
    for (const Complex& s : r.roots) best = std::min(best, std::abs(s - w));
    EXPECT_LT(best, 1e-10 * (1 + std::abs(w))) << "missing W = " << w;
  }
  EXPECT_NEAR(r.spectral_abscissa, test::lambert_w(Complex(-2, 0), 0).real(), 1e-12);
  EXPECT_EQ(r.unstable_count, 2);
}

TEST(CertifiedRoots, OrdinaryDifferentialEquationCase) {
  LinearDelaySystem y = paper(kFf);  // no delayed term: the four eigenvalues, whatever T is
  const Roots r = characteristic_roots(y);
  ASSERT_TRUE(r.complete);
  EXPECT_EQ(r.verdict, Verdict::Stable);
  EXPECT_EQ(r.roots.size(), 4u);
  y.T = 0;
  const Roots r0 = characteristic_roots(y);
  for (std::size_t i = 0; i < 4; ++i)
    EXPECT_LT(std::abs(r.roots[i] - r0.roots[i]), 1e-10 * (1 + std::abs(r0.roots[i])));
}

TEST(CertifiedRoots, ARootOnTheImaginaryAxisIsUndecided) {
  LinearDelaySystem y;  // s (s + e^{-s}) twice: a double root at s = 0
  y.Bv = Mat2::Identity();
  y.T = 1;
  const Roots r = characteristic_roots(y);
  EXPECT_EQ(r.verdict, Verdict::Undecided);
  EXPECT_FALSE(r.stable());
  EXPECT_FALSE(unstable_root_count(y).has_value());
}

// s (s + e^{-s}) (s^2 - 1): the root at +1 proves instability although the one at 0 cannot be
// placed, and the number of unstable roots is then unknown (1 or 2), not 1.
TEST(CertifiedRoots, AProvenUnstableRootDecidesDespiteARootOnTheAxis) {
  LinearDelaySystem y;
  y.Bv = Vec2(1, 0).asDiagonal();
  y.K = Vec2(0, -1).asDiagonal();
  y.T = 1;
  const Roots r = characteristic_roots(y);
  EXPECT_EQ(r.verdict, Verdict::Unstable);
  EXPECT_FALSE(r.unstable_count.has_value());
  ASSERT_FALSE(r.roots.empty());
  EXPECT_NEAR(r.roots.front().real(), 1.0, 1e-12);
  EXPECT_FALSE(unstable_root_count(y).has_value());
}

// The three reproducers of issue 9, with default settings.
TEST(CertifiedRoots, IssueReproducersGetTheRightCountAndVerdict) {
  {
    const LinearDelaySystem first = issue_case(0.49925, Vec2(0.3353, 0.0336), 113.3597, 24.9351, 336.121);
    const Roots r = characteristic_roots(first);
    ASSERT_TRUE(r.complete);
    EXPECT_EQ(r.unstable_count, 10);
    EXPECT_EQ(r.verdict, Verdict::Unstable);
    RootOptions all;
    all.count = 100;
    const Roots a = characteristic_roots(first, all);
    const Complex missed(0.176333, 42.445);  // the pair the uncertified search left out
    EXPECT_TRUE(std::any_of(a.roots.begin(), a.roots.end(), [&](Complex s) { return std::abs(s - missed) < 1e-3; }));
  }
  const LinearDelaySystem second = issue_case(0.91137, Vec2(-0.0189, 0.1015), 56.3839, 21.0187, 383.6947);
  {
    const Roots r = characteristic_roots(second);
    ASSERT_TRUE(r.complete);
    EXPECT_EQ(r.verdict, Verdict::Unstable);
    EXPECT_FALSE(r.stable());
    EXPECT_NEAR(r.spectral_abscissa, 0.0204, 1e-4);
    EXPECT_EQ(r.unstable_count, 4);
    EXPECT_NEAR(std::abs(r.roots[0].imag()), 30.93, 0.01);
    EXPECT_NEAR(r.roots[2].real(), 0.0130, 1e-4);
    EXPECT_NEAR(std::abs(r.roots[2].imag()), 37.66, 0.01);
    // The interval [0.848, 3.0] said to be stable is unstable throughout.
    const DelayMargins dm = delay_margins(second, 3.0);
    for (const auto& [a, b] : dm.stable_intervals) EXPECT_LT(b, 0.848);
    for (double T : {0.85, 1.2, 2.0, 2.9}) {
      LinearDelaySystem at = second;
      at.T = T;
      EXPECT_EQ(characteristic_roots(at).verdict, Verdict::Unstable) << "T = " << T;
    }
  }
  {
    const Roots r = characteristic_roots(issue_case(0.91137, Vec2(-0.0189, 0.1015), 56.3839, 22.0187, 383.6947));
    ASSERT_TRUE(r.complete);
    EXPECT_EQ(r.verdict, Verdict::Unstable);
    ASSERT_TRUE(r.unstable_count.has_value());
    EXPECT_GT(*r.unstable_count, 0);  // consistent with "not stable"
    EXPECT_GT(r.spectral_abscissa, 0);
  }
}

// Seeded random linearisations of the arm over the issue's ranges: the certified result is
// complete; its region holds exactly the roots an independent winding count finds there; no root
// of an independent search (the full generator at N = 64) in the region is left out; and the
// verdict, the unstable count and the abscissa agree with each other and with an independent count
// of the roots in Re s >= 0.
TEST(CertifiedRoots, NoRootInTheRegionIsLeftOutOnRandomArmCases) {
  RootOptions o;
  o.count = 10000;
  int complete = 0, n = 0, unstable = 0, searched = 0;
  for (const auto& c : test::random_arm_cases(300, 20261214)) {
    ++n;
    const Roots r = characteristic_roots(c.sys, o);
    if (!r.complete) {
      EXPECT_NE(r.verdict, Verdict::Stable);
      continue;
    }
    ++complete;
    const double H = 1.25 * r.region.radius + 1.0;
    const auto ref = test::count_in_rectangle(c.sys, r.region.sigma, H);
    ASSERT_TRUE(ref.has_value()) << "case " << n;
    EXPECT_EQ(*ref, r.count_in_region) << "case " << n;
    ASSERT_TRUE(r.unstable_count.has_value());
    const double H0 = 1.25 * root_modulus_bound(c.sys, 0.0) + 1.0;
    const auto ref0 = test::count_in_rectangle(c.sys, 0.0, H0);
    ASSERT_TRUE(ref0.has_value());
    EXPECT_EQ(*ref0, *r.unstable_count) << "case " << n;
    EXPECT_EQ(r.verdict == Verdict::Stable, *r.unstable_count == 0 && r.spectral_abscissa < 0) << "case " << n;
    EXPECT_EQ(r.verdict == Verdict::Unstable, *r.unstable_count > 0 && r.spectral_abscissa > 0) << "case " << n;
    unstable += r.verdict == Verdict::Unstable;
    if (n % 5 == 0) {  // the expensive independent search on a fifth of the cases
      ++searched;
      for (const Complex& s : test::full_generator_roots(c.sys, 64)) {
        if (s.real() < r.region.sigma + 1e-9) continue;
        double best = 1e300;
        for (const Complex& q : r.roots) best = std::min(best, std::abs(q - s));
        EXPECT_LT(best, 1e-6 * (1 + std::abs(s))) << "case " << n << ": root " << s << " left out";
      }
    }
  }
  EXPECT_GE(complete, n - 3);  // undecided is allowed, but must stay rare over these ranges
  EXPECT_GT(unstable, 30);
  EXPECT_GT(searched, 50);
  RecordProperty("complete", complete);
  RecordProperty("unstable", unstable);
}

// Issue 24: the listed rightmost roots skipped -1.0046 +- 15.72i, -1.0546 +- 20.68i and
// -1.0523 +- 25.47i, which lie right of the last one listed (-1.1947 +- 15.883i) but left of the
// certified region (sigma = -0.1), found by no collocation at N = 12. Without certify_listed the
// roots left of the region are labelled as found only; with it a region left of the last listed
// root is counted and N raised until the list is complete there.
TEST(CertifiedRoots, TheListedRootsAreTheRightmostOrLabelledAsFoundOnly) {
  const LinearDelaySystem y = issue_case(1.32424, Vec2(0.2573, -0.2664), 23.9917, 5.4325, 233.7037);
  const Roots plain = characteristic_roots(y);
  ASSERT_TRUE(plain.complete);
  ASSERT_TRUE(plain.listed_complete_down_to.has_value());
  EXPECT_EQ(*plain.listed_complete_down_to, plain.region.sigma);
  EXPECT_EQ(plain.listed_certified, 3);  // 3.67 and 0.377 +- 0.777i, in the region
  RootOptions o;
  o.certify_listed = true;
  const Roots eight = characteristic_roots(y, o);
  ASSERT_EQ(eight.roots.size(), 8u);
  EXPECT_EQ(eight.listed_certified, 8);
  EXPECT_LT(std::abs(eight.roots.back() - Complex(-1.0046, 15.72)), 1e-2);  // was -1.1947 + 15.883i
  o.count = 13;                                                             // down to the third pair the list skipped
  const Roots r = characteristic_roots(y, o);
  ASSERT_EQ(r.roots.size(), 13u);
  EXPECT_EQ(r.listed_certified, 13);
  ASSERT_TRUE(r.listed_complete_down_to.has_value());
  EXPECT_LT(*r.listed_complete_down_to, r.roots.back().real());
  // The certificate of the verdict is the same as without the list's.
  EXPECT_EQ(r.region.sigma, plain.region.sigma);
  EXPECT_EQ(r.count_in_region, plain.count_in_region);
  EXPECT_EQ(r.verdict, plain.verdict);
  EXPECT_EQ(r.unstable_count, plain.unstable_count);
  for (const Complex missed : {Complex(-1.0046, 15.72), Complex(-1.0546, 20.68), Complex(-1.0523, 25.47)})
    EXPECT_TRUE(std::any_of(r.roots.begin(), r.roots.end(), [&](Complex s) { return std::abs(s - missed) < 1e-2; }))
        << missed;
  // Independently: no root of the full generator at N = 64 right of the last one listed is missing.
  for (const Complex& s : test::full_generator_roots(y, 64)) {
    if (s.real() < r.roots.back().real() + 1e-9) continue;
    double best = 1e300;
    for (const Complex& q : r.roots) best = std::min(best, std::abs(q - s));
    EXPECT_LT(best, 1e-6 * (1 + std::abs(s))) << "root " << s << " left out";
  }
}

// Issue 24: 180 roots in Re s > 0 (FB, T = 1.9536 s). At N = 192 the search finds 160 of the 200
// in its region: incomplete, but the verdict and 160 of the unstable roots (each counted on its own
// square) are proven. The adaptive budget raises N (288, 400) while the roots found keep
// approaching the count, and completes it; the argument principle alone agrees.
TEST(CertifiedRoots, ManyUnstableRootsAreBoundedFromBelowAndCountedByTheAdaptiveBudget) {
  const LinearDelaySystem y =
      paper(kFb, {test::delay(1.9536), test::target(Vec2(-0.2335, 0.1122)), test::gains(kFb, 125.5624, 77.0985)});
  RootOptions fixed;
  fixed.adaptive_collocation_points = fixed.max_collocation_points;  // as before: no adaptation
  const Roots a = characteristic_roots(y, fixed);
  EXPECT_FALSE(a.complete);
  EXPECT_EQ(a.collocation_points_used, 192);
  EXPECT_EQ(a.verdict, Verdict::Unstable);
  EXPECT_FALSE(a.unstable_count.has_value());
  EXPECT_GE(a.unstable_count_at_least, 100);
  EXPECT_LE(a.unstable_count_at_least, 180);
  EXPECT_FALSE(a.listed_complete_down_to.has_value());
  EXPECT_EQ(a.listed_certified, 0);
  const Roots b = characteristic_roots(y);
  ASSERT_TRUE(b.complete);
  EXPECT_GT(b.collocation_points_used, 192);
  EXPECT_EQ(b.unstable_count, 180);
  EXPECT_EQ(b.unstable_count_at_least, 180);
  EXPECT_EQ(unstable_root_count(y), 180);
}

}  // namespace
}  // namespace mskstab::stability
