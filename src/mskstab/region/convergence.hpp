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
#include "mskstab/sweep/sweep.hpp"

namespace mskstab::region {

enum class Over { Starts, Targets };

// The [basin] keys.
struct RegionOptions {
  Over over = Over::Starts;      // a map over start points (to scenario.x_d) or over targets (from scenario.x0)
  double grid_spacing = 0.02;    // first grid of the map [m]
  double min_spacing = 0.005;    // refinement down to this spacing; grid_spacing / min_spacing = 2^k [m]
  double singular_band = 0.05;   // skip points with |sin theta2| below this (as analysis.singular_band)
  double tolerance = 1e-5;       // dopri5 absolute and relative tolerance of every run of a map
  double t_final = 5.0;          // simulated time of every run of a map [s]
  double delay_min = 0.05, delay_max = 1.2;  // delays of the sweep [s]
  int delay_points = 0;          // delays in [delay_min, delay_max]; 0 = only controller.delay
  double margin_resolution = 0.005;  // bisection resolution of the regional delay margin [s]
  double region_radius = 0;      // region of the regional margin: disc around the target; 0 = whole grid [m]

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
             {"s", positive(), "bisection resolution of the regional delay margin"});
    a.number("region_radius", region_radius,
             {"m", non_negative(), "the regional margin's region: disc of this radius around the target; 0 = all"});
  }
};

// One node of a map: a start (or a target) and the outcome of its run.
struct Cell {
  Vec2 x = Vec2::Zero();  // the start end point (over starts) or the target (over targets) [m]
  simulation::Status status = simulation::Status::NotSettled;
  bool simulated = false;  // false: inferred from the corners of a uniform cell (no times then)
  std::optional<double> settling_time_1mm, settling_time_5mm;  // [s]
  double peak_tension = 0, clamp_active_fraction = 0, final_error = 0;  // [N], [1], [m]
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
  std::optional<Quantiles> settling_time_1mm, peak_tension;  // over the simulated settled cells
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
  // The largest T at which every cell of the region settles, between the largest delay of the
  // sweep at which (and below which) all settle and the next one, to margin_resolution. Empty when
  // even the smallest delay fails; lower bound only (`margin_is_lower_bound`) when none failed.
  std::optional<double> regional_delay_margin;
  bool margin_is_lower_bound = false;
  double margin_resolution = 0;
  std::size_t bisection_simulations = 0;
};
DelaySweep delay_sweep(const scenario::Setup& setup, const RegionOptions& options,
                       const sweep::SweepOptions& sweep = {});

// Simulations the refinement saved: (fine-grid nodes - runs) / fine-grid nodes.
double refinement_saving(const Map& map);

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
  std::size_t simulations = 0;  // all runs, the bisection's included
  double wall_time = 0;         // [s]
};
BasinAnalysis basin_analysis(const scenario::Setup& setup, const RegionOptions& options,
                             const sweep::SweepOptions& sweep = {});

}  // namespace mskstab::region

MSKSTAB_ENUM_NAMES(mskstab::region::Over, {mskstab::region::Over::Starts, "starts"},
                   {mskstab::region::Over::Targets, "targets"});
