#pragma once
// Files of the stability analyses: lk-map, roots, chart, potential, potential-map.
#include <filesystem>

#include <nlohmann/json.hpp>

#include "mskstab/io/config.hpp"
#include "mskstab/io/output.hpp"
#include "mskstab/sweep/sweep.hpp"

namespace mskstab::io {

// lk_map.csv, lk_gains.csv, summary.json, heat maps. Uses the configured controller's gains
// (FB+FF unless controller.type says otherwise) and delay.
nlohmann::json write_lk_map(const Config& config, const RunOptions& run);
// roots.json for the configured controller (kind overridable by the caller through config).
nlohmann::json write_roots(const Config& config, const RunOptions& run);
// Gain and delay charts of the spectral abscissa for FB+FF (configured gamma) and FB (gamma = 0),
// with the LK boundary: chart_{gains,delay}_{fbff,fb}.csv, PNGs, summary.json.
nlohmann::json write_charts(const Config& config, const RunOptions& run);
// potential.json, potential_grid.csv and the contour plot, at the configured target.
nlohmann::json write_potential(const Config& config, const RunOptions& run);
// Uniqueness of the potential's minimum over a grid of targets, for the default and the
// paper-printed arrangements: potential_map_<arrangement>.csv, PNGs, summary.json.
nlohmann::json write_potential_map(const Config& config, const RunOptions& run);

}  // namespace mskstab::io
