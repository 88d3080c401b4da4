// Schedule design (design/schedule_design.hpp): the decision vector's layout, NLopt on the true
// settling time (feasible, no worse than the constant gains it starts from, final gains certified,
// on the paper's arm and another), Ipopt on the smooth objective with gradients that agree with
// central differences, and the options it refuses.
#include "mskstab/design/schedule_design.hpp"

#include "helpers.hpp"
#include "mskstab/error.hpp"
#include "setups.hpp"

namespace mskstab::design {
namespace {

const stability::RootOptions kRoots;

TuningOptions small_budget(Solver solver) {
  TuningOptions o;
  o.solver = solver;
  o.peak_max = 240;
  o.nlopt.max_evaluations = 150;
  o.nlopt.local_evaluations = 50;
  o.ipopt.max_iterations = 15;
  return o;
}

TEST(ScheduleDesign, TheDecisionVectorIsTheValuesAtTheKnots) {
  const std::vector<double> knots{0.0, 0.5};
  ScheduleDesignOptions o;
  o.knots = knots;
  const control::ScheduleOptions s = decode_schedule(o, {150, 200, 8, 12, 1.5, 2.5});
  EXPECT_EQ(*s.knots, knots);
  EXPECT_EQ(*s.gamma, (std::vector<double>{150, 200}));
  EXPECT_EQ(*s.kp, (std::vector<double>{8, 12}));
  EXPECT_EQ(*s.kv, (std::vector<double>{1.5, 2.5}));
  const control::Gains g = final_gains(s);
  EXPECT_EQ(g.gamma, 200);
  EXPECT_EQ(g.kp, Vec2(12, 12));
  EXPECT_EQ(g.kv, Vec2(2.5, 2.5));
  EXPECT_EQ(schedule_variable_names(o),
            (std::vector<std::string>{"gamma[1]", "gamma[2]", "kp[1]", "kp[2]", "kv[1]", "kv[2]"}));
  // The error blend: far and near values, the near ones the final gains, no knots.
  o.driven_by = control::ScheduleDriver::Error;
  o.error_scale = 0.03;
  const control::ScheduleOptions b = decode_schedule(o, {150, 200, 8, 12, 1.5, 2.5});
  EXPECT_FALSE(b.knots);
  EXPECT_EQ(b.error_scale, 0.03);
  EXPECT_EQ(*b.kp, (std::vector<double>{8, 12}));
  EXPECT_EQ(final_gains(b).kv, Vec2(2.5, 2.5));
  EXPECT_EQ(schedule_variable_names(o),
            (std::vector<std::string>{"gamma[far]", "gamma[near]", "kp[far]", "kp[near]", "kv[far]", "kv[near]"}));
}

// NLopt on the true settling time: a feasible schedule no slower than the constant gains on every
// knot (its start), whose re-simulation (dopri5, 1e-10) meets the peak bound, and whose final gains
// are certified stable with the decay margin.
TEST(ScheduleDesign, NloptFindsAFeasibleScheduleNoSlowerThanTheConstantGains) {
  const TuningOptions o = small_budget(Solver::Nlopt);
  const scenario::Setup base = scenario::paper_setup();
  const ScheduleTuneResult r = tune_schedule(base, o, kRoots);
  ASSERT_TRUE(r.best.valid) << r.best.reason;
  EXPECT_TRUE(r.summary.feasible) << r.summary.message;
  ASSERT_TRUE(r.resimulated.settling_time_1mm && r.constant.settling_time_1mm);
  EXPECT_LE(*r.resimulated.settling_time_1mm, *r.constant.settling_time_1mm + 0.01);
  EXPECT_LE(r.resimulated.peak_tension, 240 * (1 + 1e-3));
  EXPECT_GE(r.resimulated.min_demanded_tension, 0.0);
  EXPECT_LE(r.best.spectral_abscissa, -o.decay_margin);
  EXPECT_EQ(r.final_gains.gamma, r.schedule.gamma->back());
  EXPECT_EQ(r.summary.evaluations, r.simulations);
  EXPECT_TRUE(r.gradient_check.steps.empty());  // nlopt uses no gradients
}

// Any arm: the two-link arm with eight muscles (two biarticular over a via point).
TEST(ScheduleDesign, RunsOnAnotherArm) {
  TuningOptions o = small_budget(Solver::Nlopt);
  o.nlopt.max_evaluations = 40;
  o.nlopt.local_evaluations = 0;
  o.peak_max = std::numeric_limits<double>::infinity();
  scenario::Setup base = scenario::paper_setup();
  base.arm_preset = model::ArmPreset::TwoLinkEight;
  const ScheduleTuneResult r = tune_schedule(base, o, kRoots);
  ASSERT_TRUE(r.best.valid) << r.best.reason;
  EXPECT_TRUE(r.summary.feasible) << r.summary.message;
  ASSERT_TRUE(r.resimulated.settling_time_1mm.has_value());
}

// Ipopt on the smooth objective: its exact gradients at the start agree with central differences
// (the least error over the steps below 1e-6), and what it returns is re-simulated.
TEST(ScheduleDesign, IpoptUsesGradientsThatAgreeWithCentralDifferences) {
  const TuningOptions o = small_budget(Solver::Ipopt);
  const ScheduleTuneResult r = tune_schedule(scenario::paper_setup(), o, kRoots);
  ASSERT_FALSE(r.gradient_check.steps.empty());
  EXPECT_EQ(r.gradient_check.parameters.size(), 9u);
  EXPECT_LT(r.gradient_check.worst_at_best_step, 1e-6);
  ASSERT_TRUE(r.best.valid) << r.best.reason;
  EXPECT_GT(r.summary.evaluations, 0u);
  EXPECT_TRUE(r.resimulated.settling_time_1mm.has_value());
}

// [design.perturbation]: each scenario also runs on the perturbed arms, so the worst criteria and
// the worst abscissa over them are no better than the nominal arm's; fraction = 0 is the nominal
// design, to the last digit.
TEST(ScheduleDesign, PerturbedArmsMakeTheWorstNoBetterThanTheNominal) {
  const scenario::Setup base = scenario::paper_setup();
  TuningOptions o = small_budget(Solver::Nlopt);
  ScheduleTuner nominal(base, o, kRoots);
  const Vector x = nominal.start();
  const SchedulePoint a = nominal.evaluate(x);
  o.perturbation = {0.0, 4, 9};
  ScheduleTuner zero(base, o, kRoots);
  const SchedulePoint z = zero.evaluate(x);
  o.perturbation = {0.1, 3, 1};
  ScheduleTuner robust(base, o, kRoots);
  const SchedulePoint b = robust.evaluate(x);
  ASSERT_TRUE(a.valid && b.valid) << a.reason << b.reason;
  EXPECT_EQ(z.settling_time, a.settling_time);
  EXPECT_EQ(z.peak_tension, a.peak_tension);
  EXPECT_EQ(z.min_demanded_tension, a.min_demanded_tension);
  EXPECT_EQ(z.spectral_abscissa, a.spectral_abscissa);
  EXPECT_EQ(zero.simulations(), nominal.simulations());
  EXPECT_EQ(robust.simulations(), 4 * nominal.simulations());  // the nominal arm and three perturbed ones
  // The peak here is at the start, at rest, where the tensions are the controller's alone (the same
  // on every arm); the settling time differs.
  EXPECT_GT(b.settling_time, a.settling_time);
  EXPECT_GE(b.peak_tension, a.peak_tension);
  EXPECT_LE(b.min_demanded_tension, a.min_demanded_tension);
  EXPECT_GT(b.spectral_abscissa, a.spectral_abscissa);  // the stability constraint sees the perturbed arms
  // The same with the smooth criteria (ipopt's), whose worst carries the worst arm's gradient row.
  o.solver = Solver::Ipopt;
  const SchedulePoint sb = ScheduleTuner(base, o, kRoots).evaluate(x);
  o.perturbation.fraction = 0;
  const SchedulePoint sa = ScheduleTuner(base, o, kRoots).evaluate(x);
  EXPECT_GE(sb.smooth.tracking, sa.smooth.tracking);
  EXPECT_GT(sb.smooth.peak_tension, sa.smooth.peak_tension);
  EXPECT_LE(sb.smooth.least_demand, sa.smooth.least_demand);
}

// With design.perturbation the result re-simulates the best schedule and the constant gains on each
// perturbed arm; the heavier arm (every factor 1.1) settles the constant gains later than the
// nominal one, and a re-simulation without factors is the nominal one, bitwise.
TEST(ScheduleDesign, ResultsReSimulateOnEveryPerturbedArm) {
  TuningOptions o = small_budget(Solver::Nlopt);
  o.perturbation.fraction = 0.1;
  const scenario::Setup base = scenario::paper_setup();
  const ScheduleTuneResult r = tune_schedule(base, o, kRoots);
  ASSERT_EQ(r.perturbed_arms.size(), 2u);
  ASSERT_EQ(r.perturbed.size(), 2u);
  ASSERT_EQ(r.constant_perturbed.size(), 2u);
  EXPECT_EQ(r.perturbed_arms[0][0].mass, 1.1);
  ASSERT_TRUE(r.constant.settling_time_1mm && r.constant_perturbed[0].settling_time_1mm);
  EXPECT_GT(*r.constant_perturbed[0].settling_time_1mm, *r.constant.settling_time_1mm);
  const simulation::Outcome again = resimulate(base, r.final_gains, r.schedule, {}, {});
  EXPECT_EQ(again.settling_time_1mm, r.resimulated.settling_time_1mm);
  EXPECT_EQ(again.peak_tension, r.resimulated.peak_tension);
  EXPECT_NE(r.perturbed[0].settling_time_1mm, r.resimulated.settling_time_1mm);
}

TEST(ScheduleDesign, SpreadBoundsTakeTheEndsAndFeasiblePointsBetween) {
  ParetoFront f;
  for (double b : {180.0, 200.0, 220.0, 240.0, 260.0, 280.0, 300.0}) {
    ParetoPoint p;
    p.peak_max = b;
    p.feasible = b != 200.0;
    p.outcome.settling_time_1mm = 1.5;
    f.points.push_back(p);
  }
  EXPECT_EQ(spread_bounds(f, 3), (std::vector<double>{180, 260, 300}));  // of 180, 220, ..., 300: the middle rounds up
  EXPECT_EQ(spread_bounds(f, 10).size(), 6u);                            // the feasible ones
}

// The scheduled front: at each bound, a schedule from the constant front's gains there, feasible and
// no slower than those gains (its start).
TEST(ScheduleDesign, TheScheduledFrontIsNoSlowerThanTheConstantFrontAtEachBound) {
  TuningOptions o = small_budget(Solver::Nlopt);
  o.pareto_points = 2;
  o.pareto_peak_range = {220, 260};
  const scenario::Setup base = scenario::paper_setup();
  const ParetoFront constant = pareto_front(base, o, kRoots);
  const std::vector<double> bounds = spread_bounds(constant, 2);
  ASSERT_EQ(bounds.size(), 2u);
  const ScheduledFront f = scheduled_front(base, o, kRoots, constant, bounds);
  ASSERT_EQ(f.points.size(), 2u);
  for (const ScheduledFrontPoint& p : f.points) {
    SCOPED_TRACE(p.peak_max);
    const ScheduleTuneResult& r = p.result;
    ASSERT_TRUE(r.resimulated.settling_time_1mm && r.constant.settling_time_1mm);
    EXPECT_LE(*r.resimulated.settling_time_1mm, *r.constant.settling_time_1mm + 0.01);
    EXPECT_LE(r.resimulated.peak_tension, p.peak_max * (1 + 1e-3));
    EXPECT_EQ(r.options.peak_max, p.peak_max);
  }
  EXPECT_GT(f.simulations, 0u);
}

TEST(ScheduleDesign, OptionsItCannotDesignWithAreRefused) {
  const scenario::Setup base = scenario::paper_setup();
  TuningOptions o = small_budget(Solver::Nlopt);
  o.schedule.knots = {0.0, 0.6, 0.3};
  test::ExpectInputError([&] { tune_schedule(base, o, kRoots); },
                         {"knots[3] = 0.3 s is not after knots[2] = 0.6 s; the knots must increase."});
  o.schedule.knots = {};
  test::ExpectInputError([&] { tune_schedule(base, o, kRoots); }, {"knots = [] has 0 knots; the design takes 1 to 10"});
  o = small_budget(Solver::Nlopt);
  o.variables = Variables::Diagonal;
  test::ExpectInputError([&] { tune_schedule(base, o, kRoots); }, {"variables = \"diagonal\"; a schedule takes one"});
  scenario::Setup camera = base;
  camera.controller.camera_rate = 30;
  test::ExpectInputError([&] { tune_schedule(camera, small_budget(Solver::Nlopt), kRoots); },
                         {"controller.camera_rate = 30 Hz; scheduled feedback gains run with the ideal camera"});
}

}  // namespace
}  // namespace mskstab::design
