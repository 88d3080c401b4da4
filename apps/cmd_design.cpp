// The design subcommands: tune, pareto, design-force.
#include <memory>

#include <fmt/format.h>

#include "common.hpp"
#include "mskstab/io/design_output.hpp"

namespace mskstab::app {

namespace {

using Writer = nlohmann::json (*)(const io::Config&, const io::DesignRun&);

CLI::App* add_design(CLI::App& app, const std::string& name, const std::string& help, const std::string& default_out,
                     Writer writer, bool with_solver) {
  struct Opts {
    ConfigOptions config;
    std::string out, solver, algorithm;
    bool no_figures = false;
  };
  auto o = std::make_shared<Opts>();
  o->out = default_out;
  CLI::App* cmd = app.add_subcommand(name, help);
  o->config.add_to(*cmd);
  cmd->add_option("--out", o->out, "Output directory")->capture_default_str();
  cmd->add_flag("--no-figures", o->no_figures, "Skip the PNG figures");
  if (with_solver) {
    cmd->add_option("--solver", o->solver, "nlopt | ipopt (default: design.solver)");
    cmd->add_option("--algorithm", o->algorithm, "NLopt global algorithm by name, e.g. GN_ISRES, GN_DIRECT_L, GN_CRS2_LM");
  }
  cmd->callback([o, writer, name] {
    auto overrides = o->config.overrides;
    if (!o->solver.empty()) overrides.push_back("design.solver=\"" + o->solver + "\"");
    if (!o->algorithm.empty()) overrides.push_back("design.algorithm=\"" + o->algorithm + "\"");
    const io::Config c = ConfigOptions{o->config.file, overrides}.load();
    io::DesignRun run;
    run.dir = o->out;
    run.figures = !o->no_figures;
    run.progress = [name](const std::string& line) { fmt::print(stderr, "{}: {}\n", name, line); };
    const nlohmann::json j = writer(c, run);
    fmt::print("{}: {} -> {}\n", name, j.contains("message") ? j["message"].get<std::string>() : std::string("done"), o->out);
  });
  return cmd;
}

}  // namespace

void add_designs(CLI::App& app) {
  add_design(app, "tune", "Tune Kp, Kv, gamma against simulated settling time and peak tension (NLopt or Ipopt)",
             "out/tune", io::write_tune, true);
  add_design(app, "pareto", "Front of settling time against peak tension by the epsilon-constraint method",
             "out/pareto", io::write_pareto, false);
  add_design(app, "design-force", "Internal-force design k_e with Ipopt: least total force for v_d >= v_min, K_ff >= kappa I",
             "out/design-force", io::write_design_force, false);
}

}  // namespace mskstab::app
