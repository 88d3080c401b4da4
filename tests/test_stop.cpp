// Cooperative cancellation (mskstab/stop.hpp): every long computation stops at its next poll once
// its StopSource is asked to stop (as the CLI's SIGINT/SIGTERM handler and a Python call's Ctrl-C
// do), by throwing Cancelled, also from inside the NLopt and Ipopt callbacks, which would otherwise
// swallow the exception. Stops are passed, never global: a computation given another token runs on.
#include "mskstab/stop.hpp"

#include <thread>

#include "design/quadratic_problem.hpp"
#include "helpers.hpp"
#include "mskstab/basin/convergence.hpp"
#include "mskstab/design/tuning.hpp"
#include "mskstab/simulation/simulator.hpp"
#include "mskstab/stability/analyses.hpp"
#include "mskstab/stability/delay_margins.hpp"
#include "mskstab/stability/linearization.hpp"
#include "mskstab/stability/potential_scan.hpp"
#include "mskstab/sweep/sweep.hpp"
#include "setups.hpp"

namespace mskstab {
namespace {

// A token whose source has been asked to stop.
StopToken stopped() {
  const StopSource s;
  s.request_stop();
  return s.token();
}

TEST(Stop, ATokenSeesItsSourceAndNoOther) {
  const StopSource a, b;
  const StopToken ta = a.token(), tb = b.token();
  EXPECT_FALSE(ta.stop_requested());
  EXPECT_NO_THROW(StopToken{}.throw_if_stopped());  // the default never stops
  a.request_stop();
  EXPECT_TRUE(ta.stop_requested());
  EXPECT_TRUE(a.stop_requested());
  EXPECT_THROW(ta.throw_if_stopped(), Cancelled);
  EXPECT_FALSE(tb.stop_requested());
  EXPECT_NO_THROW(tb.throw_if_stopped());
}

TEST(Stop, SimulationSweepRootsAndScansStop) {
  scenario::Setup s = scenario::paper_setup();
  s.scenario.t_final = 100;  // long enough to reach a poll
  const simulation::Scenario sc = scenario::build_scenario(s);
  const stability::LinearDelaySystem y = stability::linearize(sc.model, sc.controller);
  const StopToken stop = stopped();
  EXPECT_THROW(simulation::simulate(sc, stop), Cancelled);
  EXPECT_THROW(sweep::for_each(1000, [](std::size_t, unsigned) {}, {.context = {.stop = stop}}), Cancelled);
  EXPECT_THROW(stability::characteristic_roots(y, stability::stopping({}, stop)), Cancelled);
  EXPECT_THROW(stability::delay_margins(y, 3.0, stability::stopping({}, stop)), Cancelled);
  EXPECT_THROW(
      stability::scan_potential(sc.model, sc.controller.theta_d, model::uniform_k_e(200), model::Branch::Up, {}, stop),
      Cancelled);
  EXPECT_THROW(stability::roots_analysis(scenario::paper_setup(), {}, stop), Cancelled);
}

TEST(Stop, TunerStops) {
  design::TuningOptions o;
  o.nlopt.max_evaluations = 50;
  EXPECT_THROW(design::tune(scenario::paper_setup(), o, stability::RootOptions{}, {}, stopped()), Cancelled);
}

// Cancellation requested inside an objective that NLopt or Ipopt calls reaches the caller as
// Cancelled, not as a solver failure reported as a result.
TEST(Stop, ReachesTheCallerThroughNloptAndIpopt) {
  for (int backend = 0; backend < 2; ++backend) {
    design::Problem p = design::test::quadratic();
    int calls = 0;
    const auto objective = p.objective;
    const StopSource source;
    p.objective = [&, token = source.token()](const design::Vector& x) {
      if (++calls == 5) source.request_stop();
      token.throw_if_stopped();
      return objective(x);
    };
    if (backend == 0) {
      EXPECT_THROW(design::solve_nlopt(p, design::NloptOptions{}), Cancelled);
    } else {
      EXPECT_THROW(design::solve_ipopt(p, design::IpoptOptions{}), Cancelled);
    }
    EXPECT_GE(calls, 5);
  }
}

// Two analyses at once in two threads: stopping one leaves the other to finish with the result it
// has alone.
TEST(Stop, StoppingOneOfTwoConcurrentMapsLeavesTheOther) {
  const scenario::Setup setup = scenario::paper_setup();
  basin::BasinOptions o;
  o.grid_spacing = 0.04;
  o.min_spacing = 0.02;
  const basin::Map alone = basin::convergence_map(setup, o, {}, {.threads = 1});
  const StopSource first, second;
  std::optional<basin::Map> finished;
  bool cancelled = false;
  std::thread a([&] {
    try {
      basin::convergence_map(setup, o, {}, {.threads = 1, .context = {.stop = first.token()}});
    } catch (const Cancelled&) { cancelled = true; }
  });
  std::thread b(
      [&] { finished = basin::convergence_map(setup, o, {}, {.threads = 1, .context = {.stop = second.token()}}); });
  first.request_stop();
  a.join();
  b.join();
  EXPECT_TRUE(cancelled);
  ASSERT_TRUE(finished.has_value());
  ASSERT_EQ(finished->cells.size(), alone.cells.size());
  for (std::size_t i = 0; i < alone.cells.size(); ++i) {
    ASSERT_EQ(finished->cells[i].status, alone.cells[i].status) << i;
    ASSERT_EQ(finished->cells[i].settling_time, alone.cells[i].settling_time) << i;
  }
}

}  // namespace
}  // namespace mskstab
