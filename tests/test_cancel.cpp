// Cooperative cancellation: every long computation stops at its next poll once cancellation is
// requested (as the CLI's SIGINT/SIGTERM handler and the Python binding do), by throwing Cancelled,
// also from inside the NLopt and Ipopt callbacks, which would otherwise swallow the exception.
#include "mskstab/cancel.hpp"

#include "design/quadratic_problem.hpp"
#include "helpers.hpp"
#include "mskstab/design/tuning.hpp"
#include "mskstab/simulation/simulator.hpp"
#include "mskstab/stability/delay_margins.hpp"
#include "mskstab/stability/linearization.hpp"
#include "mskstab/stability/potential_scan.hpp"
#include "mskstab/sweep/sweep.hpp"
#include "setups.hpp"

namespace mskstab {
namespace {

// Requests cancellation for the test's scope and clears it afterwards.
struct CancelledScope {
  CancelledScope() { request_cancel(); }
  ~CancelledScope() { reset_cancel(); }
};

TEST(Cancel, FlagIsSetAndCleared) {
  EXPECT_FALSE(cancel_requested());
  {
    CancelledScope c;
    EXPECT_TRUE(cancel_requested());
    EXPECT_THROW(throw_if_cancelled(), Cancelled);
  }
  EXPECT_FALSE(cancel_requested());
  EXPECT_NO_THROW(throw_if_cancelled());
}

TEST(Cancel, SimulationSweepRootsAndScansStop) {
  scenario::Setup s = scenario::paper_setup();
  s.task.t_final = 100;  // long enough to reach a poll
  const simulation::Scenario sc = scenario::build_scenario(s);
  const stability::LinearDelaySystem y = stability::linearize(sc.model, sc.controller);
  CancelledScope c;
  EXPECT_THROW(simulation::simulate(sc), Cancelled);
  EXPECT_THROW(sweep::for_each(1000, [](std::size_t, unsigned) {}), Cancelled);
  EXPECT_THROW(stability::characteristic_roots(y), Cancelled);
  EXPECT_THROW(stability::delay_margins(y, 3.0), Cancelled);
  EXPECT_THROW(stability::scan_potential(sc.model, sc.controller.theta_d, model::uniform_k_e(200), model::Branch::Up),
               Cancelled);
}

TEST(Cancel, TunerStops) {
  design::TuningOptions o;
  o.nlopt.max_evaluations = 50;
  CancelledScope c;
  EXPECT_THROW(design::tune(scenario::paper_setup(), o, stability::RootOptions{}), Cancelled);
}

// Cancellation requested inside an objective that NLopt or Ipopt calls reaches the caller as
// Cancelled, not as a solver failure reported as a result.
TEST(Cancel, ReachesTheCallerThroughNloptAndIpopt) {
  for (int backend = 0; backend < 2; ++backend) {
    design::Problem p = design::test::quadratic();
    int calls = 0;
    const auto objective = p.objective;
    p.objective = [&](const design::Vector& x) {
      if (++calls == 5) request_cancel();
      throw_if_cancelled();
      return objective(x);
    };
    if (backend == 0) {
      EXPECT_THROW(design::solve_nlopt(p, design::NloptOptions{}), Cancelled);
    } else {
      EXPECT_THROW(design::solve_ipopt(p, design::IpoptOptions{}), Cancelled);
    }
    reset_cancel();
    EXPECT_GE(calls, 5);
  }
}

}  // namespace
}  // namespace mskstab
