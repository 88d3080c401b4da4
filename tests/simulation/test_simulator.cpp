#include "mskstab/simulation/simulator.hpp"

#include "mskstab/simulation/chain_simulator.hpp"

#include <atomic>
#include <cstdlib>
#include <new>

#include <Eigen/LU>
#include <boost/numeric/odeint.hpp>

#include "helpers.hpp"
#include "setups.hpp"

// Counts heap allocations, to check that a warmed-up simulator allocates nothing. The replaced
// global operator new takes its memory from malloc and the replaced deletes give it back with free
// (GCC's -Wmismatched-new-delete does not see that they are replaced together).
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
static std::atomic<long> g_allocations{0};
void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace mskstab::simulation {
namespace {

using test::ControllerKind;

Scenario paper(std::initializer_list<test::Change> changes = {}) { return test::scenario_of(changes); }

double max_position_difference(const std::vector<Sample>& a, const std::vector<Sample>& b) {
  EXPECT_EQ(a.size(), b.size());
  double d = 0;
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i) d = std::max(d, (a[i].x - b[i].x).norm());
  return d;
}

std::vector<Sample> run_and_sample(const Scenario& s, double dt = 0.005) {
  Simulator sim;
  const Outcome o = sim.run(s);
  EXPECT_NE(o.status, Status::Diverged) << o.reason;
  return sim.sample(s, dt);
}

const test::Change kTight = test::dopri5(1e-12);

TEST(Simulator, ZeroDelayEqualsThePlainUndelayedOde) {
  const Scenario s = paper({kTight, test::delay(0)});
  const auto traj = run_and_sample(s, 0.05);

  // Independent undelayed closed loop, written out from the paper's equations.
  using S = std::array<double, 4>;
  const auto& m = s.model;
  const auto& c = s.controller;
  auto rhs = [&](const S& y, S& dy, double) {
    const Vec2 th(y[0], y[1]), w(y[2], y[3]);
    const Mat2 J = model::jacobian(m.arm, th);
    const Mat26 W = model::muscle_jacobian(m.muscles, th);
    Vec6 alpha = c.v_d - model::jhat(W, J) * (c.kp.cwiseProduct(model::end_point(m.arm, th) - c.x_d) +
                                              c.kv.cwiseProduct(J * w));  // (11), (12), (16) with T = 0
    alpha = alpha.cwiseMax(0.0);
    const Vec2 acc = model::mass_matrix(m.arm, th).inverse() *
                     (W * alpha - model::coriolis_term(m.arm, model::Trig(th), w) - model::damping_matrix(m.arm) * w);
    dy = {w[0], w[1], acc[0], acc[1]};
  };
  namespace odeint = boost::numeric::odeint;
  S y{s.theta0[0], s.theta0[1], 0, 0};
  double worst = 0;
  std::size_t k = 0;
  odeint::integrate_const(odeint::make_dense_output(1e-12, 1e-12, odeint::runge_kutta_dopri5<S>()), rhs, y, 0.0,
                          s.t_final, 0.05, [&](const S& yy, double t) {
                            if (k >= traj.size()) return;
                            EXPECT_NEAR(traj[k].t, t, 1e-12);
                            worst = std::max(worst, (model::end_point(m.arm, Vec2(yy[0], yy[1])) - traj[k].x).norm());
                            ++k;
                          });
  EXPECT_EQ(k, traj.size());
  EXPECT_LT(worst, 1e-9);
}

TEST(Simulator, FixedStepAndAdaptiveAgreeOnThePaperScenario) {
  const auto tight = run_and_sample(paper({kTight}));
  const auto rk4 = run_and_sample(paper({test::rk4_step(0.001)}));
  const auto rk4_half = run_and_sample(paper({test::rk4_step(0.0005)}));
  const auto dopri = run_and_sample(paper({test::dopri5()}));
  EXPECT_LT(max_position_difference(rk4, tight), 1e-6);
  EXPECT_LT(max_position_difference(dopri, tight), 1e-6);
  EXPECT_LT(max_position_difference(rk4, rk4_half), 1e-6);
}

TEST(Simulator, SettlingTimeIsLocatedBetweenSteps) {
  Simulator sim;
  const Scenario s = paper({kTight});
  const Outcome tight = sim.run(s);
  ASSERT_TRUE(tight.settling_time_1mm && tight.settling_time_5mm);
  // The error on the dense solution is exactly eps at t_s.
  State<4> y;
  sim.history().eval(*tight.settling_time_5mm, y);
  EXPECT_NEAR((model::end_point(s.model.arm, Vec2(y[0], y[1])) - s.controller.x_d).norm(), 5e-3, 1e-9);
  // A coarse fixed step finds the same instant, far below its step size of 5 ms.
  const Outcome coarse = simulate(paper({test::rk4_step(0.005)}));
  ASSERT_TRUE(coarse.settling_time_1mm);
  EXPECT_NEAR(*coarse.settling_time_1mm, *tight.settling_time_1mm, 1e-4);
  EXPECT_NEAR(*coarse.settling_time_5mm, *tight.settling_time_5mm, 1e-4);
}

// Overshoot and path length are properties of the dense solution, not of the step grid. With a
// camera, every frame stores its breakpoint twice (y' jumps there): the measures still cover every
// point, up to the end (a run stopped at 0.6 s, while the arm moves).
TEST(Simulator, OvershootAndPathLengthMatchTheDenseSolution) {
  const std::pair<std::string, Scenario> cases[] = {
      {"fbff", paper({test::rk4_step(0.005)})},
      {"ff", paper({test::rk4_step(0.005), test::controller(ControllerKind::Ff)})},
      {"fbff, 30 Hz camera, 0.6 s", paper({test::rk4_step(0.005), test::camera_rate(30), test::t_final(0.6)})}};
  for (const auto& [c, s] : cases) {
    Simulator sim;
    const Outcome o = sim.run(s);
    const auto dense = sim.sample(s, 2e-5);  // the same run's Hermite solution, 250 points per step
    const Vec2 dir = (s.controller.x_d - s.x0).normalized();
    double past = 0, length = 0;
    for (std::size_t i = 0; i < dense.size(); ++i) {
      past = std::max(past, (dense[i].x - s.controller.x_d).dot(dir));
      if (i > 0) length += (dense[i].x - dense[i - 1].x).norm();
    }
    if (s.t_final > 1) { EXPECT_GT(o.overshoot, 1e-5) << c << ": the paper scenario overshoots"; }
    EXPECT_NEAR(o.overshoot, past, 1e-9) << c;
    EXPECT_GE(o.overshoot, past - 1e-15) << c << ": the located maximum is not below any sample";
    EXPECT_NEAR(o.path_length / length, 1.0, 1e-8) << c;  // chords of the steps: 1.1e-5
  }
}

// The paper's claims (Section IV), each its own test, at the adaptive mode's accuracy.
TEST(PaperClaims, FbFfAndFfSettleWithin5mmBefore1p6s) {
  for (ControllerKind c : {ControllerKind::FbFf, ControllerKind::Ff}) {
    const Outcome o = simulate(paper({test::controller(c), test::dopri5()}));
    ASSERT_TRUE(o.settling_time_5mm) << to_string(c);
    EXPECT_LT(*o.settling_time_5mm, 1.6) << to_string(c);
  }
}

TEST(PaperClaims, FbAtTableFourGainsDoesNotSettle) {
  const Outcome o = simulate(paper({test::controller(ControllerKind::Fb), test::dopri5()}));
  EXPECT_NE(o.status, Status::Settled);
  EXPECT_FALSE(o.settling_time_5mm);
  EXPECT_GT(o.max_error_last_half_second, 5e-3);
}

TEST(PaperClaims, FfNeedsMorePeakTensionThanFbFf) {
  const Outcome fbff = simulate(paper({test::dopri5()}));
  const Outcome ff = simulate(paper({test::controller(ControllerKind::Ff), test::dopri5()}));
  const double ratio = ff.peak_tension / fbff.peak_tension;
  EXPECT_GT(ratio, 1.3);
  EXPECT_LT(ratio, 2.5);
}

TEST(PaperClaims, ClampNeverActiveForFbFfAtThePaperGains) {
  const Outcome o = simulate(paper({test::dopri5()}));
  EXPECT_EQ(o.clamp_active_fraction, 0.0);
  EXPECT_GT(o.min_demanded_tension, 0.0);
}

TEST(Simulator, ClampingOffChangesNothingWhenTheClampIsInactive) {
  const auto on = run_and_sample(paper());
  const auto off = run_and_sample(paper({test::clamp(false)}));
  EXPECT_EQ(max_position_difference(on, off), 0.0);
}

TEST(Simulator, UnstableLoopIsAResultNotAnError) {
  Simulator sim;
  const Scenario s =
      paper({test::controller(ControllerKind::Fb), test::gains(ControllerKind::Fb, 3000, 300), test::clamp(false)});
  const Outcome o = sim.run(s);
  EXPECT_EQ(o.status, Status::Diverged);
  EXPECT_NE(o.reason.find("max_joint_speed"), std::string::npos) << o.reason;
  EXPECT_LT(o.t_end, s.t_final);
  for (const auto& smp : sim.sample(s, 0.01))
    for (double v : smp.y) EXPECT_TRUE(std::isfinite(v));
}

TEST(Simulator, CameraModelApproachesTheIdealCameraAtHighFrameRate) {
  const auto ideal = run_and_sample(paper());
  const auto fast = run_and_sample(paper({test::camera_rate(2000)}));
  const auto video = run_and_sample(paper({test::camera_rate(30)}));
  const double d_fast = max_position_difference(ideal, fast), d_video = max_position_difference(ideal, video);
  EXPECT_LT(d_fast, 1e-3);
  EXPECT_GT(d_video, d_fast);
}

// The same for a chain of dynamic size (three links, ten muscles): the chain's vectors are bounded,
// on the stack.
TEST(Simulator, WarmChainSimulatorAllocatesNothing) {
  for (Method m : {Method::Rk4, Method::Dopri5})
    for (double camera : {0.0, 30.0}) {
      scenario::Setup setup = test::setup_of({test::camera_rate(camera)});
      setup.arm_preset = model::ArmPreset::ThreeLinkTen;
      setup.solver.method = m;
      const ChainScenario s = scenario::build_chain_scenario(setup);
      ChainSimulator sim;
      sim.run(s);
      const long before = g_allocations.load();
      const Outcome o = sim.run(s);
      EXPECT_EQ(g_allocations.load() - before, 0) << mskstab::to_string(m) << ", camera " << camera;
      EXPECT_NE(o.status, Status::Diverged);
    }
}

TEST(Simulator, WarmSimulatorAllocatesNothing) {
  const Scenario s = paper();
  Simulator sim;
  sim.run(s);
  const long before = g_allocations.load();
  const Outcome o = sim.run(s);
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_EQ(o.status, Status::Settled);
}

TEST(Simulator, RhsCallsAreFourPerRk4Step) {
  const Outcome o = simulate(paper({test::rk4_step(0.005)}));
  EXPECT_EQ(o.stats.accepted, 500u);
  EXPECT_LE(o.stats.rhs_calls, 4 * o.stats.accepted + 2 * 10);
}

}  // namespace
}  // namespace mskstab::simulation
