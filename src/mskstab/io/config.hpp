#pragma once
// The configuration file (TOML): arm, muscles, controller, scenario, solver. The built-in default
// is the paper's (Tables I-IV); configs/paper.toml ships the same values with every key documented.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "mskstab/control/controller.hpp"
#include "mskstab/model/arm_model.hpp"
#include "mskstab/simulation/simulator.hpp"
#include "mskstab/stability/maps.hpp"
#include "mskstab/design/options.hpp"


namespace mskstab::io {

struct MuscleConfig {
  std::string arrangement = "default";  // "default" | "paper-printed" | "custom"
  model::MuscleTable table;             // Table II [m] (default and paper-printed)
  std::optional<std::array<model::MuscleAttachment, 6>> custom;  // [[muscles.custom]], six entries
};

struct ScenarioConfig {
  Vec2 x0{0.2, 0.4};     // start end point (Table III) [m]
  Vec2 x_d{-0.2, 0.2};   // target end point (Table III) [m]
  double t_final = 2.5;  // simulated time [s], > 0
  model::Branch branch = model::Branch::Up;  // elbow branch of both ends
};

struct Config {
  model::ArmParameters arm;
  MuscleConfig muscles;
  control::ControllerOptions controller;
  ScenarioConfig scenario;
  simulation::SimulationOptions solver;
  stability::AnalysisOptions analysis;
  design::TuningOptions design;
  design::ForceDesignOptions force;

  void validate() const;  // every rule, each message naming its key
};

// The paper's configuration (identical to a default-constructed Config).
Config paper_config();

// Reads the file (or the built-in default when empty), applies `key=value` overrides in order, and
// validates. Throws InputError with a message naming the key, the value and the rule.
Config load_config(const std::optional<std::filesystem::path>& file, const std::vector<std::string>& overrides = {});
Config config_from_toml_string(const std::string& text, const std::vector<std::string>& overrides = {},
                               const std::string& source = "<string>");

// `config` with `key=value` overrides applied exactly as on the command line (through TOML), validated.
Config with_overrides(const Config& config, const std::vector<std::string>& overrides);

// The resolved configuration as TOML text and as JSON (for summaries).
std::string to_toml_string(const Config& config);
nlohmann::json to_json(const Config& config);

model::ArmModel build_model(const Config& config);
// Model, controller (resolved at x_d), start configuration and solver options. Throws InputError
// for an unreachable start or target, a rank-deficient W or a non-positive v_d.
simulation::Scenario build_scenario(const Config& config);

// The directory of the shipped configuration files.
std::filesystem::path shipped_config_dir();

}  // namespace mskstab::io
