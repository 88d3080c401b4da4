#include "mskstab/design/tuning.hpp"

#include <fstream>

#include <nlohmann/json.hpp>

#include "helpers.hpp"
#include "mskstab/io/design_output.hpp"

namespace mskstab::design {
namespace {

// A smooth quadratic in (kp, kv, gamma) with one active linear constraint; optimum by hand:
// a = (kp - 20)/10, c = (gamma - 150)/100, a + c <= -0.5  =>  a = c = -0.25: kp = 17.5, gamma = 125, kv = 5.
Problem quadratic() {
  Problem p;
  p.names = {"kp", "kv", "gamma"};
  p.lower = {1, 0.5, 20};
  p.upper = {100, 30, 400};
  p.start = {12, 2.5, 200};
  p.objective = [](const Vector& x) {
    return std::pow((x[0] - 20) / 10, 2) + std::pow((x[1] - 5) / 2, 2) + std::pow((x[2] - 150) / 100, 2);
  };
  p.constraint_names = {"kp/10 + gamma/100 <= 3"};
  p.constraints = [](const Vector& x, Vector& g) { g = {x[0] / 10 + x[2] / 100 - 3}; };
  return p;
}

TEST(Design, BothBackEndsFindTheOptimumOfAKnownQuadratic) {
  const Vector expect{17.5, 5.0, 125.0};
  NloptOptions no;
  no.max_evaluations = 2000;
  no.local_evaluations = 2000;
  no.xtol_rel = 1e-10;
  const SolverSummary a = solve_nlopt(quadratic(), no);
  EXPECT_EQ(a.status, "optimal") << a.message;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(a.x[i], expect[i], 1e-3 * expect[i]) << "nlopt " << i;
  const SolverSummary b = solve_ipopt(quadratic(), IpoptOptions{});
  EXPECT_EQ(b.status, "optimal") << b.message;
  EXPECT_EQ(b.termination, "Solve_Succeeded");
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(b.x[i], expect[i], 1e-5 * expect[i]) << "ipopt " << i;
  EXPECT_NEAR(b.objective, 0.125, 1e-8);
}

TEST(Design, InternalForceDesignSatisfiesItsKktConditionsAndBothBackEndsAgree) {
  const model::ArmModel m = model::paper_model();
  const Vec2 th = model::inverse_kinematics(m.arm, Vec2(-0.2, 0.2), model::Branch::Up);
  ForceDesignOptions o;
  o.v_min = 10;
  o.kappa = 1.0;
  const ForceDesign ip = design_force(m, {th}, o);
  ASSERT_EQ(ip.summary.status, "optimal") << ip.summary.message;
  const Problem p = force_problem(m, {th}, o);
  // KKT: grad f + sum lambda_i grad g_i = 0, lambda >= 0, lambda_i g_i = 0, g <= 0.
  Vector gf, g;
  std::vector<Vector> J;
  p.objective_gradient(ip.summary.x, gf);
  p.constraints(ip.summary.x, g);
  p.constraint_jacobian(ip.summary.x, J);
  const Vector& lambda = ip.summary.multipliers;
  ASSERT_EQ(lambda.size(), g.size());
  double scale = 0;
  for (double v : gf) scale = std::max(scale, std::abs(v));
  for (int k = 0; k < 6; ++k) {
    double r = gf[k];
    for (std::size_t i = 0; i < g.size(); ++i) r += lambda[i] * J[i][k];
    EXPECT_LT(std::abs(r), 1e-6 * scale) << "stationarity " << k;
  }
  double gap = 0;  // sum lambda_i g_i bounds the suboptimality of the objective (duality gap)
  for (std::size_t i = 0; i < g.size(); ++i) {
    EXPECT_LE(g[i], 1e-7) << p.constraint_names[i];
    EXPECT_GE(lambda[i], -1e-8) << p.constraint_names[i];
    gap += std::abs(lambda[i] * g[i]);
  }
  EXPECT_LT(gap, 1e-7 * ip.total_force);
  EXPECT_GE(ip.v_d[0].minCoeff(), o.v_min - 1e-6);
  EXPECT_GE(ip.stiffness_eigenvalues[0].minCoeff(), o.kappa - 1e-6);
  // Lower total force than gamma [1..1] at the same minimum stiffness and v_min.
  EXPECT_LT(ip.total_force, ip.uniform_total_force);
  o.solver = "nlopt";
  const ForceDesign nl = design_force(m, {th}, o);
  EXPECT_NEAR(nl.total_force, ip.total_force, 1e-6 * ip.total_force);
  EXPECT_TRUE(test::MatricesNear(nl.v_d[0], ip.v_d[0], 1e-4));
}

io::Config small_budget(std::vector<std::string> more = {}) {
  more.push_back("design.max_evaluations=150");
  more.push_back("design.local_evaluations=40");
  return io::load_config(std::nullopt, more);
}

TEST(Design, TunedResultReportsWhatAFreshSimulationOfItsGainsGives) {
  const auto dir = std::filesystem::temp_directory_path() / "mskstab_test_tune";
  io::RunOptions run{dir, false, {}, nullptr};
  const io::Config c = small_budget({"design.peak_max=235"});
  const nlohmann::json j = io::write_tune(c, run);
  std::ifstream in(dir / "best.json");
  const nlohmann::json best = nlohmann::json::parse(in);
  EXPECT_EQ(best["gains"], j["gains"]);
  io::Config f = c;
  f.controller.fbff.kp = Vec2::Constant(best["gains"]["kp"].get<double>());
  f.controller.fbff.kv = Vec2::Constant(best["gains"]["kv"].get<double>());
  f.controller.fbff.gamma = best["gains"]["gamma"].get<double>();
  f.solver.dde.method = simulation::Method::Dopri5;
  const simulation::Outcome o = simulation::simulate(io::build_scenario(f));
  ASSERT_TRUE(o.settling_time_1mm);
  EXPECT_NEAR(best["settling_time_1mm"].get<double>(), *o.settling_time_1mm, 1e-9);
  EXPECT_NEAR(best["peak_tension"].get<double>(), o.peak_tension, 1e-9);
  // And the tuner's own (RK4, 5 ms) figures agree with the adaptive run to far below the band.
  EXPECT_NEAR(best["in_tuner"]["peak_tension"].get<double>(), o.peak_tension, 1e-3);
  EXPECT_LE(best["peak_tension"].get<double>(), 235 * (1 + 1e-6));
  EXPECT_EQ(best["status"], "optimal");
}

TEST(Design, InfeasibleProblemEndsWithAnInfeasibleStatusAndAClearMessage) {
  Tuner t(small_budget(), [] { TuningOptions o = small_budget().design; o.peak_max = 1.0; return o; }());
  const SolverSummary s = t.solve();
  EXPECT_EQ(s.status, "infeasible");
  EXPECT_FALSE(s.feasible);
  EXPECT_NE(s.message.find("no feasible point"), std::string::npos) << s.message;
  EXPECT_GT(s.max_violation, 0.5);  // peaks far above 1 N
}

TEST(Design, DivergedSimulationIsAVeryBadFiniteObjective) {
  Tuner t(small_budget(), small_budget().design);
  const Problem p = t.problem();
  const double f = p.objective({100, 0.5, 20});  // gains far into the unstable region
  EXPECT_TRUE(std::isfinite(f));
  EXPECT_GT(f, p.objective(p.start));
}

TEST(Design, RobustCriterionIsTheWorstOrTheMeanOverScenarios) {
  const io::Config c = small_budget();
  const Vector x{12, 2.5, 200};  // the paper's FB+FF gains
  std::vector<DesignPoint> single;
  for (double T : {0.2, 0.4}) {
    TuningOptions o = c.design;
    o.scenarios = {{c.scenario.x0, c.scenario.x_d, T}};
    single.push_back(Tuner(c, o).evaluate(x));
  }
  TuningOptions o = c.design;
  o.scenarios = {{c.scenario.x0, c.scenario.x_d, 0.2}, {c.scenario.x0, c.scenario.x_d, 0.4}};
  const DesignPoint worst = Tuner(c, o).evaluate(x);
  EXPECT_DOUBLE_EQ(worst.settling_time, std::max(single[0].settling_time, single[1].settling_time));
  EXPECT_DOUBLE_EQ(worst.peak_tension, std::max(single[0].peak_tension, single[1].peak_tension));
  EXPECT_DOUBLE_EQ(worst.spectral_abscissa, std::max(single[0].spectral_abscissa, single[1].spectral_abscissa));
  EXPECT_NE(single[0].settling_time, single[1].settling_time);  // the delay matters
  o.worst_case = false;
  const DesignPoint mean = Tuner(c, o).evaluate(x);
  EXPECT_NEAR(mean.settling_time, 0.5 * (single[0].settling_time + single[1].settling_time), 1e-12);
  EXPECT_NEAR(mean.peak_tension, 0.5 * (single[0].peak_tension + single[1].peak_tension), 1e-9);
}

TEST(Design, BadOptionsAreNamed) {
  test::ExpectInputError([] { io::load_config(std::nullopt, {"design.solver=cplex"}); }, {"design.solver", "cplex"});
  test::ExpectInputError([] { io::load_config(std::nullopt, {"design.kp_bounds=[5, 1]"}); }, {"design.kp_bounds"});
  test::ExpectInputError([] { io::load_config(std::nullopt, {"design.criterion=fast"}); }, {"design.criterion"});
  test::ExpectInputError([] {
    NloptOptions o;
    o.algorithm = "GN_NOPE";
    solve_nlopt(quadratic(), o);
  }, {"design.algorithm", "GN_NOPE"});
}

}  // namespace
}  // namespace mskstab::design
