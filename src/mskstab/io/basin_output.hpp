#pragma once
// Files of `mskstab basin`: basin.csv (every cell of every map), delays.csv (one row per map),
// summary.json, and the maps as PNG.
#include <filesystem>

#include <nlohmann/json.hpp>

#include "mskstab/basin/convergence.hpp"
#include "mskstab/io/output.hpp"

namespace mskstab::io {

Csv basin_csv(const basin::DelaySweep& sweep);  // the sweep's maps, then the bisection's
nlohmann::json basin_summary(const basin::BasinAnalysis& a);
nlohmann::json write_basin(const std::filesystem::path& dir, const basin::BasinAnalysis& a, const Figures& figures);

}  // namespace mskstab::io
