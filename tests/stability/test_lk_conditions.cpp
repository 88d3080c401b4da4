#include "mskstab/stability/lk_conditions.hpp"

#include "mskstab/stability/analyses.hpp"

#include <Eigen/Eigenvalues>

#include "helpers.hpp"
#include "setups.hpp"

namespace mskstab::stability {
namespace {

const model::ArmModel kModel = model::paper_model();
const Vec2 kTarget = model::inverse_kinematics(kModel.arm, Vec2(-0.2, 0.2), model::Branch::Up);

TEST(LkConditions, EqualDiagonalGainsGiveCondition27ExactlyForTBelowOneSecond) {
  const LkPoint p = lk_point(kModel, kTarget);
  for (double k : {1.0, 12.0, 80.0})
    for (double T : {0.1, 0.5, 0.99, 1.0, 1.01, 2.0}) {
      const LkResult r = lk_conditions(p, {Vec2::Constant(k), Vec2::Constant(2.5)}, T);
      EXPECT_EQ(r.c27 > 0, T < 1.0) << "k = " << k << ", T = " << T;
      EXPECT_NEAR(r.c27, k / T - k, 1e-12 * k / T);
    }
  // Unequal gains: T < lmin/lmax.
  const LkResult r = lk_conditions(p, {Vec2(10, 20), Vec2(2.5, 2.5)}, 0.3);
  EXPECT_LE(r.max_delay, 0.5 + 1e-15);
}

TEST(LkConditions, B1IsIdentityWhenTheDelayedConfigurationIsTheCurrentOne) {
  for (const Vec2& th : test::random_configurations(50)) {
    EXPECT_TRUE(test::MatricesNear(lk_point(kModel, th, th).B1, Mat2::Identity(), 1e-10));
    EXPECT_EQ(lk_point(kModel, th).B1, Mat2::Identity());
  }
  EXPECT_GT((lk_point(kModel, kTarget, Vec2(kTarget + Vec2(0.3, -0.2))).B1 - Mat2::Identity()).norm(), 1e-3);
}

TEST(LkConditions, DoNotDependOnGamma) {
  // (26)-(27) hold the gains Kp, Kv, the arm and B1; the internal force does not enter.
  for (double gamma : {50.0, 200.0, 900.0}) {
    const simulation::Scenario s = test::scenario_of({test::gamma(test::ControllerKind::FbFf, gamma)});
    const LkResult r = lk_conditions(lk_point(s.model, s.controller.theta_d), {s.controller.kp, s.controller.kv}, 0.3);
    const LkResult ref = lk_conditions(lk_point(kModel, kTarget), {Vec2(12, 12), Vec2(2.5, 2.5)}, 0.3);
    EXPECT_DOUBLE_EQ(r.c26, ref.c26);
    EXPECT_DOUBLE_EQ(r.c27, ref.c27);
  }
}

TEST(LkConditions, Equation26ByHand) {
  const LkPoint p = lk_point(kModel, kTarget);
  const Mat2 Mx = model::task_mass_matrix(kModel.arm, kTarget), Dx = model::task_damping_matrix(kModel.arm, kTarget);
  const double lmin_M = Eigen::SelfAdjointEigenSolver<Mat2>(Mx).eigenvalues()[0];
  const double lmax_M = Eigen::SelfAdjointEigenSolver<Mat2>(Mx).eigenvalues()[1];
  const double lmin_D = Eigen::SelfAdjointEigenSolver<Mat2>(Dx).eigenvalues()[0];
  const double T = 0.3, kp = 12, kv = 2.5;
  const LkResult r = lk_conditions(p, {Vec2::Constant(kp), Vec2::Constant(kv)}, T);
  EXPECT_NEAR(r.c26, lmin_D + lmin_M / (2 * T) - kp + 0.5 * 1.0 * (kv + kp), 1e-10);
  EXPECT_NEAR(r.eta, std::max(lmax_M / (2 * T) + 0.5 * kv, kp / T + 0.5 * kp), 1e-10);
  EXPECT_NEAR(r.eta_over_delta, r.eta / std::min(r.c26, r.c27), 1e-12);
}

TEST(LkConditions, ClosedFormAdmissibleDelayMatchesBisection) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> kp(1, 60), kv(0.5, 30);
  for (const Vec2& th : test::random_configurations(60, 21)) {
    const LkPoint p = lk_point(kModel, th);
    const LkGains g{Vec2(kp(rng), kp(rng)), Vec2(kv(rng), kv(rng))};
    const double T_star = lk_conditions(p, g, 0.3).max_delay;
    auto holds = [&](double T) {
      const LkResult r = lk_conditions(p, g, T);
      return r.c26 > 0 && r.c27 > 0;
    };
    double lo = 1e-6, hi = 100;
    ASSERT_TRUE(holds(lo));
    if (holds(hi)) {
      EXPECT_GE(T_star, hi);
      continue;
    }
    for (int i = 0; i < 200; ++i) {
      const double m = 0.5 * (lo + hi);
      (holds(m) ? lo : hi) = m;
    }
    EXPECT_NEAR(T_star, lo, 1e-9 * (1 + lo));
  }
}

TEST(LkConditions, WorstCaseOverDelayedConfigurationsIsNoBetter) {
  const LkGains g{Vec2(12, 12), Vec2(2.5, 2.5)};
  const LkResult plain = lk_conditions(lk_point(kModel, kTarget), g, 0.3);
  const LkResult worst = lk_conditions_worst_case(kModel, kTarget, 0.2, g, 0.3);
  EXPECT_LE(worst.c26, plain.c26);
  EXPECT_GE(worst.eta, plain.eta);
  EXPECT_DOUBLE_EQ(lk_conditions_worst_case(kModel, kTarget, 0.0, g, 0.3).c26, plain.c26);
}

}  // namespace
}  // namespace mskstab::stability

