#pragma once
// The front of settling time against peak tension by the epsilon-constraint method: minimum
// t_s(settle_eps) subject to peak tension <= P_max, for P_max over a range, each point warm-started
// from the previous feasible one (pareto_warm_start, a chain that runs in one thread) or every point
// from the configured gains (independent: a sweep over the points, shared between threads and MPI
// processes); with the configured FB+FF and FF points for comparison.
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "mskstab/design/tuning.hpp"
#include "mskstab/sweep/sweep.hpp"

namespace mskstab::design {

struct ParetoPoint {
  double peak_max = 0;  // the bound P_max [N]
  Vector x;             // (kp, kv, gamma)
  control::Gains gains;
  bool feasible = false;
  SolverStatus status = SolverStatus::Failed;  // what the solver reached (problem.hpp): never a claim of optimality
  bool converged = false;                      // status == ConvergedLocally
  std::string termination;                     // the solver's own code
  simulation::Outcome outcome;                 // the gains re-simulated (resimulate)
  // The bound binds: the re-simulated peak tension is within kBoundSlack of P_max (on either side:
  // a point above it is infeasible, not bound). A point far below its bound is the front's only if
  // a lower bound gives the same point.
  static constexpr double kBoundSlack = 0.01;  // relative
  bool bound_active() const { return std::abs(outcome.peak_tension - peak_max) <= kBoundSlack * peak_max; }
};

// "[i/n] P_max = ... N: t_s(1 mm) = ... s, peak ... N (... s)": one progress line.
std::string progress_line(const ParetoPoint& p, std::size_t index, std::size_t count, double seconds);

struct ParetoFront {
  std::vector<ParetoPoint> points;
  simulation::Outcome paper_fbff;  // the configured FB+FF gains, re-simulated
  simulation::Outcome paper_ff;    // FF at its configured gamma, dopri5 at the configured tolerances
  std::size_t simulations = 0;
  double wall_time = 0;            // [s]
  bool at_or_below_paper = false;  // some feasible point has peak <= the FB+FF peak and t_s(1 mm) no later
};

ParetoFront pareto_front(
    const scenario::Setup& setup, const TuningOptions& o, const stability::RootOptions& roots,
    const std::function<void(std::size_t index, const ParetoPoint& point, double seconds)>& progress = {},
    const sweep::SweepOptions& sweep = {});

}  // namespace mskstab::design
