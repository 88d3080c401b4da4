#include "mskstab/io/design_output.hpp"

#include "helpers.hpp"

namespace mskstab::io {
namespace {

design::TuneResult fake_tune() {
  design::TuneResult r;
  r.best.gains = {Vec2(15, 15), Vec2(3, 3), 180, std::nullopt};
  r.best.settling_time = 1.6;
  r.best.peak_tension = 234;
  r.summary.status = design::SolverStatus::ConvergedLocally;
  r.summary.x = {15, 3, 180};
  r.summary.history = {{{12, 2.5, 200}, 0.7, 0.0}, {{15, 3, 180}, 0.64, std::nan("")}};
  r.summary.evaluations = 2;
  r.resimulated.settling_time_1mm = 1.601;
  r.resimulated.peak_tension = 234.1;
  r.paper_gains = {Vec2(12, 12), Vec2(2.5, 2.5), 200, std::nullopt};
  r.paper.settling_time_1mm = 1.744;
  r.paper.peak_tension = 239.2;
  r.simulations = 10;
  r.wall_time = 2.0;
  r.beats_paper_on_both = true;
  return r;
}

TEST(DesignOutput, TuneJsonAndHistorySerialiseTheResult) {
  const auto dir = test::fresh_dir("tune_output");
  const design::TuneResult r = fake_tune();
  const nlohmann::json j = write_tune(dir, r, paper_config(), false);
  const nlohmann::json back = nlohmann::json::parse(test::read_file(dir / "best.json"));
  EXPECT_EQ(back, j);
  EXPECT_EQ(back["gains"]["kp"], 15.0);
  EXPECT_EQ(back["status"], "converged_locally");
  EXPECT_EQ(back["solver"], "nlopt");
  EXPECT_DOUBLE_EQ(back["time_per_simulation"].get<double>(), 0.2);
  EXPECT_TRUE(back["settling_time_5mm"].is_null());  // not in the outcome
  EXPECT_EQ(back["config"], to_json(paper_config()));
  const auto h = test::read_csv(dir / "history.csv");
  ASSERT_EQ(h.at("evaluation").size(), 2u);
  EXPECT_EQ(h.at("gamma")[1], 180.0);
  EXPECT_TRUE(std::isnan(h.at("max_violation")[1]));  // written as an empty field
  EXPECT_EQ(test::read_file(dir / "history.csv").find("nan"), std::string::npos);
  EXPECT_EQ(back["clamp_active_at_target"], false);
  EXPECT_TRUE(back["decay_constraint_note"].is_null());
}

// Issue 24: a decay constraint taken with the clamp active at the target says so, in its field and
// in the message `mskstab tune` prints.
TEST(DesignOutput, TuneJsonCarriesTheNoteOfADecayConstraintOnTheUnclampedArm) {
  design::TuneResult r = fake_tune();
  r.summary.message = "converged";
  r.best.clamp_active_at_target = true;
  r.decay_constraint_note = "the decay constraint bounds the unclamped arm's linearisation";
  const nlohmann::json j = tune_json(r);
  EXPECT_EQ(j["clamp_active_at_target"], true);
  EXPECT_EQ(j["decay_constraint_note"], r.decay_constraint_note);
  EXPECT_EQ(j["message"], "converged; " + r.decay_constraint_note);
}

TEST(DesignOutput, ParetoAndForceDesignSerialiseTheirResults) {
  const auto dir = test::fresh_dir("pareto_output");
  design::ParetoFront f;
  design::ParetoPoint p;
  p.peak_max = 200;
  p.x = {10, 2, 150};
  p.gains = {Vec2(10, 10), Vec2(2, 2), 150, std::nullopt};
  p.feasible = true;
  p.outcome.peak_tension = 199;
  p.status = design::SolverStatus::BudgetExhausted;
  design::ParetoPoint low = p;  // converged, far below its bound
  low.peak_max = 220;
  low.status = design::SolverStatus::ConvergedLocally;
  low.converged = true;
  f.points = {p, low};
  f.paper_fbff.peak_tension = 239.2;
  f.simulations = 5;
  const nlohmann::json j = write_pareto(dir / "pareto", f, false);
  EXPECT_EQ(j["points"][0]["peak_max"], 200.0);
  EXPECT_TRUE(j["points"][0]["settling_time_1mm"].is_null());
  // Each point says what its solver reached and whether its bound binds (199 N of 200 N: within 1 %).
  EXPECT_EQ(j["points"][0]["status"], "budget_exhausted");
  EXPECT_EQ(j["points"][0]["converged"], false);
  EXPECT_EQ(j["points"][0]["bound_active"], true);
  EXPECT_EQ(j["points"][1]["status"], "converged_locally");
  EXPECT_EQ(j["points"][1]["converged"], true);
  EXPECT_EQ(j["points"][1]["bound_active"], false);
  const auto csv = test::read_csv(dir / "pareto" / "pareto.csv");
  EXPECT_EQ(csv.at("kv")[0], 2.0);
  EXPECT_TRUE(std::isnan(csv.at("settling_time_1mm")[0]));
  EXPECT_EQ(csv.at("converged")[1], 1.0);
  EXPECT_EQ(csv.at("bound_active")[1], 0.0);
  design::ForceDesignResult r;
  r.targets = {Vec2(-0.2, 0.2)};
  r.thetas = {Vec2(1.5, 2.1)};
  r.design.k_e = Vec6::Constant(100);
  r.design.v_d = {Vec6::Constant(90)};
  r.design.stiffness_eigenvalues = {Vec2(1, 2)};
  r.design.total_force = 540;
  r.design.uniform_gamma = std::numeric_limits<double>::infinity();  // no uniform k_e meets the constraints
  r.design.uniform_total_force = std::numeric_limits<double>::infinity();
  const nlohmann::json fj = write_design_force(dir / "force", r);
  EXPECT_TRUE(fj["uniform"]["gamma"].is_null());
  EXPECT_TRUE(fj["reduction"].is_null());
  EXPECT_EQ(fj["targets"][0]["v_d"][0], 90.0);
  EXPECT_EQ(nlohmann::json::parse(test::read_file(dir / "force" / "design_force.json")), fj);
}

}  // namespace
}  // namespace mskstab::io
