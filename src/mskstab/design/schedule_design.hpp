#pragma once
// Schedule design (issue 29): gamma(t), kp(t), kv(t) of the FB+FF controller, piecewise linear on
// configured knots (control/schedule.hpp), tuned against simulated outcomes on any arm. The
// variables are the values at the knots; those of the last knot are the final constant gains, which
// the stability constraint certifies (the existing characteristic roots, with the decay margin).
//
// Two back ends, as `tune` (design/tuning.hpp) and with its options ([design]: ranges, settle_eps,
// peak_max, no_clamp, stability, decay_margin, aggregate, scenarios, step, nlopt, ipopt):
//   nlopt  the true criterion: t_s(settle_eps) of ChainSimulator's RK4 run (penalised when the run does
//          not settle), s.t. peak tension <= peak_max, least demanded tension >= clamp_margin, and the
//          spectral abscissa of the final gains <= -decay_margin;
//   ipopt  the smooth stand-ins of simulation/sensitivity.hpp with exact gradients (forward
//          sensitivities): ITSE, s.t. the soft maximum of the tensions <= peak_max and the soft minimum
//          of the demand >= clamp_margin; the abscissa by central differences over the final gains
//          (root searches, no simulation).
// Robust over [[design.scenarios]] and the perturbed arms of [design.perturbation] (each scenario on
// the nominal arm and on each perturbed one) with the worst or mean criterion; the stability
// constraint is the worst abscissa over all of them.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "mskstab/design/options.hpp"
#include "mskstab/design/pareto.hpp"
#include "mskstab/design/problem.hpp"
#include "mskstab/design/tuning.hpp"
#include "mskstab/scenario/setup.hpp"
#include "mskstab/simulation/sensitivity.hpp"
#include "mskstab/stability/roots.hpp"

namespace mskstab::design {

// The schedule a decision vector stands for: x = (gamma at the knots, kp at the knots, kv at the
// knots), or for the error blend (gamma far and near, kp far and near, kv far and near); the
// controller's final gains are the last of each.
control::ScheduleOptions decode_schedule(const ScheduleDesignOptions& o, const Vector& x);
control::Gains final_gains(const control::ScheduleOptions& s);
// "gamma[1]", ..., "kv[K]", or "gamma[far]", "gamma[near]", ..., "kv[near]".
std::vector<std::string> schedule_variable_names(const ScheduleDesignOptions& o);

// What one decision vector does, aggregated over the scenarios.
struct SchedulePoint {
  control::ScheduleOptions schedule;
  bool valid = true;
  std::string reason;
  // The simulated criteria (nlopt): penalised t_s [s], peak and least demanded tension [N].
  double settling_time = 0, peak_tension = 0, min_demanded_tension = 0;
  // The smooth ones (ipopt) and their gradients with respect to x (SmoothObjectives' rows).
  simulation::SmoothObjectives smooth;
  Eigen::MatrixXd gradient;
  double spectral_abscissa = 0;  // certified upper bound at the target for the final gains [1/s]
};

class ScheduleTuner {
 public:
  ScheduleTuner(const scenario::Setup& base, TuningOptions options, stability::RootOptions roots, StopToken stop = {});
  ~ScheduleTuner();
  ScheduleTuner(ScheduleTuner&&) noexcept;
  ScheduleTuner& operator=(ScheduleTuner&&) noexcept;

  SchedulePoint evaluate(const Vector& x);  // cached on x; with gradients for the ipopt back end
  Problem problem();                        // the NLP of the configured back end
  SolverSummary solve();
  Vector start() const;  // the configured gains on every knot (clamped into the bounds)
  std::size_t simulations() const { return simulations_; }
  std::function<void(std::size_t)> progress;  // about once a second, with the simulations so far

