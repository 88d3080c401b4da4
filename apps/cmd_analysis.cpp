// The stability subcommands: lk-map, roots, chart, potential, potential-map.
#include <memory>

#include <fmt/format.h>

#include "common.hpp"
#include "mskstab/io/stability_output.hpp"

namespace mskstab::app {

namespace {

using Writer = nlohmann::json (*)(const io::Config&, const io::AnalysisRun&);

void add_analysis(CLI::App& app, const std::string& name, const std::string& help, const std::string& default_out,
                  Writer writer, bool with_controller) {
  struct Opts {
    ConfigOptions config;
    std::string out, controller;
    unsigned threads = 0;
    bool no_figures = false;
  };
  auto o = std::make_shared<Opts>();
  o->out = default_out;
  CLI::App* cmd = app.add_subcommand(name, help);
  o->config.add_to(*cmd);
  cmd->add_option("--out", o->out, "Output directory")->capture_default_str();
  cmd->add_option("--threads", o->threads, "Worker threads (0 = all cores)")->capture_default_str();
  cmd->add_flag("--no-figures", o->no_figures, "Skip the PNG figures");
  if (with_controller) cmd->add_option("--controller", o->controller, "fbff | ff | fb (default: controller.type)");
  cmd->callback([o, writer, name] {
    auto overrides = o->config.overrides;
    if (!o->controller.empty()) {
      control::parse_controller(o->controller, "--controller");
      overrides.push_back("controller.type=\"" + o->controller + "\"");
    }
    const io::Config c = ConfigOptions{o->config.file, overrides}.load();
    io::AnalysisRun run;
    run.dir = o->out;
    run.sweep.threads = o->threads;
    run.sweep.progress = true;
    run.figures = !o->no_figures;
    const nlohmann::json j = writer(c, run);
    fmt::print("{}: wrote {}\n", name, o->out);
    (void)j;
  });
}

}  // namespace

void add_analyses(CLI::App& app) {
  add_analysis(app, "lk-map", "LK conditions (26)-(27), eta/delta and admissible delay over the workspace; admissible gains",
               "out/lk-map", io::write_lk_map, false);
  add_analysis(app, "roots", "Rightmost characteristic roots of the linearised delay system and its delay margins",
               "out/roots", io::write_roots, true);
  add_analysis(app, "chart", "Exact stability charts over (kp, kv) and (T, kp) for FB+FF and FB, with the LK boundary",
               "out/chart", io::write_charts, false);
  add_analysis(app, "potential", "Stationary points of the feedforward potential P in the joint box",
               "out/potential", io::write_potential, false);
  add_analysis(app, "potential-map", "Uniqueness of P's minimum over a grid of targets, both arrangements",
               "out/potential-map", io::write_potential_map, false);
}

}  // namespace mskstab::app
