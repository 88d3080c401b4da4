#pragma once
// Convergence regions of the nonlinear, delayed, clamped arm (issue 12, issue 24): where the closed
// loop (17) with the controller (11)-(16) really reaches its target, found by simulation rather
// than by the linearisation (stability/roots) or the sufficient LK conditions (26)-(27).
//
// A map simulates from every start point of a Cartesian workspace grid (at rest, the configured
// elbow branch; the grid and the singular band of lk-map) to the configured target, or from the
// configured start to every target of the grid, and gives each start two answers:
//  - its verdict (Convergence), which does not depend on t_final: converged (in the band by
//    t_final, with evidence that it goes on to the target), slow (the same, but in the band only
//    after t_final), or not converged by max_horizon, and why (for a simulated start): still
//    moving, at rest elsewhere, in the band without evidence of decay, or diverged. A run that does
//    not show its verdict by t_final is run again for 2, 4, ... times as long, up to max_horizon;
//  - its status at t_final (simulation::Status), the time-limited answer "settled by t_final".
// Boundary refinement: the map starts on a grid of spacing grid_spacing and halves the spacing,
// down to min_spacing, inside cells whose corners disagree in either answer (the verdict, and, where
// they converge, whether they settled by t_final; why a start does not converge, and whether such a
// start is in the band at t_final, are not inferred: they change from one start to the next where
// the arm oscillates, and are known for simulated starts), have a corner near
// the band at t_final or settling near t_final, or whose converging corners enter the band from
// different directions (two routes to the target, e.g. either side of a saddle's stable manifold,
// along which the settling time grows without bound); and in cells cut by the edge of the
// workspace or of the singular band. The nodes of the other cells take their corners' answers
// ("inferred", without settling times). The inference is then checked on a seeded sample of the
// inferred nodes, simulated; wherever a sample node disagrees, the cells around it are refined
// further, and a new sample is drawn, until a sample finds no disagreement.
// Across delays: the share of starts that converge (and that settle by t_final) at each delay,
// and the regional delay margin (the largest T at which every start of a region converges, by
// bisection; the bisection's maps are kept).
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "mskstab/enum_names.hpp"
#include "mskstab/fields.hpp"
#include "mskstab/scenario/setup.hpp"
#include "mskstab/simulation/simulator.hpp"
#include "mskstab/stability/clamped_target.hpp"
#include "mskstab/stability/roots.hpp"
#include "mskstab/sweep/sweep.hpp"

namespace mskstab::basin {

enum class Over { Starts, Targets };
enum class GainAxes { KpKv, KpGamma };

// The [basin] keys.
struct BasinOptions {
  Over over = Over::Starts;          // a map over start points (to scenario.x_d) or over targets (from scenario.x0)
  double grid_spacing = 0.02;        // first grid of the map [m]
  double min_spacing = 0.005;        // refinement down to this spacing; grid_spacing / min_spacing = 2^k [m]
  double singular_band = 0.05;       // skip points with |sin theta2| below this (as analysis.singular_band)
  double tolerance = 1e-5;           // dopri5 absolute and relative tolerance of every run of a map
  double t_final = 5.0;              // horizon of the status "settled by t_final" [s]
  double max_horizon = 40.0;         // runs without a verdict at t_final are run again up to this [s], >= t_final
  double late_fraction = 0.2;        // refine around corners settling within this fraction of t_final of t_final
  double entry_angle = 45;           // refine where converging corners enter the band this far apart [deg]
  int check_samples = 200;           // inferred nodes simulated per round of the inference check; 0 = no check
  int check_seed = 1;                // seed of the check's samples
  Range delay_range{0.1, 1.2};       // delays of the sweep [s]
  int delay_points = 12;             // delays in delay_range; 0 = only controller.delay
  double margin_resolution = 0.005;  // bisection resolution of the regional delay margin [s]
  double region_radius = 0;          // region of the regional margin: disc around the target; 0 = whole grid [m]
  // The gain map (the nonlinear counterpart of `chart`): a start-point map at every gain pair.
  int gain_points = 0;  // points per gain axis; 0 = no gain map
  GainAxes gain_axes = GainAxes::KpKv;
  double gain_grid_spacing = 0.04;  // start grid of each map of the gain map (not refined) [m]
  Range kp_range{2, 100};           // [N/m]
  Range kv_range{0.5, 20};          // [N s/m]
  Range gamma_range{20, 400};       // [N]

