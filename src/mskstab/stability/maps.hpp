#pragma once
// Maps over the workspace and over gain planes, all evaluated with the sweep engine.
#include <array>
#include <functional>
#include <optional>
#include <vector>

#include "mskstab/control/controller.hpp"
#include "mskstab/fields.hpp"
#include "mskstab/stability/linearization.hpp"
#include "mskstab/stability/lk_conditions.hpp"
#include "mskstab/stability/potential_scan.hpp"
#include "mskstab/stability/roots.hpp"
#include "mskstab/sweep/sweep.hpp"

namespace mskstab::stability {

// Options of the analyses ([analysis] in the configuration).
struct AnalysisOptions {
  double grid_spacing = 0.005;  // Cartesian workspace grid [m], > 0
  double singular_band = 0.05;  // skip points with |sin theta2| below this, in (0, 1)
  double b1_radius = 0.0;       // joint-space radius of delayed configurations for B1 [rad]; 0: B1 = I
  RootOptions roots;            // collocation size and number of roots
  double margin_t_max = 3.0;    // delays scanned for stability switches [s], > 0
  // Gain-plane charts (Kp = kp I, Kv = kv I) and delay charts.
  Range kp_range{1.0, 200.0};         // [N/m], 0 < min < max
  Range kv_range{0.5, 40.0};          // [N s/m], 0 < min < max
  Range delay_range{0.01, 1.0};       // T [s], 0 < min < max
  int chart_points = 101;             // points per chart axis, >= 2
  double target_grid_spacing = 0.02;  // grid of targets of the potential uniqueness map [m], > 0
  PotentialScanOptions potential;     // Newton starts and box of the potential scan
  void validate() const;
  template <class A>
  void describe(A& a) {
    a.number("grid_spacing", grid_spacing, {"m", positive(), "Cartesian workspace grid of the LK map"});
    a.number("singular_band", singular_band, {"", open(0, 1), "skip workspace points with |sin theta2| below this"});
    a.number("b1_radius", b1_radius,
             {"rad", non_negative(), "B1 of (21) at delayed configurations within this joint distance; 0 = B1 = I"});
    a.number("margin_t_max", margin_t_max, {"s", positive(), "delays scanned for stability switches"});
    a.range("kp_range", kp_range, {"N/m", open_closed(0, control::kMaxKp), "kp axis of the gain charts, Kp = kp I"});
    a.range("kv_range", kv_range, {"N s/m", open_closed(0, control::kMaxKv), "kv axis of the gain charts, Kv = kv I"});
    a.range("delay_range", delay_range, {"s", positive(), "T axis of the delay charts"});
    a.integer("chart_points", chart_points, {"", closed(2, 2001), "points per chart axis"});
    a.number("target_grid_spacing", target_grid_spacing,
             {"m", positive(), "grid of targets of the potential uniqueness map"});
    a.table("roots", "characteristic roots (mskstab roots, chart, and the tuner's stability constraint)",
            [&](auto& t) { roots.describe(t); });
    a.table("potential", "the potential scan (mskstab potential, potential-map)",
            [&](auto& t) { potential.describe(t); });
  }
};

struct WorkspacePoint {
  Vec2 x, theta;
};

// The Cartesian grid over the reachable annulus on one branch, without the singular band.
std::vector<WorkspacePoint> workspace_grid(const model::ArmParameters& arm, double spacing, double singular_band,
                                           model::Branch branch);
// A point of the grid of an arm of n joints: its end point and the posture reaching it.
struct ChainWorkspacePoint {
  Vec2 x;
  model::JointVector<double> theta;
};
// The same grid for an arm of n >= 2 joints of model/planar_arm.hpp (its end point on link n): the
// annulus the end point reaches (chain_reach), each point's posture from `posture` (the posture rule
// with the setup's branch; a point it cannot reach is left out), without the singular band: for two
// joints |det J| < singular_band L1 L2, L2 the end point's distance from joint 2 (|sin| of the elbow,
// as above); for n joints sqrt(det J J^T) < singular_band l_a l_b, l_a and l_b the two longest of
// the links' lengths (the last one's to the end point), which is the same measure for n = 2.
std::vector<ChainWorkspacePoint> workspace_grid_n(
    const model::PlanarArm& arm, double spacing, double singular_band,
    const std::function<model::JointVector<double>(const Vec2&)>& posture);
// The points with their postures as JointVectors.
std::vector<ChainWorkspacePoint> to_chain_points(const std::vector<WorkspacePoint>& grid);
// workspace_grid_n of a two-joint arm, its postures as Vec2 (for the LK conditions).
std::vector<WorkspacePoint> workspace_grid(const model::PlanarArm& arm, double spacing, double singular_band,
                                           const std::function<model::JointVector<double>(const Vec2&)>& posture);
// The radii of the annulus the end point of an arm of n >= 2 joints reaches: the sum of the links'
// lengths (the last one's to the end point), and the most the longest exceeds the others' sum (or 0).
struct Reach {
  double min = 0, max = 0;
};
Reach chain_reach(const model::PlanarArm& arm);
// The distance from the base to the end point of a two-joint arm stretched out.
double two_joint_reach(const model::PlanarArm& arm);
// A grid of at most this many cells (of the square around the reachable disc) is built.
inline constexpr double kMaxGridCells = 1e8;
// Bytes a command's tables take per cell of that square, measured (peak resident memory of the
// command over grids of 3e5 to 1.2e6 cells, less that of a tiny grid, per cell, rounded up): an LK
// map (lk-map: 480 B; chart's workspace points take less); a convergence map while it is built
// (basin, and each map of its gain map, one at a time), and each map a delay sweep keeps (basin:
// 314 B with one delay, 193 B more per further delay or bisection map, measured again with issue 24).
inline constexpr double kLkMapBytesPerCell = 500;
inline constexpr double kConvergenceMapBytesPerCell = 150;
inline constexpr double kKeptMapBytesPerCell = 200;
// Cells of the grid of `spacing` (the square around the reachable disc).
double grid_cells(const model::ArmParameters& arm, double spacing);
double grid_cells(double reach, double spacing);  // the square around the disc of radius `reach`
// The memory the tables of one grid may take [bytes]: MSKSTAB_MAX_MEMORY_GB GB from the environment
// (a number > 0), else kDefaultMaxMemoryGb.
inline constexpr double kDefaultMaxMemoryGb = 8;
double grid_memory_limit();
// Throws InputError naming `key` when `spacing` would give a larger grid, or (bytes_per_cell > 0)
// one whose tables would need more than grid_memory_limit().
void require_grid(const model::ArmParameters& arm, double spacing, std::string_view key, double bytes_per_cell = 0);
void require_grid(double reach, double spacing, std::string_view key, double bytes_per_cell = 0);

// With B1 = I and Kp = kp I, Kv = kv I, (26) holds over the whole grid iff it holds at the point of
// least lmin[Dx] + lmin[Mx] / (2T) ((27) does not depend on the point). Empty for an empty grid.
std::optional<LkPoint> worst_lk_point(const model::ArmModel& model, const std::vector<WorkspacePoint>& grid, double T);
std::optional<LkPoint> worst_lk_point(const model::PlanarArm& arm, const std::vector<WorkspacePoint>& grid, double T);

// LK conditions at every point of the grid.
std::vector<LkResult> lk_map(const model::ArmModel& model, const std::vector<WorkspacePoint>& grid,
                             const LkGains& gains, double T, double b1_radius, const sweep::SweepOptions& sweep = {});
std::vector<LkResult> lk_map(const model::PlanarArm& arm, const std::vector<WorkspacePoint>& grid, const LkGains& gains,
                             double T, double b1_radius, const sweep::SweepOptions& sweep = {});

// A chart: values on an nx x ny grid, x fastest. For gain planes x = kp, y = kv; for delay charts
// x = T, y = kp.
struct Chart {
  std::vector<double> xs, ys;
  std::vector<double>
      spectral_abscissa;                 // exact, from the certified characteristic roots; NaN where not complete [1/s]
  std::vector<Verdict> verdict;          // certified stability of the linearisation
  std::vector<int> collocation_points;   // N the certificate needed
  std::vector<unsigned char> lk_target;  // (26) and (27) hold at the target
  std::vector<unsigned char> lk_workspace;  // ... at every point of the workspace grid
  double at(std::size_t i, std::size_t j) const { return spectral_abscissa[j * xs.size() + i]; }
};

std::vector<double> linspace(double a, double b, int n);

// (26) and (27) both hold at the point.
bool lk_admissible(const LkPoint& p, const LkGains& g, double T);

// LK-admissible diagonal gains Kp = kp I, Kv = kv I (B1 = I) on the chart grid of the options,
// kp fastest: at the target, and over the workspace through its worst point (worst_lk_point).
struct LkGainGrid {
  std::array<double, 2> kp_range, kv_range;  // [N/m], [N s/m]
  std::vector<double> kps, kvs;
  std::vector<unsigned char> at_target;  // (26) and (27) hold at the target
  std::vector<unsigned char> workspace;  // ... at every point of the workspace grid
  double fraction_at_target = 0, fraction_workspace = 0;
};
LkGainGrid lk_gain_grid(const LkPoint& target, const std::optional<LkPoint>& worst, const AnalysisOptions& o, double T);

// Spectral abscissa over (kp, kv) at delay T, for the linearisation `base` at target theta_d.
// `lk` supplies the LK ingredients at the target and over the workspace (may be empty).
Chart gain_chart(const LinearDelaySystem& base, const Mat2& J, const LkPoint& target,
                 const std::vector<LkPoint>& workspace, const AnalysisOptions& o, double T,
                 const sweep::SweepOptions& sweep = {});
// Spectral abscissa over (T, kp) at fixed kv.
Chart delay_chart(const LinearDelaySystem& base, const Mat2& J, const LkPoint& target, double kv,
                  const AnalysisOptions& o, const sweep::SweepOptions& sweep = {});
// The same two charts for n joints (J the 2 x n Jacobian at the target), without the LK columns
// (lk_target and lk_workspace empty): (26)-(27) are derived for two joints only.
Chart gain_chart(const LinearDelaySystemX& base, const model::PointJacobian<double>& J, const AnalysisOptions& o,
                 double T, const sweep::SweepOptions& sweep = {});
Chart delay_chart(const LinearDelaySystemX& base, const model::PointJacobian<double>& J, double kv,
                  const AnalysisOptions& o, const sweep::SweepOptions& sweep = {});

}  // namespace mskstab::stability
