#pragma once
// Files of the design commands: tune, pareto, design-force.
#include <filesystem>
#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "mskstab/io/config.hpp"
#include "mskstab/io/output.hpp"

namespace mskstab::io {

// best.json, history.csv, convergence.png. The tuned gains are re-simulated in the adaptive mode
// (dopri5, tolerance 1e-10) for the figures reported.
nlohmann::json write_tune(const Config& config, const RunOptions& run);
// pareto.csv, pareto.png: minimum settling time subject to peak tension <= P_max over a range of
// P_max, with the paper's FB+FF and FF points.
nlohmann::json write_pareto(const Config& config, const RunOptions& run);
// design_force.json: the internal-force design against gamma [1..1].
nlohmann::json write_design_force(const Config& config, const RunOptions& run);

}  // namespace mskstab::io
