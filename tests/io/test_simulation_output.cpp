#include "mskstab/io/simulation_output.hpp"

#include "helpers.hpp"
#include "setups.hpp"

namespace mskstab::io {
namespace {

TEST(SimulationOutput, WritesTheTrajectoryAndTheOutcomeItWasGiven) {
  const simulation::Scenario s = test::scenario_of({test::rk4_step(0.005)});
  const simulation::SimulationResult r = simulation::simulate_sampled(s);
  const auto dir = test::fresh_dir("simulation_output");
  const nlohmann::json summary = write_simulation(dir, paper_config(), s, r, false);
  const auto csv = test::read_csv(dir / "trajectory.csv");
  ASSERT_EQ(csv.at("t").size(), r.trajectory.size());
  for (std::size_t k = 0; k < r.trajectory.size(); k += 17) {
    const auto& smp = r.trajectory[k];
    EXPECT_NEAR(csv.at("t")[k], smp.t, 1e-12 * (1 + smp.t));
    EXPECT_NEAR(csv.at("x")[k], smp.x[0], 1e-12);
    EXPECT_NEAR(csv.at("dtheta2")[k], smp.y[3], 1e-11 * (1 + std::abs(smp.y[3])));
    EXPECT_NEAR(csv.at("alpha6")[k], smp.alpha[5], 1e-9 * smp.alpha[5]);
  }
  const nlohmann::json back = nlohmann::json::parse(test::read_file(dir / "summary.json"));
  EXPECT_EQ(back, summary);
  EXPECT_EQ(back["status"], "settled");
  EXPECT_DOUBLE_EQ(back["peak_tension"].get<double>(), r.outcome.peak_tension);
  EXPECT_DOUBLE_EQ(back["settling_time_1mm"].get<double>(), *r.outcome.settling_time_1mm);
  EXPECT_EQ(back["config"], to_json(paper_config()));
}

TEST(SimulationOutput, NonFiniteNumbersBecomeNullAndEmptyFields) {
  simulation::Outcome o;
  o.status = simulation::Status::Diverged;
  o.final_error = std::numeric_limits<double>::infinity();
  o.peak_tension = std::nan("");
  const nlohmann::json j = outcome_json(o);
  EXPECT_TRUE(j["final_error"].is_null());
  EXPECT_TRUE(j["peak_tension"].is_null());
  EXPECT_TRUE(j["settling_time_1mm"].is_null());
  simulation::Sample smp{0.0, Vec2(std::nan(""), 1.0), {}, Vec6::Zero()};
  const auto dir = test::fresh_dir("simulation_output_nan");
  ensure_directory(dir);
  trajectory_csv({smp}).write(dir / "t.csv");
  const std::string text = test::read_file(dir / "t.csv");
  EXPECT_EQ(text.find("nan"), std::string::npos);
  EXPECT_NE(text.find("0,,1,"), std::string::npos) << text;
}

}  // namespace
}  // namespace mskstab::io
