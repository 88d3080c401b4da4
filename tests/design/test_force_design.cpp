#include "mskstab/design/force_design.hpp"

#include "helpers.hpp"
#include "mskstab/scenario/setup.hpp"

namespace mskstab::design {
namespace {

TEST(Design, InternalForceDesignSatisfiesItsKktConditionsAndBothBackEndsAgree) {
  const model::ArmModel m = model::paper_model();
  const Vec2 th = model::inverse_kinematics(m.arm, Vec2(-0.2, 0.2), model::Branch::Up);
  ForceDesignOptions o;
  o.v_min = 10;
  o.kappa = 1.0;
  const ForceDesign ip = design_force(m, {th}, o);
  ASSERT_EQ(ip.summary.status, SolverStatus::ConvergedLocally) << ip.summary.message;
  const Problem p = force_problem(m, {th}, o);
  // KKT: grad f + sum lambda_i grad g_i = 0, lambda >= 0, lambda_i g_i = 0, g <= 0.
  Vector gf, g;
  std::vector<Vector> J;
  p.objective_gradient(ip.summary.x, gf);
  p.constraints(ip.summary.x, g);
  p.constraint_jacobian(ip.summary.x, J);
  const Vector& lambda = ip.summary.multipliers;
  ASSERT_EQ(lambda.size(), g.size());
  double scale = 0;
  for (double v : gf) scale = std::max(scale, std::abs(v));
  for (int k = 0; k < 6; ++k) {
    double r = gf[k];
    for (std::size_t i = 0; i < g.size(); ++i) r += lambda[i] * J[i][k];
    EXPECT_LT(std::abs(r), 1e-6 * scale) << "stationarity " << k;
  }
  double gap = 0;  // sum lambda_i g_i bounds the suboptimality of the objective (duality gap)
  for (std::size_t i = 0; i < g.size(); ++i) {
    EXPECT_LE(g[i], 1e-7) << p.constraint_names[i];
    EXPECT_GE(lambda[i], -1e-8) << p.constraint_names[i];
    gap += std::abs(lambda[i] * g[i]);
  }
  EXPECT_LT(gap, 1e-7 * ip.total_force);
  EXPECT_GE(ip.v_d[0].minCoeff(), o.v_min - 1e-6);
  EXPECT_GE(ip.stiffness_eigenvalues[0].minCoeff(), o.kappa - 1e-6);
  // Lower total force than gamma [1..1] at the same minimum stiffness and v_min.
  EXPECT_LT(ip.total_force, ip.uniform_total_force);
  o.solver = Solver::Nlopt;
  const ForceDesign nl = design_force(m, {th}, o);
  EXPECT_NEAR(nl.total_force, ip.total_force, 1e-6 * ip.total_force);
  EXPECT_TRUE(test::MatricesNear(nl.v_d[0], ip.v_d[0], 1e-4));
}

TEST(Design, ForceDesignAnalysisUsesTheScenarioTargetByDefault) {
  const ForceDesignResult r = force_design_analysis(scenario::paper_setup(), ForceDesignOptions{});
  ASSERT_EQ(r.targets.size(), 1u);
  EXPECT_EQ(r.targets[0], Vec2(-0.2, 0.2));
  EXPECT_EQ(r.design.summary.status, SolverStatus::ConvergedLocally);
  ForceDesignOptions bad;
  bad.targets = {Vec2(0.9, 0.0)};
  test::ExpectInputError([&] { force_design_analysis(scenario::paper_setup(), bad); },
                         {"targets[1] = (0.9, 0) m is unreachable", "annulus"});
}

// Issue 27: the design on any arm, k_e of m entries.
scenario::Setup preset_setup(model::ArmPreset preset) {
  scenario::Setup s = scenario::paper_setup();
  s.arm_preset = preset;
  return s;
}

TEST(Design, ThePapersArmAsAChainHasThePaperDesign) {
  const model::ArmModel m = model::paper_model();
  const Vec2 th = model::inverse_kinematics(m.arm, Vec2(-0.2, 0.2), model::Branch::Up);
  const ForceDesign paper = design_force(m, {th}, ForceDesignOptions{});
  const ForceDesign chain =
      design_force(model::planar_arm_of(m), {model::JointVector<double>(Eigen::Vector2d(th))}, ForceDesignOptions{});
  ASSERT_EQ(chain.summary.status, SolverStatus::ConvergedLocally) << chain.summary.message;
  EXPECT_NEAR(chain.total_force, paper.total_force, 1e-8 * paper.total_force);
  EXPECT_TRUE(test::MatricesNear(chain.v_d[0], paper.v_d[0], 1e-6));
  EXPECT_TRUE(test::MatricesNear(chain.stiffness_eigenvalues[0], paper.stiffness_eigenvalues[0], 1e-8));
  EXPECT_NEAR(chain.uniform_gamma, paper.uniform_gamma, 1e-9 * paper.uniform_gamma);
}

// Three joints: K_ff - kappa I >= 0 as its seven principal minors, with exact gradients (against
// central differences); the design meets v_min and kappa, and needs less than the uniform k_e.
TEST(Design, AThreeJointDesignMeetsItsConstraintsWithExactGradients) {
  const scenario::Setup s = preset_setup(model::ArmPreset::ThreeLinkTen);
  const ForceDesignResult r = force_design_analysis(s, ForceDesignOptions{});
  const ForceDesign& d = r.design;
  ASSERT_EQ(d.summary.status, SolverStatus::ConvergedLocally) << d.summary.message;
  ASSERT_EQ(d.k_e.size(), 10);
  EXPECT_EQ(r.arm, "three-link-10");
  EXPECT_GE(d.v_d[0].minCoeff(), 10 - 1e-6);
  ASSERT_EQ(d.stiffness_eigenvalues[0].size(), 3);
  EXPECT_GE(d.stiffness_eigenvalues[0].minCoeff(), 1 - 1e-6);
  EXPECT_NEAR(d.stiffness_eigenvalues[0].minCoeff(), 1, 1e-5);  // the stiffness bound is active
  EXPECT_LT(d.total_force, d.uniform_total_force);
  const Problem p = force_problem(scenario::build_planar_arm(s), r.thetas, ForceDesignOptions{});
  ASSERT_EQ(p.m(), 10u + 7u);  // v_d >= v_min per muscle, 2^3 - 1 minors
  EXPECT_FALSE(p.lagrangian_hessian);
  std::vector<Vector> J;
  Vector x = d.summary.x;
  p.constraint_jacobian(x, J);
  for (std::size_t j = 0; j < x.size(); ++j) {
    const double h = 1e-4 * std::max(1.0, std::abs(x[j]));
    Vector up = x, down = x, gu, gd;
    up[j] += h;
    down[j] -= h;
    p.constraints(up, gu);
    p.constraints(down, gd);
    for (std::size_t i = 0; i < gu.size(); ++i) {
      const double fd = (gu[i] - gd[i]) / (2 * h);
      EXPECT_NEAR(J[i][j], fd, 1e-6 * std::max(1.0, std::abs(fd))) << p.constraint_names[i] << ", k_e" << j + 1;
    }
  }
}

// Four monoarticular muscles cannot make K_ff positive definite at the study's target (the shoulder's
// pair stiffens it negatively): the design says infeasible, and no uniform gamma exists.
TEST(Design, FourMonoarticularMusclesCannotStiffenTheTarget) {
  const ForceDesignResult r = force_design_analysis(preset_setup(model::ArmPreset::TwoLinkFour), ForceDesignOptions{});
  EXPECT_EQ(r.design.summary.status, SolverStatus::Infeasible);
  EXPECT_FALSE(std::isfinite(r.design.uniform_total_force));
  ForceDesignOptions bad;
  bad.targets = {Vec2(2.0, 0.0)};
  test::ExpectInputError([&] { force_design_analysis(preset_setup(model::ArmPreset::ThreeLinkTen), bad); },
                         {"targets[1]"});
}

}  // namespace
}  // namespace mskstab::design
