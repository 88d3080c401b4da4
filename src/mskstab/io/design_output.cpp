#include "mskstab/io/design_output.hpp"

#include <chrono>

#include <fmt/format.h>

#include "mskstab/design/tuning.hpp"
#include "mskstab/io/output.hpp"
#include "mskstab/io/simulation_output.hpp"

namespace mskstab::io {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

nlohmann::json opt(const std::optional<double>& v) { return v ? number(*v) : nlohmann::json(nullptr); }

nlohmann::json gains_json(const control::Gains& g, design::Variables v) {
  if (v == design::Variables::Uniform) return {{"kp", g.kp[0]}, {"kv", g.kv[0]}, {"gamma", g.gamma}};
  nlohmann::json j{{"Kp", matrix(g.kp)}, {"Kv", matrix(g.kv)}};
  if (g.k_e) j["k_e"] = matrix(*g.k_e);
  else j["gamma"] = g.gamma;
  return j;
}

// The outcome of FB+FF gains on the configured scenario in the adaptive mode (dopri5, 1e-10).
simulation::Outcome resimulate(const Config& base, const control::Gains& g) {
  Config c = base;
  c.controller.kind = control::ControllerKind::FbFf;
  c.controller.fbff = g;
  c.solver.dde.method = simulation::Method::Dopri5;
  c.solver.dde.abs_tol = c.solver.dde.rel_tol = 1e-10;
  return simulation::simulate(build_scenario(c));
}

}  // namespace

nlohmann::json write_tune(const Config& c, const RunOptions& run) {
  build_scenario(c);  // the scenario itself must be valid (reachable ends, v_d > 0 at the paper's gains)
  design::Tuner tuner(c, c.design);
  ensure_directory(run.dir);
  const auto t0 = Clock::now();
  if (run.progress)
    tuner.progress = [&](std::size_t n) { run.progress(fmt::format("{} simulations, {:.1f} s", n, seconds_since(t0))); };
  const design::SolverSummary s = tuner.solve();
  const double wall = seconds_since(t0);
  const design::DesignPoint d = tuner.evaluate(s.x);
  const simulation::Outcome re = d.valid ? resimulate(c, d.gains) : simulation::Outcome{};
  const simulation::Outcome paper = resimulate(c, c.controller.fbff);

  nlohmann::json j;
  j["gains"] = gains_json(d.gains, c.design.variables);
  j["settling_time_1mm"] = opt(re.settling_time_1mm);
  j["settling_time_5mm"] = opt(re.settling_time_5mm);
  j["peak_tension"] = number(re.peak_tension);
  j["min_demanded_tension"] = number(re.min_demanded_tension);
  j["spectral_abscissa"] = number(d.spectral_abscissa);
  j["status"] = s.status;
  j["simulation_status"] = d.valid ? simulation::to_string(re.status) : "invalid";
  j["evaluations"] = s.evaluations;
  j["simulations"] = tuner.simulations();
  j["wall_time"] = wall;
  j["time_per_simulation"] = tuner.simulations() ? wall / tuner.simulations() : 0.0;
  j["solver"] = c.design.solver;
  j["algorithm"] = c.design.solver == "nlopt" ? c.design.nlopt.algorithm + " + " + c.design.nlopt.local_algorithm : "ipopt (smooth reformulation, finite differences)";
  j["termination"] = s.termination;
  j["message"] = s.message;
  j["objective"] = number(s.objective);
  j["max_constraint_violation"] = number(s.max_violation);
  j["in_tuner"] = {{"settling_time", d.settling_time}, {"peak_tension", d.peak_tension}, {"method", simulation::to_string(c.design.method)},
                   {"step", c.design.step}, {"settling_time_1mm", opt(d.settling_time_1mm)}};
  j["paper_fbff"] = {{"gains", gains_json(c.controller.fbff, design::Variables::Uniform)},
                     {"settling_time_1mm", opt(paper.settling_time_1mm)}, {"settling_time_5mm", opt(paper.settling_time_5mm)},
                     {"peak_tension", number(paper.peak_tension)}};
  const bool beats = re.settling_time_1mm && paper.settling_time_1mm && *re.settling_time_1mm < *paper.settling_time_1mm &&
                     re.peak_tension < paper.peak_tension;
  j["beats_paper_on_both"] = beats;
  j["units"] = {{"settling_time_1mm", "s"}, {"peak_tension", "N"}, {"spectral_abscissa", "1/s"}, {"wall_time", "s"}};
  j["version"] = version();
  j["config"] = to_json(c);
  write_json(run.dir / "best.json", j);

  std::vector<std::string> header{"evaluation", "objective [1]", "max_violation [1]"};
  for (const auto& n : design::variable_names(c.design)) header.push_back(n);
  Csv h(header);
  for (std::size_t k = 0; k < s.history.size(); ++k) {
    std::vector<double> row{static_cast<double>(k + 1), s.history[k].objective, s.history[k].max_violation};
    row.insert(row.end(), s.history[k].x.begin(), s.history[k].x.end());
    h.row(row);
  }
  h.write(run.dir / "history.csv");
  if (run.figures) plot("convergence", {run.dir.string()});
  return j;
}