namespace mskstab::stability {
namespace {

// The paper's arm as a chain (model/planar_arm.hpp) gives the paper's LK ingredients, B1 included,
// and the whole lk-map of the paper's setup; another two-joint arm runs, a three-joint one exits 2.
TEST(LkConditions, AnyTwoJointArmGivesThePapersNumbersForThePapersArm) {
  const model::PlanarArm arm = model::planar_arm_of(kModel);
  for (const Vec2& th : test::random_configurations(40)) {
    const Vec2 delayed = th + Vec2(0.05, -0.08);
    const LkPoint a = lk_point(kModel, th, delayed), b = lk_point(arm, th, delayed);
    EXPECT_NEAR(a.lmin_Mx, b.lmin_Mx, 1e-12 * a.lmax_Mx);
    EXPECT_NEAR(a.lmax_Mx, b.lmax_Mx, 1e-12 * a.lmax_Mx);
    EXPECT_NEAR(a.lmin_Dx, b.lmin_Dx, 1e-10 * std::abs(a.lmin_Dx) + 1e-12);
    EXPECT_TRUE(test::MatricesNear(a.B1, b.B1, 1e-10));
    EXPECT_TRUE(test::MatricesNear(lk_point(arm, th, th).B1, Mat2::Identity(), 1e-10));
  }
  scenario::Setup paper = test::setup_of();
  scenario::Setup chain = paper;
  chain.arm_links = arm.chain.links;  // the same arm, as [[arm.links]] and [[arm.muscles]]: through the chain
  for (std::size_t k = 0; k < arm.muscles.size(); ++k)
    chain.arm_muscles.push_back({arm.muscle_names[k], arm.muscles[k]});
  AnalysisOptions o;
  o.grid_spacing = 0.02;
  const LkMapAnalysis p = lk_map_analysis(paper, o), c = lk_map_analysis(chain, o);
  ASSERT_EQ(p.grid.size(), c.grid.size());
  for (std::size_t i = 0; i < p.grid.size(); ++i) {
    EXPECT_EQ(p.grid[i].x, c.grid[i].x);
    EXPECT_NEAR(p.points[i].c26, c.points[i].c26, 1e-9 * (1 + std::abs(p.points[i].c26)));
    EXPECT_NEAR(p.points[i].max_delay, c.points[i].max_delay, 1e-9 * (1 + p.points[i].max_delay));
  }
  EXPECT_EQ(p.fraction_both_positive, c.fraction_both_positive);
  EXPECT_NEAR(p.at_target.c26, c.at_target.c26, 1e-9 * (1 + std::abs(p.at_target.c26)));
  EXPECT_EQ(p.admissible.at_target, c.admissible.at_target);
  EXPECT_EQ(p.admissible.workspace, c.admissible.workspace);

  scenario::Setup eight = test::setup_of();
  eight.arm_preset = model::ArmPreset::TwoLinkEight;
  const LkMapAnalysis e = lk_map_analysis(eight, o);
  EXPECT_GT(e.grid.size(), 100u);
  EXPECT_GT(e.fraction_both_positive, 0);
  scenario::Setup three = test::setup_of();
  three.arm_preset = model::ArmPreset::ThreeLinkTen;
  test::ExpectInputError([&] { lk_map_analysis(three, o); },
                         {"arm.preset = \"three-link-10\"", "3 joints", "task space"});
}

}  // namespace
}  // namespace mskstab::stability
