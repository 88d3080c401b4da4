#pragma once
// Files of the stability analyses (lk-map, roots, chart, potential, potential-map): each writer
// serialises one typed result into its directory and returns the summary it wrote.
#include <filesystem>

#include <nlohmann/json.hpp>

#include "mskstab/io/output.hpp"
#include "mskstab/stability/analyses.hpp"

namespace mskstab::io {

// The summaries (what summary.json, potential.json hold, without the version) are also built on
// their own, for callers that keep results in memory (the Python module).
nlohmann::json lk_map_summary(const stability::LkMapAnalysis& a);
nlohmann::json chart_summary(const stability::ChartAnalysis& a);
nlohmann::json potential_json(const stability::PotentialAnalysis& a);
nlohmann::json potential_map_summary(const stability::PotentialMapAnalysis& a);
// lk_map.csv, lk_gains.csv, summary.json, heat maps.
nlohmann::json write_lk_map(const std::filesystem::path& dir, const stability::LkMapAnalysis& a,
                            const Figures& figures);
// The LK map's points whose coordinates are multiples of `spacing` (a coarser grid of the same map).
Csv lk_map_csv(const stability::LkMapAnalysis& a, double spacing);
// roots.json.
nlohmann::json roots_json(const stability::RootsAnalysis& a);
// Its "clamped_target": the clamped arm at its target (stability/clamped_target.hpp).
nlohmann::json clamped_target_json(const stability::ClampedTarget& c);
// The one-line account of roots.json that `mskstab roots` prints (its "message"): verdict, how far
// the listed roots are certified the rightmost, the delay margin or why there is none, and what the
// linearisation describes when the clamp is active at the target.
std::string roots_message(const stability::RootsAnalysis& a);
nlohmann::json write_roots(const std::filesystem::path& dir, const stability::RootsAnalysis& a,
                           const Figures& figures = Figures(false));
// chart_{gains,delay}_{fbff,fb}.csv, PNGs, summary.json.
nlohmann::json write_chart(const std::filesystem::path& dir, const stability::ChartAnalysis& a, const Figures& figures);
// potential.json, potential_grid.csv and the contour plot.
nlohmann::json write_potential(const std::filesystem::path& dir, const stability::PotentialAnalysis& a,
                               const Figures& figures);
// potential_map_<arrangement>.csv, PNG, summary.json.
// Any other arm's scan: potential.json and stationary_points.csv (interior points and face minima, n
// angles each); no figure.
nlohmann::json chain_potential_json(const stability::ChainPotentialAnalysis& a);
nlohmann::json write_chain_potential(const std::filesystem::path& dir, const stability::ChainPotentialAnalysis& a);
nlohmann::json write_potential_map(const std::filesystem::path& dir, const stability::PotentialMapAnalysis& a,
                                   const Figures& figures);

}  // namespace mskstab::io
