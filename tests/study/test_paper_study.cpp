#include "mskstab/study/paper_study.hpp"

#include "helpers.hpp"

namespace mskstab::study {
namespace {

// The study on coarse grids and small budgets: every piece is there and agrees with its parts.
TEST(PaperStudy, SmallStudyComposesTheAnalyses) {
  Config c = paper_config();
  c.analysis.grid_spacing = 0.05;
  c.analysis.chart_points = 3;
  c.analysis.target_grid_spacing = 0.15;
  c.analysis.margin_t_max = 1.0;
  c.design.nlopt.max_evaluations = 12;
  c.design.nlopt.local_evaluations = 4;
  c.design.ipopt.max_iterations = 2;
  c.design.pareto_points = 2;
  c.setup.solver.step = 0.005;
  c.basin.grid_spacing = 0.1;
  c.basin.min_spacing = 0.05;
  c.basin.delay_points = 3;
  c.basin.margin_resolution = 0.05;
  c.basin.gain_points = 2;
  c.basin.gain_grid_spacing = 0.1;
  c.basin.max_horizon = 10;  // reruns of the starts without a verdict at 10 s at the most
  c.basin.check_samples = 20;
  std::vector<std::string> progress;
  const PaperStudy st = run_paper_study(c, {{.threads = 2}, [&](const std::string& l) { progress.push_back(l); }});
  ASSERT_EQ(st.runs.size(), 5u);
  EXPECT_EQ(st.runs[0].name, "fbff");
  EXPECT_EQ(st.runs[4].config.setup.controller.fb.kp, Vec2(100, 100));
  EXPECT_EQ(st.runs[0].result.outcome.status, simulation::Status::Settled);
  EXPECT_EQ(st.runs[2].result.outcome.status, simulation::Status::NotSettled);
  EXPECT_EQ(st.roots[2].kind, control::ControllerKind::Fb);
  EXPECT_EQ(st.roots[2].roots.verdict, stability::Verdict::Unstable);
  EXPECT_EQ(st.roots[0].roots.verdict, stability::Verdict::Stable);
  EXPECT_DOUBLE_EQ(st.peak_bound, 0.98 * st.runs[0].result.outcome.peak_tension);
  EXPECT_DOUBLE_EQ(st.tune_nlopt.options.peak_max, st.peak_bound);
  EXPECT_EQ(st.tune_ipopt.options.solver, design::Solver::Ipopt);
  EXPECT_EQ(st.pareto.points.size(), 2u);
  EXPECT_EQ(st.force_design.design.summary.status, design::SolverStatus::ConvergedLocally);
  EXPECT_TRUE(st.potential_default.scan.unique_minimum_at_target);
  EXPECT_FALSE(st.potential_printed.scan.unique_minimum_at_target);
  EXPECT_EQ(st.basin_fbff.sweep.maps.size(), 3u);
  EXPECT_EQ(st.basin_fb.kind, control::ControllerKind::Fb);
  ASSERT_TRUE(st.basin_fbff.gains_map);  // FB+FF's gain map, at basin.gain_points per axis
  EXPECT_EQ(st.basin_fbff.gains_map->cells.size(), 4u);
  EXPECT_FALSE(st.basin_fb.gains_map);
  EXPECT_GT(st.basin_fb.simulations, 0u);
  EXPECT_GE(progress.size(), 10u);
  // Other arms: the four presets, roots on each (n x n on the third), the null-space stiffness on the third.
  ASSERT_EQ(st.other_arms.size(), 4u);
  EXPECT_EQ(st.other_arms[1].preset, model::ArmPreset::Paper);
  EXPECT_LE(st.other_arms[1].internal_force, 6 * 200.0);  // (I - W+ W) gamma [1..1]: a projection
  for (const OtherArm& a : st.other_arms) {
    ASSERT_TRUE(a.roots.has_value()) << mskstab::to_string(a.preset);
    EXPECT_EQ(a.roots->linearization.joints(), a.joints) << mskstab::to_string(a.preset);
    EXPECT_TRUE(a.roots->roots.complete) << mskstab::to_string(a.preset);
    EXPECT_EQ(a.k_ff_null_space_min.has_value(), a.joints == 3) << mskstab::to_string(a.preset);
    // Its convergence maps over the study's delays, on the coarse unrefined grid, LK on two joints only.
    ASSERT_TRUE(a.region.has_value()) << a.region_not_run;
    EXPECT_EQ(a.region->sweep.maps.size(), 3u);
    EXPECT_EQ(a.region->lk_derived, a.joints == 2);
    EXPECT_EQ(a.region->sweep.maps[0].spacing, kOtherArmsMapSpacing);
    EXPECT_EQ(a.region->sweep.maps[0].inferred, 0u);
    EXPECT_GT(a.region->sweep.maps[0].counts.total(), 50u);
    EXPECT_GT(a.min_v_d, 0);
    EXPECT_TRUE(a.not_run.empty()) << a.not_run;
    ASSERT_TRUE(a.potential.has_value());  // the stationary points of P at the target, on every arm
    EXPECT_EQ(a.potential->unique_minimum_at_target, a.preset != model::ArmPreset::TwoLinkFour);
    ASSERT_TRUE(a.force.has_value()) << a.force_not_run;  // the internal force it needs
    EXPECT_EQ(a.force->design.k_e.size(), a.muscles);
    EXPECT_EQ(a.force->design.summary.status == design::SolverStatus::Infeasible,
              a.preset == model::ArmPreset::TwoLinkFour);
    // Tuned on this arm, bounded by its own run's peak, re-simulated against its configured gains.
    ASSERT_TRUE(a.tuned.has_value()) << a.tune_not_run;
    EXPECT_DOUBLE_EQ(a.tuned->options.peak_max, kPeakBoundFraction * a.outcome.peak_tension);
    EXPECT_EQ(a.tuned->paper_gains.gamma, c.setup.controller.fbff.gamma);
    EXPECT_GT(a.tuned->simulations, 0u);
  }
  EXPECT_EQ(st.other_arms[3].joints, 3);
  EXPECT_EQ(st.other_arms[3].muscles, 10);
}

// What the tuning of another arm keeps of the study's [design]: all but what the arm cannot take.
TEST(PaperStudy, OtherArmsAreTunedWithTheStudysOptionsLessWhatTheArmCannotTake) {
  design::TuningOptions o;
  o.variables = design::Variables::Force;
  o.lk_at_target = true;
  o.decay_margin = 0.7;
  const design::TuningOptions two = other_arm_tuning_options(o, 2, 200);
  EXPECT_EQ(two.variables, design::Variables::Force);
  EXPECT_TRUE(two.lk_at_target);
  EXPECT_DOUBLE_EQ(two.peak_max, 196);
  const design::TuningOptions three = other_arm_tuning_options(o, 3, 200);
  EXPECT_EQ(three.variables, design::Variables::Force);  // k_e of its ten entries
  EXPECT_FALSE(three.lk_at_target);
  EXPECT_EQ(three.decay_margin, 0.7);
}

TEST(PaperStudy, OtherArmsMapsKeepTheStudysDelaysOnACoarseGrid) {
  basin::BasinOptions o;
  o.over = basin::Over::Targets;
  o.delay_points = 5;
  o.gain_points = 3;
  o.max_horizon = 20;
  const basin::BasinOptions arm = other_arm_basin_options(o);
  EXPECT_EQ(arm.over, basin::Over::Starts);
  EXPECT_EQ(arm.grid_spacing, kOtherArmsMapSpacing);
  EXPECT_EQ(arm.min_spacing, kOtherArmsMapSpacing);
  EXPECT_EQ(arm.gain_points, 0);
  EXPECT_EQ(arm.delay_points, 5);
  EXPECT_EQ(arm.max_horizon, 20);
  arm.validate();
}

TEST(PaperStudy, InvalidInputIsRejectedBeforeAnyWork) {
  Config c = paper_config();
  c.setup.scenario.x_d = Vec2(0.9, 0.1);
  test::ExpectInputError([&] { run_paper_study(c); }, {"scenario.x_d", "annulus"});
  Config d = paper_config();
  d.setup.controller.delay = 0;  // LK conditions need T > 0
  test::ExpectInputError([&] { run_paper_study(d); }, {"controller.delay"});
}

}  // namespace
}  // namespace mskstab::study
