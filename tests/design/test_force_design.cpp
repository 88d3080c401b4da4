#include "mskstab/design/force_design.hpp"

#include "helpers.hpp"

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

}  // namespace
}  // namespace mskstab::design
