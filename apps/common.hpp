#pragma once
// What every subcommand shares: --config FILE and repeatable --set key=value, an output directory,
// figures, threads and progress.
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "mskstab/io/config.hpp"
#include "mskstab/io/output.hpp"
#include "mskstab/sweep/checkpoint.hpp"
#include "mskstab/sweep/sweep.hpp"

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

// What a run computes: the version, the command, the options that change what it computes or
// where it writes (one "name: value" line each), and the resolved configuration as TOML. A
// checkpoint's manifest records it; the processes of an MPI run agree on it.
inline std::string run_identity(const std::string& command, const io::Config& c, const std::string& options = {}) {
  return fmt::format("mskstab {}\ncommand: {}\n{}{}", io::version(), command, options, io::to_toml_string(c));
}

// Before any work: every process of an MPI run runs the same command with the same configuration
// and options (sweep::agree; a mismatch, or a process that failed before this point, ends every
// process with exit 2). Alone, it does nothing.
inline void agree(const std::string& command, const io::Config& c, const std::string& options = {}) {
  sweep::agree(run_identity(command, c, options));
}

// A long command's sweeps are checkpointed beside its output directory (<out>.checkpoint): the
// finished chunks are written about every --checkpoint-every seconds and when the run is stopped
// (SIGTERM, SIGINT); --resume continues from them. The checkpoint is deleted once the output is
// committed.
struct ResumeOptions {
  bool resume = false;
  double every = 60;

  void add_to(CLI::App& cmd) {
    cmd.add_flag("--resume", resume,
                 "Continue a stopped or killed run from <out>.checkpoint (the same command and configuration); "
                 "without a checkpoint, start from the beginning");
    cmd.add_option("--checkpoint-every", every, "Seconds between checkpoint writes of finished work (0 = every chunk)")
        ->capture_default_str();
  }
  // Runs `body` (which computes, writes and commits into `out`) with the run's checkpoint active.
  void run(const std::string& command, const io::Config& c, const std::filesystem::path& out,
           const std::function<void()>& body) const {
    sweep::CheckpointOptions o;
    o.dir = io::sibling_path(io::output_path(out), ".checkpoint");  // fits beside any --out that fits
    o.identity = run_identity(command, c);
    o.interval = every;
    o.resume = resume;
    sweep::Checkpoint cp(o);
    const sweep::CheckpointScope scope(&cp);
    try {
      body();
    } catch (...) {
      cp.write_pending();
      if (sweep::is_root() && cp.kept())
        fmt::print(stderr, "{}: the finished work is kept in {}; run the same command with --resume to continue\n",
                   command, o.dir.string());
      throw;
    }
    cp.finished();
  }
};

// Where and how a command writes its results.
struct RunOptions {
  std::filesystem::path dir;                         // output directory
  bool figures = true;                               // draw the PNG figures
  sweep::SweepOptions sweep;                         // threads and progress of sweeps
  std::function<void(const std::string&)> progress;  // one line at a time, for long work
};

void add_inspect(CLI::App& app);
void add_simulate(CLI::App& app);
void add_study(CLI::App& app);
void add_config(CLI::App& app);
void add_runs(CLI::App& app);  // analysis and design commands

}  // namespace mskstab::app
