#include "mskstab/io/simulation_output.hpp"

#include "mskstab/io/output.hpp"

namespace mskstab::io {

namespace {

nlohmann::json optional_number(const std::optional<double>& v) { return v ? number(*v) : nlohmann::json(nullptr); }

}  // namespace

nlohmann::json outcome_json(const simulation::Outcome& o) {
  nlohmann::json j;
  j["status"] = mskstab::to_string(o.status);
  if (!o.reason.empty()) j["reason"] = o.reason;
  j["settling_time_1mm"] = optional_number(o.settling_time_1mm);
  j["settling_time_5mm"] = optional_number(o.settling_time_5mm);
  j["peak_tension"] = number(o.peak_tension);
  j["min_tension"] = number(o.min_tension);
  j["min_demanded_tension"] = number(o.min_demanded_tension);
  j["clamp_active_fraction"] = number(o.clamp_active_fraction);
  j["final_error"] = number(o.final_error);
  j["max_error_last_0_5s"] = number(o.max_error_last_half_second);
  j["overshoot"] = number(o.overshoot);
  j["path_length"] = number(o.path_length);
  j["t_end"] = number(o.t_end);
  j["steps"] = {{"accepted", o.stats.accepted}, {"rejected", o.stats.rejected}, {"rhs_calls", o.stats.rhs_calls}};
  j["units"] = {{"settling_time_1mm", "s"},
                {"settling_time_5mm", "s"},
                {"peak_tension", "N"},
                {"min_tension", "N"},
                {"min_demanded_tension", "N"},
                {"clamp_active_fraction", "1"},
                {"final_error", "m"},
                {"max_error_last_0_5s", "m"},
                {"overshoot", "m"},
                {"path_length", "m"},
                {"t_end", "s"}};
  return j;
}

Csv trajectory_csv(const std::vector<simulation::Sample>& samples) {
  Csv csv({"t [s]", "x [m]", "y [m]", "theta1 [rad]", "theta2 [rad]", "dtheta1 [rad/s]", "dtheta2 [rad/s]",
           "alpha1 [N]", "alpha2 [N]", "alpha3 [N]", "alpha4 [N]", "alpha5 [N]", "alpha6 [N]"});
  for (const auto& s : samples)
    csv.row({s.t, s.x[0], s.x[1], s.y[0], s.y[1], s.y[2], s.y[3], s.alpha[0], s.alpha[1], s.alpha[2], s.alpha[3],
             s.alpha[4], s.alpha[5]});
  return csv;
}

nlohmann::json simulation_summary(const Config& config, const simulation::Scenario& scenario,
                                  const simulation::Outcome& outcome) {
  nlohmann::json summary = outcome_json(outcome);
  summary["controller"] = mskstab::to_string(scenario.controller.kind);
  summary["x0"] = matrix(scenario.x0);
  summary["x_d"] = matrix(scenario.controller.x_d);
  summary["v_d"] = matrix(scenario.controller.v_d);
  summary["version"] = version();
  summary["config"] = to_json(config);
  return summary;
}

nlohmann::json write_simulation(const std::filesystem::path& dir, const Config& config,
                                const simulation::Scenario& scenario, const simulation::SimulationResult& result,
                                const Figures& figures) {
  ensure_directory(dir);
  trajectory_csv(result.trajectory).write(dir / "trajectory.csv");
  const nlohmann::json summary = simulation_summary(config, scenario, result.outcome);
  write_json(dir / "summary.json", summary);
  if (figures.draw) plot("simulation", {dir.string()}, figures);
  return summary;
}

Csv chain_trajectory_csv(const model::PlanarArm& arm, const std::vector<simulation::ChainSample>& samples) {
  const int n = arm.joints(), m = arm.muscle_count();
  std::vector<std::string> header{"t [s]", "x [m]", "y [m]"};
  for (int i = 1; i <= n; ++i) header.push_back(fmt::format("theta{} [rad]", i));
  for (int i = 1; i <= n; ++i) header.push_back(fmt::format("dtheta{} [rad/s]", i));
  for (int i = 1; i <= m; ++i) header.push_back(fmt::format("alpha{} [N]", i));
  Csv csv(header);
  std::vector<double> row;
  for (const auto& s : samples) {
    row = {s.t, s.x[0], s.x[1]};
    row.insert(row.end(), s.theta.begin(), s.theta.end());
    row.insert(row.end(), s.thetadot.begin(), s.thetadot.end());
    row.insert(row.end(), s.alpha.begin(), s.alpha.end());
    csv.row(row);
  }
  return csv;
}

nlohmann::json chain_simulation_summary(const Config& config, const simulation::ChainScenario& scenario,
                                        const simulation::Outcome& outcome) {
  nlohmann::json summary = outcome_json(outcome);
  summary["controller"] = mskstab::to_string(scenario.controller.kind);
  summary["arm"] = {
      {"name", scenario.arm.name}, {"joints", scenario.arm.joints()}, {"muscles", scenario.arm.muscle_names}};
  summary["x0"] = matrix(scenario.x0);
  summary["x_d"] = matrix(scenario.controller.x_d);
  summary["theta0"] = matrix(scenario.theta0);
  summary["theta_d"] = matrix(scenario.controller.theta_d);
  summary["v_d"] = matrix(scenario.controller.v_d);
  summary["units"]["theta0"] = "rad";
  summary["units"]["theta_d"] = "rad";
  summary["units"]["v_d"] = "N";
  summary["version"] = version();
  summary["config"] = to_json(config);
  return summary;
}

nlohmann::json write_chain_simulation(const std::filesystem::path& dir, const Config& config,
                                      const simulation::ChainScenario& scenario,
                                      const simulation::ChainSimulationResult& result, const Figures& figures) {
  ensure_directory(dir);
  chain_trajectory_csv(scenario.arm, result.trajectory).write(dir / "trajectory.csv");
  const nlohmann::json summary = chain_simulation_summary(config, scenario, result.outcome);
  write_json(dir / "summary.json", summary);
  if (figures.draw) plot("simulation", {dir.string()}, figures);
  return summary;
}

}  // namespace mskstab::io
