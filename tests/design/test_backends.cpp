#include "mskstab/design/problem.hpp"

#include <cmath>

#include "helpers.hpp"

namespace mskstab::design {
namespace {

// A smooth quadratic in (kp, kv, gamma) with one active linear constraint; optimum by hand:
// a = (kp - 20)/10, c = (gamma - 150)/100, a + c <= -0.5  =>  a = c = -0.25: kp = 17.5, gamma = 125, kv = 5.
Problem quadratic() {
  Problem p;
  p.names = {"kp", "kv", "gamma"};
  p.lower = {1, 0.5, 20};
  p.upper = {100, 30, 400};
  p.start = {12, 2.5, 200};
  p.objective = [](const Vector& x) {
    return std::pow((x[0] - 20) / 10, 2) + std::pow((x[1] - 5) / 2, 2) + std::pow((x[2] - 150) / 100, 2);
  };
  p.constraint_names = {"kp/10 + gamma/100 <= 3"};
  p.constraints = [](const Vector& x, Vector& g) { g = {x[0] / 10 + x[2] / 100 - 3}; };
  return p;
}

TEST(Design, BothBackEndsFindTheOptimumOfAKnownQuadratic) {
  const Vector expect{17.5, 5.0, 125.0};
  NloptOptions no;
  no.max_evaluations = 2000;
  no.local_evaluations = 2000;
  no.xtol_rel = 1e-10;
  const SolverSummary a = solve_nlopt(quadratic(), no);
  EXPECT_EQ(a.status, SolverStatus::Optimal) << a.message;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(a.x[i], expect[i], 1e-3 * expect[i]) << "nlopt " << i;
  const SolverSummary b = solve_ipopt(quadratic(), IpoptOptions{});
  EXPECT_EQ(b.status, SolverStatus::Optimal) << b.message;
  EXPECT_EQ(b.termination, "Solve_Succeeded");
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(b.x[i], expect[i], 1e-5 * expect[i]) << "ipopt " << i;
  EXPECT_NEAR(b.objective, 0.125, 1e-8);
}

TEST(Design, UnknownNloptAlgorithmIsNamed) {
  test::ExpectInputError([] {
    NloptOptions o;
    o.algorithm = "GN_NOPE";
    solve_nlopt(quadratic(), o);
  }, {"design.algorithm", "GN_NOPE"});
}

}  // namespace
}  // namespace mskstab::design
