#pragma once
// Gain tuning against simulated outcomes (settling time, peak tension), with constraints on clamp
// activity, certified local stability and optionally the paper's LK conditions; robust over
// scenarios.
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "mskstab/design/options.hpp"
#include "mskstab/design/problem.hpp"
#include "mskstab/scenario/setup.hpp"
#include "mskstab/stability/roots.hpp"

namespace mskstab::design {

// The gains a decision vector stands for (variables "force": k_e of x.size() - 2 entries).
control::Gains decode(const TuningOptions& o, const Vector& x);
// The names of the variables on an arm of `muscles` muscles (k_e1..k_em with variables "force").
std::vector<std::string> variable_names(const TuningOptions& o, int muscles = 6);

// What one decision vector does, aggregated over the scenarios.
struct DesignPoint {
  control::Gains gains;
  bool valid = true;  // false when the gains are rejected (e.g. v_d not positive)
  std::string reason;
  double settling_time = 0;                                    // t_s(settle_eps), penalised when not settled [s]
  std::optional<double> settling_time_1mm, settling_time_5mm;  // of the first scenario [s]
  double peak_tension = 0, min_demanded_tension = 0;           // [N]
  double spectral_abscissa = 0;                                // certified upper bound [1/s]
  // In some scenario the tension clamp is active at the target (control::clamp_active_at_target):
  // spectral_abscissa, and so the decay constraint, are then of the unclamped arm's linearisation.
  bool clamp_active_at_target = false;
  double c26 = 0, c27 = 0;                 // (26), (27) at the target [N/m] (two-joint arms; else 0)
  double itse = 0;                         // integral of t |x - x_d|^2 [m^2 s^2]
  double smooth_peak = 0, smooth_min = 0;  // smooth max / min of the tensions [N]
};

// Factors on one link's dynamics ([design.perturbation]): its mass, its inertia about the centre of
// mass and its joint's viscosity.
struct LinkScale {
  double mass = 1, inertia = 1, viscosity = 1;
  bool operator==(const LinkScale&) const = default;
};
// The perturbed arms of [design.perturbation] on an arm of `links` links, one factor list each (one
// LinkScale a link): draw 1 every factor 1 + fraction, draw 2 every factor 1 - fraction, draws 3 on
// independent factors 1 + fraction (2 u - 1), u = (g() >> 11) 2^-53 in [0, 1) from std::mt19937_64
// seeded with `seed` (mass, inertia, viscosity, link by link, draw by draw: the same numbers on
// every standard library). Empty when fraction = 0.
std::vector<std::vector<LinkScale>> perturbed_arms(const PerturbationOptions& p, int links);
// The same on the arm `setup` names (the paper's two links, or its planar arm's).
std::vector<std::vector<LinkScale>> perturbed_arms(const PerturbationOptions& p, const scenario::Setup& setup);
// The one place the factors meet an arm: each link's mass, inertia and viscosity times its factors,
// the geometry (lengths, centres of mass, muscle paths) untouched; `scales` empty: unchanged.
void scale_dynamics(model::Chain& chain, const std::vector<LinkScale>& scales);
void scale_dynamics(model::ArmParameters& arm, const std::vector<LinkScale>& scales);  // the paper's two links

// The design scenarios resolved against the setup (an empty field is the setup's) and checked:
// InputError naming design.scenarios[i].x0 or .x_d when an end is unreachable. With
// design.perturbation.fraction > 0, each is followed by its copies on the perturbed arms
// (perturbed_arms): the nominal arm's scenario first.
struct ResolvedScenario {
  Vec2 x0, x_d;
  double delay;
  std::vector<LinkScale> scales;  // the plant's dynamics scaled link by link (scale_dynamics); empty: nominal
};
std::vector<ResolvedScenario> design_scenarios(const scenario::Setup& setup, const TuningOptions& o);

class Tuner {
 public:
  // `base` gives the arm, the scenario and the solver's options; the tuner varies the FB+FF gains
  // and simulates with o.method and o.step. `roots` are the options of the stability constraint.
  // `stop` is polled between evaluations and inside each (Cancelled).
  // Any arm the setup names (scenario::uses_planar_arm): variables "force" tunes its m entries of
  // k_e; lk_at_target takes two-joint arms only (InputError naming the key otherwise).
  Tuner(const scenario::Setup& base, TuningOptions options, stability::RootOptions roots, StopToken stop = {});
  ~Tuner();
  Tuner(Tuner&&) noexcept;
  Tuner& operator=(Tuner&&) noexcept;
  DesignPoint evaluate(const Vector& x);  // cached on x
  Problem problem();                      // the NLP for the configured solver
  SolverSummary solve();                  // problem() with the configured back end
  const TuningOptions& options() const { return o_; }
  std::size_t simulations() const { return simulations_; }
  int muscles() const { return muscles_; }  // of the arm (the entries of k_e with variables "force")
  // Called about once a second during evaluate(), with the number of simulations so far.
  std::function<void(std::size_t)> progress;

