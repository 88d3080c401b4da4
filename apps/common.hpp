#pragma once
// Options every subcommand shares: --config FILE and repeatable --set key=value.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "mskstab/io/config.hpp"

namespace mskstab::app {

struct ConfigOptions {
  std::string file;
  std::vector<std::string> overrides;

  void add_to(CLI::App& cmd) {
    cmd.add_option("--config", file, "TOML configuration file (default: the paper's, as in configs/paper.toml)");
    cmd.add_option("--set", overrides, "Override one key, e.g. --set controller.delay=0.2 (repeatable)")
        ->take_all()
        ->allow_extra_args(false);
  }
  io::Config load() const {
    return io::load_config(file.empty() ? std::nullopt : std::optional<std::filesystem::path>(file), overrides);
  }
};

void add_inspect(CLI::App& app);
void add_simulate(CLI::App& app);
void add_study(CLI::App& app);
void add_runs(CLI::App& app);  // analysis and design commands

}  // namespace mskstab::app
