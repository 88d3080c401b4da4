#pragma once
// Files of one simulation: trajectory.csv, summary.json and the figures.
#include <filesystem>

#include <nlohmann/json.hpp>

#include "mskstab/io/config.hpp"
#include "mskstab/io/output.hpp"
#include "mskstab/simulation/chain_simulator.hpp"
#include "mskstab/simulation/simulator.hpp"

namespace mskstab::io {

nlohmann::json outcome_json(const simulation::Outcome& outcome);
// t, x, y, theta, dtheta and the applied alpha at the samples, with units in the header.
Csv trajectory_csv(const std::vector<simulation::Sample>& samples);
// summary.json as built in memory: the outcome, the run's ends and v_d, and `config` for the record.
nlohmann::json simulation_summary(const Config& config, const simulation::Scenario& scenario,
                                  const simulation::Outcome& outcome);
// trajectory.csv and summary.json (the outcome, the run's ends and v_d, and `config` for the
// record) into dir, and the figures when `figures` is set. Returns the summary.
nlohmann::json write_simulation(const std::filesystem::path& dir, const Config& config,
                                const simulation::Scenario& scenario, const simulation::SimulationResult& result,
                                const Figures& figures);

// The same for a run on any planar arm (simulation/chain_simulator.hpp): trajectory.csv with
// theta1..n, dtheta1..n and alpha1..m, summary.json with the arm's name, its muscles' names, theta_d
// and theta0 besides the outcome.
Csv chain_trajectory_csv(const model::PlanarArm& arm, const std::vector<simulation::ChainSample>& samples);
nlohmann::json chain_simulation_summary(const Config& config, const simulation::ChainScenario& scenario,
                                        const simulation::Outcome& outcome);
nlohmann::json write_chain_simulation(const std::filesystem::path& dir, const Config& config,
                                      const simulation::ChainScenario& scenario,
                                      const simulation::ChainSimulationResult& result, const Figures& figures);

}  // namespace mskstab::io
