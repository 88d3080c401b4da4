#include "helpers.hpp"
#include "quadratic_problem.hpp"

namespace mskstab::design {
namespace {

TEST(NloptBackend, FindsTheOptimumOfAKnownQuadratic) {
  NloptOptions no;
  no.max_evaluations = 2000;
  no.local_evaluations = 2000;
  no.xtol_rel = 1e-10;
  const SolverSummary a = solve_nlopt(test::quadratic(), no);
  EXPECT_EQ(a.status, SolverStatus::ConvergedLocally) << a.message;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(a.x[i], test::kQuadraticOptimum[i], 1e-3 * test::kQuadraticOptimum[i]) << i;
  EXPECT_EQ(a.evaluations, a.history.size());
  EXPECT_EQ(a.history.front().x, test::quadratic().start);  // the start is always a candidate
}

TEST(NloptBackend, InfeasibleProblemIsAStatusWithTheLeastViolation) {
  Problem p = test::quadratic();
  p.constraints = [](const Vector& x, Vector& g) { g = {x[0] / 10 + x[2] / 100 + 100}; };  // never met
  NloptOptions no;
  no.max_evaluations = 50;
  no.local_evaluations = 20;
  const SolverSummary s = solve_nlopt(p, no);
  EXPECT_EQ(s.status, SolverStatus::Infeasible);
  EXPECT_GT(s.max_violation, 100);
  EXPECT_NE(s.message.find("no feasible point"), std::string::npos);
}

TEST(NloptBackend, FiniteDifferenceGradientMatchesTheAnalyticOne) {
  const Problem p = test::quadratic();
  const Vector x{30, 7, 300};
  Vector g;
  finite_difference_gradient(p.objective, x, p.lower, p.upper, 1e-6, g);
  const Vector exact{2 * (30 - 20) / 100.0, 2 * (7 - 5) / 4.0, 2 * (300 - 150) / 10000.0};
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(g[i], exact[i], 1e-7);
  finite_difference_gradient(p.objective, {100, 7, 300}, p.lower, p.upper, 1e-6, g);  // one-sided at the bound
  EXPECT_NEAR(g[0], 2 * (100 - 20) / 100.0, 1e-5);
}

TEST(NloptBackend, UnknownAlgorithmIsNamed) {
  ::mskstab::test::ExpectInputError(
      [] {
        NloptOptions o;
        o.algorithm = "GN_NOPE";
        solve_nlopt(test::quadratic(), o);
      },
      {"algorithm = \"GN_NOPE\""});
}

}  // namespace
}  // namespace mskstab::design
