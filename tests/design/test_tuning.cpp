#include "mskstab/design/tuning.hpp"

#include "helpers.hpp"
#include "mskstab/stability/linearization.hpp"
#include "mskstab/stability/lk_conditions.hpp"
#include "setups.hpp"

namespace mskstab::design {
namespace {

const stability::RootOptions kRoots;  // the configured (default) options of the stability constraint

TuningOptions small_budget() {
  TuningOptions o;
  o.nlopt.max_evaluations = 150;
  o.nlopt.local_evaluations = 40;
  return o;
}

TEST(Design, TunedResultReportsWhatAFreshSimulationOfItsGainsGives) {
  TuningOptions o = small_budget();
  o.peak_max = 235;
  const scenario::Setup base = scenario::paper_setup();
  const TuneResult r = tune(base, o, kRoots);
  ASSERT_TRUE(r.best.valid);
  scenario::Setup f = base;
  f.set_gains(control::ControllerKind::FbFf, r.best.gains);
  f.solver.method = simulation::Method::Dopri5;
  const simulation::Outcome out = simulation::simulate(scenario::build_scenario(f));
  ASSERT_TRUE(out.settling_time_1mm && r.resimulated.settling_time_1mm);
  EXPECT_NEAR(*r.resimulated.settling_time_1mm, *out.settling_time_1mm, 1e-9);
  EXPECT_NEAR(r.resimulated.peak_tension, out.peak_tension, 1e-9);
  // And the tuner's own (RK4, 5 ms) figures agree with the adaptive run to far below the band.
  EXPECT_NEAR(r.best.peak_tension, out.peak_tension, 1e-3);
  EXPECT_LE(r.resimulated.peak_tension, 235 * (1 + 1e-6));
  EXPECT_EQ(r.summary.status, SolverStatus::BudgetExhausted);  // a small budget: both stages use it up
  EXPECT_GT(r.simulations, 0u);
}

// Issue 25: best.json said "optimal" after "MAXEVAL_REACHED + XTOL_REACHED", which proves nothing
// of the kind. The status says what the last stage reached.
TEST(Design, TheStatusSaysWhatTheSearchReached) {
  TuningOptions o;  // the default budgets: the global stage uses its own, the local polish converges
  Tuner polished(scenario::paper_setup(), o, kRoots);
  const SolverSummary a = polished.solve();
  ASSERT_EQ(a.termination, "MAXEVAL_REACHED + XTOL_REACHED");
  EXPECT_EQ(a.status, SolverStatus::ConvergedLocally);  // the local polish converged; the global search ran out
  EXPECT_TRUE(a.converged);
  o = small_budget();
  o.nlopt.local_evaluations = 0;  // the global stage alone, out of budget
  Tuner global(scenario::paper_setup(), o, kRoots);
  const SolverSummary b = global.solve();
  EXPECT_EQ(b.termination, "MAXEVAL_REACHED");
  EXPECT_EQ(b.status, SolverStatus::BudgetExhausted);
  EXPECT_FALSE(b.converged);
  EXPECT_EQ(mskstab::to_string(b.status), "budget_exhausted");
}

TEST(Design, InfeasibleProblemEndsWithAnInfeasibleStatusAndAClearMessage) {
  TuningOptions o = small_budget();
  o.peak_max = 1.0;
  Tuner t(scenario::paper_setup(), o, kRoots);
  const SolverSummary s = t.solve();
  EXPECT_EQ(s.status, SolverStatus::Infeasible);
  EXPECT_FALSE(s.feasible);
  EXPECT_NE(s.message.find("no feasible point"), std::string::npos) << s.message;
  EXPECT_GT(s.max_violation, 0.5);  // peaks far above 1 N
}

// design.step follows solver.step's rule for every method: a step above a scenario's delay is
// bad input, not a run cut silently to the delay.
TEST(Design, AStepLongerThanTheDelayIsRefused) {
  for (simulation::Method m : {simulation::Method::Rk4, simulation::Method::Dopri5}) {
    TuningOptions o = small_budget();
    o.method = m;
    o.step = 1.0;
    test::ExpectInputError([&] { Tuner(scenario::paper_setup(), o, kRoots); }, {"step = 1 s", "0.3 s"});
  }
}

// When every evaluated point is rejected, the result says so and reports no outcome.
TEST(Design, NoValidGainsEndsAsFailedWithTheReason) {
  TuningOptions o = small_budget();
  o.variables = Variables::Force;
  o.k_e_range.min = -500;
  o.k_e_range.max = -400;
  o.nlopt.max_evaluations = 3;
  o.nlopt.local_evaluations = 0;
  const TuneResult r = tune(scenario::paper_setup(), o, kRoots);
  EXPECT_FALSE(r.best.valid);
  EXPECT_EQ(r.summary.status, SolverStatus::Failed);
  EXPECT_NE(r.summary.message.find("v_d"), std::string::npos) << r.summary.message;
}

TEST(Design, DivergedSimulationIsAVeryBadFiniteObjective) {
  Tuner t(scenario::paper_setup(), small_budget(), kRoots);
  const Problem p = t.problem();
  const double f = p.objective({100, 0.5, 20});  // gains far into the unstable region
  EXPECT_TRUE(std::isfinite(f));
  EXPECT_GT(f, p.objective(p.start));
}

TEST(Design, RobustCriterionIsTheWorstOrTheMeanOverScenarios) {
  const scenario::Setup base = scenario::paper_setup();
  const Vector x{12, 2.5, 200};  // the paper's FB+FF gains
  std::vector<DesignPoint> single;
  for (double T : {0.2, 0.4}) {
    TuningOptions o = small_budget();
    o.scenarios = {{std::nullopt, std::nullopt, T}};
    single.push_back(Tuner(base, o, kRoots).evaluate(x));
  }
  TuningOptions o = small_budget();
  o.scenarios = {{std::nullopt, std::nullopt, 0.2}, {base.scenario.x0, base.scenario.x_d, 0.4}};
  const DesignPoint worst = Tuner(base, o, kRoots).evaluate(x);
  EXPECT_DOUBLE_EQ(worst.settling_time, std::max(single[0].settling_time, single[1].settling_time));
  EXPECT_DOUBLE_EQ(worst.peak_tension, std::max(single[0].peak_tension, single[1].peak_tension));
  EXPECT_DOUBLE_EQ(worst.spectral_abscissa, std::max(single[0].spectral_abscissa, single[1].spectral_abscissa));
  EXPECT_NE(single[0].settling_time, single[1].settling_time);  // the delay matters
  o.aggregate = Aggregate::Mean;
  const DesignPoint mean = Tuner(base, o, kRoots).evaluate(x);
  EXPECT_NEAR(mean.settling_time, 0.5 * (single[0].settling_time + single[1].settling_time), 1e-12);
  EXPECT_NEAR(mean.peak_tension, 0.5 * (single[0].peak_tension + single[1].peak_tension), 1e-9);
}

// Issue 24: the decay constraint is on the linearisation, which omits the clamp; with an upper limit
// at the largest v_d_i the clamp is active at the target and the point says so.
TEST(Design, APointSaysWhenTheClampIsActiveAtTheTargetOfItsDecayConstraint) {
  const Vector x{12, 2.5, 200};  // the paper's FB+FF gains
  scenario::Setup base = scenario::paper_setup();
  EXPECT_FALSE(Tuner(base, small_budget(), kRoots).evaluate(x).clamp_active_at_target);
  base.controller.tension_max = scenario::build_scenario(base).controller.v_d.maxCoeff();
  const DesignPoint d = Tuner(base, small_budget(), kRoots).evaluate(x);
  EXPECT_TRUE(d.valid);
  EXPECT_TRUE(d.clamp_active_at_target);
}

TEST(Design, RejectedGainsAreAnInvalidPointWithTheReason) {
  TuningOptions o = small_budget();
  o.variables = Variables::Force;
  Tuner t(scenario::paper_setup(), o, kRoots);
  const DesignPoint d = t.evaluate({12, 2.5, 200, 0, 0, 0, 0, 0});  // v_d not positive
  EXPECT_FALSE(d.valid);
  EXPECT_NE(d.reason.find("controller.fbff"), std::string::npos) << d.reason;
  EXPECT_TRUE(std::isfinite(t.problem().objective({12, 2.5, 200, 0, 0, 0, 0, 0})));
}

// Issue 27: the tuner on any arm. Its figures are those of the chain's own simulator, roots and LK
// conditions at the same options; what needs six muscles or two joints is refused by its key.
scenario::Setup other_arm(model::ArmPreset preset) {
  scenario::Setup s = scenario::paper_setup();
  s.arm_preset = preset;
  s.scenario.t_final = 5;  // the study's horizon for other arms
  return s;
}

TEST(Design, TheTunerMeasuresAnyArmWithTheChainsOwnSimulatorRootsAndConditions) {
  const Vector x{12, 2.5, 200};  // the paper's FB+FF gains
  for (model::ArmPreset preset : {model::ArmPreset::TwoLinkFour, model::ArmPreset::ThreeLinkTen}) {
    const scenario::Setup base = other_arm(preset);
    const DesignPoint d = Tuner(base, small_budget(), kRoots).evaluate(x);
    ASSERT_TRUE(d.valid) << d.reason;
    scenario::Setup c = base;
    c.solver.method = simulation::Method::Rk4;  // the tuner's simulator
    c.solver.step = small_budget().step;
    const simulation::ChainScenario sc = scenario::build_chain_scenario(c);
    simulation::ChainSimulator sim;
    const simulation::Outcome out = sim.run(sc);
    EXPECT_EQ(d.settling_time_1mm, out.settling_time_1mm);
    EXPECT_EQ(d.peak_tension, out.peak_tension);
    EXPECT_EQ(d.min_demanded_tension, out.min_demanded_tension);
    const stability::LinearDelaySystemX lin = stability::linearize(sc.arm, sc.controller);
    const double abscissa =
        lin.joints() == 2 ? stability::characteristic_roots(stability::to_fixed(lin), kRoots).abscissa_upper_bound()
                          : stability::characteristic_roots(lin, kRoots).abscissa_upper_bound();
    EXPECT_EQ(d.spectral_abscissa, abscissa);
    EXPECT_LT(d.spectral_abscissa, 0);  // both arms are stable at these gains (the study's other arms)
    if (lin.joints() == 2) {
      const Vec2 theta_d(sc.controller.theta_d[0], sc.controller.theta_d[1]);
      const stability::LkResult lk = stability::lk_conditions(stability::lk_point(sc.arm, theta_d),
                                                              {Vec2::Constant(12), Vec2::Constant(2.5)}, 0.3);
      EXPECT_EQ(d.c26, lk.c26);
      EXPECT_EQ(d.c27, lk.c27);
      EXPECT_NE(d.c26, 0);
    } else {
      EXPECT_EQ(d.c26, 0);  // no (26), (27) on three joints
    }
  }
}

TEST(Design, TuningAnotherArmGivesGainsNoWorseThanTheConfiguredOnes) {
  const scenario::Setup base = other_arm(model::ArmPreset::ThreeLinkTen);
  TuningOptions o = small_budget();
  o.nlopt.max_evaluations = 60;
  o.nlopt.local_evaluations = 20;
  Tuner t(base, o, kRoots);
  const double start = t.problem().objective(t.problem().start);
  const TuneResult r = tune(base, o, kRoots);
  ASSERT_TRUE(r.best.valid) << r.best.reason;
  EXPECT_LE(r.summary.objective, start);
  ASSERT_TRUE(r.resimulated.settling_time_1mm && r.paper.settling_time_1mm);  // both settle (dopri5, 1e-10)
  EXPECT_LT(*r.resimulated.settling_time_1mm, *r.paper.settling_time_1mm);
}

// Variables "force" tune one entry of k_e per muscle; (26)-(27) need two joints.
TEST(Design, ForceVariablesTuneTheArmsMusclesAndTheLkConstraintNeedsTwoJoints) {
  TuningOptions o = small_budget();
  o.variables = Variables::Force;
  Tuner four(other_arm(model::ArmPreset::TwoLinkFour), o, kRoots);
  const Problem p = four.problem();
  EXPECT_EQ(p.names, (std::vector<std::string>{"kp", "kv", "k_e1", "k_e2", "k_e3", "k_e4"}));
  EXPECT_EQ(p.start, (Vector{12, 2.5, 200, 200, 200, 200}));  // the configured gamma in every muscle
  const DesignPoint d = four.evaluate(p.start);
  ASSERT_TRUE(d.valid) << d.reason;
  ASSERT_TRUE(d.gains.k_e.has_value());
  EXPECT_EQ(d.gains.k_e->size(), 4u);
  // The same point through gamma: the same run.
  EXPECT_EQ(
      d.peak_tension,
      Tuner(other_arm(model::ArmPreset::TwoLinkFour), small_budget(), kRoots).evaluate({12, 2.5, 200}).peak_tension);
  scenario::Setup six_entries = other_arm(model::ArmPreset::TwoLinkFour);
  six_entries.controller.fbff.k_e = std::vector<double>(6, 200.0);
  test::ExpectInputError([&] { tune(six_entries, small_budget(), kRoots); },
                         {"fbff.k_e has 6 entries", "\"two-link-4\" has 4 muscles"});
  o = small_budget();
  o.lk_at_target = true;
  test::ExpectInputError([&] { Tuner(other_arm(model::ArmPreset::ThreeLinkTen), o, kRoots); },
                         {"lk_at_target = true", "3 joints"});
  EXPECT_NO_THROW(Tuner(other_arm(model::ArmPreset::TwoLinkEight), o, kRoots));  // two joints, any m
  o = small_budget();
  o.scenarios = {{std::nullopt, Vec2(2.0, 0.0), std::nullopt}};  // out of every preset's reach
  test::ExpectInputError([&] { (void)design_scenarios(other_arm(model::ArmPreset::ThreeLinkTen), o); },
                         {"scenarios[1].x_d"});
}

// [design.perturbation]: draw 1 every factor 1 + f, draw 2 every factor 1 - f, the others within
// the box and the same for the same seed.
TEST(Design, PerturbedArmsAreTheBoxCornersThenSeededDraws) {
  EXPECT_TRUE(perturbed_arms({}, 3).empty());  // fraction 0: the nominal arm only
  const PerturbationOptions p{0.1, 5, 7};
  const std::vector<std::vector<LinkScale>> arms = perturbed_arms(p, 3);
  ASSERT_EQ(arms.size(), 5u);
  EXPECT_EQ(arms[0], std::vector<LinkScale>(3, {1.1, 1.1, 1.1}));
  EXPECT_EQ(arms[1], std::vector<LinkScale>(3, {0.9, 0.9, 0.9}));
  for (std::size_t k = 2; k < arms.size(); ++k) {
    ASSERT_EQ(arms[k].size(), 3u);
    for (const LinkScale& l : arms[k])
      for (double v : {l.mass, l.inertia, l.viscosity}) {
        EXPECT_GE(v, 0.9);
        EXPECT_LT(v, 1.1);
      }
  }
  EXPECT_NE(arms[2], arms[3]);
  EXPECT_NE(arms[2][0].mass, arms[2][0].inertia);
  EXPECT_EQ(perturbed_arms(p, 3), arms);                  // reproducible with the seed ...
  EXPECT_NE(perturbed_arms({0.1, 5, 8}, 3)[2], arms[2]);  // ... and another seed draws others
  EXPECT_EQ(perturbed_arms({0.1, 1, 7}, 3).size(), 1u);   // draws = 1: the upper corner alone
}

// Each design scenario on the nominal arm, then on each perturbed one; the factors scale the
// dynamics alone.
TEST(Design, DesignScenariosRunOnTheNominalAndThePerturbedArms) {
  TuningOptions o;
  o.scenarios = {{std::nullopt, std::nullopt, 0.2}, {std::nullopt, Vec2(-0.1, 0.3), std::nullopt}};
  o.perturbation = {0.2, 3, 1};
  for (const model::ArmPreset preset : {model::ArmPreset::Paper, model::ArmPreset::ThreeLinkTen}) {
    const scenario::Setup base = other_arm(preset);
    const int links = preset == model::ArmPreset::Paper ? 2 : 3;
    const std::vector<std::vector<LinkScale>> arms = perturbed_arms(o.perturbation, links);
    const std::vector<ResolvedScenario> all = design_scenarios(base, o);
    ASSERT_EQ(all.size(), 2u * (1 + arms.size()));
    for (std::size_t i = 0; i < all.size(); ++i) {
      const std::size_t scenario = i / 4, arm = i % 4;
      EXPECT_EQ(all[i].scales, arm == 0 ? std::vector<LinkScale>{} : arms[arm - 1]);
      EXPECT_EQ(all[i].delay, scenario == 0 ? 0.2 : base.controller.delay);
      EXPECT_EQ(all[i].x_d, scenario == 0 ? base.scenario.x_d : Vec2(-0.1, 0.3));
    }
  }
  model::Chain chain = model::chain_of(model::ArmParameters{});
  const model::Chain nominal = chain;
  scale_dynamics(chain, {{1.1, 0.9, 1.2}, {0.8, 1.0, 1.0}});
  EXPECT_DOUBLE_EQ(chain.links[0].mass, 1.1 * nominal.links[0].mass);
  EXPECT_DOUBLE_EQ(chain.links[0].inertia, 0.9 * nominal.links[0].inertia);
  EXPECT_DOUBLE_EQ(chain.links[0].viscosity, 1.2 * nominal.links[0].viscosity);
  EXPECT_DOUBLE_EQ(chain.links[1].mass, 0.8 * nominal.links[1].mass);
  for (int i = 0; i < 2; ++i) {  // the geometry stays
    EXPECT_EQ(chain.links[i].length, nominal.links[i].length);
    EXPECT_EQ(chain.links[i].com, nominal.links[i].com);
  }
  model::ArmParameters paper;
  scale_dynamics(paper, {{1.1, 0.9, 1.2}, {0.8, 1.0, 1.0}});  // the paper's two links alike
  EXPECT_DOUBLE_EQ(paper.m1, chain.links[0].mass);
  EXPECT_DOUBLE_EQ(paper.I1, chain.links[0].inertia);
  EXPECT_DOUBLE_EQ(paper.D1, chain.links[0].viscosity);
  EXPECT_DOUBLE_EQ(paper.m2, chain.links[1].mass);
  EXPECT_EQ(paper.L1, model::ArmParameters{}.L1);
  EXPECT_EQ(paper.lc2, model::ArmParameters{}.lc2);
}

// The constant-gain tuner follows the perturbed arms too, on the paper's arm and on a chain: the
// worst over them is no better than the nominal arm alone, and fraction = 0 is the nominal tuner.
TEST(Design, TheWorstOverPerturbedArmsIsNoBetterThanTheNominal) {
  for (const model::ArmPreset preset : {model::ArmPreset::Paper, model::ArmPreset::TwoLinkEight}) {
    SCOPED_TRACE(mskstab::to_string(preset));
    const scenario::Setup base = other_arm(preset);
    TuningOptions o = small_budget();
    const Vector x{12, 2.5, 200};
    Tuner nominal(base, o, kRoots);
    const DesignPoint a = nominal.evaluate(x);
    o.perturbation = {0.0, 5, 3};
    const DesignPoint zero = Tuner(base, o, kRoots).evaluate(x);
    o.perturbation = {0.2, 3, 1};
    Tuner robust(base, o, kRoots);
    const DesignPoint b = robust.evaluate(x);
    ASSERT_TRUE(a.valid && b.valid) << a.reason << b.reason;
    EXPECT_EQ(zero.settling_time, a.settling_time);
    EXPECT_EQ(zero.peak_tension, a.peak_tension);
    EXPECT_EQ(zero.spectral_abscissa, a.spectral_abscissa);
    EXPECT_EQ(robust.simulations(), 4 * nominal.simulations());
    EXPECT_GT(b.settling_time, a.settling_time);  // the perturbed arms do differ
    EXPECT_GE(b.peak_tension, a.peak_tension);    // at the start, at rest: the controller's alone, as nominal
    EXPECT_LE(b.min_demanded_tension, a.min_demanded_tension);
    EXPECT_GE(b.spectral_abscissa, a.spectral_abscissa);
    EXPECT_EQ(b.settling_time_1mm, a.settling_time_1mm);  // of the first scenario: the nominal arm
  }
}

TEST(Design, BadOptionsAreNamed) {
  TuningOptions o;
  o.kp_range.min = 5;
  o.kp_range.max = 1;
  test::ExpectInputError([&] { o.validate(); }, {"kp_range = [5, 1]"});
  TuningOptions w;
  w.weights = {0, 0};
  test::ExpectInputError([&] { w.validate(); }, {"weights = [0, 0]"});
  TuningOptions f;
  f.perturbation.fraction = 0.6;
  test::ExpectInputError([&] { f.validate(); }, {"perturbation.fraction = 0.6", "[0, 0.5]"});
}

}  // namespace
}  // namespace mskstab::design
