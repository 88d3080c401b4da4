#pragma once
// The delayed closed-loop simulator and its outcome measures (docs/model.md, "Outcome measures").
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "mskstab/control/controller.hpp"
#include "mskstab/model/arm_model.hpp"
#include "mskstab/simulation/dde_options.hpp"
#include "mskstab/simulation/history.hpp"
#include "mskstab/stop.hpp"

namespace mskstab::simulation {

// The closed loop's state y = (theta1, theta2, thetadot1, thetadot2).
using ArmState = State<4>;
// The feedback history: at every stored point, the two theta-dependent factors of u_b (16),
// a (6) and B (6 x 2, column-major) of u_b = a + B thetadot, and their rates.
inline constexpr std::size_t kFeedbackHistoryWidth = 18;
using FeedbackHistory = History<kFeedbackHistoryWidth>;

// What one simulation may cost at most, checked before it starts (scenario::Setup::validate names
// the keys): accepted steps (its history holds about 100 bytes per step), samples of the output
// trajectory, and breakpoints (multiples of the delay and camera frames).
inline constexpr double kMaxStepsBound = 4e7;
inline constexpr double kMaxSamples = 1e7;
inline constexpr double kMaxBreakpoints = 1e7;

struct SimulationOptions : DdeOptions {  // stepper, step or tolerances, and:
  double max_joint_speed = 50;           // a joint speed above this ends the run as "diverged" [rad/s], > 0
  double sample = 0.01;                  // output sampling interval of trajectory.csv [s], > 0
  void validate(double delay) const;     // throws InputError naming the field
  // The [solver] keys.
  template <class A>
  void describe(A& a) {
    a.choice("method", method, {"", {}, "\"rk4\" (fixed step, for sweeps) or \"dopri5\" (adaptive, error control)"});
    a.number(
        "step", step,
        {"s", positive().with_note("and <= controller.delay"), "rk4 step; shortened to divide each delay interval"});
    a.number("abs_tol", abs_tol, {"", closed(1e-15, 1e-2), "dopri5 absolute tolerance"});
    a.number("rel_tol", rel_tol, {"", closed(1e-15, 1e-2), "dopri5 relative tolerance"});
    a.number("initial_step", initial_step, {"s", positive(), "dopri5 first trial step"});
    a.integer("max_steps", max_steps,
              {"", closed(1, kMaxStepsBound).with_note("about 100 bytes of history each"),
               "accepted steps before a run is stopped as diverged"});
    a.number("max_joint_speed", max_joint_speed,
             {"rad/s", positive(), "a joint speed above this stops the run as diverged"});
    a.number("sample", sample, {"s", positive(), "sampling interval of trajectory.csv"});
  }
};

// Everything one simulation needs (configuration -> Scenario -> trajectory -> numbers).
struct Scenario {
  model::ArmModel model;
  control::Controller controller;
  Vec2 x0 = Vec2::Zero();      // start end point [m]
  Vec2 theta0 = Vec2::Zero();  // start joint angles [rad]
  double t_final = 2.5;        // [s], > 0
  double settle_eps = 1e-3;    // error band of the status "settled" [m], > 0
  SimulationOptions options;
};

enum class Status { Settled, NotSettled, Diverged };

struct Outcome {
  Status status = Status::NotSettled;
  std::string reason;                       // why a run diverged, empty otherwise
  std::optional<double> settling_time_1mm;  // t_s(1 mm) [s]; empty when not settled
  std::optional<double> settling_time_5mm;  // t_s(5 mm) [s]
  std::optional<double> settling_time;      // t_s(settle_eps) [s]
  double peak_tension = 0;                  // max_i,t applied alpha_i [N]
  double min_tension = 0;                   // min_i,t applied alpha_i [N]
  double min_demanded_tension = 0;          // min_i,t alpha_i before the clamp [N]
  double clamp_active_fraction = 0;         // share of [0, t_f] with any clamp active
  double final_error = 0;                   // |x(t_end) - x_d| [m]
  double max_error_last_half_second = 0;    // max |x - x_d| over [t_end - 0.5, t_end] [m]
  double path_last_half_second = 0;         // length of the end-point path over [t_end - 0.5, t_end] [m]
  Vec2 final_offset = Vec2::Zero();         // x(t_end) - x_d [m]
  Vec2 settling_offset = Vec2::Zero();      // x - x_d where the path last enters the settle_eps band, at
                                            // settling_time (zero when not settled) [m]
  double overshoot = 0;                     // furthest travel past x_d along the start-target line [m]
  double path_length = 0;                   // length of the end-point path [m]
  double t_end = 0;                         // where the run ended (t_f unless diverged) [s]
  DdeStats stats;
};

// One sampled instant of a trajectory (from the dense solution).
struct Sample {
  double t;
  Vec2 x;
  ArmState y;
  Vec6 alpha;  // applied tensions [N]
};

// Settling time t_s(eps): the earliest t with |x(tau) - x_d| <= eps on all of [t, t_end], located
// between the stored points on the Hermite interpolant (false position, Illinois). Empty when the last point is
// outside the band.
std::optional<double> settling_time(const model::ArmParameters& arm, const History<4>& history, const Vec2& x_d,
                                    double eps);

// The simulator owns its workspace (history, breakpoints), so repeated runs allocate nothing once
// warmed up. One Simulator per thread.
class Simulator {
 public:
  Simulator();
  ~Simulator();
  Simulator(const Simulator& other);  // the histories; the workspace is its own
  Simulator& operator=(const Simulator& other);
  Simulator(Simulator&&) noexcept;
  Simulator& operator=(Simulator&&) noexcept;

  // `stop` is polled every few thousand steps (Cancelled).
  Outcome run(const Scenario& scenario, const StopToken& stop = {});
  const History<4>& history() const { return history_; }
  // u_b (16) with its rate at the same points (empty without a delayed, continuous feedback).
  const FeedbackHistory& feedback_history() const { return feedback_history_; }
  // The last run sampled at multiples of dt, from the dense solution.
  std::vector<Sample> sample(const Scenario& scenario, double dt);

 private:
  struct Workspace;  // a run's records, breakpoints and outcome measures (simulator.cpp)
  History<4> history_;
  FeedbackHistory feedback_history_;
  std::unique_ptr<Workspace> work_;
};

// Convenience: validates and runs one scenario.
Outcome simulate(const Scenario& scenario, const StopToken& stop = {});

// A settling time as "1.744" (`decimals` digits), or "not settled".
std::string format_seconds(const std::optional<double>& t, int decimals = 3);

// A run with its trajectory sampled every scenario.options.sample (from the dense solution).
struct SimulationResult {
  Outcome outcome;
  std::vector<Sample> trajectory;
};
SimulationResult simulate_sampled(const Scenario& scenario, const StopToken& stop = {});

}  // namespace mskstab::simulation

MSKSTAB_ENUM_NAMES(mskstab::simulation::Status, {mskstab::simulation::Status::Settled, "settled"},
                   {mskstab::simulation::Status::NotSettled, "not_settled"},
                   {mskstab::simulation::Status::Diverged, "diverged"});