  void validate() const;  // messages name the basin.* key
  int levels() const;     // k with grid_spacing = 2^k min_spacing
  std::vector<double> delays(double configured) const;
  // The most maps a delay sweep keeps: one per delay, and the bisection's (for the memory check).
  int kept_maps() const;
  // The horizons of a start's runs: t_final, 2 t_final, 4 t_final, ..., max_horizon.
  std::vector<double> horizons() const;
  template <class A>
  void describe(A& a) {
    a.choice("over", over,
             {"", {}, "\"starts\" (every start to scenario.x_d) or \"targets\" (scenario.x0 to every target)"});
    a.number("grid_spacing", grid_spacing, {"m", positive(), "first Cartesian grid of the map"});
    a.number("min_spacing", min_spacing,
             {"m", positive().with_note("grid_spacing / min_spacing a power of 2, <= 1024"),
              "cells that need it are halved down to this spacing; = grid_spacing: no refinement"});
    a.number("singular_band", singular_band, {"", open(0, 1), "skip grid points with |sin theta2| below this"});
    a.number("tolerance", tolerance,
             {"", closed(1e-12, 1e-3), "dopri5 absolute and relative tolerance of the map's runs"});
    a.number("t_final", t_final,
             {"s", open_closed(0, 1000), "horizon of the status \"settled by t_final\" (as scenario.t_final)"});
    a.number("max_horizon", max_horizon,
             {"s", open_closed(0, 10000).with_note("and >= t_final"),
              "a start without a verdict at t_final is run again for 2, 4, ... t_final, up to this"});
    a.number("late_fraction", late_fraction,
             {"", closed(0, 1), "refine cells with a corner settling within this fraction of t_final of t_final"});
    a.number("entry_angle", entry_angle,
             {"deg", closed(0, 180), "refine cells whose converging corners enter the band this far apart"});
    a.integer("check_samples", check_samples,
              {"", closed(0, 1e6), "inferred nodes simulated per round of the inference check; 0 = no check"});
    a.integer("check_seed", check_seed, {"", closed(0, 2147483647), "seed of the inference check's samples"});
    a.range("delay_range", delay_range, {"s", non_negative(), "delays of the delay sweep"});
    a.integer("delay_points", delay_points,
              {"", closed(0, 1000), "delays evenly spaced in delay_range; 0 = only controller.delay"});
    a.number("margin_resolution", margin_resolution,
             {"s", closed(1e-6, 1000).with_note("each halving is a whole map"),
              "bisection resolution of the regional delay margin"});
    a.number("region_radius", region_radius,
             {"m", non_negative(), "the regional margin's region: disc of this radius around the target; 0 = all"});
    a.integer("gain_points", gain_points,
              {"", closed(0, 101), "points per axis of the gain map (share of starts that converge); 0 = none"});
    a.choice("gain_axes", gain_axes,
             {"", {}, "\"kp-kv\" (Kp = kp I, Kv = kv I) or \"kp-gamma\" (kv as configured; FB+FF only)"});
    a.number("gain_grid_spacing", gain_grid_spacing, {"m", positive(), "start grid of each map of the gain map"});
    a.range("kp_range", kp_range, {"N/m", open_closed(0, control::kMaxKp), "kp axis of the gain map"});
    a.range("kv_range", kv_range,
            {"N s/m", open_closed(0, control::kMaxKv), "kv axis of the gain map (gain_axes = \"kp-kv\")"});
    a.range("gamma_range", gamma_range,
            {"N", open_closed(0, control::kMaxForce), "gamma axis of the gain map (\"kp-gamma\")"});
  }
};

// A start's verdict, from runs up to BasinOptions::max_horizon (not from t_final alone).
enum class Convergence {
  Converged,     // in the band (settle_eps) to stay by t_final, with evidence that it goes on to the target
  Slow,          // the same, but in the band to stay only after t_final
  NotConverged,  // neither by max_horizon (why: NotConverged below, for simulated starts)
};
inline bool converges(Convergence c) { return c != Convergence::NotConverged; }

// Why a simulated start did not converge by max_horizon.
enum class NotConverged {
  None,             // it converged, or the cell was inferred
  StillMoving,      // outside the band and moving: oscillating, or slower than max_horizon
  AtRestElsewhere,  // outside the band and at rest: another equilibrium, or held by the clamp
  InBand,           // in the band, but neither kind of evidence shows it decaying (undecided)
  Diverged,         // a joint-speed or step limit ended a run
};

// Why a start in the band is taken to converge.
enum class Evidence {
  None,
  LocalDecay,  // in the band for at least one delay before the run's end, at a target whose local decay
               // is shown (LocalDecay::available): the linearisation's, or the clamped arm's
  DeepInBand,  // the run's end lies within kDeepFraction of the band: it went on towards the target
};
// A run whose final error is below this fraction of settle_eps went on to the target (DeepInBand).
inline constexpr double kDeepFraction = 0.01;
// A run outside the band whose end point moved less than this fraction of its error over its last
// half second is at rest (AtRestElsewhere).
inline constexpr double kRestFraction = 1e-3;

// What one run of a start shows, for its verdict (from simulation::Outcome).
struct RunFacts {
  simulation::Status status = simulation::Status::NotSettled;
  std::optional<double> settling_time;  // t_s(settle_eps) [s]
  double final_error = 0;               // [m]
  double path_last_half_second = 0;     // [m]
};
// The verdict of a start from its run to `horizon` (the last horizon of BasinOptions::horizons()
// when `last`); empty when a longer run must decide. `local`: the evidence LocalDecay applies at the
// start's target (LocalDecay::available); `delay` is the controller's.
struct Verdict {
  Convergence convergence = Convergence::NotConverged;
  Evidence evidence = Evidence::None;
  NotConverged why = NotConverged::None;
  bool operator==(const Verdict&) const = default;
};
std::optional<Verdict> verdict(const RunFacts& run, double horizon, bool last, bool local, double delay, double t_final,
                               double settle_eps);

// One node of a map: a start (or a target) and the outcome of its runs.
struct Cell {
  Vec2 x = Vec2::Zero();  // the start end point (over starts) or the target (over targets) [m]
  Convergence convergence = Convergence::NotConverged;
  Evidence evidence = Evidence::None;
  NotConverged why = NotConverged::None;  // simulated cells only
  // At t_final; an inferred cell is Settled or NotSettled (a diverged run has not settled either),
  // and only where it converges: where the arm oscillates, a start that does not converge may be in
  // the band at t_final by chance, which its neighbours do not tell (status_known = false).
  simulation::Status status = simulation::Status::NotSettled;
  bool status_known = true;
  bool simulated = false;               // false: inferred from the corners of a uniform cell (no times then)
  bool checked = false;                 // simulated as a sample of the inference check
  double horizon = 0;                   // the run the verdict comes from ends here (t_final, 2 t_final, ...) [s]
  std::optional<double> settling_time;  // t_s(settle_eps) of that run; > t_final when slow [s]
  // Of the run to t_final:
  std::optional<double> settling_time_1mm, settling_time_5mm;           // [s]
  double peak_tension = 0, clamp_active_fraction = 0, final_error = 0;  // [N], [1], [m]
  double max_error_last_half_second = 0;                                // max |x - x_d| over [t_f - 0.5, t_f] [m]
  Vec2 entry = Vec2::Zero();  // x - x_d where the verdict's run last enters the band (refinement) [m]
  bool lk = false;            // (26) and (27) hold at this configuration (B1 = I) with the map's gains and delay
};

struct StatusCounts {
  std::size_t settled = 0, not_settled = 0, diverged = 0;
  std::size_t unknown = 0;  // inferred cells that do not converge (Cell::status_known)
  std::size_t total() const { return settled + not_settled + diverged + unknown; }
};
struct ConvergenceCounts {
  std::size_t converged = 0, slow = 0, not_converged = 0;  // every cell
  // The simulated cells that did not converge, by why.
  std::size_t still_moving = 0, at_rest_elsewhere = 0, in_band = 0, diverged = 0;
  std::size_t total() const { return converged + slow + not_converged; }
  std::size_t converging() const { return converged + slow; }
  void add(const Cell& c);
};

struct Quantiles {
  double q10, median, q90, max;
};

// What the linearisation at a target says, for the evidence LocalDecay. Where no clamp acts at the
// target, the linearisation (stability/linearization.hpp) must be certified stable; where the clamp
// acts there (FB: every tension zero at x_d), the linearisation is the unclamped arm's and the
// clamped arm's own first-order picture decides instead: its mean-gain linearisation stable and the
// small-gain test passed (stability/clamped_target.hpp).
struct LocalDecay {
  bool available = false;
  bool clamp_at_target = false;                                  // some v_d_i at an end of the clamp interval
  stability::Verdict linear = stability::Verdict::Undecided;     // the (unclamped) linearisation at the map's delay
  double spectral_abscissa = 0;                                  // of the linearisation [1/s]; NaN when undecided
  stability::Verdict mean_gain = stability::Verdict::Undecided;  // clamp at the target: the mean-gain linearisation
  double small_gain_product = 0;  // clamp at the target: gamma ||G||_inf (< 1 passes); NaN when not computed
};

// The inference check of a map: rounds of `samples` inferred nodes each, simulated.
struct InferenceCheck {
  std::size_t rounds = 0;         // rounds drawn (the last one found no disagreement, unless nothing was left)
  std::size_t samples = 0;        // nodes simulated by the check, over all rounds
  std::size_t disagreements = 0;  // sample nodes whose inferred answers were wrong, over all rounds
  std::size_t last_samples = 0;   // nodes of the last round, which found no disagreement
  // One-sided 95 % upper bound on the share of wrong inferred nodes after the last round (the rule of
  // three, 3 / last_samples); 1 without a check (check_samples = 0) while nodes are inferred; 0 when none is.
  double error_bound = 0;
};

// A convergence map at one delay.
struct Map {
  Over over = Over::Starts;
  double delay = 0;                     // T [s]
  Vec2 fixed_end = Vec2::Zero();        // the target (over starts) or the start (over targets) [m]
  bool lk_defined = false;              // the LK column means something (a feedback controller, T > 0)
  double spacing = 0;                   // of the finest grid [m]
  double t_final = 0, max_horizon = 0;  // [s]
  std::vector<Cell> cells;              // every node of the finest grid in the workspace, y then x ascending
  ConvergenceCounts counts;             // verdicts over all cells
  StatusCounts settled_by_t_final;      // statuses at t_final over all cells
  std::size_t simulations = 0;          // nodes simulated (cells with simulated = true)
  std::size_t runs = 0;                 // runs done: every horizon of every simulated node
  std::size_t inferred = 0;             // cells with simulated = false
  InferenceCheck check;
  LocalDecay local;                  // over starts; over targets each target has its own
  std::size_t excluded_targets = 0;  // over targets: grid points without a controller (v_d <= 0 there)
  // Distance from the fixed end to the nearest cell that does not converge / does not settle by
  // t_final; empty: every cell does [m].
  std::optional<double> all_converge_radius, all_settled_radius;
  std::optional<Quantiles> settling_time_1mm, peak_tension;  // over the settled nodes of the first (grid_spacing) grid
  std::size_t clamp_active_not_converging = 0;    // simulated cells that do not converge and had the clamp act
  double wall_time = 0;                           // of the map, its longer runs and its inference check included [s]
  bool all_converge_within(double radius) const;  // every cell with |x - fixed_end| <= radius (0: all) converges
  bool all_converge() const { return counts.converging() == counts.total(); }
};

// A map of `setup` (its controller, gains, delay, target or start) with the options' grid; `roots`
// certifies the linearisation at the target for the evidence LocalDecay. Throws InputError naming
// the key when the grid has no point.
Map convergence_map(const scenario::Setup& setup, const BasinOptions& options, const stability::RootOptions& roots = {},
                    const sweep::SweepOptions& sweep = {});

// The outcome of one cell's run alone, on the setup's arm (as the map runs it): the setup with the
// cell's start or target, at rest, with the map's dopri5 tolerance, run for `horizon` (0:
// options.t_final).
simulation::Outcome cell_outcome(const scenario::Setup& setup, const BasinOptions& options, const Vec2& x,
                                 double horizon = 0);
// The same run's scenario on the paper's arm (for a BatchSimulator of one's own).
simulation::Scenario cell_scenario(const scenario::Setup& setup, const BasinOptions& options, const Vec2& x,
                                   double horizon = 0);

// Maps at each delay of the options, and the regional delay margin.
struct DelaySweep {
  std::vector<Map> maps;       // by increasing delay
  std::vector<Map> bisection;  // the bisection's maps, in the order they were made
  double region_radius = 0;    // 0: the whole grid [m]
  // The largest T at which every cell of the region converges: bisected, to margin_resolution,
  // between the largest delay of the sweep at which all converge and the next delay of the sweep.
  // Empty when no delay of the sweep has all converge, or when the sweep has one delay (`swept`
  // false); a lower bound only (`margin_is_lower_bound`) when the largest does. `non_monotone`: some
  // smaller delay of the sweep has a cell that does not converge.
  std::optional<double> regional_delay_margin;
  bool swept = false;  // more than one delay: a margin was looked for
  bool margin_is_lower_bound = false;
  bool non_monotone = false;
  std::optional<std::size_t> first_failure_above;  // index in maps of the delay that ends the margin
  double margin_resolution = 0;
  std::size_t bisection_simulations = 0;
  double sweep_time = 0, bisection_time = 0;  // wall time of the sweep's maps and of the bisection's [s]
  // The map that ends the margin (maps[first_failure_above]), or without a margin the first map
  // with a cell of the region that does not converge; null when every map has all converge.
  const Map* ending_map() const;
};
DelaySweep delay_sweep(const scenario::Setup& setup, const BasinOptions& options,
                       const stability::RootOptions& roots = {}, const sweep::SweepOptions& sweep = {});

// Simulations the refinement saved: (fine-grid nodes - simulated nodes) / fine-grid nodes.
double refinement_saving(const Map& map);

// A start-point map at every gain pair of a (kp, kv) or (kp, gamma) grid at the configured delay,
// beside the certified verdict of the linearisation at the target and the LK conditions there.
struct GainCell {
  double kp = 0, second = 0;  // kp [N/m] and kv [N s/m] or gamma [N]
  ConvergenceCounts counts;
  StatusCounts settled_by_t_final;
  std::optional<double> all_converge_radius;  // [m]
  std::size_t simulations = 0;
  stability::Verdict linear = stability::Verdict::Undecided;
  double spectral_abscissa = 0;   // [1/s]; NaN when undecided
  bool lk_target = false;         // (26) and (27) at the target
  bool controller_exists = true;  // false: v_d <= 0 at the target with this gamma (no runs)
};
struct GainMap {
  GainAxes axes = GainAxes::KpKv;
  double delay = 0;
  double grid_spacing = 0;
  bool lk_defined = false;           // lk_target means something (T > 0; two joints: J invertible)
  std::vector<double> kps, seconds;  // axes; cells kp fastest
  std::vector<GainCell> cells;
  std::size_t simulations = 0, runs = 0;
};
GainMap gain_map(const scenario::Setup& setup, const BasinOptions& options, const stability::RootOptions& roots,
                 const sweep::SweepOptions& sweep = {});

// How the gain map's three answers compare: gain pairs with a controller, where every start
// converges, where the linearisation is certified stable, where (26)-(27) hold at the target, and
// the two disagreements (all converge where LK fails; certified stable where some start does not).
struct GainTally {
  std::size_t with_controller = 0, all_converge = 0, linear_stable = 0, lk_target = 0;
  std::size_t all_converge_where_lk_fails = 0, stable_where_some_fail = 0;
};
GainTally tally(const GainMap& map);

// The whole analysis of `mskstab basin`: the delay sweep of the configured controller, with what it
// was run with.
struct BasinAnalysis {
  std::string arm = "paper";  // the arm's name
  bool chain = false;         // run as a chain (model/planar_arm.hpp), not by the paper arm's closed forms
  bool lk_derived = true;     // (26)-(27) are derived on it (task space, J invertible: two joints)
  control::ControllerKind kind = control::ControllerKind::FbFf;
  control::Gains gains;  // feedback gains of the controller (FB+FF or FB)
  double gamma = 0;      // feedforward gain (FB+FF, FF) [N]
  Vec2 x0 = Vec2::Zero(), x_d = Vec2::Zero();
  double delay = 0;  // controller.delay, the one map's delay when basin.delay_points = 0 [s]
  double t_final = 0, settle_eps = 0;
  BasinOptions options;
  DelaySweep sweep;
  std::optional<GainMap> gains_map;  // when options.gain_points > 0
  std::size_t simulations = 0;       // all nodes simulated, the bisection's and the gain map's included
  std::size_t runs = 0;              // all runs (every horizon of every simulated node)
  double sweep_time = 0;             // of the delay sweep's maps [s]
  double bisection_time = 0;         // of the bisection's maps [s]
  double gain_map_time = 0;          // [s]
  double wall_time = 0;              // all of it [s]
};
BasinAnalysis basin_analysis(const scenario::Setup& setup, const BasinOptions& options,
                             const stability::RootOptions& roots, const sweep::SweepOptions& sweep = {});

}  // namespace mskstab::basin

