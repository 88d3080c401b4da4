#include "mskstab/simulation/internal/closed_loop.hpp"

#include <Eigen/LU>

#include "helpers.hpp"
#include "mskstab/simulation/simulator.hpp"
#include "setups.hpp"

namespace mskstab::simulation {
namespace {

// The right-hand side (17) with (11), (12), (16) written out independently at a delayed instant.
TEST(ClosedLoop, RightHandSideIsTheArmDrivenByTheDelayedFeedback) {
  const Scenario s = test::scenario_of({test::rk4_step(0.005)});
  Simulator sim;
  sim.run(s);
  FeedbackHistory feedback = sim.feedback_history();
  const ClosedLoop loop(s.model, s.controller, sim.history(), feedback);
  const auto& m = s.model;
  const auto& c = s.controller;
  for (double t : {0.1, 0.7, 1.3, 2.2}) {
    ArmState y, yd, f;
    sim.history().eval(t, y);
    sim.history().eval(t - c.delay, yd);
    loop(y, f, t);
    const Vec2 th(y[0], y[1]), w(y[2], y[3]), thd(yd[0], yd[1]), wd(yd[2], yd[3]);
    const Mat2 Jd = model::jacobian(m.arm, thd);
    const Vec2 force = c.kp.cwiseProduct(model::end_point(m.arm, thd) - c.x_d) + c.kv.cwiseProduct(Jd * wd);
    Vec6 alpha = c.v_d - model::jhat(model::muscle_jacobian(m.muscles, thd), Jd) * force;
    alpha = alpha.cwiseMax(0.0);
    const Vec2 acc = model::mass_matrix(m.arm, th).inverse() *
                     (model::muscle_jacobian(m.muscles, th) * alpha - model::coriolis_term(m.arm, model::Trig(th), w) -
                      model::damping_matrix(m.arm) * w);
    EXPECT_NEAR(f[0], w[0], 1e-15);
    EXPECT_NEAR(f[1], w[1], 1e-15);
    EXPECT_NEAR(f[2], acc[0], 1e-10 * (1 + std::abs(acc[0])));
    EXPECT_NEAR(f[3], acc[1], 1e-10 * (1 + std::abs(acc[1])));
  }
}

// The feedback history: at a stored point its a + B thetadot is u_b of that state; its rates match
// central differences of the entry along thetadot; between points the interpolated feedback
// agrees with u_b of the interpolated state to the interpolants' own order. Here no interval is
// refined, and the history stops at the first point past t_final - T, the last time fed back.
TEST(ClosedLoop, DelayedFeedbackIsInterpolatedFromTheStoredFactorsAndTheirRates) {
  const Scenario s = test::scenario_of({test::dopri5(1e-5)});
  Simulator sim;
  sim.run(s);
  const auto& p = sim.history().points();
  const auto& g = sim.feedback_history().points();
  const double T = s.controller.delay;
  ASSERT_GE(g.size(), 2u);
  ASSERT_LT(g.size(), p.size());
  EXPECT_GE(g.back().t, s.t_final - T);
  EXPECT_LT(g[g.size() - 2].t, s.t_final - T);
  FeedbackHistory feedback = sim.feedback_history();
  const ClosedLoop loop(s.model, s.controller, sim.history(), feedback);
  double worst_point = 0, worst_rate = 0, worst_between = 0;
  for (std::size_t k = 1; k + 1 < g.size(); ++k) {
    if (p[k + 1].t == p[k].t) continue;
    EXPECT_EQ(g[k].t, p[k].t);
    const Vec6 u = feedback_of_state(s.model, s.controller, p[k].y);
    worst_point = std::max(worst_point, (loop.feedback(p[k].t + T, p[k].y) - u).norm() / u.norm());
    const double eps = 1e-6;
    ArmState yp = p[k].y, ym = p[k].y;
    for (int i = 0; i < 2; ++i) {
      yp[i] += eps * p[k].y[2 + i];
      ym[i] -= eps * p[k].y[2 + i];
    }
    State<kFeedbackHistoryWidth> vp, vm, rp, rm;
    feedback_history_entry(s.model, s.controller, yp, vp, rp);
    feedback_history_entry(s.model, s.controller, ym, vm, rm);
    for (std::size_t i = 0; i < kFeedbackHistoryWidth; ++i)
      worst_rate = std::max(worst_rate, std::abs(g[k].f[i] - (vp[i] - vm[i]) / (2 * eps)) / (1 + std::abs(g[k].f[i])));
    const double t_mid = 0.5 * (p[k].t + p[k + 1].t);
    ArmState y_mid;
    sim.history().eval(t_mid, y_mid);
    const Vec6 exact = feedback_of_state(s.model, s.controller, y_mid);
    worst_between = std::max(worst_between, (loop.feedback(t_mid + T, y_mid) - exact).norm() / exact.norm());
  }
  EXPECT_LT(worst_point, 1e-13);
  EXPECT_LT(worst_rate, 1e-7);
  EXPECT_LT(worst_between, 1e-4);
  std::printf(
      "at points %.3g, rates against central differences %.3g, mid-interval against u_b of the Hermite state %.3g\n",
      worst_point, worst_rate, worst_between);
}

// Where the arm swings fast through a steep Jhat (this start of the paper's 5 mm map, theta1 near
// -pi at 3 rad/s), the cubic through the stored points alone is not accurate enough: the check
// halves those intervals, and then every interval of the feedback history meets the tolerance at
// its midpoint against u_b of the state's interpolant.
TEST(ClosedLoop, TheFeedbackInterpolantIsRefinedWhereItFailsItsCheck) {
  const double tol = 1e-5;
  const Scenario s = test::scenario_of({test::dopri5(tol), test::start(Vec2(-0.05, -0.265)), test::t_final(1.0)});
  Simulator sim;
  sim.run(s);
  const auto& g = sim.feedback_history().points();
  EXPECT_GT(g.size(), sim.history().size());  // refined
  FeedbackHistory feedback = sim.feedback_history();
  const ClosedLoop loop(s.model, s.controller, sim.history(), feedback);
  double worst = 0;  // in units of the tolerance
  for (std::size_t k = 0; k + 1 < g.size(); ++k) {
    if (g[k + 1].t == g[k].t) continue;
    const double t_mid = 0.5 * (g[k].t + g[k + 1].t);
    ArmState y;
    sim.history().eval(t_mid, y);
    const Vec6 exact = feedback_of_state(s.model, s.controller, y);
    const double err = (loop.feedback(t_mid + s.controller.delay, y) - exact).cwiseAbs().maxCoeff();
    worst = std::max(worst, err / (tol + tol * exact.cwiseAbs().maxCoeff()));
  }
  EXPECT_LE(worst, 1.0);
  std::printf("%zu feedback points for %zu state points; worst midpoint error %.3g of the tolerance\n", g.size(),
              sim.history().size(), worst);
}

TEST(ClosedLoop, EachEvaluationRecordsTheDemandedAndAppliedTensions) {
  const Scenario s = test::scenario_of({test::controller(test::ControllerKind::Fb)});  // FB: the clamp acts
  Simulator sim;
  sim.run(s);
  FeedbackHistory feedback = sim.feedback_history();
  const ClosedLoop loop(s.model, s.controller, sim.history(), feedback);
  ArmState y, f;
  sim.history().eval(0.5, y);
  loop(y, f, 0.5);
  const LoopOutputs& o = loop.last_outputs();
  EXPECT_EQ(o.applied, o.demanded.cwiseMax(0.0));
  EXPECT_EQ(o.clamped, (o.demanded.array() < 0).any());
}

}  // namespace
}  // namespace mskstab::simulation
