// Google Benchmark suite: `make bench` or build/release/bench/bench.
// Figures reported in the issues come from here, as ratios against baselines run alongside.
#include <benchmark/benchmark.h>

#include <Eigen/LU>

#include "mskstab/io/config.hpp"
#include "mskstab/simulation/simulator.hpp"

namespace {

using namespace mskstab;

simulation::Scenario paper(const std::vector<std::string>& overrides = {}) {
  return io::build_scenario(io::load_config(std::nullopt, overrides));
}

// One right-hand-side evaluation of the FB+FF closed loop, mid-run (delayed state interpolated).
void BM_RightHandSide(benchmark::State& state) {
  const simulation::Scenario s = paper({"solver.step=0.005"});
  simulation::Simulator sim;
  sim.run(s);
  const simulation::ClosedLoop loop(s.model, s.controller, sim.history());
  simulation::ArmState y{}, dydt{};
  sim.history().eval(1.0, y);
  double t = 1.0;
  for (auto _ : state) {
    loop(y, dydt, t);
    benchmark::DoNotOptimize(dydt);
    t += 1e-9;
  }
}
BENCHMARK(BM_RightHandSide);

// Baseline for the right-hand side: the undelayed arm dynamics alone (M, C, W, tau).
void BM_ArmDynamicsOnly(benchmark::State& state) {
  const simulation::Scenario s = paper();
  const Vec2 th(0.5, 1.2), w(0.3, -0.2);
  for (auto _ : state) {
    const model::Trig tr(th);
    const Vec2 tau = model::muscle_jacobian(s.model.muscles, tr) * s.controller.v_d;
    const Vec2 acc = model::mass_matrix(s.model.arm, tr).inverse() * (tau - model::coriolis_term(s.model.arm, tr, w));
    benchmark::DoNotOptimize(acc);
  }
}
BENCHMARK(BM_ArmDynamicsOnly);

// One paper-scenario FB+FF simulation (t_f = 2.5 s), warm workspace.
void simulate(benchmark::State& state, const std::vector<std::string>& overrides) {
  const simulation::Scenario s = paper(overrides);
  simulation::Simulator sim;
  std::size_t rhs = 0;
  for (auto _ : state) {
    const auto o = sim.run(s);
    rhs = o.stats.rhs_calls;
    benchmark::DoNotOptimize(o.peak_tension);
  }
  state.counters["rhs_calls"] = static_cast<double>(rhs);
}
BENCHMARK_CAPTURE(simulate, fbff_rk4_5ms, std::vector<std::string>{"solver.step=0.005"})->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(simulate, fbff_rk4_1ms, std::vector<std::string>{"solver.step=0.001"})->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(simulate, fbff_dopri5_1e-6,
                  std::vector<std::string>{"solver.method=dopri5", "solver.abs_tol=1e-6", "solver.rel_tol=1e-6"})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(simulate, fbff_dopri5_1e-5,
                  std::vector<std::string>{"solver.method=dopri5", "solver.abs_tol=1e-5", "solver.rel_tol=1e-5"})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(simulate, fbff_dopri5_1e-10, std::vector<std::string>{"solver.method=dopri5"})->Unit(benchmark::kMicrosecond);

}  // namespace



namespace {
void BM_Trig(benchmark::State& state) {
  Vec2 th(0.5, 1.2);
  for (auto _ : state) {
    benchmark::DoNotOptimize(th);
    const model::Trig tr(th);
    benchmark::DoNotOptimize(tr);
  }
}
BENCHMARK(BM_Trig);
void BM_MuscleJacobian(benchmark::State& state) {
  const auto m = model::paper_model();
  Vec2 th(0.5, 1.2);
  const model::Trig tr(th);
  for (auto _ : state) {
    benchmark::DoNotOptimize(tr);
    const Mat26 W = model::muscle_jacobian(m.muscles, tr);
    benchmark::DoNotOptimize(W);
  }
}
BENCHMARK(BM_MuscleJacobian);
}  // namespace
BENCHMARK_MAIN();
