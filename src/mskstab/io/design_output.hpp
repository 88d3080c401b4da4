#pragma once
// Files of the design commands (tune, pareto, design-force): each writer serialises one typed
// result and returns the summary it wrote.
#include <filesystem>

#include <nlohmann/json.hpp>

#include "mskstab/design/force_design.hpp"
#include "mskstab/design/pareto.hpp"
#include "mskstab/design/schedule_design.hpp"
#include "mskstab/design/tuning.hpp"
#include "mskstab/io/config.hpp"
#include "mskstab/io/output.hpp"

namespace mskstab::io {

// best.json (with the configuration for the record: `config` with the tuning's own options),
// history.csv, convergence.png.
nlohmann::json tune_json(const design::TuneResult& r);
nlohmann::json write_tune(const std::filesystem::path& dir, const design::TuneResult& r, const Config& config,
                          const Figures& figures);
// tune-schedule: best.json (its `config` runs the best schedule: controller.schedule and the final
// gains), history.csv, schedule.csv, gradient_check.csv (ipopt); convergence.png, schedule.png,
// gradient_check.png.
nlohmann::json tune_schedule_json(const design::ScheduleTuneResult& r);
nlohmann::json write_tune_schedule(const std::filesystem::path& dir, const design::ScheduleTuneResult& r,
                                   const Config& config, const Figures& figures);
// pareto.json and design_force.json as built in memory; the writers store them.
nlohmann::json pareto_json(const design::ParetoFront& f);
nlohmann::json design_force_json(const design::ForceDesignResult& r);
// pareto.csv, pareto.json, pareto.png.
nlohmann::json write_pareto(const std::filesystem::path& dir, const design::ParetoFront& f, const Figures& figures);
// design_force.json.
nlohmann::json write_design_force(const std::filesystem::path& dir, const design::ForceDesignResult& r,
                                  const Figures& figures = Figures(false));

}  // namespace mskstab::io
