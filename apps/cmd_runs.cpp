// The analysis and design subcommands: each loads the configuration, calls one library writer
// and reports where it wrote.
#include <memory>

#include <fmt/format.h>

#include "common.hpp"
#include "mskstab/io/design_output.hpp"
#include "mskstab/io/stability_output.hpp"

namespace mskstab::app {

namespace {

using Writer = nlohmann::json (*)(const io::Config&, const io::RunOptions&);
enum Extra : unsigned { kNone = 0, kThreads = 1, kController = 2, kSolver = 4 };

void add_run(CLI::App& app, const std::string& name, const std::string& help, Writer writer, unsigned extra) {
  struct Opts {
    ConfigOptions config;
    std::string out, controller, solver, algorithm;
    unsigned threads = 0;
    bool no_figures = false;
  };
  auto o = std::make_shared<Opts>();
  o->out = "out/" + name;
  CLI::App* cmd = app.add_subcommand(name, help);
  o->config.add_to(*cmd);
  cmd->add_option("--out", o->out, "Output directory")->capture_default_str();
  cmd->add_flag("--no-figures", o->no_figures, "Skip the PNG figures");
  if (extra & kThreads) cmd->add_option("--threads", o->threads, "Worker threads (0 = all cores)")->capture_default_str();
  if (extra & kController) cmd->add_option("--controller", o->controller, "fbff | ff | fb (default: controller.type)");
  if (extra & kSolver) {
    cmd->add_option("--solver", o->solver, "nlopt | ipopt (default: design.solver)");
    cmd->add_option("--algorithm", o->algorithm, "NLopt global algorithm by name, e.g. GN_DIRECT_L, GN_ISRES, GN_CRS2_LM");
  }
  cmd->callback([o, writer, name] {
    auto overrides = o->config.overrides;
    if (!o->controller.empty()) {
      control::parse_controller(o->controller, "--controller");
      overrides.push_back("controller.type=\"" + o->controller + "\"");
    }
    if (!o->solver.empty()) overrides.push_back("design.solver=\"" + o->solver + "\"");
    if (!o->algorithm.empty()) overrides.push_back("design.algorithm=\"" + o->algorithm + "\"");
    const io::Config c = ConfigOptions{o->config.file, overrides}.load();
    io::RunOptions run;
    run.dir = o->out;
    run.figures = !o->no_figures;
    run.sweep.threads = o->threads;
    run.sweep.progress = true;
    run.progress = [name](const std::string& line) { fmt::print(stderr, "{}: {}\n", name, line); };
    const nlohmann::json j = writer(c, run);
    fmt::print("{}: {}wrote {}\n", name, j.contains("message") ? j["message"].get<std::string>() + "; " : "", o->out);
  });
}

}  // namespace

void add_runs(CLI::App& app) {
  add_run(app, "lk-map", "LK conditions (26)-(27), eta/delta and admissible delay over the workspace; admissible gains",
          io::write_lk_map, kThreads);
  add_run(app, "roots", "Rightmost characteristic roots of the linearised delay system and its delay margins",
          io::write_roots, kController);
  add_run(app, "chart", "Exact stability charts over (kp, kv) and (T, kp) for FB+FF and FB, with the LK boundary",
          io::write_charts, kThreads);
  add_run(app, "potential", "Stationary points of the feedforward potential P in the joint box", io::write_potential, kNone);
  add_run(app, "potential-map", "Uniqueness of P's minimum over a grid of targets, both arrangements",
          io::write_potential_map, kThreads);
  add_run(app, "tune", "Tune Kp, Kv, gamma against simulated settling time and peak tension (NLopt or Ipopt)",
          io::write_tune, kSolver);
  add_run(app, "pareto", "Front of settling time against peak tension by the epsilon-constraint method",
          io::write_pareto, kNone);
  add_run(app, "design-force", "Internal-force design k_e with Ipopt: least total force for v_d >= v_min, K_ff >= kappa I",
          io::write_design_force, kNone);
}

}  // namespace mskstab::app