nlohmann::json write_pareto(const Config& c, const RunOptions& run) {
  build_scenario(c);
  c.design.validate();
  ensure_directory(run.dir);
  const auto t0 = Clock::now();
  const auto& o = c.design;
  Csv csv({"peak_max [N]", "kp [N/m]", "kv [N s/m]", "gamma [N]", "settling_time_1mm [s]", "settling_time_5mm [s]",
           "peak_tension [N]", "feasible [1]"});
  nlohmann::json pts = nlohmann::json::array();
  design::Vector start;
  std::size_t sims = 0;
  for (int i = 0; i < o.pareto_points; ++i) {
    const double pmax = o.pareto_peak_min + (o.pareto_peak_max - o.pareto_peak_min) * i / (o.pareto_points - 1);
    design::TuningOptions ti = o;
    ti.variables = design::Variables::Uniform;
    ti.criterion = design::Criterion::Settling;
    ti.peak_max = pmax;
    ti.solver = "nlopt";
    design::Tuner tuner(c, ti);
    design::Problem p = tuner.problem();
    if (!start.empty()) p.start = start;  // warm start from the previous point
    const design::SolverSummary s = design::solve_nlopt(p, ti.nlopt);
    sims += tuner.simulations();
    const design::DesignPoint d = tuner.evaluate(s.x);
    if (s.feasible) start = s.x;
    const simulation::Outcome re = resimulate(c, d.gains);
    csv.row({pmax, s.x[0], s.x[1], s.x[2], re.settling_time_1mm ? *re.settling_time_1mm : NAN,
             re.settling_time_5mm ? *re.settling_time_5mm : NAN, re.peak_tension, double(s.feasible)});
    pts.push_back({{"peak_max", pmax}, {"gains", gains_json(d.gains, ti.variables)}, {"settling_time_1mm", opt(re.settling_time_1mm)},
                   {"peak_tension", number(re.peak_tension)}, {"feasible", s.feasible}, {"termination", s.termination}});
    if (run.progress)
      run.progress(fmt::format("[{}/{}] P_max = {:.1f} N: t_s(1 mm) = {} s, peak {:.1f} N ({:.1f} s)", i + 1, o.pareto_points, pmax,
                               re.settling_time_1mm ? fmt::format("{:.4f}", *re.settling_time_1mm) : "-", re.peak_tension,
                               seconds_since(t0)));
  }
  csv.write(run.dir / "pareto.csv");
  Config ff = c;
  ff.controller.kind = control::ControllerKind::Ff;
  ff.solver.dde.method = simulation::Method::Dopri5;
  const simulation::Outcome paper = resimulate(c, c.controller.fbff), ffo = simulation::simulate(build_scenario(ff));
  nlohmann::json j{{"points", pts},
                   {"paper_fbff", {{"settling_time_1mm", opt(paper.settling_time_1mm)}, {"peak_tension", paper.peak_tension}}},
                   {"paper_ff", {{"settling_time_1mm", opt(ffo.settling_time_1mm)}, {"peak_tension", ffo.peak_tension}}},
                   {"simulations", sims},
                   {"wall_time", seconds_since(t0)},
                   {"version", version()}};
  // The front passes at or below the paper's FB+FF point: some point with peak <= the paper's peak
  // settles no later.
  bool below = false;
  for (const auto& p : pts)
    below = below || (p["feasible"].get<bool>() && !p["settling_time_1mm"].is_null() && paper.settling_time_1mm &&
                      p["peak_tension"].get<double>() <= paper.peak_tension + 1e-9 &&
                      p["settling_time_1mm"].get<double>() <= *paper.settling_time_1mm);
  j["front_at_or_below_paper_fbff"] = below;
  write_json(run.dir / "pareto.json", j);
  if (run.figures) plot("pareto", {run.dir.string()});
  return j;
}

nlohmann::json write_design_force(const Config& c, const RunOptions& run) {
  const model::ArmModel m = build_model(c);
  std::vector<Vec2> targets = c.force.targets.empty() ? std::vector<Vec2>{c.scenario.x_d} : c.force.targets;
  std::vector<Vec2> thetas;
  for (std::size_t i = 0; i < targets.size(); ++i)
    thetas.push_back(model::inverse_kinematics(m.arm, targets[i], c.scenario.branch, fmt::format("design.force.targets[{}]", i + 1)));
  c.force.validate();
  ensure_directory(run.dir);
  const auto t0 = Clock::now();
  const design::ForceDesign d = design::design_force(m, thetas, c.force);
  nlohmann::json per = nlohmann::json::array();
  for (std::size_t i = 0; i < targets.size(); ++i)
    per.push_back({{"x_d", matrix(targets[i])}, {"theta_d", matrix(thetas[i])}, {"v_d", matrix(d.v_d[i])},
                   {"K_ff_eigenvalues", matrix(d.stiffness_eigenvalues[i])}});
  nlohmann::json j{{"k_e", matrix(d.k_e)},
                   {"targets", per},
                   {"total_force", d.total_force},
                   {"uniform", {{"gamma", number(d.uniform_gamma)}, {"total_force", number(d.uniform_total_force)}}},
                   {"reduction", std::isfinite(d.uniform_total_force) ? number(1 - d.total_force / d.uniform_total_force) : nlohmann::json(nullptr)},
                   {"v_min", c.force.v_min},
                   {"kappa", c.force.kappa},
                   {"status", d.summary.status},
                   {"termination", d.summary.termination},
                   {"message", d.summary.message},
                   {"solver", c.force.solver},
                   {"evaluations", d.summary.evaluations},
                   {"wall_time", seconds_since(t0)},
                   {"units", {{"k_e", "N"}, {"v_d", "N"}, {"total_force", "N"}, {"K_ff_eigenvalues", "N m/rad"}}},
                   {"version", version()}};
  write_json(run.dir / "design_force.json", j);
  return j;
}

}  // namespace mskstab::io
