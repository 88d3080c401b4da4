#include "mskstab/stability/clamped_target.hpp"

#include <cmath>
#include <random>

#include "helpers.hpp"
#include "mskstab/basin/convergence.hpp"
#include "mskstab/model/arm.hpp"
#include "mskstab/model/muscles.hpp"
#include "mskstab/scenario/setup.hpp"

namespace mskstab::stability {
namespace {

simulation::Scenario fb_at(double T) {
  scenario::Setup s = scenario::paper_setup();
  s.set_controller(control::ControllerKind::Fb).set_delay(T);
  return scenario::build_scenario(s);
}

// The decomposition tau = W max(u, 0) = -L f + phi(f), u = -Jhat f, is an identity, not an
// approximation, at the frozen target: for FB every tension is at the clamp's end.
TEST(ClampedTarget, TheClampedTorqueIsTheMeanGainTermPlusPhi) {
  const simulation::Scenario sc = fb_at(0.3);
  const model::Trig tr(sc.controller.theta_d);
  const Mat2 J = model::jacobian(sc.model.arm, tr);
  const Mat26 W = model::muscle_jacobian(sc.model.muscles, tr);
  const Mat62 Jhat = model::jhat(W, J);
  std::mt19937 rng(3);
  std::normal_distribution<double> n;
  for (int k = 0; k < 50; ++k) {
    const Vec2 f(n(rng), n(rng));
    const Vec6 u = -Jhat * f;
    const Vec2 clamped = W * u.cwiseMax(0.0);
    const Vec2 phi = 0.5 * W * u.cwiseAbs();
    EXPECT_TRUE(test::MatricesNear(clamped, Vec2(-0.5 * J.transpose() * f + phi), 1e-12 * (1 + clamped.norm())));
    EXPECT_LE(phi.norm(), clamp_sector_gain(W, Jhat, {0, 1, 2, 3, 4, 5}) * f.norm() * (1 + 1e-9));
  }
}

// Exactly antagonistic pairs (w_j = -w_i): phi vanishes, the clamped arm is the half-gain one.
TEST(ClampedTarget, ExactlyAntagonisticPairsHaveNoSectorTerm) {
  std::mt19937 rng(5);
  std::normal_distribution<double> n;
  Mat26 W;
  for (int p = 0; p < 3; ++p) {
    const Vec2 w(n(rng), n(rng));
    W.col(2 * p) = w;
    W.col(2 * p + 1) = -w;
  }
  const Mat2 J = Mat2::Identity() + 0.3 * Mat2::Random();
  EXPECT_LT(clamp_sector_gain(W, model::jhat(W, J), {0, 1, 2, 3, 4, 5}), 1e-12);
}

// ||G||_inf of a damped oscillator, omega^2 / (s^2 + 2 zeta omega s + omega^2) on both axes:
// 1 / (2 zeta sqrt(1 - zeta^2)) for zeta < 1/sqrt(2).
TEST(ClampedTarget, TheLoopNormOfAnOscillatorIsItsResonancePeak) {
  const double w = 6, zeta = 0.05;
  LinearDelaySystem s;
  s.M = Mat2::Identity();
  s.D = 2 * zeta * w * Mat2::Identity();
  s.Bp = w * w * Mat2::Identity();
  s.T = 0;
  const double expected = 1 / (2 * zeta * std::sqrt(1 - zeta * zeta));
  EXPECT_NEAR(clamp_loop_hinf(s, Mat2::Identity(), Vec2::Constant(w * w), Vec2::Zero()), expected, 1e-8 * expected);
}

// The paper's FB: the clamp acts at the target (every v_d_i = 0), the mean-gain linearisation is the
// half-gain one, certified stable up to 0.4723 s (the unclamped margin is 0.2636 s), and the
// small-gain test proves the clamped target locally asymptotically stable up to 0.41 s.
TEST(ClampedTarget, ThePapersFeedbackIsTheHalfGainArm) {
  const simulation::Scenario sc = fb_at(0.3);
  const ClampedTarget r = clamped_target(sc.model, sc.controller, {}, 3.0);
  ASSERT_TRUE(r.clamp_acts);
  EXPECT_EQ(r.clamped_muscles, (std::vector<int>{1, 2, 3, 4, 5, 6}));
  const Mat2 J = model::jacobian(sc.model.arm, model::Trig(sc.controller.theta_d));
  EXPECT_TRUE(test::MatricesNear(r.mean_gain.Bp, Mat2(0.5 * J.transpose() * sc.controller.kp.asDiagonal() * J), 1e-12));
  EXPECT_EQ(r.roots.verdict, Verdict::Stable);
  ASSERT_TRUE(r.margins.delay_margin);
  EXPECT_NEAR(*r.margins.delay_margin, 0.4723, 1e-4);
  EXPECT_NEAR(r.sector_gain, 0.01766, 1e-4);
  EXPECT_TRUE(r.small_gain);
  ASSERT_TRUE(r.small_gain_delay);
  EXPECT_NEAR(*r.small_gain_delay, 0.41, 1e-9);
  // FB+FF: v_d > 0, no clamp at the target.
  const simulation::Scenario ff = scenario::build_scenario(scenario::paper_setup());
  EXPECT_FALSE(clamped_target(ff.model, ff.controller, {}, 3.0).clamp_acts);
  EXPECT_FALSE(clamped_target_at_delay(ff.model, ff.controller, {}).clamp_acts);
}

// Against simulation, from a start 1 cm from the target (dopri5 at 1e-8, 40 s): below the small-gain
// delay the clamped arm converges, between the unclamped margin and the half-gain margin it still
// converges (the unclamped linearisation says it cannot), past the half-gain margin it does not,
// and without the clamp it does not converge at 0.3 s either.
TEST(ClampedTarget, TheHalfGainPictureAgainstSimulation) {
  auto final_error = [](double T, bool clamp, double t_final) {
    scenario::Setup s = scenario::paper_setup();
    s.set_controller(control::ControllerKind::Fb).set_delay(T);
    s.controller.clamp = clamp;
    s.set_start(s.scenario.x_d + Vec2(0.01, 0.0));
    s.scenario.t_final = t_final;
    s.solver.method = simulation::Method::Dopri5;
    s.solver.abs_tol = s.solver.rel_tol = 1e-8;
    return simulation::simulate(scenario::build_scenario(s)).final_error;
  };
  EXPECT_LT(final_error(0.3, true, 20), 1e-7);   // small gain holds (0.41 s)
  EXPECT_LT(final_error(0.44, true, 40), 1e-3);  // mean-gain stable (0.4723 s), small gain not shown
  EXPECT_GT(final_error(0.50, true, 40), 1e-3);  // past the half-gain margin
  EXPECT_GT(final_error(0.3, false, 20), 1e-2);  // unclamped: the linearisation's roots 0.38 +- 5.9i
}

}  // namespace
}  // namespace mskstab::stability
