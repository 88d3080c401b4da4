#pragma once
// What the simulation-based tuners share (design/tuning.cpp for constant gains,
// design/schedule_design.cpp for schedules): the penalties of rejected or diverged points, the
// penalised settling time, and the aggregation over the design scenarios.
#include <algorithm>
#include <optional>

#include "mskstab/design/options.hpp"
#include "mskstab/simulation/simulator.hpp"

namespace mskstab::design::internal {

// Penalties (in units of the criteria).
constexpr double kInvalidSettlingFactor = 3;  // rejected or diverged gains: t_s = 3 t_f
constexpr double kInvalidPeak = 1e4;          // rejected gains: peak tension [N]
constexpr double kInvalidMinTension = -1e3;   // rejected gains: least demanded tension [N]
constexpr double kUnprovenAbscissa = 10;  // rejected gains, or a stability search that cannot prove its abscissa [1/s]
constexpr double kResidualPercentCap =
    100;  // not settled: t_f (1 + min(residual / band, 100) / 100), a slope for the optimiser

// The band the tuners settle into: settle_eps shrunk by settle_margin, so that a trajectory grazing
// the band's edge (where t_s jumps) is not chosen on the strength of the tuner's integration error.
inline double settling_band(const TuningOptions& o) { return o.settle_eps * (1 - o.settle_margin); }

// The settling time the optimiser sees: t_s(band) when the run settles; t_f plus the residual error
// (a slope) when it does not; 3 t_f when it diverged.
inline double penalised_settling_time(const std::optional<double>& ts, const simulation::Outcome& out, double band,
                                      double t_final) {
  if (out.status == simulation::Status::Diverged) return kInvalidSettlingFactor * t_final;
  return ts ? *ts : t_final * (1 + std::min(out.max_error_last_half_second / band, kResidualPercentCap) / 100);
}

// Worst-case (or mean: summed here, divided by the count after) aggregation of one criterion over
// the scenarios.
inline void aggregate(double& acc, double v, bool larger_is_worse, bool first, Aggregate how) {
  if (first)
    acc = v;
  else if (how == Aggregate::Worst)
    acc = larger_is_worse ? std::max(acc, v) : std::min(acc, v);
  else
    acc += v;
}

}  // namespace mskstab::design::internal
