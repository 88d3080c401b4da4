#include "mskstab/internal/dde_solver.hpp"

#include <cmath>
#include <limits>
#include <vector>

#include "helpers.hpp"

namespace mskstab::simulation {
namespace {

// x'(t) = -x(t - 1), x = 1 for t <= 0.
struct ScalarDde {
  const History<1>* history;
  void operator()(const State<1>&, State<1>& dydt, double t) const {
    State<1> yd;
    history->eval(t - 1.0, yd);
    dydt[0] = -yd[0];
  }
  void begin_segment(double) {}
};

// Exact solution by the method of steps: on [k, k+1], x = p_k(t - k) with p_k(tau) =
// p_{k-1}(1) - int_0^tau p_{k-1}, p_{-1} = 1. Polynomials as coefficient vectors.
double exact(double t) {
  std::vector<double> p{1.0};  // p_{-1}
  const int k_end = static_cast<int>(std::floor(t));
  for (int k = 0; k <= k_end; ++k) {
    double at1 = 0;
    for (double c : p) at1 += c;
    std::vector<double> q(p.size() + 1, 0.0);
    q[0] = (k == 0) ? 1.0 : at1;
    for (std::size_t i = 0; i < p.size(); ++i) q[i + 1] = -p[i] / static_cast<double>(i + 1);
    p = q;
  }
  const double tau = t - k_end;
  double v = 0, pw = 1;
  for (double c : p) {
    v += c * pw;
    pw *= tau;
  }
  return v;
}

double solve(const DdeOptions& opt, double tf = 5.0, int multiples = std::numeric_limits<int>::max(),
             DdeStats* out = nullptr) {
  History<1> h;
  ScalarDde sys{&h};
  std::vector<double> bp;
  make_breakpoints(0.0, tf, 1.0, {}, bp, multiples);
  const auto stats = integrate_dde<1>(sys, h, 0.0, State<1>{1.0}, bp, opt,
                                      [](double, const State<1>&, const State<1>&) { return true; });
  EXPECT_EQ(stats.stop, DdeStop::Completed);
  if (out) *out = stats;
  return h.points().back().y[0];
}

TEST(DdeSolver, ExactSolutionByMethodOfSteps) {
  EXPECT_DOUBLE_EQ(exact(0.5), 0.5);       // 1 - t
  EXPECT_NEAR(exact(1.5), -0.375, 1e-15);  // -tau + tau^2 / 2 at tau = 0.5
  EXPECT_NEAR(exact(1.0), 0.0, 1e-15);
  EXPECT_NEAR(exact(2.0), -0.5, 1e-15);  // x(2) = -int_1^2 (2 - t) dt = -1/2
}

TEST(DdeSolver, FixedStepRk4ConvergesAtFourthOrder) {
  DdeOptions opt;
  opt.method = Method::Rk4;
  const double ref = exact(5.0);
  std::vector<double> err;
  for (double h : {0.1, 0.05, 0.025, 0.0125}) {
    opt.step = h;
    err.push_back(std::abs(solve(opt) - ref));
  }
  for (std::size_t i = 1; i < err.size(); ++i) {
    const double order = std::log2(err[i - 1] / err[i]);
    EXPECT_NEAR(order, 4.0, 0.3) << "h = " << 0.1 / (1 << (i - 1)) << " -> " << 0.1 / (1 << i) << ", errors "
                                 << err[i - 1] << " -> " << err[i];
  }
  EXPECT_LT(err.back(), 1e-8);
}

TEST(DdeSolver, AdaptiveDopri5MeetsItsTolerance) {
  DdeOptions opt;
  opt.method = Method::Dopri5;
  const double ref = exact(5.0);
  for (double tol : {1e-6, 1e-8, 1e-10}) {
    opt.abs_tol = opt.rel_tol = tol;
    EXPECT_LE(std::abs(solve(opt) - ref), tol) << "tol " << tol;
  }
}

// Breakpoints past kDopri5Multiples (where y^(k+1), k > 5, jumps) are not needed by dopri5: over 12
// delays the solution still meets the tolerance against the method of steps, with fewer steps; the
// step never exceeds max_step (the delay), so every stage's delayed time is in the history.
TEST(DdeSolver, Dopri5NeedsNoBreakpointsPastTheSixthDerivative) {
  DdeOptions opt;
  opt.method = Method::Dopri5;
  opt.max_step = 1.0;
  const double ref = exact(12.0);
  for (double tol : {1e-6, 1e-8, 1e-10}) {
    opt.abs_tol = opt.rel_tol = tol;
    DdeStats all, pruned;
    const double e_all = std::abs(solve(opt, 12.0, std::numeric_limits<int>::max(), &all) - ref);
    const double e_pruned = std::abs(solve(opt, 12.0, kDopri5Multiples, &pruned) - ref);
    EXPECT_LE(e_pruned, tol) << "tol " << tol;
    EXPECT_LE(e_pruned, 10 * e_all + 1e-15) << "tol " << tol;
    EXPECT_LT(pruned.rhs_calls, all.rhs_calls) << "tol " << tol;
  }
  // Without any breakpoint past t = 0 the long steps are still bounded by the delay.
  opt.abs_tol = opt.rel_tol = 1e-3;
  opt.max_step = 0.25;
  History<1> h;
  ScalarDde sys{&h};
  std::vector<double> bp;
  make_breakpoints(0.0, 12.0, 1.0, {}, bp, 0);
  ASSERT_EQ(bp.size(), 1u);
  integrate_dde<1>(sys, h, 0.0, State<1>{1.0}, bp, opt, [](double, const State<1>&, const State<1>&) { return true; });
  for (std::size_t i = 1; i < h.size(); ++i) ASSERT_LE(h.points()[i].t - h.points()[i - 1].t, 0.25 + 1e-12);
}

// The System concept's promise: the last evaluation before the observer sees an accepted point is
// at that point (state bitwise, time within rounding of the step), for both methods.
TEST(DdeSolver, LastEvaluationBeforeEachObservedPointIsAtThatPoint) {
  struct Recording : ScalarDde {
    mutable double t_last = NAN;
    mutable State<1> y_last{NAN};
    void operator()(const State<1>& y, State<1>& dydt, double t) const {
      ScalarDde::operator()(y, dydt, t);
      t_last = t;
      y_last = y;
    }
  };
  for (Method method : {Method::Rk4, Method::Dopri5}) {
    DdeOptions opt;
    opt.method = method;
    opt.step = 0.01;
    opt.abs_tol = opt.rel_tol = 1e-8;
    History<1> h;
    Recording sys{{&h}};
    std::vector<double> bp;
    make_breakpoints(0.0, 3.0, 1.0, std::vector<double>{0.37}, bp);
    std::size_t observed = 0;
    integrate_dde<1>(sys, h, 0.0, State<1>{1.0}, bp, opt, [&](double t, const State<1>& y, const State<1>&) {
      EXPECT_EQ(sys.y_last[0], y[0]) << to_string(method) << " t = " << t;
      EXPECT_NEAR(sys.t_last, t, 1e-14) << to_string(method);
      ++observed;
      return true;
    });
    EXPECT_GT(observed, 5u);
  }
}

TEST(DdeSolver, BreakpointsIncludeDelayMultiplesAndEnd) {
  std::vector<double> bp;
  const std::vector<double> extra{0.45, 0.6, 3.0};
  make_breakpoints(0.0, 1.0, 0.3, extra, bp);
  ASSERT_EQ(bp.size(), 5u);
  EXPECT_DOUBLE_EQ(bp[0], 0.3);
  EXPECT_DOUBLE_EQ(bp[1], 0.45);
  EXPECT_DOUBLE_EQ(bp[2], 0.6);
  EXPECT_NEAR(bp[3], 0.9, 1e-15);
  EXPECT_DOUBLE_EQ(bp[4], 1.0);
  make_breakpoints(0.0, 2.5, 0.0, {}, bp);
  ASSERT_EQ(bp.size(), 1u);
  make_breakpoints(0.0, 1.0, 0.3, extra, bp, 2);  // the multiples up to 2T only
  ASSERT_EQ(bp.size(), 4u);
  EXPECT_DOUBLE_EQ(bp[2], 0.6);
  EXPECT_DOUBLE_EQ(bp[3], 1.0);
}

}  // namespace
}  // namespace mskstab::simulation
