#include <algorithm>
#include <chrono>
#include <memory>

#include <fmt/format.h>

#include "common.hpp"
#include "mskstab/io/mjcf.hpp"
#include "mskstab/io/output.hpp"
#include "mskstab/io/study_output.hpp"
#include "mskstab/model/chain.hpp"
#include "mskstab/scenario/setup.hpp"

namespace mskstab::app {

void add_study(CLI::App& app, Process& process) {
  struct Opts {
    ConfigOptions config;
    ResumeOptions resume;
    std::string out = "notebooks_out/paper";
    FigureOptions figures;
    unsigned threads = 0;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = app.add_subcommand("study", "The main study: the paper's scenario end to end, with report.md");
  o->config.add_to(*cmd);
  cmd->add_option("--out", o->out, "Output directory")->capture_default_str();
  o->figures.add_to(*cmd);
  cmd->add_option("--threads", o->threads,
                  "Worker threads of the sweeps (0 = the cores this process may use: its share of the node under MPI)")
      ->capture_default_str();
  o->resume.add_to(*cmd);
  cmd->callback([o, &process] {
    const io::Config c = o->config.load(process);
    o->figures.check();
    io::check_output_target(o->out);
    agree(process, "study", c,
          fmt::format("out: {}\nresume: {}\n", io::output_path(o->out).string(), o->resume.resume));
    const auto start = std::chrono::steady_clock::now();
    study::StudyOptions opts;
    opts.sweep.threads = o->threads;
    opts.sweep.progress = true;
    opts.progress = [&process](const std::string& line) {
      if (process.writes()) fmt::print(stderr, "study: {}\n", line);
    };
    o->resume.run("study", c, o->out, process, [&](const sweep::RunContext& context) {
      opts.sweep.context = context;
      const study::PaperStudy st = study::run_paper_study(c, opts);
      io::OutputDirectory dir(o->out, context);
      io::Figures figures = o->figures.make(context);
      // report.md shows the PNGs: they are drawn whatever other formats are asked for.
      if (std::find(figures.formats.begin(), figures.formats.end(), "png") == figures.formats.end())
        figures.formats.insert(figures.formats.begin(), "png");
      io::write_paper_study(dir.path(), st, figures);
      dir.commit();
    });
    fmt::print(stderr, "study: wrote {} in {:.1f} s\n", (std::filesystem::path(o->out) / "report.md").string(),
               std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  });
}

// `mskstab config`: the resolved configuration as documented TOML (configs/paper.toml is its output
// without --config and --set), or as the Markdown reference (docs/configuration.md likewise).
void add_config(CLI::App& app, Process& process) {
  struct Opts {
    ConfigOptions config;
    std::string format = "toml";
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd =
      app.add_subcommand("config", "Print the resolved configuration as TOML, every key documented with unit and rule");
  o->config.add_to(*cmd);
  cmd->add_option("--format", o->format,
                  "toml (a configuration file) | markdown (the reference, docs/configuration.md)")
      ->check(CLI::IsMember({"toml", "markdown"}))
      ->capture_default_str();
  cmd->callback([o, &process] {
    const io::Config c = o->config.load(process);
    agree(process, "config", c, fmt::format("format: {}\n", o->format));
    if (process.writes())
      fmt::print("{}", o->format == "markdown" ? io::configuration_reference(c) : io::documented_toml(c));
    // Not every command reaches both points (lk-map reaches neither, basin --over targets not
    // x_d): an unreachable one is told, not refused.
    for (const auto angles : {scenario::start_angles, scenario::target_angles}) try {
        angles(c.setup);
      } catch (const InputError& e) {
        fmt::print(stderr, "warning: {} Commands that simulate from or to it stop with exit 2.\n", e.what());
      }
  });
}

// `mskstab mjcf`: the configured arm as a MuJoCo model (MJCF) on stdout, to run it in MuJoCo
// (docs/arms.md says how frames, units and signs map).
void add_mjcf(CLI::App& app, Process& process) {
  auto o = std::make_shared<ConfigOptions>();
  CLI::App* cmd = app.add_subcommand("mjcf", "Print the configured arm and its muscles as a MuJoCo model (MJCF)");
  o->add_to(*cmd);
  cmd->callback([o, &process] {
    const io::Config c = o->load(process);
    agree(process, "mjcf", c);
    const model::PlanarArm arm = scenario::build_planar_arm(c.setup);
    const std::string xml = io::to_mjcf(arm.chain, arm.muscles, "mskstab", arm.muscle_names);
    if (process.writes()) fmt::print("{}", xml);
  });
}

}  // namespace mskstab::app
