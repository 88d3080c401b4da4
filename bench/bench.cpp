// Google Benchmark suite: `make bench` or build/release/bench/bench.
// Figures reported in the issues come from here, as ratios against baselines run alongside.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <functional>

#include <Eigen/LU>

#include "mskstab/basin/convergence.hpp"
#include "mskstab/model/internal/muscle_jacobian.hpp"
#include "mskstab/model/internal/trig.hpp"
#include "mskstab/scenario/setup.hpp"
#include "mskstab/simulation/batch_simulator.hpp"
#include "mskstab/simulation/chain_simulator.hpp"
#include "mskstab/simulation/internal/closed_loop.hpp"
#include "mskstab/simulation/sensitivity.hpp"
#include "mskstab/simulation/simulator.hpp"
#include "mskstab/stability/delay_margins.hpp"
#include "mskstab/stability/lk_conditions.hpp"
#include "mskstab/stability/maps.hpp"
#include "mskstab/stability/potential_scan.hpp"
#include "mskstab/stability/roots.hpp"
#include "mskstab/sweep/checkpoint.hpp"

namespace {

using namespace mskstab;

using Change = std::function<void(scenario::Setup&)>;
using control::ControllerKind;

// The paper's scenario, changed through the typed setup.
simulation::Scenario paper(const Change& change = {}) {
  scenario::Setup s = scenario::paper_setup();
  if (change) change(s);
  return scenario::build_scenario(s);
}
Change rk4(double step) {
  return [step](scenario::Setup& s) { s.solver.step = step; };
}
Change dopri5(double tol) {
  return [tol](scenario::Setup& s) {
    s.solver.method = simulation::Method::Dopri5;
    s.solver.abs_tol = s.solver.rel_tol = tol;
  };
}

// One right-hand-side evaluation of the FB+FF closed loop at t = 1 s, mid-run; `advance` moves t
// by 1 ns each call. The delayed feedback is interpolated from the feedback history (a, B of u_b (16)).
void right_hand_side(benchmark::State& state, double advance) {
  const simulation::Scenario s = paper(rk4(0.005));
  simulation::Simulator sim;
  sim.run(s);
  simulation::FeedbackHistory feedback = sim.feedback_history();
  const simulation::ClosedLoop loop(s.model, s.controller, sim.history(), feedback);
  simulation::ArmState y{}, dydt{};
  sim.history().eval(1.0, y);
  double t = 1.0;
  for (auto _ : state) {
    loop(y, dydt, t);
    benchmark::DoNotOptimize(dydt);
    t += advance;
  }
}
BENCHMARK_CAPTURE(right_hand_side, full, 1e-9);

// What each stored point adds: the feedback history's entry (a, B and their rates), against u_b
// alone, which is what every stage cost when the feedback was recomputed from the delayed state.
void feedback_point(benchmark::State& state, bool entry) {
  const simulation::Scenario s = paper(rk4(0.005));
  simulation::Simulator sim;
  sim.run(s);
  simulation::ArmState y{};
  sim.history().eval(1.0, y);
  Vec6 u;
  simulation::State<simulation::kFeedbackHistoryWidth> value, rate;
  for (auto _ : state) {
    if (entry)
      simulation::feedback_history_entry(s.model, s.controller, y, value, rate);
    else
      u = simulation::feedback_of_state(s.model, s.controller, y);
    benchmark::DoNotOptimize(u);
    benchmark::DoNotOptimize(value);
    benchmark::DoNotOptimize(rate);
    benchmark::ClobberMemory();
    y[0] += 1e-12;
  }
}
BENCHMARK_CAPTURE(feedback_point, u_b, false);
BENCHMARK_CAPTURE(feedback_point, history_entry, true);

// Baseline for the right-hand side: the undelayed arm dynamics alone (M, C, W, tau).
void BM_ArmDynamicsOnly(benchmark::State& state) {
  const simulation::Scenario s = paper();
  const Vec2 th(0.5, 1.2), w(0.3, -0.2);
  for (auto _ : state) {
    const model::Trig tr = model::internal::trig(th);  // the inline forms, as the right-hand side's
    const Vec2 tau = model::internal::muscle_jacobian(s.model.muscles, tr) * s.controller.v_d;
    const Vec2 acc = model::mass_matrix(s.model.arm, tr).inverse() * (tau - model::coriolis_term(s.model.arm, tr, w));
    benchmark::DoNotOptimize(acc);
  }
}
BENCHMARK(BM_ArmDynamicsOnly);

// Runs of one scenario by one simulator, warm workspace.
template <class Simulator, class Scenario>
void run_repeatedly(benchmark::State& state, const Scenario& s) {
  Simulator sim;
  std::size_t rhs = 0;
  for (auto _ : state) {
    const auto o = sim.run(s);
    rhs = o.stats.rhs_calls;
    benchmark::DoNotOptimize(o.peak_tension);
  }
  state.counters["rhs_calls"] = static_cast<double>(rhs);
}
// One paper-scenario FB+FF simulation (t_f = 2.5 s).
void simulate(benchmark::State& state, const Change& solver) {
  run_repeatedly<simulation::Simulator>(state, paper(solver));
}
// clang-format off
BENCHMARK_CAPTURE(simulate, fbff_rk4_5ms, rk4(0.005))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(simulate, fbff_rk4_1ms, rk4(0.001))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(simulate, fbff_dopri5_1e-6, dopri5(1e-6))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(simulate, fbff_dopri5_1e-5, dopri5(1e-5))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(simulate, fbff_dopri5_1e-10, dopri5(1e-10))->Unit(benchmark::kMicrosecond);
// clang-format on

// Any planar arm (simulation/chain_simulator.hpp), per preset: one right-hand side at the state
// of t = 1 s with the delayed state of t = 0.7 s, and one run of the paper's task (RK4 at 5 ms).
// The paper preset through the chain's general formulas, against the paper's path above.
simulation::ChainScenario preset_scenario(model::ArmPreset p) {
  scenario::Setup s = scenario::paper_setup();
  s.arm_preset = p;
  s.solver.step = 0.005;
  return scenario::build_chain_scenario(s);
}
void chain_right_hand_side(benchmark::State& state, model::ArmPreset p) {
  const simulation::ChainScenario s = preset_scenario(p);
  simulation::ChainSimulator sim;
  sim.run(s);
  simulation::ChainState y{}, yd{}, dydt{};
  sim.history().eval(1.0, y);
  sim.history().eval(0.7, yd);
  model::MuscleVector<double> alpha;
  for (auto _ : state) {
    simulation::chain_rhs(s, y, yd, dydt, alpha);
    benchmark::DoNotOptimize(dydt);
    y[0] += 1e-12;
  }
}
void chain_simulate(benchmark::State& state, model::ArmPreset p) {
  run_repeatedly<simulation::ChainSimulator>(state, preset_scenario(p));
}
// clang-format off
BENCHMARK_CAPTURE(chain_right_hand_side, paper, model::ArmPreset::Paper);
BENCHMARK_CAPTURE(chain_right_hand_side, two_link_4, model::ArmPreset::TwoLinkFour);
BENCHMARK_CAPTURE(chain_right_hand_side, two_link_8, model::ArmPreset::TwoLinkEight);
BENCHMARK_CAPTURE(chain_right_hand_side, three_link_10, model::ArmPreset::ThreeLinkTen);
BENCHMARK_CAPTURE(chain_simulate, paper_rk4_5ms, model::ArmPreset::Paper)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(chain_simulate, two_link_4_rk4_5ms, model::ArmPreset::TwoLinkFour)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(chain_simulate, two_link_8_rk4_5ms, model::ArmPreset::TwoLinkEight)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(chain_simulate, three_link_10_rk4_5ms, model::ArmPreset::ThreeLinkTen)->Unit(benchmark::kMicrosecond);
// clang-format on

// A run with forward sensitivities (simulation/sensitivity.hpp) against the same run without them,
// in doubles, and against the simulator's own run: the paper's task on the paper's arm as a chain,
// RK4 at 5 ms, gamma, kp and kv scheduled on three knots (9 parameters) or constant (3).
simulation::ChainScenario sensitivity_scenario(bool scheduled) {
  scenario::Setup s = scenario::paper_setup();
  s.arm_preset = model::ArmPreset::Paper;
  s.solver.step = 0.005;
  if (scheduled) {
    s.controller.schedule.knots = std::vector<double>{0.0, 0.5, 1.5};
    s.controller.schedule.gamma = std::vector<double>{350.0, 250.0, 200.0};
    s.controller.schedule.kp = std::vector<double>{4.0, 8.0, 12.0};
    s.controller.schedule.kv = std::vector<double>{1.0, 2.0, 2.5};
  }
  return scenario::build_chain_scenario(s);
}
void sensitivity_run(benchmark::State& state, bool scheduled, int what) {
  const simulation::ChainScenario s = sensitivity_scenario(scheduled);
  simulation::ChainSimulator sim;
  for (auto _ : state) {
    if (what == 0) benchmark::DoNotOptimize(sim.run(s));
    if (what == 1) benchmark::DoNotOptimize(simulation::simulate_smooth(s));
    if (what == 2) benchmark::DoNotOptimize(simulation::simulate_sensitivities(s));
  }
}
// clang-format off
BENCHMARK_CAPTURE(sensitivity_run, scheduled_simulator, true, 0)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(sensitivity_run, scheduled_without_sensitivities, true, 1)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(sensitivity_run, scheduled_with_9_sensitivities, true, 2)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(sensitivity_run, constant_without_sensitivities, false, 1)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(sensitivity_run, constant_with_3_sensitivities, false, 2)->Unit(benchmark::kMillisecond);
// clang-format on

// The kinematics on the right-hand side's path (the inline forms it calls, model/internal/; the
// public model::Trig and model::muscle_jacobian call them out of line), each with what it replaced
// as its baseline. sin and cos of two angles: the library's fdlibm kernel on two SIMD lanes ...
void BM_Trig(benchmark::State& state) {
  Vec2 th(0.5, 1.2);
  for (auto _ : state) {
    benchmark::DoNotOptimize(th);
    const model::Trig tr = model::internal::trig(th);
    benchmark::DoNotOptimize(tr);
  }
}
BENCHMARK(BM_Trig);

// ... and, as the baseline, glibc's scalar sincos twice (what Trig called before).
void BM_TrigLibm(benchmark::State& state) {
  Vec2 th(0.5, 1.2);
  for (auto _ : state) {
    benchmark::DoNotOptimize(th);
    double s[2], c[2];
    ::sincos(th[0], &s[0], &c[0]);
    ::sincos(th[1], &s[1], &c[1]);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(c);
  }
}
BENCHMARK(BM_TrigLibm);

// W of the six muscles (default arrangement, packed closed form).
void BM_MuscleJacobian(benchmark::State& state) {
  const auto m = model::paper_model();
  const model::Trig tr(Vec2(0.5, 1.2));
  for (auto _ : state) {
    benchmark::DoNotOptimize(tr);
    const Mat26 W = model::internal::muscle_jacobian(m.muscles, tr);
    benchmark::DoNotOptimize(W);
  }
}
BENCHMARK(BM_MuscleJacobian);

}  // namespace