 private:
  std::optional<double> evaluate_scenario(const ResolvedScenario& sc, DesignPoint& d, bool first);
  template <class Arm>
  std::optional<double> evaluate_on(Arm& arm, const scenario::Setup& c, const ResolvedScenario& sc, DesignPoint& d,
                                    bool first);

  // The arm, built once (the tuner never changes it), with its simulator: the paper's arm or any
  // planar arm (tuning.cpp).
  struct Plant;

  scenario::Setup base_;
  std::unique_ptr<Plant> plant_;
  TuningOptions o_;
  stability::RootOptions roots_;
  std::vector<ResolvedScenario> scenarios_;
  std::vector<std::pair<Vector, DesignPoint>> cache_;
  std::size_t simulations_ = 0;
  int muscles_ = 6;
  double last_report_ = 0;
};

// "GN_DIRECT_L + LN_COBYLA", or Ipopt's smooth reformulation: what solved the problem.
std::string algorithm_name(const TuningOptions& o);
// One progress line of a tuning: "<n> simulations, <s> s".
std::string tuning_progress(std::size_t simulations, double seconds);

// The start vector for the configured FB+FF gains (clamped into the bounds by problem()).
Vector paper_start(const TuningOptions& o, const control::Gains& fbff, int muscles = 6);

// FB+FF gains on the setup's scenario in the adaptive mode (dopri5, tolerance 1e-10), constant (a
// configured controller.schedule is not used, as in the Tuner): what the tuning results report.
simulation::Outcome resimulate(const scenario::Setup& base, const control::Gains& gains, const StopToken& stop = {});
// The same with the schedule `schedule` (none: constant gains) and the plant's dynamics scaled by
// `scales` (scale_dynamics; the controller nominal), as the robust designs meet it; and on each of
// `arms` (perturbed_arms).
simulation::Outcome resimulate(const scenario::Setup& base, const control::Gains& gains,
                               const control::ScheduleOptions& schedule, const std::vector<LinkScale>& scales,
                               const StopToken& stop = {});
std::vector<simulation::Outcome> resimulate_on_arms(const scenario::Setup& base, const control::Gains& gains,
                                                    const control::ScheduleOptions& schedule,
                                                    const std::vector<std::vector<LinkScale>>& arms,
                                                    const StopToken& stop = {});

struct TuneResult {
  TuningOptions options;
  int muscles = 6;  // of the arm tuned (the k_e entries of variables "force")
  SolverSummary summary;
  DesignPoint best;                 // the best point, in the tuner's own simulator
  simulation::Outcome resimulated;  // the best gains re-simulated (resimulate); default when invalid
  control::Gains paper_gains;       // the configured FB+FF gains ...
  simulation::Outcome paper;        // ... re-simulated the same way
  std::size_t simulations = 0;
  double wall_time = 0;              // [s]
  bool beats_paper_on_both = false;  // sooner t_s(1 mm) and a lower peak tension than the paper's gains
  // Set when the decay constraint was applied with the clamp active at the best point's target: it
  // then constrains the unclamped arm's linearisation, not the clamped arm.
  std::string decay_constraint_note;
};
TuneResult tune(const scenario::Setup& setup, const TuningOptions& o, const stability::RootOptions& roots,
                const std::function<void(std::size_t simulations, double seconds)>& progress = {},
                const StopToken& stop = {});

}  // namespace mskstab::design
