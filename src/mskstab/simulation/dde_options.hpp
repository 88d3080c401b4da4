#pragma once
// The options and statistics of the delay-differential integrator (internal/dde_solver.hpp, after
// Boost.Odeint's steppers): what a scenario configures and an outcome reports.
#include <cstddef>
#include <limits>

#include "mskstab/enum_names.hpp"

namespace mskstab::simulation {

enum class Method { Rk4, Dopri5 };

struct DdeOptions {
  Method method = Method::Rk4;
  double step = 1e-3;                 // RK4: largest step [s]; each segment takes equal steps no longer than this
  double abs_tol = 1e-10;             // Dopri5: absolute error tolerance per step
  double rel_tol = 1e-10;             // Dopri5: relative error tolerance per step
  double initial_step = 1e-3;         // Dopri5: first trial step [s]
  double min_step = 1e-12;            // Dopri5: a step below this ends the run as failed [s]
  std::size_t max_steps = 5'000'000;  // accepted steps before the run ends as failed
  // Longest step [s], set by the caller to the delay (not a configuration key).
  double max_step = std::numeric_limits<double>::infinity();
};

// The multiples kT at which dopri5 stops (see above): y^(k+1) jumps there, up to y^(6).
inline constexpr int kDopri5Multiples = 5;

enum class DdeStop { Completed, ObserverStopped, StepTooSmall, TooManySteps };

struct DdeStats {
  DdeStop stop = DdeStop::Completed;
  double t_end = 0.0;
  std::size_t accepted = 0;
  std::size_t rejected = 0;
  std::size_t rhs_calls = 0;
};

}  // namespace mskstab::simulation

MSKSTAB_ENUM_NAMES(mskstab::simulation::Method, {mskstab::simulation::Method::Rk4, "rk4"},
                   {mskstab::simulation::Method::Dopri5, "dopri5"});