namespace {

// LK conditions over the default 5 mm workspace grid (~37,000 points), all cores.
void BM_LkMapWorkspace(benchmark::State& state) {
  const auto m = model::paper_model();
  const auto grid = stability::workspace_grid(m.arm, 0.005, 0.05, model::Branch::Up);
  sweep::SweepOptions so;
  so.threads = static_cast<unsigned>(state.range(0));
  for (auto _ : state) {
    const auto r = stability::lk_map(m, grid, {Vec2(12, 12), Vec2(2.5, 2.5)}, 0.3, 0.0, so);
    benchmark::DoNotOptimize(r.data());
  }
  state.counters["points"] = static_cast<double>(grid.size());
}
BENCHMARK(BM_LkMapWorkspace)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

// The linearisations of the root benchmarks: the paper's FB+FF point and the three high-frequency
// cases of issue 9 (roots up to |Im s| T ~ 35 that N = 12 alone missed).
stability::LinearDelaySystem root_case(int which) {
  struct Case {
    double T, x, y, kp, kv, gamma;
  };
  static const Case cases[] = {{0.49925, 0.3353, 0.0336, 113.3597, 24.9351, 336.121},
                               {0.91137, -0.0189, 0.1015, 56.3839, 21.0187, 383.6947},
                               {0.91137, -0.0189, 0.1015, 56.3839, 22.0187, 383.6947}};
  const auto s = which == 0 ? paper() : paper([c = cases[which - 1]](scenario::Setup& st) {
    st.set_delay(c.T).set_target(Vec2(c.x, c.y));
    st.controller.fbff = {Vec2::Constant(c.kp), Vec2::Constant(c.kv), c.gamma, std::nullopt};
  });
  return stability::linearize(s.model, s.controller);
}

// Certified characteristic roots (collocation from N = 12, argument-principle certificate).
void BM_CharacteristicRoots(benchmark::State& state) {
  const auto lin = root_case(static_cast<int>(state.range(0)));
  stability::RootOptions o;
  int n_used = 0;
  for (auto _ : state) {
    const auto r = stability::characteristic_roots(lin, o);
    benchmark::DoNotOptimize(r.spectral_abscissa);
    n_used = r.collocation_points_used;
  }
  state.counters["N"] = n_used;
}
BENCHMARK(BM_CharacteristicRoots)->DenseRange(0, 3)->Unit(benchmark::kMicrosecond);

// Delay margins with certified intervals up to 3 s (FB at Table IV, and the second case of issue 9).
void BM_DelayMargins(benchmark::State& state) {
  const auto fb = paper([](scenario::Setup& st) { st.set_controller(ControllerKind::Fb); });
  const auto lin = state.range(0) == 0 ? stability::linearize(fb.model, fb.controller) : root_case(2);
  std::size_t crossings = 0;
  for (auto _ : state) {
    const auto d = stability::delay_margins(lin, 3.0);
    crossings = d.crossings.size();
    benchmark::DoNotOptimize(d.delay_margin);
  }
  state.counters["crossings"] = static_cast<double>(crossings);
}
BENCHMARK(BM_DelayMargins)->Arg(0)->Arg(2)->Unit(benchmark::kMicrosecond);

// An exact (kp, kv) chart of 101 x 101 points on both cores.
void BM_GainChart101(benchmark::State& state) {
  const auto s = paper();
  const auto lin = stability::linearize(s.model, s.controller);
  const Mat2 J = model::jacobian(s.model.arm, s.controller.theta_d);
  const auto target = stability::lk_point(s.model, s.controller.theta_d);
  stability::AnalysisOptions o;
  for (auto _ : state) {
    const auto c = stability::gain_chart(lin, J, target, {target}, o, 0.3, {.threads = 2});
    benchmark::DoNotOptimize(c.spectral_abscissa.data());
  }
}
BENCHMARK(BM_GainChart101)->Unit(benchmark::kMillisecond)->Iterations(2);

// Potential scan at one target (default 48 x 24 Newton starts).
void BM_PotentialScan(benchmark::State& state) {
  const auto s = paper();
  for (auto _ : state) {
    const auto r = stability::scan_potential(s.model, s.controller.theta_d, model::uniform_k_e(200), model::Branch::Up);
    benchmark::DoNotOptimize(r.stationary.data());
  }
}
BENCHMARK(BM_PotentialScan)->Unit(benchmark::kMillisecond);

}  // namespace
// Convergence maps (issue 12): the paper's FB+FF start-point map on the 5 mm grid (36,980 starts,
// dopri5 1e-5, t_f = 5 s) on 2 threads, uniform and refined from 20 mm; against the same runs one by
// one on one thread (every 16th start, through simulate(cell_scenario)), per simulation.
basin::BasinOptions map_options(double grid, double min = 0.005) {
  basin::BasinOptions o;
  o.grid_spacing = grid;
  o.min_spacing = min;
  return o;
}
void BM_ConvergenceMap(benchmark::State& state, double grid) {
  const scenario::Setup setup = scenario::paper_setup();
  std::size_t sims = 0, cells = 0;
  for (auto _ : state) {
    const basin::Map m = basin::convergence_map(setup, map_options(grid), {}, {.threads = 2});
    sims += m.simulations;
    cells = m.cells.size();
  }
  state.counters["simulations/s"] = benchmark::Counter(double(sims), benchmark::Counter::kIsRate);
  state.counters["cells"] = double(cells);
}
BENCHMARK_CAPTURE(BM_ConvergenceMap, uniform_5mm_2threads, 0.005)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_ConvergenceMap, refined_20_to_5mm_2threads, 0.02)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2)
    ->UseRealTime();

