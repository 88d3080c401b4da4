#pragma once
// What every subcommand shares: --config FILE and repeatable --set key=value, an output directory,
// figures, threads and progress.
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "mskstab/io/config.hpp"
#include "mskstab/io/output.hpp"
#include "mskstab/stop.hpp"
#include "mskstab/sweep/checkpoint.hpp"
#include "mskstab/sweep/sweep.hpp"

namespace mskstab::app {

// What main() makes once and every command runs in: the processes of the run (MPI's, or this
// process alone) and the request to stop that SIGINT and SIGTERM set. The commands pass it on to
// the library in each analysis's run context (sweep::RunContext); the library keeps none.
struct Process {
  const sweep::Group* group = &sweep::alone();
  StopSource stop;
  bool agreed = false;  // this process took part in the agreement (agree or agree_failed)

  sweep::RunContext context() const { return {stop.token(), group, nullptr}; }
  bool writes() const { return group->rank() == 0; }  // process 0 writes the outputs and the messages
};

// --no-figures, --format and --dpi: the figures of a command run in `context`, drawn when asked for by
// the process that writes, stopped with the run, by the installed plots.py or else this build's
// scripts/plots.py (CMakeLists.txt).
struct FigureOptions {
  bool none = false;
  std::string formats = "png";
  int dpi = 130;

  void add_to(CLI::App& cmd) {
    cmd.add_flag("--no-figures", none, "Skip the figures");
    cmd.add_option("--format", formats, "Figure formats, comma-separated: png, pdf, svg (e.g. png,pdf)")
        ->capture_default_str();
    cmd.add_option("--dpi", dpi, "Resolution of the PNG figures [dots per inch]")->capture_default_str();
  }
  // The figures; checked before any work (exit 2 on a bad --format or --dpi).
  io::Figures make(const sweep::RunContext& context) const {
    io::Figures f(!none && context.writes(), context.stop);
    f.formats = io::split_formats(formats);
    f.dpi = dpi;
    f.validate();
    // Installed: <prefix>/bin/mskstab beside <prefix>/share/mskstab/scripts/plots.py, or inside the
    // Python package of a wheel, mskstab/bin/mskstab beside mskstab/plots.py. Else this build's.
    std::error_code ec;
    const std::filesystem::path up = std::filesystem::read_symlink("/proc/self/exe", ec).parent_path().parent_path();
    f.plot_dir = MSKSTAB_PLOT_DIR;
    if (!ec)
      for (const std::filesystem::path& dir : {up / "share/mskstab/scripts", up})
        if (std::filesystem::is_regular_file(dir / "plots.py", ec)) {
          f.plot_dir = dir;
          break;
        }
    f.python = MSKSTAB_PYTHON;
    return f;
  }
  void check() const { make({}); }
};

struct ConfigOptions {
  std::string file;
  std::vector<std::string> overrides;

  void add_to(CLI::App& cmd) {
    cmd.add_option("--config", file, "TOML configuration file (default: the paper's, as in configs/paper.toml)");
    cmd.add_option("--set", overrides, "Override one key, e.g. --set controller.delay=0.2 (repeatable)")
        ->take_all()
        ->allow_extra_args(false);
  }
  // The configuration; an old key's warning is printed by process 0 only.
  io::Config load(const Process& process) const {
    return io::load_config(file.empty() ? std::nullopt : std::optional<std::filesystem::path>(file), overrides,
                           [&](const std::string& w) {
                             if (process.writes()) io::warn_on_stderr(w);
                           });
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
inline void agree(Process& p, const std::string& command, const io::Config& c, const std::string& options = {}) {
  p.agreed = true;
  sweep::agree(*p.group, run_identity(command, c, options));
}
// For a process that failed before its command agreed (sweep::agree_failed); once agreed, nothing.
inline void agree_failed(Process& p, const std::string& message) {
  if (p.agreed) return;
  p.agreed = true;
  sweep::agree_failed(*p.group, message);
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
  // Runs `body` (which computes, writes and commits into `out`) in the process's run context with
  // the run's checkpoint.
  void run(const std::string& command, const io::Config& c, const std::filesystem::path& out, const Process& p,
           const std::function<void(const sweep::RunContext&)>& body) const {
    sweep::CheckpointOptions o;
    o.dir = io::sibling_path(io::output_path(out), ".checkpoint");  // fits beside any --out that fits
    o.identity = run_identity(command, c);
    o.interval = every;
    o.resume = resume;
    sweep::Checkpoint cp(o, *p.group);
    sweep::RunContext context = p.context();
    context.checkpoint = &cp;
    try {
      body(context);
    } catch (...) {
      cp.write_pending();
      if (p.writes() && cp.kept())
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
  io::Figures figures;                               // draw the PNG figures
  sweep::SweepOptions sweep;                         // threads, progress and the run context of sweeps
  std::function<void(const std::string&)> progress;  // one line at a time, for long work
};

// The subcommands; `process` outlives them.
void add_inspect(CLI::App& app, Process& process);
void add_simulate(CLI::App& app, Process& process);
void add_study(CLI::App& app, Process& process);
void add_config(CLI::App& app, Process& process);
void add_mjcf(CLI::App& app, Process& process);
void add_runs(CLI::App& app, Process& process);  // analysis and design commands

}  // namespace mskstab::app
