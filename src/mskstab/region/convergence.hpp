#pragma once
// Convergence regions of the nonlinear, delayed, clamped arm (issue 12): where the closed loop (17)
// with the controller (11)-(16) really reaches its target, found by simulation rather than by the
// linearisation (stability/roots) or the sufficient LK conditions (26)-(27).
//
// A map simulates from every start point of a Cartesian workspace grid (at rest, the configured
// elbow branch; the grid and the singular band of lk-map) to the configured target, or from the
// configured start to every target of the grid, and classifies each run (settled, not_settled,
// diverged; simulation::Outcome). Boundary refinement: the map starts on a grid of spacing
// grid_spacing and halves the spacing, down to min_spacing, only inside cells whose corners
// disagree in status (or that touch the edge of the workspace or of the singular band); the nodes
// of the other cells take the status of their corners ("inferred", without settling times), so
// that the fine grid's region is found with a fraction of its simulations.
// Across delays: the fraction of runs that settle and the all-settled radius at each delay, and
// the regional delay margin (the largest T at which every start of a region settles, by bisection).
#include <optional>
#include <vector>

#include "mskstab/enum_names.hpp"
#include "mskstab/fields.hpp"
#include "mskstab/scenario/setup.hpp"
#include "mskstab/simulation/simulator.hpp"
#include "mskstab/stability/roots.hpp"
#include "mskstab/sweep/sweep.hpp"

namespace mskstab::region {

enum class Over { Starts, Targets };
enum class GainAxes { KpKv, KpGamma };

// The [basin] keys.
struct RegionOptions {
  Over over = Over::Starts;      // a map over start points (to scenario.x_d) or over targets (from scenario.x0)
  double grid_spacing = 0.02;    // first grid of the map [m]
  double min_spacing = 0.005;    // refinement down to this spacing; grid_spacing / min_spacing = 2^k [m]
  double singular_band = 0.05;   // skip points with |sin theta2| below this (as analysis.singular_band)
  double tolerance = 1e-5;       // dopri5 absolute and relative tolerance of every run of a map
  double t_final = 5.0;          // simulated time of every run of a map [s]
  double delay_min = 0.1, delay_max = 1.2;  // delays of the sweep [s]
  int delay_points = 12;         // delays in [delay_min, delay_max]; 0 = only controller.delay
  double margin_resolution = 0.005;  // bisection resolution of the regional delay margin [s]
  double region_radius = 0;      // region of the regional margin: disc around the target; 0 = whole grid [m]
  // The gain map (the nonlinear counterpart of `chart`): a start-point map at every gain pair.
  int gain_points = 0;           // points per gain axis; 0 = no gain map
  GainAxes gain_axes = GainAxes::KpKv;
  double gain_grid_spacing = 0.04;  // start grid of each map of the gain map (not refined) [m]
  double kp_min = 2, kp_max = 100;      // [N/m]
  double kv_min = 0.5, kv_max = 20;     // [N s/m]
  double gamma_min = 20, gamma_max = 400;  // [N]

