#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>

#include "common.hpp"
#include "mskstab/error.hpp"
#include "mskstab/io/inspect.hpp"
#include "mskstab/io/output.hpp"
#include "mskstab/scenario/setup.hpp"

namespace mskstab::app {

namespace {

Vec2 parse_pair(const std::string& text, const char* option, const char* unit) {
  double a = 0, b = 0;
  char comma = 0, extra = 0;
  const int n = std::sscanf(text.c_str(), "%lf %c %lf %c", &a, &comma, &b, &extra);
  require(n == 3 && comma == ',' && std::isfinite(a) && std::isfinite(b),
          "Invalid option: {} {}; it must be two finite numbers a,b ({}).", option, text, unit);
  return {a, b};
}

// --out replaces only a file that an earlier `mskstab inspect` wrote (JSON with its "generator").
void require_own_file(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::exists(file, ec) || std::filesystem::is_directory(file, ec))
    return;  // a directory: write_json says
  std::ifstream in(file);
  const nlohmann::json old = nlohmann::json::parse(in, nullptr, false);
  const bool own = old.is_object() && old.contains("generator") && old["generator"].is_string() &&
                   old["generator"].get<std::string>().rfind("mskstab inspect", 0) == 0;
  require(own,
          "Invalid output: --out {} exists and is not an earlier `mskstab inspect` output (JSON with \"generator\"); "
          "choose a new file or remove it.",
          file.string());
}

}  // namespace

void add_inspect(CLI::App& app, Process& process) {
  struct Opts {
    ConfigOptions config;
    std::string theta, x, out;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd =
      app.add_subcommand("inspect", "Print the model at the configured target (or at --theta / --x) as JSON");
  o->config.add_to(*cmd);
  auto* th = cmd->add_option("--theta", o->theta, "Joint angles theta1,theta2 [rad] to inspect instead of the target");
  cmd->add_option("--x", o->x, "End point x,y [m] to inspect instead of the target (configured branch)")->excludes(th);
  cmd->add_option("--out", o->out, "Also write the JSON to this file");
  cmd->callback([o, &process] {
    const io::Config cfg = o->config.load(process);
    agree(process, "inspect", cfg, fmt::format("theta: {}\nx: {}\nout: {}\n", o->theta, o->x, o->out));
    const scenario::Setup& c = cfg.setup;
    if (scenario::uses_planar_arm(c))
      require(o->theta.empty() && o->x.empty(),
              "Invalid option: --theta and --x are for the paper's arm; on another arm (arm.preset, arm.mjcf, "
              "[[arm.links]]) inspect "
              "looks at the configured target scenario.x_d.");
    std::optional<Vec2> theta;
    if (!o->theta.empty()) theta = parse_pair(o->theta, "--theta", "rad");
    if (!o->x.empty()) theta = model::inverse_kinematics(c.arm, parse_pair(o->x, "--x", "m"), c.scenario.branch, "--x");
    nlohmann::json j = scenario::uses_planar_arm(c) ? io::inspect_planar_json(c) : io::inspect_json(c, theta);
    j["generator"] = "mskstab inspect " + io::version();
    if (!o->out.empty()) {
      require_own_file(o->out);
      if (process.writes()) io::write_json(o->out, j);
    }
    std::cout << j.dump(2) << "\n";
  });
}

}  // namespace mskstab::app
