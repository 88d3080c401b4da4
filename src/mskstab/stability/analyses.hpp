#pragma once
// The stability analyses of a setup, each a function from typed inputs to a typed result (io only
// writes these): the LK conditions over the workspace, the certified characteristic roots and
// delay margins at the target, exact stability charts, and the feedforward potential.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "mskstab/scenario/setup.hpp"
#include "mskstab/stability/clamped_target.hpp"
#include "mskstab/stability/delay_margins.hpp"
#include "mskstab/stability/linearization.hpp"
#include "mskstab/stability/lk_conditions.hpp"
#include "mskstab/stability/maps.hpp"
#include "mskstab/stability/potential_scan.hpp"
#include "mskstab/stability/roots.hpp"
#include "mskstab/sweep/sweep.hpp"

namespace mskstab::stability {

// Smallest, median and largest of a sample.
struct Spread {
  double min, median, max;
};

// (26)-(27), delta, eta and the admissible delay at every point of the workspace grid (docs/model.md,
// "Lyapunov-Krasovskii conditions"), with the configured controller's feedback gains and delay.
struct LkMapAnalysis {
  LkGains gains;
  double delay = 0;      // T [s]
  double b1_radius = 0;  // 0: B1 = I; else the worst case within this joint distance [rad]
  double grid_spacing = 0;
  std::vector<WorkspacePoint> grid;
  std::vector<LkResult> points;  // per grid point
  double fraction_c26_positive = 0, fraction_both_positive = 0;
  std::optional<Spread> eta_over_delta;  // over the points with delta > 0
  LkResult at_target, at_start;
  Vec2 x0, x_d;
  LkGainGrid admissible;
};
LkMapAnalysis lk_map_analysis(const scenario::Setup& setup, const AnalysisOptions& options,
                              const sweep::SweepOptions& sweep = {});
// Throws InputError unless the LK conditions can be evaluated for the setup (T > 0).
void require_lk_delay(const scenario::Setup& setup);

// Certified roots and delay margins of the linearisation at the target.
struct RootsAnalysis {
  control::ControllerKind kind = control::ControllerKind::FbFf;
  LinearDelaySystemX linearization;  // n x n for an arm of n joints
  Roots roots;                       // its verdict and unstable count may come from the delay scan (below)
  DelayMargins margins;
  double delay_scan_max = 0;  // [s]
  RootOptions options;
  bool verdict_from_delay_scan = false;  // the root search was undecided at T; the delay scan decided
  // The tension clamp is active at the target or in every neighbourhood of it (FB: v_d = 0), so the
  // linearisation, its roots and its delay margin are those of the unclamped arm, not the arm's
  // (control::clamp_active_at_target); clamped_muscles numbered from 0.
  bool clamp_active_at_target = false;
  std::vector<int> clamped_muscles{};
  std::string linearisation_describes = "arm";  // control::linearisation_describes
  // Where the clamp cuts muscles at zero tension there: the mean-gain linearisation and the
  // small-gain test of the clamped arm (stability/clamped_target.hpp), delays up to delay_scan_max.
  std::optional<ClampedTarget> clamped_target{};
};
RootsAnalysis roots_analysis(const scenario::Setup& setup, const AnalysisOptions& options, const StopToken& stop = {});

// Gain and delay charts of one controller: spectral abscissa over (kp, kv) at the configured
// delay and over (T, kp) at the configured kv, with the LK boundary.
struct ControllerCharts {
  control::ControllerKind kind = control::ControllerKind::FbFf;
  double delay = 0;              // of the gain chart [s]
  double kv_of_delay_chart = 0;  // [N s/m]
  double gamma = 0;              // feedforward gain (0 for FB) [N]
  Vec2 configured_gains;         // (kp, kv) of the configuration
  Chart gains, delays;
  double fraction_stable = 0, fraction_lk_at_target = 0;
  std::size_t lk_not_stable = 0;  // gain cells where (26)-(27) hold at the target but the linearisation is not stable
  std::size_t undecided = 0;      // cells (both charts) whose certificate is incomplete
  int max_collocation_points = 0;
  // At the target of both charts: the clamp active there makes them charts of the unclamped arm.
  bool clamp_active_at_target = false;
  std::string linearisation_describes = "arm";
  // The LK columns are there (two joints); false on an arm of n != 2 joints, whose charts have none.
  bool lk = true;
};
struct ChartAnalysis {
  ControllerCharts fbff, fb;  // FB+FF with its configured gamma; FB (K_ff = 0)
  AnalysisOptions options;
  Vec2 x0;
};
ChartAnalysis chart_analysis(const scenario::Setup& setup, const AnalysisOptions& options,
                             const sweep::SweepOptions& sweep = {});

// Every stationary point of P at the target, and P on a grid of the joint box for the contour plot.
struct PotentialAnalysis {
  scenario::Arrangement arrangement = scenario::Arrangement::Default;
  Vec2 theta_d, x_d;
  Vec6 k_e, v_d;
  PotentialScan scan;
  std::array<double, 2> theta2_box;    // theta2 range of the box [rad] (theta1 in [-pi, pi])
  std::vector<double> theta1, theta2;  // grid axes [rad]
  std::vector<double> P;               // on the grid, theta1 fastest [J]
};
PotentialAnalysis potential_analysis(const scenario::Setup& setup, const AnalysisOptions& options,
                                     const StopToken& stop = {});

// The same on any other arm (scenario::uses_planar_arm), in n dimensions: every stationary point of P
// at the target posture (the posture rule's) over the box of stability::scan_potential for chains.
struct ChainPotentialAnalysis {
  std::string arm;                        // its name
  std::vector<std::string> muscle_names;  // of the k_e and v_d entries
  model::JointVector<double> theta_d;     // [rad]
  Vec2 x_d;                               // [m]
  model::MuscleVector<double> k_e, v_d;   // [N]
  ChainPotentialScan scan;
};
ChainPotentialAnalysis chain_potential_analysis(const scenario::Setup& setup, const AnalysisOptions& options,
                                                const StopToken& stop = {});

// Uniqueness of P's minimum over a grid of targets: on the paper's arm for the default and the
// paper-printed muscles, on any other arm for its own (each target in the posture rule's posture).
struct PotentialMapCell {
  bool v_d_positive, hessian_pd, unique_minimum;
};
struct PotentialMap {
  std::string name;  // the arrangement ("default", "paper-printed") or the arm's name
  std::vector<ChainWorkspacePoint> targets;
  std::vector<PotentialMapCell> cells;
  double fraction_v_d_positive = 0, fraction_hessian_pd = 0, fraction_unique = 0, fraction_positive_and_unique = 0;
};
struct PotentialMapAnalysis {
  std::vector<PotentialMap> maps;  // paper's arm: default, paper-printed; another arm: its own
  double target_grid_spacing = 0;
  Vec2 x0, x_d;
};
PotentialMapAnalysis potential_map_analysis(const scenario::Setup& setup, const AnalysisOptions& options,
                                            const sweep::SweepOptions& sweep = {});

}  // namespace mskstab::stability