  void validate() const;  // messages name the basin.* key
  int levels() const;     // k with grid_spacing = 2^k min_spacing
  std::vector<double> delays(double configured) const;
  template <class A>
  void describe(A& a) {
    a.choice("over", over,
             {"", {}, "\"starts\" (every start to scenario.x_d) or \"targets\" (scenario.x0 to every target)"});
    a.number("grid_spacing", grid_spacing, {"m", positive(), "first Cartesian grid of the map"});
    a.number("min_spacing", min_spacing,
             {"m", positive().with_note("grid_spacing / min_spacing a power of 2, <= 1024"),
              "cells whose corners disagree are halved down to this spacing; = grid_spacing: no refinement"});
    a.number("singular_band", singular_band, {"", open(0, 1), "skip grid points with |sin theta2| below this"});
    a.number("tolerance", tolerance,
             {"", closed(1e-12, 1e-3), "dopri5 absolute and relative tolerance of the map's runs"});
    a.number("t_final", t_final,
             {"s", open_closed(0, 1000), "simulated time of every run (status at t_final, as scenario.t_final)"});
    a.range("delay_range", delay_min, delay_max, {"s", non_negative(), "delays of the delay sweep"});
    a.integer("delay_points", delay_points,
              {"", closed(0, 1000), "delays evenly spaced in delay_range; 0 = only controller.delay"});
    a.number("margin_resolution", margin_resolution,
             {"s", closed(1e-6, 1000).with_note("each halving is a whole map"),
              "bisection resolution of the regional delay margin"});
    a.number("region_radius", region_radius,
             {"m", non_negative(), "the regional margin's region: disc of this radius around the target; 0 = all"});
    a.integer("gain_points", gain_points,
              {"", closed(0, 101), "points per axis of the gain map (fraction of starts that settle); 0 = none"});
    a.choice("gain_axes", gain_axes,
             {"", {}, "\"kp-kv\" (Kp = kp I, Kv = kv I) or \"kp-gamma\" (kv as configured; FB+FF only)"});
    a.number("gain_grid_spacing", gain_grid_spacing, {"m", positive(), "start grid of each map of the gain map"});
    a.range("kp_range", kp_min, kp_max, {"N/m", open_closed(0, control::kMaxKp), "kp axis of the gain map"});
    a.range("kv_range", kv_min, kv_max,
            {"N s/m", open_closed(0, control::kMaxKv), "kv axis of the gain map (gain_axes = \"kp-kv\")"});
    a.range("gamma_range", gamma_min, gamma_max,
            {"N", open_closed(0, control::kMaxForce), "gamma axis of the gain map (\"kp-gamma\")"});
  }
};

// One node of a map: a start (or a target) and the outcome of its run.
struct Cell {
  Vec2 x = Vec2::Zero();  // the start end point (over starts) or the target (over targets) [m]
  simulation::Status status = simulation::Status::NotSettled;
  bool simulated = false;  // false: inferred from the corners of a uniform cell (no times then)
  std::optional<double> settling_time_1mm, settling_time_5mm;  // [s]
  double peak_tension = 0, clamp_active_fraction = 0, final_error = 0;  // [N], [1], [m]
  double max_error_last_half_second = 0;  // max |x - x_d| over [t_f - 0.5, t_f] [m]
  bool lk = false;  // (26) and (27) hold at this configuration (B1 = I) with the map's gains and delay
};

struct StatusCounts {
  std::size_t settled = 0, not_settled = 0, diverged = 0;
  std::size_t total() const { return settled + not_settled + diverged; }
};

struct Quantiles {
  double q10, median, q90, max;
};

// A convergence map at one delay.
struct Map {
  Over over = Over::Starts;
  double delay = 0;     // T [s]
  Vec2 fixed_end = Vec2::Zero();  // the target (over starts) or the start (over targets) [m]
  bool lk_defined = false;        // the LK column means something (a feedback controller, T > 0)
  double spacing = 0;   // of the finest grid [m]
  std::vector<Cell> cells;  // every node of the finest grid in the workspace, y then x ascending
  StatusCounts counts;      // over all cells
  std::size_t simulations = 0;  // runs done (cells with simulated = true)
  std::size_t excluded_targets = 0;  // over targets: grid points without a controller (v_d <= 0 there)
  std::optional<double> all_settled_radius;  // distance from the fixed end to the nearest cell that did not settle; empty: all settled [m]
  std::optional<Quantiles> settling_time_1mm, peak_tension;  // over the settled nodes of the first (grid_spacing) grid
  bool all_settle_within(double radius) const;  // every cell with |x - fixed_end| <= radius (0: all) settled
};

// A map of `setup` (its controller, gains, delay, target or start) with the options' grid.
// Throws InputError naming the key when the grid has no point.
Map convergence_map(const scenario::Setup& setup, const RegionOptions& options, const sweep::SweepOptions& sweep = {});

// The simulator's scenario of one cell (as the map runs it): the setup with the cell's start or
// target, at rest, with the map's dopri5 tolerance.
simulation::Scenario cell_scenario(const scenario::Setup& setup, const RegionOptions& options, const Vec2& x);

// Maps at each delay of the options, and the regional delay margin.
struct DelaySweep {
  std::vector<Map> maps;          // by increasing delay
  double region_radius = 0;       // 0: the whole grid [m]
  // The largest T at which every cell of the region settles: bisected, to margin_resolution,
  // between the largest delay of the sweep at which all settle and the next delay of the sweep.
  // Empty when no delay of the sweep has all settle; a lower bound only (`margin_is_lower_bound`)
  // when the largest does. `non_monotone`: some smaller delay of the sweep has a cell that fails.
  std::optional<double> regional_delay_margin;
  bool margin_is_lower_bound = false;
  bool non_monotone = false;
  std::optional<std::size_t> first_failure_above;  // index in maps of the delay that ends the margin
  double margin_resolution = 0;
  std::size_t bisection_simulations = 0;
  // The map that ends the margin (maps[first_failure_above]), or without a margin the first map
  // with a cell of the region that does not settle; null when every map has all settle.
  const Map* ending_map() const;
};
DelaySweep delay_sweep(const scenario::Setup& setup, const RegionOptions& options,
                       const sweep::SweepOptions& sweep = {});

// Why the runs of a map that did not settle did not: they diverged (joint speed or step limit),
// came to rest away from the target (final error above 10 settle_eps and moving less than
// settle_eps over the last 0.5 s: another equilibrium, e.g. a minimum of P or the clamp holding
// the arm), or were still moving at t_f (oscillation, or convergence slower than t_f); how many
// of them had the tension clamp active at some time; and how many of those that did not diverge
// do settle when run again for kLongerHorizon t_f (the horizon, not the dynamics, failed them).
inline constexpr double kLongerHorizon = 4;
struct FailureCauses {
  double delay = 0;  // of the map [s]
  std::size_t runs = 0, diverged = 0, at_rest_elsewhere = 0, still_moving = 0, clamp_active = 0;
  double longer_t_final = 0;     // kLongerHorizon t_final [s]
  std::size_t settle_later = 0;  // settled by longer_t_final
};
// `setup` and `options` are the map's (its delay is the map's own).
FailureCauses failure_causes(const Map& map, const scenario::Setup& setup, const RegionOptions& options,
                             const sweep::SweepOptions& sweep = {});

// Simulations the refinement saved: (fine-grid nodes - runs) / fine-grid nodes.
double refinement_saving(const Map& map);

// A start-point map at every gain pair of a (kp, kv) or (kp, gamma) grid at the configured delay,
// beside the certified verdict of the linearisation at the target and the LK conditions there.
struct GainCell {
  double kp = 0, second = 0;  // kp [N/m] and kv [N s/m] or gamma [N]
  StatusCounts counts;
  std::optional<double> all_settled_radius;  // [m]
  std::size_t simulations = 0;
  stability::Verdict linear = stability::Verdict::Undecided;
  double spectral_abscissa = 0;  // [1/s]; NaN when undecided
  bool lk_target = false;        // (26) and (27) at the target
  bool controller_exists = true; // false: v_d <= 0 at the target with this gamma (no runs)
};
struct GainMap {
  GainAxes axes = GainAxes::KpKv;
  double delay = 0;
  double grid_spacing = 0;
  std::vector<double> kps, seconds;  // axes; cells kp fastest
  std::vector<GainCell> cells;
  std::size_t simulations = 0;
};
GainMap gain_map(const scenario::Setup& setup, const RegionOptions& options, const stability::RootOptions& roots,
                 const sweep::SweepOptions& sweep = {});

// How the gain map's three answers compare: gain pairs with a controller, where every start
// settles, where the linearisation is certified stable, where (26)-(27) hold at the target, and the
// two disagreements (all settle where LK fails; certified stable where some start fails).
struct GainTally {
  std::size_t with_controller = 0, all_settle = 0, linear_stable = 0, lk_target = 0;
  std::size_t all_settle_where_lk_fails = 0, stable_where_some_fail = 0;
};
GainTally tally(const GainMap& map);

// The whole analysis of `mskstab basin`: the delay sweep of the configured controller, with what it
// was run with.
struct BasinAnalysis {
  control::ControllerKind kind = control::ControllerKind::FbFf;
  control::Gains gains;        // feedback gains of the controller (FB+FF or FB)
  double gamma = 0;            // feedforward gain (FB+FF, FF) [N]
  Vec2 x0 = Vec2::Zero(), x_d = Vec2::Zero();
  double t_final = 0, settle_eps = 0;
  RegionOptions options;
  DelaySweep sweep;
  std::optional<FailureCauses> causes;  // of the sweep's ending_map(), when there is one
  std::optional<GainMap> gains_map;  // when options.gain_points > 0
  std::size_t simulations = 0;  // all runs, the bisection's and the gain map's included
  double wall_time = 0;         // [s]
};
BasinAnalysis basin_analysis(const scenario::Setup& setup, const RegionOptions& options,
                             const stability::RootOptions& roots, const sweep::SweepOptions& sweep = {});

}  // namespace mskstab::region

MSKSTAB_ENUM_NAMES(mskstab::region::Over, {mskstab::region::Over::Starts, "starts"},
                   {mskstab::region::Over::Targets, "targets"});
MSKSTAB_ENUM_NAMES(mskstab::region::GainAxes, {mskstab::region::GainAxes::KpKv, "kp-kv"},
                   {mskstab::region::GainAxes::KpGamma, "kp-gamma"});
