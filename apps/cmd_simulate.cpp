#include <memory>

#include <fmt/format.h>

#include "common.hpp"
#include "mskstab/io/simulation_output.hpp"
#include "mskstab/scenario/setup.hpp"

namespace mskstab::app {

namespace {

void print_outcome(control::ControllerKind kind, const simulation::Outcome& out, const std::string& dir) {
  fmt::print("{}: {}; t_s(1 mm) = {}, t_s(5 mm) = {}, peak tension {:.4g} N, final error {:.3g} m -> {}\n",
             mskstab::to_string(kind), mskstab::to_string(out.status),
             simulation::format_seconds(out.settling_time_1mm, 4) + (out.settling_time_1mm ? " s" : ""),
             simulation::format_seconds(out.settling_time_5mm, 4) + (out.settling_time_5mm ? " s" : ""),
             out.peak_tension, out.final_error, dir);
}

// An arm other than the paper's (arm.preset, arm.mjcf): the chain's closed loop.
void simulate_planar_arm(const io::Config& c, const std::string& out_dir, const FigureOptions& figures,
                         Process& process) {
  const simulation::ChainScenario s = scenario::build_chain_scenario(c.setup);
  const sweep::RunContext context = process.context();
  io::OutputDirectory dir(out_dir, context);
  const simulation::ChainSimulationResult r = simulation::simulate_chain(s, context.stop);
  io::write_chain_simulation(dir.path(), c, s, r, figures.make(context));
  dir.commit();
  print_outcome(s.controller.kind, r.outcome, out_dir);
}

}  // namespace

void add_simulate(CLI::App& app, Process& process) {
  struct Opts {
    ConfigOptions config;
    std::string out = "out/simulate";
    io::CommandOptions options;
    FigureOptions figures;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd =
      app.add_subcommand("simulate", "Simulate the delayed closed loop; write trajectory.csv, summary.json, figures");
  o->config.add_to(*cmd);
  cmd->add_option("--controller", o->options.controller, "fbff | ff | fb (default: controller.kind)");
  cmd->add_option("--out", o->out, "Output directory")->capture_default_str();
  cmd->add_option("--sample", o->options.sample,
                  "Sampling interval of trajectory.csv [s] (default: solver.sample = 0.01)");
  o->figures.add_to(*cmd);
  cmd->callback([o, &process] {
    io::Config c = o->config.load(process);
    io::apply_command_options(c, o->options);
    o->figures.check();
    io::check_output_target(o->out);
    agree(process, "simulate", c, fmt::format("out: {}\n", io::output_path(o->out).string()));
    if (scenario::uses_planar_arm(c.setup)) return simulate_planar_arm(c, o->out, o->figures, process);
    const simulation::Scenario s = scenario::build_scenario(c.setup);
    const sweep::RunContext context = process.context();
    io::OutputDirectory dir(o->out, context);
    const simulation::SimulationResult r = simulation::simulate_sampled(s, context.stop);
    io::write_simulation(dir.path(), c, s, r, o->figures.make(context));
    dir.commit();
    print_outcome(s.controller.kind, r.outcome, o->out);
  });
}

}  // namespace mskstab::app
