#include "mskstab/stability/analyses.hpp"

#include "helpers.hpp"
#include "mskstab/stability/linearization.hpp"
#include "mskstab/stability/lk_conditions.hpp"
#include "setups.hpp"

namespace mskstab::stability {
namespace {

using test::ControllerKind;

AnalysisOptions coarse() {
  AnalysisOptions o;
  o.grid_spacing = 0.03;
  o.chart_points = 5;
  o.target_grid_spacing = 0.1;
  o.margin_t_max = 1.0;
  return o;
}

TEST(Analyses, RootsAnalysisIsTheCertifiedRootsOfTheLinearisation) {
  const scenario::Setup s = test::setup_of({test::controller(ControllerKind::Fb)});
  const RootsAnalysis a = roots_analysis(s, coarse());
  const simulation::Scenario sc = scenario::build_scenario(s);
  const LinearDelaySystem lin = linearize(sc.model, sc.controller);
  EXPECT_EQ(a.kind, ControllerKind::Fb);
  EXPECT_EQ(a.linearization.Bp, lin.Bp);
  EXPECT_EQ(a.roots.roots, characteristic_roots(lin, coarse().roots).roots);
  EXPECT_EQ(a.roots.verdict, Verdict::Unstable);
  ASSERT_TRUE(a.margins.delay_margin.has_value());
  EXPECT_NEAR(*a.margins.delay_margin, 0.26357, 1e-5);
}

// At T = 30 s the root search for FB+FF runs out (1,850 roots in its region), but FB+FF has no
// crossing for any delay: stable, as at T = 0, by the delay scan. FB exactly at its margin (a
// crossing: a root on the axis) stays undecided.
TEST(Analyses, TheDelayScanDecidesWhereTheRootSearchCannot) {
  const RootsAnalysis fbff = roots_analysis(test::setup_of({test::delay(30)}), coarse());
  EXPECT_FALSE(fbff.roots.complete);
  EXPECT_TRUE(fbff.verdict_from_delay_scan);
  EXPECT_EQ(fbff.roots.verdict, Verdict::Stable);
  EXPECT_EQ(fbff.roots.unstable_count, 0);
  const RootsAnalysis fb = roots_analysis(test::setup_of({test::controller(ControllerKind::Fb)}), coarse());
  ASSERT_TRUE(fb.margins.delay_margin.has_value());
  const RootsAnalysis at = roots_analysis(
      test::setup_of({test::controller(ControllerKind::Fb), test::delay(*fb.margins.delay_margin)}), coarse());
  EXPECT_EQ(at.roots.verdict, Verdict::Undecided);
  EXPECT_FALSE(at.verdict_from_delay_scan);
  EXPECT_FALSE(fb.verdict_from_delay_scan);
}

// Issue 24: `roots` lists the rightmost roots certified as such (N raised until a region left of
// the last one listed holds only roots found), and says what its linearisation describes: FB has
// every tension zero at the target, so its linearisation is the unclamped arm's.
TEST(Analyses, RootsAnalysisCertifiesItsListAndSaysWhatTheLinearisationDescribes) {
  const RootsAnalysis listed =
      roots_analysis(test::setup_of({test::delay(1.32424), test::target(Vec2(0.2573, -0.2664)),
                                     test::gains(ControllerKind::FbFf, 23.9917, 5.4325, 233.7037)}),
                     coarse());
  EXPECT_EQ(listed.roots.listed_certified, listed.options.count);
  const RootsAnalysis fb = roots_analysis(test::setup_of({test::controller(ControllerKind::Fb)}), coarse());
  EXPECT_TRUE(fb.clamp_active_at_target);
  EXPECT_EQ(fb.clamped_muscles.size(), 6u);
  EXPECT_EQ(fb.linearisation_describes.rfind("unclamped arm", 0), 0u);
  // ... and the clamped arm's own picture: half the gains, margin 0.4723 s, small gain beyond T = 0.3 s.
  ASSERT_TRUE(fb.clamped_target);
  EXPECT_EQ(fb.clamped_target->clamped_muscles, (std::vector<int>{1, 2, 3, 4, 5, 6}));
  ASSERT_TRUE(fb.clamped_target->margins.delay_margin);
  EXPECT_NEAR(*fb.clamped_target->margins.delay_margin, 0.47234, 1e-4);
  EXPECT_TRUE(fb.clamped_target->small_gain);
  for (const scenario::Setup& s : {test::setup_of({}), test::setup_of({test::clamp(false)}),
                                   test::setup_of({test::controller(ControllerKind::Fb), test::clamp(false)})}) {
    const RootsAnalysis a = roots_analysis(s, coarse());
    EXPECT_FALSE(a.clamp_active_at_target);
    EXPECT_EQ(a.linearisation_describes, "arm");
    EXPECT_FALSE(a.clamped_target);
  }
}

// Bad input as for simulate: the LK map needs a delayed feedback, the potential a v_d > 0.
TEST(Analyses, LkMapAndPotentialRefuseWhatSimulateRefuses) {
  test::ExpectInputError([] { lk_map_analysis(test::setup_of({test::controller(ControllerKind::Ff)}), coarse()); },
                         {"controller.kind = ff"});
  scenario::Setup zero = test::setup_of({});
  zero.controller.fbff.k_e = std::vector<double>(6, 0.0);
  test::ExpectInputError([&] { potential_analysis(zero, coarse()); }, {"controller.fbff.k_e", "v_d"});
}

TEST(Analyses, LkMapSummariesFollowFromItsPoints) {
  const LkMapAnalysis a = lk_map_analysis(scenario::paper_setup(), coarse(), {.threads = 2});
  ASSERT_EQ(a.points.size(), a.grid.size());
  ASSERT_GT(a.grid.size(), 50u);
  std::size_t both = 0;
  for (const LkResult& r : a.points) both += r.c26 > 0 && r.c27 > 0;
  EXPECT_DOUBLE_EQ(a.fraction_both_positive, static_cast<double>(both) / a.grid.size());
  ASSERT_TRUE(a.eta_over_delta.has_value());
  EXPECT_LE(a.eta_over_delta->min, a.eta_over_delta->median);
  EXPECT_LE(a.eta_over_delta->median, a.eta_over_delta->max);
  const simulation::Scenario sc = scenario::build_scenario(scenario::paper_setup());
  EXPECT_EQ(a.at_target.c26, lk_conditions(lk_point(sc.model, sc.controller.theta_d), a.gains, 0.3).c26);
  EXPECT_EQ(a.admissible.at_target.size(), 25u);
  test::ExpectInputError([] { lk_map_analysis(test::setup_of({test::delay(0)}), coarse()); },
                         {"controller.delay", "T > 0"});
}

TEST(Analyses, ChartsCoverBothControllersFbWithoutFeedforward) {
  const ChartAnalysis a = chart_analysis(scenario::paper_setup(), coarse(), {.threads = 2});
  EXPECT_EQ(a.fbff.kind, ControllerKind::FbFf);
  EXPECT_EQ(a.fb.kind, ControllerKind::Fb);
  EXPECT_EQ(a.fbff.gamma, 200.0);
  EXPECT_EQ(a.fb.gamma, 0.0);
  EXPECT_EQ(a.fb.configured_gains, Vec2(80, 10));
  EXPECT_EQ(a.fbff.gains.spectral_abscissa.size(), 25u);
  EXPECT_EQ(a.fbff.undecided, 0u);
  EXPECT_GE(a.fbff.fraction_stable, a.fb.fraction_stable);  // the feedforward stiffness does not hurt
}

// Issue 27: the charts of any arm are its certified roots cell by cell: n x n for three joints (no
// LK columns there), the closed forms and the LK boundary for two.
TEST(Analyses, AnotherArmsChartsAreItsCertifiedRootsCellByCell) {
  for (model::ArmPreset preset : {model::ArmPreset::TwoLinkEight, model::ArmPreset::ThreeLinkTen}) {
    scenario::Setup s = scenario::paper_setup();
    s.arm_preset = preset;
    AnalysisOptions o = coarse();
    o.chart_points = 3;
    const ChartAnalysis a = chart_analysis(s, o, {.threads = 2});
    const simulation::ChainScenario sc = scenario::build_chain_scenario(s);
    const LinearDelaySystemX lin = linearize(sc.arm, sc.controller);
    const model::PointJacobian<double> J =
        model::jacobian(sc.arm.chain, model::frames(sc.arm.chain, sc.controller.theta_d));
    const bool two = sc.arm.joints() == 2;
    EXPECT_EQ(a.fbff.lk, two);
    ASSERT_EQ(a.fbff.gains.spectral_abscissa.size(), 9u);
    EXPECT_EQ(a.fbff.gains.lk_target.size(), two ? 9u : 0u);
    EXPECT_EQ(a.fbff.gains.lk_workspace.size(), two ? 9u : 0u);
    for (std::size_t k = 0; k < 9; ++k) {
      const Vec2 kp = Vec2::Constant(a.fbff.gains.xs[k % 3]), kv = Vec2::Constant(a.fbff.gains.ys[k / 3]);
      LinearDelaySystemX y = with_gains(lin, J, kp, kv);
      const Roots r = two ? characteristic_roots(to_fixed(y), o.roots) : characteristic_roots(y, o.roots);
      ASSERT_TRUE(r.complete);
      EXPECT_EQ(a.fbff.gains.spectral_abscissa[k], r.spectral_abscissa) << mskstab::to_string(preset) << " cell " << k;
      EXPECT_EQ(a.fbff.gains.verdict[k], r.verdict);
      if (two) {
        const Vec2 theta_d(sc.controller.theta_d[0], sc.controller.theta_d[1]);
        EXPECT_EQ(bool(a.fbff.gains.lk_target[k]), lk_admissible(lk_point(sc.arm, theta_d), {kp, kv}, 0.3));
      }
    }
  }
}

TEST(Analyses, PotentialAtThePaperTargetAndItsMap) {
  const PotentialAnalysis p = potential_analysis(scenario::paper_setup(), coarse());
  EXPECT_TRUE(p.scan.unique_minimum_at_target);
  EXPECT_EQ(p.P.size(), p.theta1.size() * p.theta2.size());
  EXPECT_EQ(p.arrangement, scenario::Arrangement::Default);
  const PotentialMapAnalysis m = potential_map_analysis(scenario::paper_setup(), coarse(), {.threads = 2});
  ASSERT_EQ(m.maps.size(), 2u);
  EXPECT_EQ(m.maps[0].name, "default");
  EXPECT_EQ(m.maps[1].name, "paper-printed");
  EXPECT_GT(m.maps[0].fraction_positive_and_unique, m.maps[1].fraction_positive_and_unique);
  for (const PotentialMap& map : m.maps) EXPECT_EQ(map.cells.size(), map.targets.size());
}

// On another arm the map is one, of its own muscles: each cell is the scan of `mskstab potential`
// at that target, in the posture the posture rule gives it.
TEST(Analyses, PotentialMapOfAnotherArmIsItsScanAtEachTarget) {
  for (model::ArmPreset preset : {model::ArmPreset::TwoLinkFour, model::ArmPreset::ThreeLinkTen}) {
    SCOPED_TRACE(mskstab::to_string(preset));
    scenario::Setup s = scenario::paper_setup();
    s.arm_preset = preset;
    AnalysisOptions o = coarse();
    o.target_grid_spacing = 0.15;
    o.potential.grid = {8, 4};  // 8 x 4 x 4 starts for three joints
    const PotentialMapAnalysis m = potential_map_analysis(s, o, {.threads = 2});
    ASSERT_EQ(m.maps.size(), 1u);
    const PotentialMap& map = m.maps[0];
    EXPECT_EQ(map.name, mskstab::to_string(preset));
    ASSERT_EQ(map.cells.size(), map.targets.size());
    ASSERT_GT(map.targets.size(), 10u);
    const int joints = preset == model::ArmPreset::ThreeLinkTen ? 3 : 2;
    std::size_t compared = 0;
    for (std::size_t i = 0; i < map.targets.size(); i += 5) {
      ASSERT_EQ(map.targets[i].theta.size(), joints);
      const scenario::Setup there = scenario::Setup(s).set_target(map.targets[i].x);
      if (!map.cells[i].v_d_positive) {  // `potential` refuses such a target, naming the gain
        EXPECT_THROW(chain_potential_analysis(there, o), FieldError);
        continue;
      }
      const ChainPotentialAnalysis at = chain_potential_analysis(there, o);
      EXPECT_EQ(at.theta_d, map.targets[i].theta);
      EXPECT_EQ(map.cells[i].unique_minimum, at.scan.unique_minimum_at_target) << map.targets[i].x.transpose();
      EXPECT_EQ(map.cells[i].hessian_pd, at.scan.hessian_pd_at_target);
      ++compared;
    }
    EXPECT_GT(compared, 2u);
  }
}

}  // namespace
}  // namespace mskstab::stability
