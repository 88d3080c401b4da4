#include "mskstab/io/design_output.hpp"

#include <cmath>

#include <fmt/format.h>

#include "mskstab/design/internal/criteria.hpp"
#include "mskstab/io/simulation_output.hpp"

namespace mskstab::io {

namespace {

nlohmann::json opt(const std::optional<double>& v) { return v ? number(*v) : nlohmann::json(nullptr); }
double opt_nan(const std::optional<double>& v) { return v ? *v : std::nan(""); }

nlohmann::json gains_json(const control::Gains& g, design::Variables v) {
  if (v == design::Variables::Uniform) return {{"kp", g.kp[0]}, {"kv", g.kv[0]}, {"gamma", g.gamma}};
  nlohmann::json j{{"Kp", matrix(g.kp)}, {"Kv", matrix(g.kv)}};
  if (g.k_e)
    j["k_e"] = *g.k_e;
  else
    j["gamma"] = g.gamma;
  return j;
}

// history.csv of a solve: every evaluation's objective, largest violation and variables.
Csv history_csv(const design::SolverSummary& s, const std::vector<std::string>& names) {
  std::vector<std::string> header{"evaluation", "objective [1]", "max_violation [1]"};
  header.insert(header.end(), names.begin(), names.end());
  Csv h(header);
  for (std::size_t k = 0; k < s.history.size(); ++k) {
    std::vector<double> row{static_cast<double>(k + 1), s.history[k].objective, s.history[k].max_violation};
    row.insert(row.end(), s.history[k].x.begin(), s.history[k].x.end());
    h.row(row);
  }
  return h;
}

}  // namespace

nlohmann::json tune_json(const design::TuneResult& r) {
  const design::TuningOptions& o = r.options;
  const design::DesignPoint& d = r.best;
  const simulation::Outcome& re = r.resimulated;
  nlohmann::json j;
  // A rejected best point (no valid gains found) has no outcome: null, not the tuner's penalties.
  auto valid = [&](double v) { return d.valid ? number(v) : nlohmann::json(nullptr); };
  j["gains"] = gains_json(d.gains, o.variables);
  j["settling_time_1mm"] = opt(re.settling_time_1mm);
  j["settling_time_5mm"] = opt(re.settling_time_5mm);
  j["peak_tension"] = valid(re.peak_tension);
  j["min_demanded_tension"] = valid(re.min_demanded_tension);
  j["spectral_abscissa"] = valid(d.spectral_abscissa);
  j["clamp_active_at_target"] = d.clamp_active_at_target;  // then spectral_abscissa is the unclamped arm's
  j["decay_constraint_note"] =
      r.decay_constraint_note.empty() ? nlohmann::json(nullptr) : nlohmann::json(r.decay_constraint_note);
  j["status"] = mskstab::to_string(r.summary.status);  // what the solver reached: never a claim of optimality
  j["converged"] = r.summary.converged;
  j["simulation_status"] = d.valid ? mskstab::to_string(re.status) : "invalid";
  j["evaluations"] = r.summary.evaluations;
  j["simulations"] = r.simulations;
  j["wall_time"] = r.wall_time;
  j["time_per_simulation"] = r.simulations ? r.wall_time / static_cast<double>(r.simulations) : 0.0;
  j["solver"] = mskstab::to_string(o.solver);
  j["algorithm"] = design::algorithm_name(o);
  j["termination"] = r.summary.termination;
  j["message"] =
      r.decay_constraint_note.empty() ? r.summary.message : r.summary.message + "; " + r.decay_constraint_note;
  j["objective"] = number(r.summary.objective);
  j["max_constraint_violation"] = number(r.summary.max_violation);
  j["in_tuner"] = {{"settling_time", valid(d.settling_time)},
                   {"peak_tension", valid(d.peak_tension)},
                   {"method", mskstab::to_string(o.method)},
                   {"step", o.step},
                   {"settling_time_1mm", opt(d.settling_time_1mm)}};
  j["paper_fbff"] = {{"gains", gains_json(r.paper_gains, design::Variables::Uniform)},
                     {"settling_time_1mm", opt(r.paper.settling_time_1mm)},
                     {"settling_time_5mm", opt(r.paper.settling_time_5mm)},
                     {"peak_tension", number(r.paper.peak_tension)}};
  j["beats_paper_on_both"] = r.beats_paper_on_both;
  j["units"] = {{"settling_time_1mm", "s"}, {"peak_tension", "N"}, {"spectral_abscissa", "1/s"}, {"wall_time", "s"}};
  j["version"] = version();
  return j;
}

nlohmann::json write_tune(const std::filesystem::path& dir, const design::TuneResult& r, const Config& config,
                          const Figures& figures) {
  ensure_directory(dir);
  nlohmann::json j = tune_json(r);
  Config record = config;  // the configuration of this tuning: its own options
  record.design = r.options;
  j["config"] = to_json(record);
  write_json(dir / "best.json", j);
  history_csv(r.summary, design::variable_names(r.options, r.muscles)).write(dir / "history.csv");
  if (figures.draw) plot("convergence", {dir.string()}, figures);
  return j;
}

nlohmann::json tune_schedule_json(const design::ScheduleTuneResult& r) {
  const design::TuningOptions& o = r.options;
  const design::SchedulePoint& d = r.best;
  const simulation::Outcome& re = r.resimulated;
  auto valid = [&](double v) { return d.valid ? number(v) : nlohmann::json(nullptr); };
  const bool smooth = o.solver == design::Solver::Ipopt;
  nlohmann::json j;
  j["schedule"] = {{"driven_by", mskstab::to_string(r.schedule.driven_by)},
                   {"gamma", *r.schedule.gamma},
                   {"kp", *r.schedule.kp},
                   {"kv", *r.schedule.kv}};
  if (r.schedule.by_error())
    j["schedule"]["error_scale"] = *r.schedule.error_scale;
  else
    j["schedule"]["knots"] = *r.schedule.knots;
  j["final_gains"] = gains_json(r.final_gains, design::Variables::Uniform);
  j["settling_time_1mm"] = opt(re.settling_time_1mm);
  j["settling_time_5mm"] = opt(re.settling_time_5mm);
  j["peak_tension"] = valid(re.peak_tension);
  j["min_demanded_tension"] = valid(re.min_demanded_tension);
  j["simulation_status"] = d.valid ? mskstab::to_string(re.status) : "invalid";
  j["resimulated"] = "the best schedule on the configured scenario, dopri5 at 1e-10";
  // The certified bound, or null where the root search could not prove one (the tuner's cap).
  const bool proven = d.valid && d.spectral_abscissa < design::internal::kUnprovenAbscissa;
  j["spectral_abscissa"] = proven ? number(d.spectral_abscissa) : nlohmann::json(nullptr);
  j["status"] = mskstab::to_string(r.summary.status);  // what the solver reached: never a claim of optimality
  j["converged"] = r.summary.converged;
  j["evaluations"] = r.summary.evaluations;
  j["simulations"] = r.simulations;
  j["wall_time"] = r.wall_time;
  j["solver"] = mskstab::to_string(o.solver);
  j["algorithm"] = smooth ? "ipopt (smooth objective, exact gradients by forward sensitivities)"
                          : o.nlopt.algorithm + " + " + o.nlopt.local_algorithm;
  j["termination"] = r.summary.termination;
  j["message"] = r.summary.message;
  j["objective"] = number(r.summary.objective);
  j["max_constraint_violation"] = number(r.summary.max_violation);
  nlohmann::json in{{"method", "rk4"}, {"step", o.step}};
  if (smooth) {
    in["tracking"] = valid(d.smooth.tracking);
    in["soft_peak_tension"] = valid(d.smooth.peak_tension);
    in["soft_least_demand"] = valid(d.smooth.least_demand);
  } else {
    in["settling_time"] = valid(d.settling_time);
    in["peak_tension"] = valid(d.peak_tension);
    in["min_demanded_tension"] = valid(d.min_demanded_tension);
  }
  j["in_tuner"] = in;
  j["constant"] = {{"gains", gains_json(r.constant_gains, design::Variables::Uniform)},
                   {"settling_time_1mm", opt(r.constant.settling_time_1mm)},
                   {"settling_time_5mm", opt(r.constant.settling_time_5mm)},
                   {"peak_tension", number(r.constant.peak_tension)}};
  if (!r.perturbed_arms.empty()) {
    // The arms of design.perturbation, each with the best schedule and the constant gains on it.
    nlohmann::json arms = nlohmann::json::array();
    for (std::size_t i = 0; i < r.perturbed_arms.size(); ++i) {
      nlohmann::json links = nlohmann::json::array();
      for (const design::LinkScale& l : r.perturbed_arms[i])
        links.push_back({{"mass", l.mass}, {"inertia", l.inertia}, {"viscosity", l.viscosity}});
      nlohmann::json a{{"factors", links}};
      if (i < r.perturbed.size()) {
        a["settling_time_1mm"] = opt(r.perturbed[i].settling_time_1mm);
        a["peak_tension"] = number(r.perturbed[i].peak_tension);
        a["simulation_status"] = mskstab::to_string(r.perturbed[i].status);
      }
      a["constant"] = {{"settling_time_1mm", opt(r.constant_perturbed[i].settling_time_1mm)},
                       {"peak_tension", number(r.constant_perturbed[i].peak_tension)}};
      arms.push_back(a);
    }
    j["perturbed"] = {{"arms", arms},
                      {"what",
                       "the best schedule and the constant gains on each perturbed arm of design.perturbation (each "
                       "link's mass, inertia and viscosity times the factors; the controller nominal), dopri5 at "
                       "1e-10"}};
  }
  if (smooth && !r.gradient_check.steps.empty())
    j["gradient_check"] = {{"worst_relative_error", number(r.gradient_check.worst_at_best_step)},
                           {"at_relative_step", r.gradient_check.best_step},
                           {"what",
                            "exact gradients of the smooth objectives at the start against central "
                            "differences of the same run (gradient_check.csv)"}};
  j["units"] = {{"knots", "s"},    {"error_scale", "m"},       {"gamma", "N"},        {"kp", "N/m"},
                {"kv", "N s/m"},   {"settling_time_1mm", "s"}, {"peak_tension", "N"}, {"spectral_abscissa", "1/s"},
                {"wall_time", "s"}};
  j["version"] = version();
  return j;
}

nlohmann::json write_tune_schedule(const std::filesystem::path& dir, const design::ScheduleTuneResult& r,
                                   const Config& config, const Figures& figures) {
  ensure_directory(dir);
  nlohmann::json j = tune_schedule_json(r);
  Config record = config;  // runs the best schedule: `mskstab simulate --config` of this config
  record.design = r.options;
  if (r.best.valid) {
    record.setup.controller.kind = control::ControllerKind::FbFf;
    record.setup.controller.fbff = r.final_gains;
    record.setup.controller.schedule = r.schedule;
  }
  j["config"] = to_json(record);
  write_json(dir / "best.json", j);
  history_csv(r.summary, design::schedule_variable_names(r.options.schedule)).write(dir / "history.csv");
  // The schedule every 10 ms over the run (or, for the error blend, every mm of the measured error up
  // to the start's), with the constant gains it replaces.
  const bool by_error = r.schedule.by_error();
  const std::vector<double> t = r.options.schedule.levels();
  Csv sch({by_error ? "error [m]" : "t [s]", "gamma [N]", "kp [N/m]", "kv [N s/m]", "constant_gamma [N]",
           "constant_kp [N/m]", "constant_kv [N s/m]"});
  const double span =
      by_error ? (config.setup.scenario.x0 - config.setup.scenario.x_d).norm() : config.setup.scenario.t_final;
  const double step = by_error ? 1e-3 : 0.01;
  const int n = static_cast<int>(t.size());
  for (int k = 0; k <= static_cast<int>(std::round(span / step)); ++k) {
    const double at = step * k;
    const double x = by_error ? control::formulas::closeness(at * at, *r.schedule.error_scale) : at;
    sch.row({at, control::formulas::schedule_value(t.data(), r.schedule.gamma->data(), n, x),
             control::formulas::schedule_value(t.data(), r.schedule.kp->data(), n, x),
             control::formulas::schedule_value(t.data(), r.schedule.kv->data(), n, x), r.constant_gains.gamma,
             r.constant_gains.kp[0], r.constant_gains.kv[0]});
  }
  sch.write(dir / "schedule.csv");
  const design::GradientCheck& g = r.gradient_check;
  if (!g.steps.empty()) {
    Csv gc({"relative_step [1]", "objective", "parameter", "exact [objective/parameter]", "relative_error [1]"});
    for (std::size_t k = 0; k < g.steps.size(); ++k)
      for (int i = 0; i < simulation::SmoothObjectives::kCount; ++i)
        for (std::size_t p = 0; p < g.parameters.size(); ++p) {
          const auto col = static_cast<Eigen::Index>(p);
          gc.row(std::vector<CsvCell>{g.steps[k], std::string(simulation::SmoothObjectives::name(i)), g.parameters[p],
                                      g.exact(i, col), g.error[k](i, col)});
        }
    gc.write(dir / "gradient_check.csv");
  }
  if (figures.draw) plot("schedule_design", {dir.string()}, figures);  // convergence, schedule, gradient check
  return j;
}

nlohmann::json pareto_json(const design::ParetoFront& f) {
  nlohmann::json pts = nlohmann::json::array();
  for (const design::ParetoPoint& p : f.points) {
    const simulation::Outcome& re = p.outcome;
    pts.push_back({{"peak_max", p.peak_max},
                   {"gains", gains_json(p.gains, design::Variables::Uniform)},
                   {"settling_time_1mm", opt(re.settling_time_1mm)},
                   {"peak_tension", number(re.peak_tension)},
                   {"feasible", p.feasible},
                   {"status", mskstab::to_string(p.status)},
                   {"converged", p.converged},
                   {"bound_active", p.bound_active()},
                   {"termination", p.termination}});
  }
  return nlohmann::json{
      {"points", pts},
      {"paper_fbff",
       {{"settling_time_1mm", opt(f.paper_fbff.settling_time_1mm)}, {"peak_tension", f.paper_fbff.peak_tension}}},
      {"paper_ff",
       {{"settling_time_1mm", opt(f.paper_ff.settling_time_1mm)}, {"peak_tension", f.paper_ff.peak_tension}}},
      {"simulations", f.simulations},
      {"wall_time", f.wall_time},
      {"front_at_or_below_paper_fbff", f.at_or_below_paper},
      {"bound_slack", design::ParetoPoint::kBoundSlack},
      {"notes",
       "status: what the solver reached (converged_locally, budget_exhausted, stopped, infeasible, failed; "
       "never a proof of optimality); bound_active: the re-simulated peak tension is within bound_slack "
       "(relative) of peak_max"},
      {"version", version()}};
}

nlohmann::json write_pareto(const std::filesystem::path& dir, const design::ParetoFront& f, const Figures& figures) {
  ensure_directory(dir);
  Csv csv({"peak_max [N]", "kp [N/m]", "kv [N s/m]", "gamma [N]", "settling_time_1mm [s]", "settling_time_5mm [s]",
           "peak_tension [N]", "feasible [1]", "converged [1]", "bound_active [1]"});
  for (const design::ParetoPoint& p : f.points) {
    const simulation::Outcome& re = p.outcome;
    csv.row({p.peak_max, p.x[0], p.x[1], p.x[2], opt_nan(re.settling_time_1mm), opt_nan(re.settling_time_5mm),
             re.peak_tension, double(p.feasible), double(p.converged), double(p.bound_active())});
  }
  csv.write(dir / "pareto.csv");
  const nlohmann::json j = pareto_json(f);
  write_json(dir / "pareto.json", j);
  if (figures.draw) plot("pareto", {dir.string()}, figures);
  return j;
}

nlohmann::json design_force_json(const design::ForceDesignResult& r) {
  const design::ForceDesign& d = r.design;
  nlohmann::json per = nlohmann::json::array();
  for (std::size_t i = 0; i < r.targets.size(); ++i)
    per.push_back({{"x_d", matrix(r.targets[i])},
                   {"theta_d", matrix(r.thetas[i])},
                   {"v_d", matrix(d.v_d[i])},
                   {"K_ff_eigenvalues", matrix(d.stiffness_eigenvalues[i])}});
  nlohmann::json j{{"k_e", matrix(d.k_e)},
                   {"arm", r.arm},
                   {"targets", per},
                   {"total_force", number(d.total_force)},
                   {"uniform", {{"gamma", number(d.uniform_gamma)}, {"total_force", number(d.uniform_total_force)}}},
                   {"reduction", number(d.reduction())},
                   {"v_min", r.options.v_min},
                   {"kappa", r.options.kappa},
                   {"status", mskstab::to_string(d.summary.status)},
                   {"converged", d.summary.converged},
                   {"termination", d.summary.termination},
                   {"message", d.summary.message},
                   {"solver", mskstab::to_string(r.options.solver)},
                   {"evaluations", d.summary.evaluations},
                   {"wall_time", r.wall_time},
                   {"units", {{"k_e", "N"}, {"v_d", "N"}, {"total_force", "N"}, {"K_ff_eigenvalues", "N m/rad"}}},
                   {"version", version()}};
  if (!r.muscle_names.empty()) j["muscles"] = r.muscle_names;
  return j;
}

nlohmann::json write_design_force(const std::filesystem::path& dir, const design::ForceDesignResult& r,
                                  const Figures& figures) {
  ensure_directory(dir);
  const nlohmann::json j = design_force_json(r);
  write_json(dir / "design_force.json", j);
  if (figures.draw) plot("design_force", {dir.string()}, figures);
  return j;
}

}  // namespace mskstab::io