MSKSTAB_ENUM_NAMES(mskstab::basin::Over, {mskstab::basin::Over::Starts, "starts"},
                   {mskstab::basin::Over::Targets, "targets"});
MSKSTAB_ENUM_NAMES(mskstab::basin::GainAxes, {mskstab::basin::GainAxes::KpKv, "kp-kv"},
                   {mskstab::basin::GainAxes::KpGamma, "kp-gamma"});
MSKSTAB_ENUM_NAMES(mskstab::basin::Convergence, {mskstab::basin::Convergence::Converged, "converged"},
                   {mskstab::basin::Convergence::Slow, "slow"},
                   {mskstab::basin::Convergence::NotConverged, "not_converged"});
MSKSTAB_ENUM_NAMES(mskstab::basin::NotConverged, {mskstab::basin::NotConverged::None, ""},
                   {mskstab::basin::NotConverged::StillMoving, "still_moving"},
                   {mskstab::basin::NotConverged::AtRestElsewhere, "at_rest_elsewhere"},
                   {mskstab::basin::NotConverged::InBand, "in_band_without_evidence"},
                   {mskstab::basin::NotConverged::Diverged, "diverged"});
MSKSTAB_ENUM_NAMES(mskstab::basin::Evidence, {mskstab::basin::Evidence::None, "none"},
                   {mskstab::basin::Evidence::LocalDecay, "local_decay"},
                   {mskstab::basin::Evidence::DeepInBand, "deep_in_band"});
