#pragma once
// The delayed closed loop on any planar arm (model/planar_arm.hpp): the chain's dynamics (17),
// M(theta) thetaddot + C(theta, thetadot) thetadot + D thetadot = W(theta) alpha (6), driven by the
// controller (11)-(16) of control::ChainController through the tension clamp, with the outcome
// measures of the paper's arm (simulation/simulator.hpp).
//
// The state is (theta_1..n, thetadot_1..n) in a fixed array of 2 kMaxJoints (the rest zero), so
// that one integrator serves every n and the step loop allocates nothing (the chain's vectors are
// bounded, model/chain.hpp). The delayed feedback u_b(t) is that of the state's Hermite interpolant
// at t - T, which the integrator checks; the camera option holds the feedback of the newest frame,
// with the velocity from the difference of two frames, as for the paper's arm.
#include <memory>
#include <optional>
#include <vector>

#include "mskstab/control/controller.hpp"
#include "mskstab/model/planar_arm.hpp"
#include "mskstab/simulation/simulator.hpp"
#include "mskstab/stop.hpp"

namespace mskstab::simulation {

inline constexpr std::size_t kChainStateWidth = 2 * model::kMaxJoints;
using ChainState = State<kChainStateWidth>;

struct ChainScenario {
  model::PlanarArm arm;
  control::ChainController controller;
  Vec2 x0 = Vec2::Zero();             // start end point [m]
  model::JointVector<double> theta0;  // start posture [rad] (at rest)
  double t_final = 2.5;               // [s], > 0
  double settle_eps = 1e-3;           // [m], > 0
  SimulationOptions options;
};

// One sampled instant of a trajectory.
struct ChainSample {
  double t;
  Vec2 x;
  model::JointVector<double> theta, thetadot;
  model::MuscleVector<double> alpha;  // applied tensions [N]
};

struct ChainSimulationResult {
  Outcome outcome;
  std::vector<ChainSample> trajectory;
};

// One run, reusing its buffers from run to run (one ChainSimulator per thread).
class ChainSimulator {
 public:
  ChainSimulator();
  ~ChainSimulator();
  ChainSimulator(ChainSimulator&&) noexcept;
  ChainSimulator& operator=(ChainSimulator&&) noexcept;

  Outcome run(const ChainScenario& scenario, const StopToken& stop = {});
  const History<kChainStateWidth>& history() const { return history_; }
  // The last run sampled at multiples of dt.
  std::vector<ChainSample> sample(const ChainScenario& scenario, double dt) const;

 private:
  struct Workspace;  // breakpoints, records and outcome measures (chain_simulator.cpp)
  History<kChainStateWidth> history_;
  std::unique_ptr<Workspace> work_;
};

// Settling time t_s(eps) of a run of `arm` (as simulation::settling_time for the paper's arm).
std::optional<double> settling_time(const model::PlanarArm& arm, const History<kChainStateWidth>& history,
                                    const Vec2& x_d, double eps);

// The end point of `arm` at a state.
Vec2 end_point_of(const model::PlanarArm& arm, const ChainState& y);

// Validates the options and runs the scenario, its trajectory sampled every options.sample.
ChainSimulationResult simulate_chain(const ChainScenario& scenario, const StopToken& stop = {});

// The closed loop's right-hand side at (t, y) with the delayed state y_d = y(t - T) given (for the
// benchmark and the tests; the simulator evaluates it through its history): y' and the applied
// tensions. `t` matters to a gain schedule only (its gains at t).
void chain_rhs(const ChainScenario& scenario, const ChainState& y, const ChainState& y_delayed, ChainState& dydt,
               model::MuscleVector<double>& applied, double t = 0.0);

}  // namespace mskstab::simulation
