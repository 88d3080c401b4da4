// The analysis and design subcommands: each loads the configuration, calls one library analysis,
// has io write its result, and reports where it wrote.
#include <memory>

#include <fmt/format.h>

#include "common.hpp"
#include "mskstab/io/basin_output.hpp"
#include "mskstab/io/design_output.hpp"
#include "mskstab/io/output.hpp"
#include "mskstab/io/stability_output.hpp"

namespace mskstab::app {

namespace {

// Runs the analysis of `config` and writes it; returns the summary written.
using Command = nlohmann::json (*)(const io::Config& config, const RunOptions& run);
// kSweeps: the command runs sweeps (--threads, and a checkpoint with --resume).
enum Extra : unsigned { kNone = 0, kSweeps = 1, kController = 2, kSolver = 4, kOver = 8 };

nlohmann::json lk_map(const io::Config& c, const RunOptions& r) {
  return io::write_lk_map(r.dir, stability::lk_map_analysis(c.setup, c.analysis, r.sweep), r.figures);
}
nlohmann::json roots(const io::Config& c, const RunOptions& r) {
  return io::write_roots(r.dir, stability::roots_analysis(c.setup, c.analysis, r.sweep.context.stop), r.figures);
}
nlohmann::json chart(const io::Config& c, const RunOptions& r) {
  return io::write_chart(r.dir, stability::chart_analysis(c.setup, c.analysis, r.sweep), r.figures);
}
nlohmann::json potential(const io::Config& c, const RunOptions& r) {
  if (scenario::uses_planar_arm(c.setup))
    return io::write_chain_potential(r.dir,
                                     stability::chain_potential_analysis(c.setup, c.analysis, r.sweep.context.stop));
  return io::write_potential(r.dir, stability::potential_analysis(c.setup, c.analysis, r.sweep.context.stop),
                             r.figures);
}
nlohmann::json potential_map(const io::Config& c, const RunOptions& r) {
  return io::write_potential_map(r.dir, stability::potential_map_analysis(c.setup, c.analysis, r.sweep), r.figures);
}
nlohmann::json tune(const io::Config& c, const RunOptions& r) {
  const auto result = design::tune(
      c.setup, c.design, c.analysis.roots, [&](std::size_t n, double s) { r.progress(design::tuning_progress(n, s)); },
      r.sweep.context.stop);
  return io::write_tune(r.dir, result, c, r.figures);
}
nlohmann::json tune_schedule(const io::Config& c, const RunOptions& r) {
  const auto result = design::tune_schedule(
      c.setup, c.design, c.analysis.roots, [&](std::size_t n, double s) { r.progress(design::tuning_progress(n, s)); },
      r.sweep.context.stop);
  return io::write_tune_schedule(r.dir, result, c, r.figures);
}
nlohmann::json pareto(const io::Config& c, const RunOptions& r) {
  const auto front = design::pareto_front(
      c.setup, c.design, c.analysis.roots,
      [&](std::size_t i, const design::ParetoPoint& p, double s) {
        r.progress(design::progress_line(p, i, c.design.pareto_points, s));
      },
      r.sweep);
  return io::write_pareto(r.dir, front, r.figures);
}
nlohmann::json basin(const io::Config& c, const RunOptions& r) {
  return io::write_basin(r.dir, basin::basin_analysis(c.setup, c.basin, c.analysis.roots, r.sweep), r.figures);
}
nlohmann::json design_force(const io::Config& c, const RunOptions& r) {
  return io::write_design_force(r.dir, design::force_design_analysis(c.setup, c.force_design), r.figures);
}

// A command and the configuration section of its options: it runs within the section, so that an
// error about one of its options names the key (basin.gain_points).
void add_run(CLI::App& app, Process& process, const std::string& name, const std::string& help, Command command,
             const char* section, unsigned extra) {
  struct Opts {
    ConfigOptions config;
    ResumeOptions resume;
    std::string out;
    io::CommandOptions options;
    unsigned threads = 0;
    FigureOptions figures;
  };
  auto o = std::make_shared<Opts>();
  o->out = "out/" + name;
  CLI::App* cmd = app.add_subcommand(name, help);
  o->config.add_to(*cmd);
  cmd->add_option("--out", o->out, "Output directory")->capture_default_str();
  o->figures.add_to(*cmd);
  if (extra & kSweeps) {
    cmd->add_option("--threads", o->threads,
                    "Worker threads (0 = the cores this process may use: its share of the node under MPI)")
        ->capture_default_str();
    o->resume.add_to(*cmd);
  }
  if (extra & kController)
    cmd->add_option("--controller", o->options.controller, "fbff | ff | fb (default: controller.kind)");
  if (extra & kOver) cmd->add_option("--over", o->options.over, "starts | targets (default: basin.over)");
  if (extra & kSolver) {
    cmd->add_option("--solver", o->options.solver, "nlopt | ipopt (default: design.solver)");
    cmd->add_option("--algorithm", o->options.algorithm,
                    "NLopt global algorithm by name, e.g. GN_DIRECT_L, GN_ISRES (default: design.nlopt.algorithm)");
  }
  cmd->callback([o, command, section, name, extra, &process] {
    // Command options set typed fields of the loaded configuration, which is then checked again.
    io::Config c = o->config.load(process);
    io::apply_command_options(c, o->options);
    o->figures.check();
    io::check_output_target(o->out);  // before any work, and before a checkpoint is made
    agree(process, name, c, fmt::format("out: {}\nresume: {}\n", io::output_path(o->out).string(), o->resume.resume));
    const auto compute = [&](const sweep::RunContext& context) {
      io::OutputDirectory out(o->out, context);  // staged; replaces --out whole on commit, removed on failure
      RunOptions run;
      run.dir = out.path();
      run.figures = o->figures.make(context);
      run.sweep.threads = o->threads;
      run.sweep.progress = true;
      run.sweep.context = context;
      run.progress = [name, &process](const std::string& line) {
        if (process.writes()) fmt::print(stderr, "{}: {}\n", name, line);
      };
      const nlohmann::json j = within(section, [&] { return command(c, run); });
      out.commit();
      fmt::print("{}: {}wrote {}\n", name, j.contains("message") ? j["message"].get<std::string>() + "; " : "", o->out);
    };
    if (extra & kSweeps)
      o->resume.run(name, c, o->out, process, compute);
    else
      compute(process.context());
  });
}

}  // namespace

void add_runs(CLI::App& app, Process& process) {
  add_run(app, process, "lk-map",
          "LK conditions (26)-(27), eta/delta and admissible delay over the workspace; admissible gains", lk_map,
          "analysis", kSweeps);
  add_run(app, process, "roots", "Certified characteristic roots of the linearised delay system and its delay margins",
          roots, "analysis", kController);
  add_run(app, process, "chart",
          "Certified stability charts over (kp, kv) and (T, kp) for FB+FF and FB, with the LK boundary", chart,
          "analysis", kSweeps);
  add_run(app, process, "potential", "Stationary points of the feedforward potential P in the joint box", potential,
          "analysis", kNone);
  add_run(app, process, "potential-map", "Uniqueness of P's minimum over a grid of targets, both arrangements",
          potential_map, "analysis", kSweeps);
  add_run(app, process, "tune", "Tune Kp, Kv, gamma against simulated settling time and peak tension (NLopt or Ipopt)",
          tune, "design", kSolver);
  add_run(app, process, "tune-schedule",
          "Design gamma(t), kp(t), kv(t) on [design.schedule] knots: true settling time (NLopt) or a smooth "
          "objective with exact gradients (Ipopt)",
          tune_schedule, "design", kSolver);
  add_run(app, process, "pareto", "Front of settling time against peak tension by the epsilon-constraint method",
          pareto, "design", kSweeps);
  add_run(
      app, process, "basin",
      "Convergence regions of the nonlinear delayed arm by simulation: starts (or targets) that settle, over delays",
      basin, "basin", kSweeps | kController | kOver);
  add_run(app, process, "design-force",
          "Internal-force design k_e with Ipopt: least total force for v_d >= v_min, K_ff >= kappa I", design_force,
          "force_design", kNone);
}

}  // namespace mskstab::app
