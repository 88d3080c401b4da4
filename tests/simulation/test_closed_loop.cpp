#include "mskstab/simulation/closed_loop.hpp"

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
  const ClosedLoop loop(s.model, s.controller, sim.history());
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

// The memo of the delayed feedback returns what a fresh evaluation gives.
TEST(ClosedLoop, FeedbackMemoEqualsRecomputation) {
  const Scenario s = test::scenario_of();
  Simulator sim;
  sim.run(s);
  const ClosedLoop loop(s.model, s.controller, sim.history());
  ArmState y;
  sim.history().eval(1.0, y);
  const Vec6 first = loop.feedback(1.0, y), again = loop.feedback(1.0, y);
  const ClosedLoop fresh(s.model, s.controller, sim.history());
  EXPECT_EQ(first, again);
  EXPECT_EQ(first, fresh.feedback(1.0, y));
}

TEST(ClosedLoop, EachEvaluationRecordsTheDemandedAndAppliedTensions) {
  const Scenario s = test::scenario_of({test::controller(test::ControllerKind::Fb)});  // FB: the clamp acts
  Simulator sim;
  sim.run(s);
  const ClosedLoop loop(s.model, s.controller, sim.history());
  ArmState y, f;
  sim.history().eval(0.5, y);
  loop(y, f, 0.5);
  const LoopOutputs& o = loop.last_outputs();
  EXPECT_EQ(o.applied, o.demanded.cwiseMax(0.0));
  EXPECT_EQ(o.clamped, (o.demanded.array() < 0).any());
}

}  // namespace
}  // namespace mskstab::simulation
