// Gain schedules (control/schedule.hpp, issue 29): the piecewise-linear formula, its rules, one knot
// as today's constant gains bitwise, the scheduled feedforward in the null space of W at the target,
// and scheduled runs on the paper's arm, on another arm and in the batch simulator.
#include "mskstab/control/schedule.hpp"

#include <unsupported/Eigen/AutoDiff>

#include "helpers.hpp"
#include "mskstab/error.hpp"
#include "mskstab/scenario/setup.hpp"
#include "mskstab/simulation/batch_simulator.hpp"
#include "mskstab/simulation/chain_simulator.hpp"
#include "mskstab/simulation/simulator.hpp"

namespace mskstab::control {
namespace {

// The paper's setup, FB+FF, with gamma and kp scheduled from the start to Table IV's gains.
scenario::Setup scheduled_setup() {
  scenario::Setup s = scenario::paper_setup();
  s.controller.schedule.knots = std::vector<double>{0.0, 0.5, 1.5};
  s.controller.schedule.gamma = std::vector<double>{350.0, 250.0, 200.0};
  s.controller.schedule.kp = std::vector<double>{4.0, 8.0, 12.0};
  return s;
}

// The error blend: gamma from 100 N far from the target to the controller's 200 N near it (more
// feedforward as the error shrinks), kp from 20 to 12 N/m, at an error scale of 5 cm.
scenario::Setup blended_setup() {
  scenario::Setup s = scenario::paper_setup();
  ScheduleOptions& b = s.controller.schedule;
  b.driven_by = ScheduleDriver::Error;
  b.error_scale = 0.05;
  b.gamma = std::vector<double>{100.0, 200.0};
  b.kp = std::vector<double>{20.0, 12.0};
  return s;
}

// Two chain runs are the same, bitwise: their sampled postures and peak tension.
void expect_bitwise_equal(const simulation::ChainSimulationResult& c, const simulation::ChainSimulationResult& d) {
  ASSERT_EQ(c.trajectory.size(), d.trajectory.size());
  for (std::size_t i = 0; i < c.trajectory.size(); ++i) ASSERT_EQ(c.trajectory[i].theta, d.trajectory[i].theta) << i;
  EXPECT_EQ(c.outcome.peak_tension, d.outcome.peak_tension);
}

// The largest distance between the end points of two runs sampled at the same times [m].
double end_point_gap(const simulation::SimulationResult& a, const simulation::SimulationResult& b) {
  double dx = 0;
  for (std::size_t i = 0; i < std::min(a.trajectory.size(), b.trajectory.size()); ++i)
    dx = std::max(dx, (a.trajectory[i].x - b.trajectory[i].x).norm());
  return dx;
}

// Runs of `s` at tolerances 1e-6, 1e-8, 1e-10 approach the tight run, each within 100 tol of it.
void expect_convergence_to(const simulation::SimulationResult& tight, scenario::Setup s) {
  double previous = 1.0;
  for (double tol : {1e-6, 1e-8, 1e-10}) {
    s.solver.abs_tol = s.solver.rel_tol = tol;
    const auto r = simulation::simulate_sampled(scenario::build_scenario(s));
    double err = 0;
    for (std::size_t i = 0; i < r.trajectory.size(); ++i)
      for (int k = 0; k < 4; ++k) err = std::max(err, std::abs(r.trajectory[i].y[k] - tight.trajectory[i].y[k]));
    EXPECT_LT(err, 100 * tol) << tol;
    EXPECT_LT(err, previous) << tol;
    previous = err;
  }
}

TEST(Schedule, IsPiecewiseLinearAndConstantOutsideTheKnots) {
  const double t[] = {0.2, 0.5, 1.5};
  const double v[] = {4.0, 10.0, 12.0};
  EXPECT_EQ(formulas::schedule_value(t, v, 3, 0.0), 4.0);
  EXPECT_EQ(formulas::schedule_value(t, v, 3, 0.2), 4.0);
  EXPECT_DOUBLE_EQ(formulas::schedule_value(t, v, 3, 0.35), 7.0);
  EXPECT_EQ(formulas::schedule_value(t, v, 3, 0.5), 10.0);
  EXPECT_DOUBLE_EQ(formulas::schedule_value(t, v, 3, 1.0), 11.0);
  EXPECT_EQ(formulas::schedule_value(t, v, 3, 1.5), 12.0);
  EXPECT_EQ(formulas::schedule_value(t, v, 3, 9.0), 12.0);
  EXPECT_EQ(formulas::schedule_value(t, v, 1, 9.0), 4.0);
  // The same formula on AutoDiffScalar: d value / d v_k are the interpolation weights.
  using AD = Eigen::AutoDiffScalar<Eigen::Vector3d>;
  const AD a[] = {AD(4.0, 3, 0), AD(10.0, 3, 1), AD(12.0, 3, 2)};
  const AD r = formulas::schedule_value(t, a, 3, 1.0);
  EXPECT_DOUBLE_EQ(r.value(), 11.0);
  EXPECT_DOUBLE_EQ(r.derivatives()[0], 0.0);
  EXPECT_DOUBLE_EQ(r.derivatives()[1], 0.5);
  EXPECT_DOUBLE_EQ(r.derivatives()[2], 0.5);
}

// The blend's closeness: 1 at the target, 1/2 at |e| = e0, towards 0 far away; flat at the target
// (its derivative along the error vanishes there, so the linearisation sees the near gains only).
TEST(Schedule, TheErrorBlendIsFlatAtTheTarget) {
  EXPECT_EQ(formulas::closeness(0.0, 0.05), 1.0);
  EXPECT_DOUBLE_EQ(formulas::closeness(0.05 * 0.05, 0.05), 0.5);
  EXPECT_LT(formulas::closeness(1.0, 0.05), 0.0025);
  Schedule s;
  s.driven_by = ScheduleDriver::Error;
  s.t = {0.0, 1.0};
  s.error_scale = 0.05;
  s.ff_scale = {0.5, 1.0};
  EXPECT_EQ(s.feedforward_scale(s.abscissa(7.0, 0.0)), 1.0);                  // near: the controller's
  EXPECT_DOUBLE_EQ(s.feedforward_scale(s.abscissa(7.0, 0.05 * 0.05)), 0.75);  // halfway
  EXPECT_NEAR(s.feedforward_scale(s.abscissa(7.0, 100.0)), 0.5, 2e-5);        // far
  using AD = Eigen::AutoDiffScalar<Eigen::Vector2d>;
  const AD e[] = {AD(0.0, 2, 0), AD(0.0, 2, 1)};  // the error's components at the target
  const AD c = formulas::closeness(AD(e[0] * e[0] + e[1] * e[1]), 0.05);
  EXPECT_EQ(c.value(), 1.0);
  EXPECT_EQ(c.derivatives().norm(), 0.0);
}

TEST(Schedule, BadSchedulesNameTheFieldAndTheRule) {
  struct Case {
    const char* what;
    void (*change)(ScheduleOptions&);
    const char* message;
  };
  const Case cases[] = {
      {"knots out of order",
       [](ScheduleOptions& o) {
         o.knots = std::vector<double>{0.0, 1.0, 0.5};
       },
       "controller.schedule.knots[3] = 0.5 s is not after knots[2] = 1 s; the knots must increase."},
      {"no knots", [](ScheduleOptions& o) { o.knots = std::vector<double>{}; },
       "controller.schedule.knots = [] has 0 knots; it must hold 1 to 64."},
      {"negative gamma", [](ScheduleOptions& o) { (*o.gamma)[0] = -5; },
       "controller.schedule.gamma[1] = -5 N; it must be in (0, 100000]."},
      {"negative kp", [](ScheduleOptions& o) { (*o.kp)[1] = -1; }, "controller.schedule.kp[2] = -1 N/m"},
      {"a knot at a negative time", [](ScheduleOptions& o) { (*o.knots)[0] = -0.1; },
       "controller.schedule.knots[1] = -0.1 s; it must be >= 0."},
      {"values for fewer knots",
       [](ScheduleOptions& o) {
         o.kp = std::vector<double>{4.0, 12.0};
       },
       "controller.schedule.kp has 2 values for 3 knots; give one value per knot."},
      {"an end off the controller's gains", [](ScheduleOptions& o) { o.gamma->back() = 250.0; },
       "controller.schedule.gamma ends at 250 N and controller.fbff.gamma = 200 N"},
      {"values without knots", [](ScheduleOptions& o) { o.knots.reset(); },
       "controller.schedule.gamma is given without controller.schedule.knots"},
  };
  for (const Case& k : cases) {
    SCOPED_TRACE(k.what);
    scenario::Setup s = scheduled_setup();
    k.change(s.controller.schedule);
    test::ExpectInputError([&] { scenario::validate_scenario(s); }, {k.message});
  }
  scenario::Setup fb = scheduled_setup();
  fb.controller.kind = ControllerKind::Fb;
  test::ExpectInputError([&] { scenario::validate_scenario(fb); },
                         {"controller.schedule.gamma is given, but controller.kind = \"fb\" has no feedforward."});
}

TEST(Schedule, BadErrorBlendsNameTheFieldAndTheRule) {
  struct Case {
    const char* what;
    void (*change)(scenario::Setup&);
    const char* message;
  };
  const Case cases[] = {
      {"knots with the blend",
       [](scenario::Setup& s) {
         s.controller.schedule.knots = std::vector<double>{0.0, 1.0};
       },
       "controller.schedule.knots is given with controller.schedule.driven_by = \"error\""},
      {"no error scale", [](scenario::Setup& s) { s.controller.schedule.error_scale.reset(); },
       "controller.schedule.error_scale is missing"},
      {"a zero error scale", [](scenario::Setup& s) { s.controller.schedule.error_scale = 0.0; },
       "controller.schedule.error_scale = 0 m; it must be in (0, 1]."},
      {"three values",
       [](scenario::Setup& s) {
         s.controller.schedule.kp = std::vector<double>{6.0, 9.0, 12.0};
       },
       "controller.schedule.kp has 3 values; driven_by = \"error\" takes two, far and near."},
      {"a negative far gamma", [](scenario::Setup& s) { (*s.controller.schedule.gamma)[0] = -100; },
       "controller.schedule.gamma[1] = -100 N; it must be in (0, 100000]."},
      {"near off the controller's", [](scenario::Setup& s) { s.controller.schedule.kp->back() = 10.0; },
       "controller.schedule.kp ends at 10 N/m and controller.fbff.kp = [12, 12] N/m"},
      {"no camera feedback",
       [](scenario::Setup& s) {
         s.controller.kind = ControllerKind::Ff;
         s.controller.schedule.kp.reset();
         s.controller.schedule.gamma = std::vector<double>{100.0, 350.0};
       },
       "controller.schedule.driven_by = \"error\" needs the measured error, and controller.kind = \"ff\" has no "
       "camera feedback."},
      {"a frame camera", [](scenario::Setup& s) { s.controller.camera_rate = 30; },
       "controller.schedule.driven_by = \"error\" with controller.camera_rate = 30 Hz"},
      {"an error scale on a time schedule",
       [](scenario::Setup& s) {
         s = scheduled_setup();
         s.controller.schedule.error_scale = 0.05;
       },
       "controller.schedule.error_scale = 0.05 m is given with controller.schedule.driven_by = \"time\""},
  };
  for (const Case& k : cases) {
    SCOPED_TRACE(k.what);
    scenario::Setup s = blended_setup();
    k.change(s);
    test::ExpectInputError([&] { scenario::validate_scenario(s); }, {k.message});
  }
}

// A blend whose far values are the near ones is constant gains: bitwise today's run on a chain arm
// (the same operations), and to the tolerance on the paper's arm (whose constant path interpolates
// the feedback's factors).
TEST(Schedule, AFlatErrorBlendRunsAsConstantGains) {
  scenario::Setup constant = scenario::paper_setup();
  scenario::Setup flat = constant;
  flat.controller.schedule.driven_by = ScheduleDriver::Error;
  flat.controller.schedule.error_scale = 0.05;
  flat.controller.schedule.gamma = std::vector<double>{200.0, 200.0};
  flat.controller.schedule.kp = std::vector<double>{12.0, 12.0};
  flat.controller.schedule.kv = std::vector<double>{2.5, 2.5};
  constant.arm_preset = flat.arm_preset = model::ArmPreset::TwoLinkEight;
  const auto c = simulation::simulate_chain(scenario::build_chain_scenario(constant));
  const auto d = simulation::simulate_chain(scenario::build_chain_scenario(flat));
  ASSERT_TRUE(scenario::build_chain_scenario(flat).controller.schedule);
  ASSERT_NO_FATAL_FAILURE(expect_bitwise_equal(c, d));
  constant.arm_preset = flat.arm_preset = model::ArmPreset::Paper;
  constant.solver.method = flat.solver.method = simulation::Method::Dopri5;
  const auto a = simulation::simulate_sampled(scenario::build_scenario(constant));
  const auto b = simulation::simulate_sampled(scenario::build_scenario(flat));
  ASSERT_EQ(a.trajectory.size(), b.trajectory.size());
  EXPECT_LT(end_point_gap(a, b), 1e-9);
}

// At the target the blended loop is the near gains' loop to first order: the right-hand side's
// Jacobians with respect to the state and the delayed state (central differences) agree with those
// of constant near gains, on the paper's arm and a three-link arm; the blend's feedforward stays in
// the null space of W at the target at any error.
TEST(Schedule, TheBlendedLoopLinearisesAsTheNearGainsAtTheTarget) {
  for (const model::ArmPreset arm : {model::ArmPreset::Paper, model::ArmPreset::ThreeLinkTen}) {
    SCOPED_TRACE(mskstab::to_string(arm));
    scenario::Setup blended = blended_setup();
    blended.arm_preset = arm;
    scenario::Setup constant = blended;
    constant.controller.schedule = {};
    const simulation::ChainScenario b = scenario::build_chain_scenario(blended);
    const simulation::ChainScenario c = scenario::build_chain_scenario(constant);
    const int n = b.arm.joints();
    simulation::ChainState target{};
    for (int i = 0; i < n; ++i) target[i] = b.controller.theta_d[i];
    const auto jacobian = [&](const simulation::ChainScenario& s, bool delayed) {
      Eigen::MatrixXd J(2 * n, 2 * n);
      for (int k = 0; k < 2 * n; ++k) {
        simulation::ChainState f[2];
        for (int side = 0; side < 2; ++side) {
          simulation::ChainState y = target, yd = target;
          (delayed ? yd : y)[k] += side == 0 ? 1e-6 : -1e-6;
          model::MuscleVector<double> applied;
          simulation::chain_rhs(s, y, yd, f[side], applied, 1.0);
        }
        for (int i = 0; i < 2 * n; ++i) J(i, k) = (f[0][i] - f[1][i]) / 2e-6;
      }
      return J;
    };
    for (const bool delayed : {false, true}) {
      const Eigen::MatrixXd Jb = jacobian(b, delayed), Jc = jacobian(c, delayed);
      EXPECT_LT((Jb - Jc).cwiseAbs().maxCoeff(), 1e-6 * (1 + Jc.cwiseAbs().maxCoeff())) << delayed;
    }
    model::MuscleVector<double> q;
    model::MuscleJacobianMatrix<double> W;
    model::muscle_lengths(b.arm.muscles, model::frames(b.arm.chain, b.controller.theta_d), q, W);
    for (const double e : {0.0, 0.01, 0.05, 0.3}) {
      const control::Schedule& s = *b.controller.schedule;
      const model::MuscleVector<double> u_f = b.controller.v_d * s.feedforward_scale(s.abscissa(0.0, e * e));
      EXPECT_LT((W * u_f).norm(), 1e-12 * u_f.norm()) << e;
      EXPECT_GT(u_f.minCoeff(), 0.0) << e;
    }
  }
}

// A blended run on the paper's arm converges to a tight run as the tolerance shrinks, and starts
// with less feedforward than the constant gains (gamma far = 100 N against 200 N).
TEST(Schedule, ErrorBlendedRunsConverge) {
  scenario::Setup s = blended_setup();
  s.solver.method = simulation::Method::Dopri5;
  s.solver.abs_tol = s.solver.rel_tol = 1e-12;
  const auto tight = simulation::simulate_sampled(scenario::build_scenario(s));
  EXPECT_EQ(tight.outcome.status, simulation::Status::Settled);
  const auto constant = simulation::simulate_sampled(scenario::build_scenario(scenario::paper_setup()));
  EXPECT_LT(tight.trajectory.front().alpha.sum(), constant.trajectory.front().alpha.sum());
  expect_convergence_to(tight, s);
}

// One knot is constant gains: the run is today's, bitwise, on the paper's arm and on another.
TEST(Schedule, OneKnotIsTodaysConstantGainsBitwise) {
  scenario::Setup constant = scenario::paper_setup();
  scenario::Setup one = constant;
  one.controller.schedule.knots = std::vector<double>{0.7};
  one.controller.schedule.gamma = std::vector<double>{200.0};
  one.controller.schedule.kp = std::vector<double>{12.0};
  one.controller.schedule.kv = std::vector<double>{2.5};
  EXPECT_FALSE(scenario::build_scenario(one).controller.schedule);
  const auto a = simulation::simulate_sampled(scenario::build_scenario(constant));
  const auto b = simulation::simulate_sampled(scenario::build_scenario(one));
  ASSERT_EQ(a.trajectory.size(), b.trajectory.size());
  for (std::size_t i = 0; i < a.trajectory.size(); ++i) ASSERT_EQ(a.trajectory[i].y, b.trajectory[i].y) << i;
  EXPECT_EQ(a.outcome.settling_time_1mm, b.outcome.settling_time_1mm);
  EXPECT_EQ(a.outcome.peak_tension, b.outcome.peak_tension);
  constant.arm_preset = one.arm_preset = model::ArmPreset::TwoLinkEight;
  const auto c = simulation::simulate_chain(scenario::build_chain_scenario(constant));
  const auto d = simulation::simulate_chain(scenario::build_chain_scenario(one));
  ASSERT_NO_FATAL_FAILURE(expect_bitwise_equal(c, d));
}

// A schedule that holds the gains constant runs through the scheduled path (the feedback recomputed
// from the delayed state at every stage) and the constant path (the interpolated feedback factors of
// closed_loop.cpp): the same solution, to the tolerance, at three delays, with and without
// feedforward.
TEST(Schedule, AConstantScheduleRunsAsConstantGains) {
  for (const ControllerKind kind : {ControllerKind::FbFf, ControllerKind::Fb})
    for (const double T : {0.1, 0.3, 0.5}) {
      SCOPED_TRACE(::testing::Message() << mskstab::to_string(kind) << ", T = " << T);
      scenario::Setup constant = scenario::paper_setup();
      constant.controller.kind = kind;
      constant.controller.delay = T;
      constant.solver.method = simulation::Method::Dopri5;
      const Gains& g = constant.controller.gains();
      scenario::Setup held = constant;
      held.controller.schedule.knots = std::vector<double>{0.0, 0.8};
      held.controller.schedule.kp = std::vector<double>{g.kp[0], g.kp[0]};
      held.controller.schedule.kv = std::vector<double>{g.kv[0], g.kv[0]};
      if (kind == ControllerKind::FbFf) held.controller.schedule.gamma = std::vector<double>{g.gamma, g.gamma};
      ASSERT_TRUE(scenario::build_scenario(held).controller.schedule);
      const auto a = simulation::simulate_sampled(scenario::build_scenario(constant));
      const auto b = simulation::simulate_sampled(scenario::build_scenario(held));
      ASSERT_EQ(a.trajectory.size(), b.trajectory.size());
      EXPECT_LT(end_point_gap(a, b), 1e-9);  // 1.0e-10 m at most, measured
      EXPECT_EQ(a.outcome.status, b.outcome.status);
    }
}

// u_f(t) = v_d gamma(t) / gamma stays in the null space of W at the target (8), (12), on the paper's
// arm and on a three-link arm, at every time of the schedule.
TEST(Schedule, ScheduledFeedforwardStaysInTheNullSpaceOfW) {
  const scenario::Setup s = scheduled_setup();
  const simulation::Scenario paper = scenario::build_scenario(s);
  ASSERT_TRUE(paper.controller.schedule);
  const Mat26 W = model::muscle_jacobian(paper.model.muscles, paper.controller.theta_d);
  scenario::Setup three = s;
  three.arm_preset = model::ArmPreset::ThreeLinkTen;
  const simulation::ChainScenario chain = scenario::build_chain_scenario(three);
  model::MuscleVector<double> q;
  model::MuscleJacobianMatrix<double> Wc;
  model::muscle_lengths(chain.arm.muscles, model::frames(chain.arm.chain, chain.controller.theta_d), q, Wc);
  for (double t = 0.0; t <= 2.0; t += 0.05) {
    const double scale = paper.controller.schedule->feedforward_scale(t);
    const Vec6 u_f = paper.controller.v_d * scale;
    EXPECT_LT((W * u_f).norm(), 1e-12 * u_f.norm()) << t;
    EXPECT_GT(u_f.minCoeff(), 0.0) << t;
    const model::MuscleVector<double> uc = chain.controller.v_d * chain.controller.schedule->feedforward_scale(t);
    EXPECT_LT((Wc * uc).norm(), 1e-12 * uc.norm()) << t;
  }
  EXPECT_DOUBLE_EQ(paper.controller.schedule->feedforward_scale(0.0), 350.0 / 200.0);
  EXPECT_EQ(paper.controller.schedule->feedforward_scale(3.0), 1.0);
}

// A scheduled run: the feedforward of the start (gamma(0) = 350 N) shows in the peak tension; with
// the feedback recomputed from the delayed state, the run converges to the tight run as the
// tolerance shrinks; the batch simulator runs it one by one, bitwise the Simulator's.
TEST(Schedule, ScheduledRunsConvergeAndTheBatchRunsThemAlone) {
  scenario::Setup s = scheduled_setup();
  s.solver.method = simulation::Method::Dopri5;
  s.solver.abs_tol = s.solver.rel_tol = 1e-12;
  const auto tight = simulation::simulate_sampled(scenario::build_scenario(s));
  EXPECT_EQ(tight.outcome.status, simulation::Status::Settled);
  EXPECT_GT(tight.outcome.peak_tension, 300.0);  // 350 N of feedforward at the start
  expect_convergence_to(tight, s);
  s.solver.abs_tol = s.solver.rel_tol = 1e-8;
  const simulation::Scenario sc = scenario::build_scenario(s);
  std::vector<simulation::Scenario> batch(3, sc);
  std::vector<simulation::Outcome> out(3);
  simulation::BatchSimulator b;
  b.run(batch, out);
  EXPECT_EQ(b.lane_runs(), 0u);
  const simulation::Outcome alone = simulation::Simulator().run(sc);
  for (const simulation::Outcome& o : out) {
    EXPECT_EQ(o.settling_time_1mm, alone.settling_time_1mm);
    EXPECT_EQ(o.peak_tension, alone.peak_tension);
  }
}

}  // namespace
}  // namespace mskstab::control
