#include <memory>

#include <fmt/format.h>

#include "common.hpp"
#include "mskstab/io/simulation_output.hpp"
#include "mskstab/scenario/setup.hpp"

namespace mskstab::app {

void add_simulate(CLI::App& app, Process& process) {
  struct Opts {
    ConfigOptions config;
    std::string controller, out = "out/simulate";
    double sample = 0;
    bool no_figures = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd =
      app.add_subcommand("simulate", "Simulate the delayed closed loop; write trajectory.csv, summary.json, figures");
  o->config.add_to(*cmd);
  cmd->add_option("--controller", o->controller, "fbff | ff | fb (default: controller.kind)");
  cmd->add_option("--out", o->out, "Output directory")->capture_default_str();
  CLI::Option* sample =
      cmd->add_option("--sample", o->sample, "Sampling interval of trajectory.csv [s] (default: solver.sample = 0.01)");
  cmd->add_flag("--no-figures", o->no_figures, "Skip the PNG figures");
  cmd->callback([o, sample, &process] {
    io::Config c = o->config.load(process);
    if (!o->controller.empty())
      c.setup.controller.kind = parse_enum<control::ControllerKind>(o->controller, "--controller");
    if (sample->count() > 0) c.setup.solver.sample = o->sample;  // then validated as solver.sample
    c.validate();
    io::check_output_target(o->out);
    agree(process, "simulate", c, fmt::format("out: {}\n", io::output_path(o->out).string()));
    const simulation::Scenario s = scenario::build_scenario(c.setup);
    const sweep::RunContext context = process.context();
    io::OutputDirectory dir(o->out, context);
    const simulation::SimulationResult r = simulation::simulate_sampled(s, context.stop);
    io::write_simulation(dir.path(), c, s, r, figures(!o->no_figures, context));
    dir.commit();
    const simulation::Outcome& out = r.outcome;
    fmt::print("{}: {}; t_s(1 mm) = {}, t_s(5 mm) = {}, peak tension {:.4g} N, final error {:.3g} m -> {}\n",
               mskstab::to_string(s.controller.kind), mskstab::to_string(out.status),
               simulation::format_seconds(out.settling_time_1mm, 4) + (out.settling_time_1mm ? " s" : ""),
               simulation::format_seconds(out.settling_time_5mm, 4) + (out.settling_time_5mm ? " s" : ""),
               out.peak_tension, out.final_error, o->out);
  });
}

}  // namespace mskstab::app
