// The closed loop on any planar arm (simulation/chain_simulator.hpp): the paper's arm as a chain
// against the paper's own simulator, and the presets.
#include "mskstab/simulation/chain_simulator.hpp"

#include "helpers.hpp"
#include "setups.hpp"

namespace mskstab::simulation {
namespace {

using test::ControllerKind;

// The scenario of a paper setup on the paper's arm as a chain, with the same ends and controller.
ChainScenario as_chain(const scenario::Setup& setup) {
  const Scenario s = scenario::build_scenario(setup);
  ChainScenario c;
  c.arm = model::planar_arm_of(s.model);
  c.controller = control::make_chain_controller(c.arm, setup.controller, s.controller.x_d, s.controller.theta_d);
  c.x0 = s.x0;
  c.theta0 = s.theta0;
  c.t_final = s.t_final;
  c.settle_eps = s.settle_eps;
  c.options = s.options;
  return c;
}

// The paper's arm through the chain's formulas (model/chain.hpp, a general solve of (17), u_b from
// the interpolated delayed state) and through the paper's closed forms (model/arm.hpp, the
// interpolated feedback factors): the same run, to the tolerance of the integration.
TEST(ChainSimulator, ThePaperArmAsAChainRunsAsTheSimulator) {
  struct Case {
    const char* what;
    std::initializer_list<test::Change> changes;
  };
  for (const Case& k :
       {Case{"fbff", {test::dopri5(1e-10)}}, Case{"ff", {test::dopri5(1e-10), test::controller(ControllerKind::Ff)}},
        Case{"fb", {test::dopri5(1e-10), test::controller(ControllerKind::Fb)}},
        Case{"fbff, 30 Hz camera", {test::dopri5(1e-10), test::camera_rate(30)}},
        Case{"fbff, no delay", {test::dopri5(1e-10), test::delay(0)}}}) {
    SCOPED_TRACE(k.what);
    const scenario::Setup setup = test::setup_of(k.changes);
    const Scenario s = scenario::build_scenario(setup);
    const ChainScenario c = as_chain(setup);
    EXPECT_TRUE(test::MatricesNear(c.controller.v_d, s.controller.v_d, 1e-11));
    const SimulationResult a = simulate_sampled(s);
    const ChainSimulationResult b = simulate_chain(c);
    ASSERT_EQ(a.trajectory.size(), b.trajectory.size());
    double dx = 0, dalpha = 0;
    for (std::size_t i = 0; i < a.trajectory.size(); ++i) {
      dx = test::worst(dx, (a.trajectory[i].x - b.trajectory[i].x).norm());
      dalpha = test::worst(dalpha, (a.trajectory[i].alpha - b.trajectory[i].alpha).cwiseAbs().maxCoeff());
    }
    EXPECT_LT(dx, 1e-7);
    EXPECT_LT(dalpha, 1e-4);
    EXPECT_EQ(a.outcome.status, b.outcome.status);
    ASSERT_EQ(a.outcome.settling_time_1mm.has_value(), b.outcome.settling_time_1mm.has_value());
    if (a.outcome.settling_time_1mm) { EXPECT_NEAR(*a.outcome.settling_time_1mm, *b.outcome.settling_time_1mm, 1e-6); }
    EXPECT_NEAR(a.outcome.peak_tension, b.outcome.peak_tension, 1e-5 * a.outcome.peak_tension);  // at stored points
    EXPECT_NEAR(a.outcome.path_length, b.outcome.path_length, 1e-7);
  }
}

// RK4's order on a chain: halving the step divides the error against a tight dopri5 run by about 16.
TEST(ChainSimulator, Rk4ConvergesAtFourthOrderOnTheThreeLinkArm) {
  scenario::Setup setup = test::setup_of({test::t_final(1.0)});
  setup.arm_preset = model::ArmPreset::ThreeLinkTen;
  auto run_final = [&](const std::initializer_list<test::Change>& changes) {
    scenario::Setup s = setup;
    for (const test::Change& c : changes) c(s);
    ChainSimulator sim;
    const ChainScenario sc = scenario::build_chain_scenario(s);
    sim.run(sc);
    return sim.history().points().back().y;
  };
  const ChainState ref = run_final({test::dopri5(1e-12)});
  const auto error = [&](double h) {
    const ChainState y = run_final({test::rk4_step(h)});
    double e = 0;
    for (std::size_t i = 0; i < y.size(); ++i) e = test::worst(e, std::abs(y[i] - ref[i]));
    return e;
  };
  const double e1 = error(0.001), e2 = error(0.0005);
  EXPECT_GT(e1 / e2, 12.0) << e1 << " " << e2;
  EXPECT_LT(e1 / e2, 21.0) << e1 << " " << e2;
}

// Every preset runs FB+FF at T = 0.3 s from the paper's start to its target without a NaN, and
// the unused components of the state stay zero.
TEST(ChainSimulator, EveryPresetRuns) {
  for (model::ArmPreset p : {model::ArmPreset::Paper, model::ArmPreset::TwoLinkFour, model::ArmPreset::TwoLinkEight,
                             model::ArmPreset::ThreeLinkTen}) {
    SCOPED_TRACE(mskstab::to_string(p));
    scenario::Setup setup = test::setup_of();
    setup.arm_preset = p;
    const ChainScenario sc = scenario::build_chain_scenario(setup);
    ChainSimulator sim;
    const Outcome o = sim.run(sc);
    EXPECT_NE(o.status, Status::Diverged) << o.reason;
    EXPECT_TRUE(std::isfinite(o.final_error));
    const int n = sc.arm.joints();
    for (const auto& p : sim.history().points())
      for (std::size_t i = 2 * n; i < kChainStateWidth; ++i) ASSERT_EQ(p.y[i], 0.0);
    EXPECT_NEAR(
        (model::end_point(sc.arm.chain, model::frames(sc.arm.chain, sc.controller.theta_d)) - sc.controller.x_d).norm(),
        0.0, 1e-12);
  }
}

}  // namespace
}  // namespace mskstab::simulation
