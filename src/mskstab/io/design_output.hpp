#pragma once
// Files of the design commands: tune, pareto, design-force.
#include <filesystem>
#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "mskstab/io/config.hpp"

namespace mskstab::io {

struct DesignRun {
  std::filesystem::path dir;
  bool figures = true;
  std::function<void(const std::string&)> progress;  // one line at a time
};

// best.json, history.csv, convergence.png. The tuned gains are re-simulated in the adaptive mode
// (dopri5, tolerance 1e-10) for the figures reported.
nlohmann::json write_tune(const Config& config, const DesignRun& run);
// pareto.csv, pareto.png: minimum settling time subject to peak tension <= P_max over a range of
// P_max, with the paper's FB+FF and FF points.
nlohmann::json write_pareto(const Config& config, const DesignRun& run);
// design_force.json: the internal-force design against gamma [1..1].
nlohmann::json write_design_force(const Config& config, const DesignRun& run);

}  // namespace mskstab::io
