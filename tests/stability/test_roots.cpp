#include "mskstab/stability/roots.hpp"

#include <Eigen/Eigenvalues>

#include "helpers.hpp"
#include "mskstab/io/config.hpp"
#include "mskstab/simulation/simulator.hpp"
#include "mskstab/stability/linearization.hpp"

namespace mskstab::stability {
namespace {

LinearDelaySystem paper(const std::string& controller, const std::vector<std::string>& more = {}) {
  std::vector<std::string> ov{"controller.type=" + controller};
  ov.insert(ov.end(), more.begin(), more.end());
  const simulation::Scenario s = io::build_scenario(io::load_config(std::nullopt, ov));
  return linearize(s.model, s.controller);
}

TEST(Roots, EveryReportedRootSatisfiesTheCharacteristicEquation) {
  for (const char* c : {"fbff", "ff", "fb"}) {
    const Roots r = characteristic_roots(paper(c));
    ASSERT_FALSE(r.roots.empty()) << c;
    for (std::size_t i = 0; i < r.roots.size(); ++i) EXPECT_LE(r.residuals[i], 1e-10) << c << " root " << r.roots[i];
    for (std::size_t i = 1; i < r.roots.size(); ++i) EXPECT_GE(r.roots[i - 1].real(), r.roots[i].real());
  }
}

TEST(Roots, AtZeroDelayTheyAreTheEigenvaluesOfTheUndelayedSystem) {
  LinearDelaySystem y = paper("fbff");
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
}

TEST(Roots, RightmostRootsDoNotDependOnTheDiscretisationSize) {
  for (const char* c : {"fbff", "fb"}) {
    RootOptions a, b;
    a.collocation_points = 12;
    b.collocation_points = 24;
    const Roots ra = characteristic_roots(paper(c), a), rb = characteristic_roots(paper(c), b);
    for (int i = 0; i < 4; ++i) EXPECT_LT(std::abs(ra.roots[i] - rb.roots[i]), 1e-9) << c << " " << ra.roots[i] << " " << rb.roots[i];
  }
}

TEST(Roots, FbIsUnstableAndFbFfStableAtThePaperDelay) {
  const Roots fb = characteristic_roots(paper("fb"));
  const Roots fbff = characteristic_roots(paper("fbff"));
  EXPECT_GT(fb.spectral_abscissa, 0.0);
  EXPECT_GE(fb.unstable_count, 2);
  EXPECT_LT(fbff.spectral_abscissa, 0.0);
  EXPECT_EQ(fbff.unstable_count, 0);
}

TEST(Roots, HighGainReconstructionIsUnstableForBoth) {  // the spec's warning about Table V
  EXPECT_GT(characteristic_roots(paper("fbff", {"controller.fbff.Kp=100", "controller.fbff.Kv=10"})).spectral_abscissa, 0.0);
  EXPECT_GT(characteristic_roots(paper("fb", {"controller.fb.Kp=100", "controller.fb.Kv=10"})).spectral_abscissa, 0.0);
}

TEST(DelayMargins, FbLosesStabilityAtARootOnTheImaginaryAxis) {
  const LinearDelaySystem y = paper("fb");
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
  const DelayMargins dm = delay_margins(paper("ff"), 2.0);
  EXPECT_TRUE(dm.delay_independent);
  EXPECT_FALSE(dm.delay_margin.has_value());
  ASSERT_EQ(dm.stable_intervals.size(), 1u);
}

TEST(DelayMargins, StabilitySwitchesAreReportedAsIntervals) {
  // A system that is stable, loses stability and regains it as T grows cannot come from every
  // gain; but the intervals must agree with the roots at sample delays in any case.
  const LinearDelaySystem y = paper("fb", {"controller.fb.Kp=20", "controller.fb.Kv=4"});
  const DelayMargins dm = delay_margins(y, 2.0);
  for (double T = 0.02; T < 2.0; T += 0.0731) {
    LinearDelaySystem at = y;
    at.T = T;
    bool in = false;
    for (const auto& [a, b] : dm.stable_intervals) in = in || (T > a && T < b);
    EXPECT_EQ(in, characteristic_roots(at).spectral_abscissa < 0) << "T = " << T;
  }
}

// The nonlinear simulator, started 1 mm from the target, decays on the stable side of the exact
// boundary and grows on the unstable side.
TEST(Roots, NonlinearSimulationAgreesOnBothSidesOfTheExactBoundary) {
  auto sa = [](double kp) { return characteristic_roots(paper("fbff", {"controller.fbff.Kp=" + std::to_string(kp)})).spectral_abscissa; };
  double lo = 12, hi = 150;  // stable at 12, unstable at 150 (kv = 2.5)
  ASSERT_LT(sa(lo), 0);
  ASSERT_GT(sa(hi), 0);
  for (int i = 0; i < 60; ++i) { const double m = 0.5 * (lo + hi); (sa(m) < 0 ? lo : hi) = m; }
  const double kp_star = lo;
  for (double factor : {0.9, 1.1}) {
    const double kp = kp_star * factor;
    const double rate = sa(kp);
    const io::Config c = io::load_config(std::nullopt, {"controller.fbff.Kp=" + std::to_string(kp), "scenario.x0=[-0.2, 0.201]",
                                                        "scenario.t_final=15", "solver.step=0.005"});
    simulation::Simulator sim;
    const simulation::Scenario s = io::build_scenario(c);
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

}  // namespace
}  // namespace mskstab::stability