// Another arm's map (the chain, one ChainSimulator per thread, no SIMD lanes): three-link-10 on a
// uniform 40 mm grid.
void BM_ConvergenceMapThreeLink(benchmark::State& state) {
  scenario::Setup setup = scenario::paper_setup();
  setup.arm_preset = model::ArmPreset::ThreeLinkTen;
  std::size_t sims = 0, cells = 0;
  for (auto _ : state) {
    const basin::Map m = basin::convergence_map(setup, map_options(0.04, 0.04), {}, {.threads = 2});
    sims += m.simulations;
    cells = m.cells.size();
  }
  state.counters["simulations/s"] = benchmark::Counter(double(sims), benchmark::Counter::kIsRate);
  state.counters["cells"] = double(cells);
}
BENCHMARK(BM_ConvergenceMapThreeLink)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();

void BM_ConvergenceOneByOne(benchmark::State& state) {
  const scenario::Setup setup = scenario::paper_setup();
  const basin::BasinOptions o = map_options(0.005);
  const auto grid = stability::workspace_grid(setup.arm, 0.005, o.singular_band, setup.scenario.branch);
  std::size_t sims = 0;
  for (auto _ : state)
    for (std::size_t i = 0; i < grid.size(); i += 16) {
      benchmark::DoNotOptimize(simulation::simulate(basin::cell_scenario(setup, o, grid[i].x)));
      ++sims;
    }
  state.counters["simulations/s"] = benchmark::Counter(double(sims), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ConvergenceOneByOne)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();

// The same runs (every 16th start) on one thread, as the map takes them: simulation::BatchSimulator,
// eight runs in SIMD lanes, bitwise the runs above. The scenarios are built outside the timing.
void BM_ConvergenceBatch(benchmark::State& state) {
  const scenario::Setup setup = scenario::paper_setup();
  const basin::BasinOptions o = map_options(0.005);
  const auto grid = stability::workspace_grid(setup.arm, 0.005, o.singular_band, setup.scenario.branch);
  std::vector<simulation::Scenario> runs;
  for (std::size_t i = 0; i < grid.size(); i += 16) runs.push_back(basin::cell_scenario(setup, o, grid[i].x));
  std::vector<simulation::Outcome> out(runs.size());
  simulation::BatchSimulator batch;
  std::size_t sims = 0;
  for (auto _ : state) {
    batch.run(runs, out);
    sims += runs.size();
  }
  state.counters["simulations/s"] = benchmark::Counter(double(sims), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ConvergenceBatch)->Unit(benchmark::kMillisecond)->Iterations(2)->UseRealTime();

// Checkpointing (issue 13): the refined map with every finished chunk written (and fdatasync'd) to
// a checkpoint, against BM_ConvergenceMap/refined_20_to_5mm_2threads without one.
void BM_ConvergenceMapCheckpointEveryChunk(benchmark::State& state) {
  const scenario::Setup setup = scenario::paper_setup();
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "mskstab-bench-checkpoint";
  for (auto _ : state) {
    std::filesystem::remove_all(dir);
    sweep::Checkpoint cp({.dir = dir, .identity = "bench", .interval = 0, .resume = false});
    benchmark::DoNotOptimize(
        basin::convergence_map(setup, map_options(0.02), {}, {.threads = 2, .context = {.checkpoint = &cp}}));
    cp.finished();
  }
}
BENCHMARK(BM_ConvergenceMapCheckpointEveryChunk)->Unit(benchmark::kMillisecond)->Iterations(2)->UseRealTime();

BENCHMARK_MAIN();
