#include "helpers.hpp"
#include "quadratic_problem.hpp"

namespace mskstab::design {
namespace {

TEST(IpoptBackend, FindsTheOptimumOfAKnownQuadraticWithItsMultiplier) {
  const SolverSummary b = solve_ipopt(test::quadratic(), IpoptOptions{});
  EXPECT_EQ(b.status, SolverStatus::ConvergedLocally) << b.message;
  EXPECT_EQ(b.termination, "Solve_Succeeded");
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(b.x[i], test::kQuadraticOptimum[i], 1e-5 * test::kQuadraticOptimum[i]) << i;
  EXPECT_NEAR(b.objective, 0.125, 1e-8);
  ASSERT_EQ(b.multipliers.size(), 1u);
  EXPECT_NEAR(b.multipliers[0], 0.5, 1e-6);  // grad f + lambda grad g = 0: -0.05 + 0.1 lambda at kp = 17.5
}

TEST(IpoptBackend, AnObjectiveThatIsNotFiniteIsNotACrash) {
  Problem p = test::quadratic();
  p.objective = [](const Vector& x) { return x[0] > 50 ? std::nan("") : std::pow(x[0] - 60, 2); };
  const SolverSummary s = solve_ipopt(p, IpoptOptions{});
  EXPECT_FALSE(s.x.empty());
  for (double v : s.x) EXPECT_TRUE(std::isfinite(v));
}

}  // namespace
}  // namespace mskstab::design