 private:
  // The base setup on scenario sc with the final gains (no schedule).
  scenario::Setup setup_of(const ResolvedScenario& sc, const control::Gains& final) const;
  // Setup c on the arm: the controller built on the nominal arm, the plant's dynamics scaled by sc's
  // factors (design.perturbation).
  simulation::ChainScenario chain_scenario(const scenario::Setup& c, const ResolvedScenario& sc) const;
  double abscissa(const control::Gains& final);  // certified, worst over the scenarios, capped
  struct Plant;
  scenario::Setup base_;
  std::unique_ptr<Plant> plant_;
  TuningOptions o_;
  stability::RootOptions roots_;
  std::vector<ResolvedScenario> scenarios_;
  std::vector<std::pair<Vector, SchedulePoint>> cache_;
  std::size_t simulations_ = 0;
  double last_report_ = 0;
};

// The exact gradients of the smooth objectives against central differences at one point, for the
// relative steps `steps`: error[k](i, j) = |exact - difference| / max |exact row i| of objective i,
// parameter j, at step k.
struct GradientCheck {
  std::vector<std::string> parameters;
  std::vector<double> steps;
  Eigen::MatrixXd exact;  // SmoothObjectives::kCount x parameters
  std::vector<Eigen::MatrixXd> error;
  double worst_at_best_step = 0;  // max over objectives and parameters at the step with the least error
  double best_step = 0;
};
GradientCheck check_gradients(const simulation::ChainScenario& s, const std::vector<double>& steps,
                              const simulation::SensitivityOptions& o = {}, const StopToken& stop = {});

struct ScheduleTuneResult {
  TuningOptions options;
  SolverSummary summary;
  SchedulePoint best;
  control::ScheduleOptions schedule;  // the best schedule ([controller.schedule])
  control::Gains final_gains;         // its last values: the controller's gains after the last knot
  simulation::Outcome resimulated;    // the best schedule on the setup's scenario, dopri5 at 1e-10
  control::Gains constant_gains;      // the configured FB+FF gains ...
  simulation::Outcome constant;       // ... re-simulated the same way
  // design.perturbation's arms (perturbed_arms) and, on each, the best schedule (when valid) and the
  // constant gains re-simulated the same way
  std::vector<std::vector<LinkScale>> perturbed_arms;
  std::vector<simulation::Outcome> perturbed, constant_perturbed;
  GradientCheck gradient_check;  // at the start, with the ipopt back end
  std::size_t simulations = 0;
  double wall_time = 0;  // [s]
};
ScheduleTuneResult tune_schedule(const scenario::Setup& setup, const TuningOptions& o,
                                 const stability::RootOptions& roots,
                                 const std::function<void(std::size_t simulations, double seconds)>& progress = {},
                                 const StopToken& stop = {});

// The scheduled front beside a constant-gain one: at each bound P_max of `bounds` (the bounds of
// feasible points of `constant`), tune_schedule with peak_max = P_max starting from that point's
// gains on every knot, so that each scheduled point is compared with the constant front's point at
// the same bound (its result's `constant`).
// A budgeted search at one bound can miss a schedule that the search at a lower bound found (and
// that meets this bound too): the front then carries the better one, with the bound whose search
// found it (found_at), and the constant gains of its own bound.
struct ScheduledFrontPoint {
  double peak_max = 0;  // [N]
  ScheduleTuneResult result;
  double found_at = 0;  // the bound whose search found the schedule [N]
};
struct ScheduledFront {
  std::vector<ScheduledFrontPoint> points;
  std::size_t simulations = 0;
  double wall_time = 0;  // [s]
};
// The feasible points of `front` spread over it: at most `count` of them, the first and the last
// among them (their bounds P_max).
std::vector<double> spread_bounds(const ParetoFront& front, std::size_t count);
ScheduledFront scheduled_front(
    const scenario::Setup& setup, const TuningOptions& o, const stability::RootOptions& roots,
    const ParetoFront& constant, const std::vector<double>& bounds,
    const std::function<void(std::size_t index, const ScheduledFrontPoint& point)>& progress = {},
    const StopToken& stop = {});

}  // namespace mskstab::design
