#include <memory>

#include <fmt/format.h>

#include "common.hpp"
#include "mskstab/io/output.hpp"
#include "mskstab/io/simulation_output.hpp"

namespace mskstab::app {

void add_simulate(CLI::App& app) {
  struct Opts {
    ConfigOptions config;
    std::string controller, out = "out/simulate";
    double sample = 0;
    bool no_figures = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = app.add_subcommand("simulate", "Simulate the delayed closed loop; write trajectory.csv, summary.json, figures");
  o->config.add_to(*cmd);
  cmd->add_option("--controller", o->controller, "fbff | ff | fb (default: controller.type)");
  cmd->add_option("--out", o->out, "Output directory")->capture_default_str();
  cmd->add_option("--sample", o->sample, "Sampling interval of trajectory.csv [s] (default: solver.sample = 0.01)");
  cmd->add_flag("--no-figures", o->no_figures, "Skip the PNG figures");
  cmd->callback([o] {
    auto overrides = o->config.overrides;
    if (!o->controller.empty()) control::parse_controller(o->controller, "--controller");
    if (!o->controller.empty()) overrides.push_back("controller.type=\"" + o->controller + "\"");
    if (o->sample != 0) overrides.push_back(fmt::format("solver.sample={}", o->sample));
    ConfigOptions resolved{o->config.file, overrides};
    const io::Config c = resolved.load();
    const simulation::Scenario s = io::build_scenario(c);
    simulation::Simulator sim;
    const simulation::Outcome out = sim.run(s);
    io::write_simulation(o->out, c, s, sim, out, !o->no_figures);
    fmt::print("{}: {}; t_s(1 mm) = {}, t_s(5 mm) = {}, peak tension {:.4g} N, final error {:.3g} m -> {}\n",
               control::to_string(s.controller.kind), simulation::to_string(out.status),
               out.settling_time_1mm ? fmt::format("{:.4f} s", *out.settling_time_1mm) : "not settled",
               out.settling_time_5mm ? fmt::format("{:.4f} s", *out.settling_time_5mm) : "not settled",
               out.peak_tension, out.final_error, o->out);
  });
}

}  // namespace mskstab::app
