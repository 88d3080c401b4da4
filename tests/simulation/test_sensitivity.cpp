// Forward sensitivities of the delayed closed loop (simulation/sensitivity.hpp): the values are the
// simulator's RK4 run, the gradients agree with central differences of the same run on seeded
// random schedules (paper's arm and a three-link arm, constant gains too), the sensitivities
// converge at the method's order as the step shrinks, and bad requests are refused.
#include "mskstab/simulation/sensitivity.hpp"

#include <random>

#include "helpers.hpp"
#include "mskstab/scenario/setup.hpp"
#include "setups.hpp"

namespace mskstab::simulation {
namespace {

// A random schedule of gamma, kp and kv on three knots (the first at 0), ending at the setup's gains.
scenario::Setup random_schedule(std::mt19937& rng, model::ArmPreset arm, double t_final) {
  scenario::Setup s = test::setup_of({test::t_final(t_final)});
  s.arm_preset = arm;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const control::Gains& g = s.controller.gains();
  const double t1 = 0.1 + 0.3 * u(rng), t2 = t1 + 0.1 + 0.4 * u(rng);
  s.controller.schedule.knots = std::vector<double>{0.0, t1, t2};
  s.controller.schedule.gamma = std::vector<double>{g.gamma * (0.6 + u(rng)), g.gamma * (0.6 + u(rng)), g.gamma};
  s.controller.schedule.kp = std::vector<double>{g.kp[0] * (0.3 + u(rng)), g.kp[0] * (0.5 + u(rng)), g.kp[0]};
  s.controller.schedule.kv = std::vector<double>{g.kv[0] * (0.5 + u(rng)), g.kv[0] * (0.5 + u(rng)), g.kv[0]};
  return s;
}

// A random error blend of gamma, kp and kv (far values random, near the setup's gains) at a random
// error scale of 2 to 12 cm.
scenario::Setup random_blend(std::mt19937& rng, model::ArmPreset arm, double t_final) {
  scenario::Setup s = test::setup_of({test::t_final(t_final)});
  s.arm_preset = arm;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const control::Gains& g = s.controller.gains();
  control::ScheduleOptions& b = s.controller.schedule;
  b.driven_by = control::ScheduleDriver::Error;
  b.error_scale = 0.02 + 0.1 * u(rng);
  b.gamma = std::vector<double>{g.gamma * (0.4 + u(rng)), g.gamma};
  b.kp = std::vector<double>{g.kp[0] * (0.3 + u(rng)), g.kp[0]};
  b.kv = std::vector<double>{g.kv[0] * (0.5 + u(rng)), g.kv[0]};
  return s;
}

// Central differences of the objectives and of y(t_f) over the double run, step h_i = rel |p_i|.
struct Differences {
  Eigen::MatrixXd objectives, final_state;
};
Differences central_differences(const ChainScenario& s, double rel, const SensitivityOptions& o = {}) {
  const ScheduleParameters p = schedule_parameters(s.controller);
  Differences d{Eigen::MatrixXd(SmoothObjectives::kCount, p.size()), Eigen::MatrixXd(2 * s.arm.joints(), p.size())};
  for (int i = 0; i < p.size(); ++i) {
    const double h = rel * std::abs(p.values[i]);
    SmoothRun r[2];
    for (int side = 0; side < 2; ++side) {
      Eigen::VectorXd v = p.values;
      v[i] += side == 0 ? h : -h;
      ChainScenario sp = s;
      sp.controller = with_parameters(s.controller, p, v);
      r[side] = simulate_smooth(sp, o);
    }
    for (int k = 0; k < SmoothObjectives::kCount; ++k)
      d.objectives(k, i) = (r[0].objectives[k] - r[1].objectives[k]) / (2 * h);
    d.final_state.col(i) = (r[0].final_state - r[1].final_state) / (2 * h);
  }
  return d;
}

// The largest error of a gradient row against its difference row, relative to the row's size.
double relative_error(const Eigen::MatrixXd& exact, const Eigen::MatrixXd& approx, int row) {
  const double scale = exact.row(row).cwiseAbs().maxCoeff();
  return scale == 0 ? approx.row(row).cwiseAbs().maxCoeff()
                    : (exact.row(row) - approx.row(row)).cwiseAbs().maxCoeff() / scale;
}

TEST(Sensitivity, ValuesAreTheSimulatorsRk4Run) {
  std::mt19937 rng(1);
  const ChainScenario s = scenario::build_chain_scenario(random_schedule(rng, model::ArmPreset::Paper, 1.5));
  ASSERT_EQ(s.options.method, Method::Rk4);
  ChainSimulator sim;
  const Outcome o = sim.run(s);
  const ChainState& y = sim.history().points().back().y;
  const Sensitivities a = simulate_sensitivities(s);
  const SmoothRun b = simulate_smooth(s);
  ASSERT_TRUE(a.diverged.empty()) << a.diverged;
  EXPECT_EQ(a.steps + 1, sim.history().size());
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(a.final_state[i], y[i], 1e-12 * (1 + std::abs(y[i]))) << i;
    EXPECT_NEAR(b.final_state[i], y[i], 1e-12 * (1 + std::abs(y[i]))) << i;
  }
  for (int k = 0; k < SmoothObjectives::kCount; ++k)
    EXPECT_NEAR(a.objectives[k], b.objectives[k], 1e-12 * (1e-12 + std::abs(b.objectives[k]))) << k;
  EXPECT_EQ(a.parameters.names(), (std::vector<std::string>{"gamma[1]", "gamma[2]", "gamma[3]", "kp[1]", "kp[2]",
                                                            "kp[3]", "kv[1]", "kv[2]", "kv[3]"}));
  EXPECT_GT(a.objectives.tracking, 0.0);
  // The soft extremes bound the simulator's extremes at the same points, within s ln(count).
  const double slack = 0.5 * std::log(6.0 * static_cast<double>(sim.history().size()));
  EXPECT_GE(a.objectives.peak_tension, o.peak_tension);
  EXPECT_LE(a.objectives.peak_tension, o.peak_tension + slack);
  EXPECT_LE(a.objectives.least_demand, o.min_demanded_tension);
  EXPECT_GE(a.objectives.least_demand, o.min_demanded_tension - slack);
}

// Gradients against central differences of the same discrete run (relative steps 1e-5: truncation
// and rounding both near 1e-9 of the value), on seeded random schedules of the paper's arm and of
// the three-link arm.
TEST(Sensitivity, GradientsMatchCentralDifferencesOnRandomSchedules) {
  struct Case {
    model::ArmPreset arm;
    unsigned seed;
    SensitivityOptions options;
  };
  SensitivityOptions banded;  // the schedule design's objective: t^3 and the excess over a 1 mm band
  banded.time_power = 3;
  banded.band = 1e-3;
  banded.soft_scale = 2;
  for (const Case& k : {Case{model::ArmPreset::Paper, 2, {}}, Case{model::ArmPreset::Paper, 3, banded},
                        Case{model::ArmPreset::ThreeLinkTen, 4, {}}, Case{model::ArmPreset::ThreeLinkTen, 5, banded}}) {
    SCOPED_TRACE(::testing::Message() << "arm " << mskstab::to_string(k.arm) << ", seed " << k.seed);
    for (const bool blend : {false, true}) {
      SCOPED_TRACE(blend ? "error blend" : "time schedule");
      std::mt19937 rng(k.seed);
      const ChainScenario s =
          scenario::build_chain_scenario(blend ? random_blend(rng, k.arm, 1.2) : random_schedule(rng, k.arm, 1.2));
      const Sensitivities a = simulate_sensitivities(s, k.options);
      ASSERT_TRUE(a.diverged.empty()) << a.diverged;
      const Differences d = central_differences(s, 1e-5, k.options);
      for (int row = 0; row < SmoothObjectives::kCount; ++row)
        EXPECT_LT(relative_error(a.gradient, d.objectives, row), 1e-6) << SmoothObjectives::name(row);
      for (int row = 0; row < a.final_state_sensitivity.rows(); ++row)
        EXPECT_LT(relative_error(a.final_state_sensitivity, d.final_state, row), 1e-6) << "y[" << row << "]";
    }
  }
}

// The error blend's run is the simulator's RK4 run too, and its parameters are named far and near.
TEST(Sensitivity, ErrorBlendValuesAreTheSimulatorsRk4Run) {
  std::mt19937 rng(6);
  const ChainScenario s = scenario::build_chain_scenario(random_blend(rng, model::ArmPreset::Paper, 1.5));
  ASSERT_TRUE(s.controller.schedule && s.controller.schedule->by_error());
  ChainSimulator sim;
  sim.run(s);
  const ChainState& y = sim.history().points().back().y;
  const Sensitivities a = simulate_sensitivities(s);
  ASSERT_TRUE(a.diverged.empty()) << a.diverged;
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(a.final_state[i], y[i], 1e-12 * (1 + std::abs(y[i]))) << i;
  EXPECT_EQ(a.parameters.names(),
            (std::vector<std::string>{"gamma[far]", "gamma[near]", "kp[far]", "kp[near]", "kv[far]", "kv[near]"}));
}

// Constant gains are the parameters without a schedule, with and without the clamp acting (fb: v_d
// = 0, so that the clamp cuts some tension at every instant; the clamped ones have no derivative).
TEST(Sensitivity, ConstantGainsHaveTheirGradientsWithTheClampActing) {
  for (const auto& changes :
       {std::initializer_list<test::Change>{test::t_final(1.0)},
        std::initializer_list<test::Change>{test::t_final(1.0), test::controller(test::ControllerKind::Fb),
                                            test::gains(test::ControllerKind::Fb, 40, 6)}}) {
    const scenario::Setup setup = test::setup_of(changes);
    const ChainScenario s = scenario::build_chain_scenario(setup);
    const Sensitivities a = simulate_sensitivities(s);
    ASSERT_TRUE(a.diverged.empty()) << a.diverged;
    const bool ff = setup.controller.kind != test::ControllerKind::Fb;
    const std::vector<std::string> names =
        ff ? std::vector<std::string>{"gamma[1]", "kp[1]", "kv[1]"} : std::vector<std::string>{"kp[1]", "kv[1]"};
    EXPECT_EQ(a.parameters.names(), names);
    const Differences d = central_differences(s, 1e-5);
    for (int row = 0; row < SmoothObjectives::kCount; ++row)
      EXPECT_LT(relative_error(a.gradient, d.objectives, row), 1e-5) << SmoothObjectives::name(row);
    if (!ff) { EXPECT_LT(a.objectives.least_demand, 0.0); }
  }
}

// The sensitivities converge as the step shrinks: against a run at 1/16 of the coarsest step,
// halving the step divides the error of d y(t_f) / dp by about 16 (fourth order: the knots and the
// multiples of T are breakpoints, where the solution's derivatives jump).
TEST(Sensitivity, SensitivitiesConvergeAtFourthOrderWithTheStep) {
  std::mt19937 rng(5);
  scenario::Setup setup = random_schedule(rng, model::ArmPreset::Paper, 1.0);
  const auto run = [&](double h) {
    scenario::Setup s = setup;
    s.solver.step = h;
    return simulate_sensitivities(scenario::build_chain_scenario(s)).final_state_sensitivity;
  };
  const double coarse = 8e-3;
  const Eigen::MatrixXd ref = run(coarse / 16);
  double previous = 0;
  for (double h : {coarse, coarse / 2, coarse / 4}) {
    const double e = (run(h) - ref).cwiseAbs().maxCoeff() / ref.cwiseAbs().maxCoeff();
    if (previous > 0) { EXPECT_GT(previous / e, 10.0) << "h = " << h; }
    previous = e;
  }
  EXPECT_LT(previous, 1e-6);
}

// with_parameters is the inverse of schedule_parameters, and rebuilds the same controller.
TEST(Sensitivity, ParametersRoundTripThroughTheController) {
  std::mt19937 rng(6);
  const ChainScenario s = scenario::build_chain_scenario(random_schedule(rng, model::ArmPreset::TwoLinkEight, 1.0));
  const ScheduleParameters p = schedule_parameters(s.controller);
  const control::ChainController same = with_parameters(s.controller, p, p.values);
  EXPECT_TRUE(test::MatricesNear(same.v_d, s.controller.v_d, 1e-14));
  EXPECT_EQ(same.kp, s.controller.kp);
  Eigen::VectorXd v = p.values;
  v[2] *= 1.5;  // gamma at the last knot: the controller's gamma, and v_d with it
  const control::ChainController moved = with_parameters(s.controller, p, v);
  EXPECT_DOUBLE_EQ(moved.gamma, 1.5 * s.controller.gamma);
  EXPECT_TRUE(test::MatricesNear(moved.v_d, s.controller.v_d * 1.5, 1e-12));
  EXPECT_TRUE(test::MatricesNear(schedule_parameters(moved).values, v, 1e-12));
}

TEST(Sensitivity, RequestsItCannotFollowAreRefused) {
  scenario::Setup camera = test::setup_of({test::camera_rate(30)});
  test::ExpectInputError([&] { simulate_sensitivities(scenario::build_chain_scenario(camera)); },
                         {"camera_rate = 30 Hz holds the feedback between frames"});
  scenario::Setup uneven = test::setup_of();
  uneven.controller.fbff.kp = Vec2(12, 10);
  test::ExpectInputError([&] { simulate_sensitivities(scenario::build_chain_scenario(uneven)); },
                         {"fbff.kp = [12, 10] differs between the axes"});
  scenario::Setup many = test::setup_of();
  std::vector<double> knots, gamma, kp;
  for (int k = 0; k < 17; ++k) knots.push_back(0.05 * k), gamma.push_back(200), kp.push_back(12);
  many.controller.schedule.knots = knots;
  many.controller.schedule.gamma = gamma;
  many.controller.schedule.kp = kp;
  test::ExpectInputError([&] { simulate_sensitivities(scenario::build_chain_scenario(many)); },
                         {"schedule.knots gives 34 schedule values; exact gradients follow at most 32."});
  SensitivityOptions o;
  o.soft_scale = 0;
  test::ExpectInputError([&] { simulate_sensitivities(scenario::build_chain_scenario(test::setup_of()), o); },
                         {"soft_scale = 0 N; it must be in [0.001, 100]"});
}

}  // namespace
}  // namespace mskstab::simulation
