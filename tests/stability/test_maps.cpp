#include "mskstab/stability/maps.hpp"

#include "helpers.hpp"
#include "setups.hpp"

namespace mskstab::stability {
namespace {

const model::ArmModel kModel = model::paper_model();

TEST(Maps, WorkspaceGridCoversTheAnnulusOnTheBranch) {
  const auto grid = workspace_grid(kModel.arm, 0.005, 0.05, model::Branch::Up);
  EXPECT_GT(grid.size(), 35000u);
  EXPECT_LT(grid.size(), 39000u);
  for (const auto& p : grid) {
    EXPECT_GT(p.theta[1], 0.0);
    EXPECT_GE(std::abs(std::sin(p.theta[1])), 0.05);
    EXPECT_TRUE(test::MatricesNear(model::end_point(kModel.arm, p.theta), p.x, 1e-12));
  }
}

TEST(Maps, LkMapIsTheLkConditionsAtEveryPoint) {
  const auto grid = workspace_grid(kModel.arm, 0.05, 0.05, model::Branch::Up);
  const LkGains g{Vec2(12, 12), Vec2(2.5, 2.5)};
  const auto map = lk_map(kModel, grid, g, 0.3, 0.0, {.threads = 2});
  ASSERT_EQ(map.size(), grid.size());
  for (std::size_t i = 0; i < grid.size(); ++i) {
    const LkResult r = lk_conditions(lk_point(kModel, grid[i].theta), g, 0.3);
    EXPECT_EQ(map[i].c26, r.c26);
    EXPECT_EQ(map[i].c27, r.c27);
    EXPECT_EQ(map[i].max_delay, r.max_delay);
  }
}

// A chart cell equals a direct call: certified roots of the linearisation with the cell's gains and
// delay, and the LK conditions at the target and at the workspace's worst point.
TEST(Maps, ChartCellsEqualDirectRootsAndLkCalls) {
  const simulation::Scenario s = test::scenario_of();
  const LinearDelaySystem base = linearize(s.model, s.controller);
  const Mat2 J = model::jacobian(s.model.arm, s.controller.theta_d);
  const LkPoint target = lk_point(s.model, s.controller.theta_d);
  const auto grid = workspace_grid(s.model.arm, 0.02, 0.05, model::Branch::Up);
  const LkPoint worst = *worst_lk_point(s.model, grid, 0.3);
  AnalysisOptions o;
  o.chart_points = 7;
  for (unsigned threads : {1u, 2u}) {
    const Chart gains = gain_chart(base, J, target, {worst}, o, 0.3, {.threads = threads});
    const Chart delays = delay_chart(base, J, target, 2.5, o, {.threads = threads});
    for (std::size_t k = 0; k < gains.spectral_abscissa.size(); ++k) {
      const double kp = gains.xs[k % 7], kv = gains.ys[k / 7];
      LinearDelaySystem y = with_gains(base, J, Vec2::Constant(kp), Vec2::Constant(kv));
      y.T = 0.3;
      const Roots r = characteristic_roots(y, o.roots);
      EXPECT_EQ(gains.verdict[k], r.verdict);
      EXPECT_EQ(gains.spectral_abscissa[k], r.spectral_abscissa) << "kp " << kp << ", kv " << kv;
      EXPECT_EQ(gains.collocation_points[k], r.collocation_points_used);
      const LkGains g{Vec2::Constant(kp), Vec2::Constant(kv)};
      EXPECT_EQ(bool(gains.lk_target[k]), lk_admissible(target, g, 0.3));
      EXPECT_EQ(bool(gains.lk_workspace[k]), lk_admissible(worst, g, 0.3));
    }
    for (std::size_t k = 0; k < delays.spectral_abscissa.size(); ++k) {
      const double T = delays.xs[k % 7], kp = delays.ys[k / 7];
      LinearDelaySystem y = with_gains(base, J, Vec2::Constant(kp), Vec2::Constant(2.5));
      y.T = T;
      EXPECT_EQ(delays.spectral_abscissa[k], characteristic_roots(y, o.roots).spectral_abscissa)
          << "T " << T << ", kp " << kp;
    }
  }
}

TEST(Maps, LkGainGridAgreesWithTheConditionsAndTheWorstPoint) {
  const auto grid = workspace_grid(kModel.arm, 0.02, 0.05, model::Branch::Up);
  const Vec2 th = model::inverse_kinematics(kModel.arm, Vec2(-0.2, 0.2), model::Branch::Up);
  AnalysisOptions o;
  o.chart_points = 9;
  const LkGainGrid g = lk_gain_grid(lk_point(kModel, th), worst_lk_point(kModel, grid, 0.3), o, 0.3);
  ASSERT_EQ(g.at_target.size(), 81u);
  std::size_t n = 0;
  for (std::size_t k = 0; k < 81; ++k) {
    const LkGains gains{Vec2::Constant(g.kps[k % 9]), Vec2::Constant(g.kvs[k / 9])};
    // The workspace flag through the worst point equals the conditions at every grid point.
    bool all = true;
    for (const auto& p : grid) all = all && lk_admissible(lk_point(kModel, p.theta), gains, 0.3);
    EXPECT_EQ(bool(g.workspace[k]), all) << k;
    n += g.at_target[k];
  }
  EXPECT_DOUBLE_EQ(g.fraction_at_target, n / 81.0);
  EXPECT_FALSE(lk_gain_grid(lk_point(kModel, th), std::nullopt, o, 0.3).workspace[0]);  // empty workspace: no
}

TEST(Maps, OptionsAreValidatedWithTheirKeys) {
  AnalysisOptions o;
  o.kp_range.min = 5;
  o.kp_range.max = 1;
  test::ExpectInputError([&] { o.validate(); }, {"kp_range = [5, 1]"});
  AnalysisOptions p;
  p.potential.grid[0] = 3;
  test::ExpectInputError([&] { p.validate(); }, {"theta1"});
}

}  // namespace
}  // namespace mskstab::stability
