#pragma once
// The main study: the paper's scenario end to end (Tables I-V), as typed results; io writes them
// (io/study_output.hpp) and renders the report from them.
#include <array>
#include <functional>
#include <string>
#include <vector>

#include "mskstab/basin/convergence.hpp"
#include "mskstab/design/force_design.hpp"
#include "mskstab/design/pareto.hpp"
#include "mskstab/design/schedule_design.hpp"
#include "mskstab/design/tuning.hpp"
#include "mskstab/stability/analyses.hpp"
#include "mskstab/study/config.hpp"
#include "mskstab/sweep/sweep.hpp"

namespace mskstab::study {

// One simulation of the study.
struct StudyRun {
  std::string name;            // its folder
  std::string label;           // its name in the paper
  Config config;               // the study's configuration with this run's controller and gains
  bool reconstructed = false;  // Table V (high gains), illegible in the source: docs/model.md's reconstruction
  simulation::Scenario scenario;
  simulation::SimulationResult result;
};

inline constexpr int kStudyGainPoints = 9;
// The tuning of the study bounds the peak tension 2 % below the FB+FF run's own peak (the paper's, and
// each other arm's): settle sooner with less tension.
inline constexpr double kPeakBoundFraction = 0.98;

// The section on other arms (model/planar_arm.hpp): each preset with the study's FB+FF gains and
// delay on the paper's task, simulated through the chain's closed loop over kOtherArmsHorizon.
// Each arm's convergence maps over the study's delays: a start grid of kOtherArmsMapSpacing, not
// refined (other_arm_basin_options).
inline constexpr double kOtherArmsHorizon = 5.0;      // [s]
inline constexpr double kOtherArmsMapSpacing = 0.08;  // [m]
struct OtherArm {
  model::ArmPreset preset = model::ArmPreset::Paper;
  int joints = 0, muscles = 0;
  simulation::Outcome outcome;                    // from the configured x0
  double internal_force = 0;                      // sum_i v_d,i at the target [N]
  double min_v_d = 0;                             // [N]
  double k_ff_min = 0;                            // smallest eigenvalue of K_ff at the target [N m/rad]
  std::optional<double> k_ff_null_space_min;      // ... on the null space of J (n > 2)
  std::optional<stability::RootsAnalysis> roots;  // certified roots and delay margins (n x n)
  // Convergence maps over the study's delays (other_arm_basin_options) and the regional delay margin;
  // empty with region_not_run saying why.
  std::optional<basin::BasinAnalysis> region;
  std::string region_not_run;
  std::optional<stability::ChainPotentialScan> potential;  // stationary points of P at the target (14)
  std::string potential_not_run;                           // why not (too many Newton starts in n dimensions)
  // FB+FF gains tuned on this arm (other_arm_tuning_options), against its configured gains re-simulated the
  // same way (tuned->paper); empty with tune_not_run saying why (a design scenario out of its reach, ...).
  std::optional<design::TuneResult> tuned;
  std::string tune_not_run;
  // The internal force this arm needs ([force_design]: v_d >= v_min, K_ff >= kappa I at the targets).
  std::optional<design::ForceDesignResult> force;
  std::string force_not_run;
  std::string not_run;  // why the arm was not run (its InputError: the study's target out of its reach, ...)
};

// The study's design options for one other arm: its peak bound kPeakBoundFraction of the arm's own
// FB+FF peak tension `peak`; the LK constraint is dropped where it has n != 2 joints (it does not
// apply there).
design::TuningOptions other_arm_tuning_options(const design::TuningOptions& base, int joints, double peak);
// The study's [basin] options for one other arm's maps: its delays, horizons and band, on a start grid
// of kOtherArmsMapSpacing not refined, without a gain map.
basin::BasinOptions other_arm_basin_options(const basin::BasinOptions& base);

inline constexpr std::size_t kScheduledBounds = 4;  // points of the scheduled front
inline constexpr double kStudyPerturbation = 0.1;   // design.perturbation.fraction of the robust schedule, when 0

// Gain schedules beside the scheduled front, at one of its bounds and from that bound's constant
// gains (as the front's own search): the time schedule designed on the nominal arm, the same robust
// over perturbed arms (design.perturbation, or kStudyPerturbation of each link's mass, inertia and
// viscosity when it is off), and the error blend (design.schedule.driven_by = "error") on the nominal
// arm. Each is re-simulated (dopri5, 1e-10) on the nominal arm and on every perturbed one (arms).
struct ScheduleVariants {
  double peak_max = 0;  // [N]
  design::ScheduleTuneResult nominal, robust, blend;
  std::vector<std::vector<design::LinkScale>> arms;                     // robust's perturbed arms
  std::vector<simulation::Outcome> nominal_perturbed, blend_perturbed;  // on each of `arms`
};

struct PaperStudy {
  Config config;
  std::vector<StudyRun> runs;  // FB+FF, FF, FB (Table IV), FB+FF and FB high gain (Table V, reconstructed)
  stability::LkMapAnalysis lk_fbff, lk_fb;
  std::array<stability::RootsAnalysis, 3> roots;  // FB+FF, FF, FB
  stability::ChartAnalysis charts;
  stability::PotentialAnalysis potential_default, potential_printed;
  stability::PotentialMapAnalysis potential_map;
  // Start-point maps over the delay sweep at the paper's gains; FB+FF's with a (kp, kv) gain map at
  // controller.delay (basin.gain_points per axis, kStudyGainPoints when that is 0); FB's without.
  basin::BasinAnalysis basin_fbff, basin_fb;
  double peak_bound = 0;  // the tuning's epsilon constraint: 98 % of the FB+FF run's peak tension [N]
  design::TuneResult tune_nlopt, tune_ipopt;
  design::ParetoFront pareto;
  // Gain schedules at kScheduledBounds bounds of the constant front (design::spread_bounds), each from
  // the front's gains at its bound, by NLopt on the true settling time (design::scheduled_front).
  design::ScheduledFront scheduled;
  ScheduleVariants schedule_variants;  // at the front's bound nearest peak_bound
  design::ForceDesignResult force_design;
  // two-link-4, paper (as a chain; left out for the printed muscles), two-link-8, three-link-10
  std::vector<OtherArm> other_arms;
};

struct StudyOptions {
  sweep::SweepOptions sweep;                         // threads and progress of the sweeps
  std::function<void(const std::string&)> progress;  // one line per finished piece of work
};

// Everything of the study, validated before the first computation.
PaperStudy run_paper_study(const Config& config, const StudyOptions& options = {});

}  // namespace mskstab::study
