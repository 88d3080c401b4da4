// Python bindings of the gain design: tuning, the Pareto front, the internal-force design.
#include "common.hpp"

namespace mskstab::python {

namespace {

struct Tuned {
  io::Config config;
  design::TuneResult r;
};
struct ScheduleTuned {
  io::Config config;
  design::ScheduleTuneResult r;
};
struct ParetoResult {
  io::Config config;
  design::ParetoFront f;
};
struct ForceDesigned {
  io::Config config;
  design::ForceDesignResult r;
};

}  // namespace

void bind_design(py::module_& m) {
  // ---- design
  py::class_<Tuned>(m, "TuneResult", "A gain tuning (mskstab tune).")
      .def_property_readonly(
          "summary", [](const Tuned& r) { return to_python(io::tune_json(r.r)); },
          "best.json as a dict (best gains, settling_time_1mm [s], peak_tension [N], ..., the paper's gains).")
      .def_property_readonly(
          "variables", [](const Tuned& r) { return design::variable_names(r.r.options, r.r.muscles); },
          "Names of the tuned variables (columns of history_x).")
      .def_property_readonly(
          "history_objective",
          [](const Tuned& r) { return column(r.r.summary.history, [](const auto& e) { return e.objective; }); },
          "Objective of every evaluation, in order [1].")
      .def_property_readonly(
          "history_max_violation",
          [](const Tuned& r) { return column(r.r.summary.history, [](const auto& e) { return e.max_violation; }); },
          "Largest constraint violation of every evaluation [1].")
      .def_property_readonly(
          "history_x",
          [](const Tuned& r) {
            const auto n = static_cast<py::ssize_t>(design::variable_names(r.r.options, r.r.muscles).size());
            return rows(r.r.summary.history, n,
                        [](const auto& e, py::ssize_t k) { return e.x[static_cast<std::size_t>(k)]; });
          },
          "Variables of every evaluation, shape (evaluations, len(variables)) (units as named).")
      .def_property_readonly(
          "outcome", [](const Tuned& r) { return r.r.resimulated; }, "The best gains re-simulated (mskstab.Outcome).")
      .def_property_readonly(
          "paper_outcome", [](const Tuned& r) { return r.r.paper; },
          "The configured FB+FF gains re-simulated the same way.")
      .def_readonly("config", &Tuned::config, "The configuration (mskstab.Config).")
      .def(
          "save",
          [](const Tuned& r, const fs::path& out, bool figures, const std::string& format, int dpi) {
            save_to(out,
                    [&](const fs::path& d) { io::write_tune(d, r.r, r.config, figures_of(figures, format, dpi)); });
          },
          py::arg("out"), py::arg("figures") = false, py::arg("format") = "png", py::arg("dpi") = 130,
          "Writes best.json, history.csv (and convergence.png) into `out`, as `mskstab tune`.");
  m.def(
      "tune",
      [](const py::object& config, const std::vector<std::string>& overrides, const std::optional<std::string>& solver,
         const std::optional<std::string>& algorithm, bool progress) {
        io::Config c = make_config(config, overrides);
        io::apply_command_options(c, {.solver = solver, .algorithm = algorithm}, "");
        return run_released([c, progress](const StopToken& stop) {
          auto report = [progress](std::size_t n, double s) {
            if (progress) progress_to_python(fmt::format("tune: {}\n", design::tuning_progress(n, s)));
          };
          return Tuned{
              c, within("design", [&] { return design::tune(c.setup, c.design, c.analysis.roots, report, stop); })};
        });
      },
      py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{}, py::kw_only(),
      py::arg("solver") = py::none(), py::arg("algorithm") = py::none(), py::arg("progress") = false,
      (std::string(R"(Tunes kp, kv, gamma (or the [design] variables) against the simulated settling time and peak
tension, with the [design] constraints. Returns a mskstab.TuneResult.

    solver: 'nlopt' or 'ipopt'; default: design.solver.
    algorithm: NLopt global algorithm by name (e.g. 'GN_DIRECT_L'); default: design.nlopt.algorithm.
    progress: report progress on sys.stderr (a notebook shows it).)") +
       kConfigArgs)
          .c_str());

  py::class_<ScheduleTuned>(m, "ScheduleTuneResult", "A gain-schedule design (mskstab tune-schedule).")
      .def_property_readonly(
          "summary", [](const ScheduleTuned& r) { return to_python(io::tune_schedule_json(r.r)); },
          "best.json as a dict (schedule: driven_by, knots [s] or error_scale [m], gamma [N], kp [N/m], kv [N s/m]; "
          "settling_time_1mm [s], "
          "peak_tension [N], ..., the constant gains it replaces, gradient_check).")
      .def_property_readonly(
          "variables", [](const ScheduleTuned& r) { return design::schedule_variable_names(r.r.options.schedule); },
          "Names of the designed values, gamma[1..K], kp[1..K], kv[1..K] (or gamma[far], gamma[near], ...: the "
          "error blend), the columns of history_x.")
      .def_property_readonly(
          "history_objective",
          [](const ScheduleTuned& r) { return column(r.r.summary.history, [](const auto& e) { return e.objective; }); },
          "Objective of every evaluation, in order [1].")
      .def_property_readonly(
          "history_max_violation",
          [](const ScheduleTuned& r) {
            return column(r.r.summary.history, [](const auto& e) { return e.max_violation; });
          },
          "Largest constraint violation of every evaluation [1].")
      .def_property_readonly(
          "history_x",
          [](const ScheduleTuned& r) {
            const auto n = static_cast<py::ssize_t>(3 * r.r.options.schedule.levels().size());
            return rows(r.r.summary.history, n,
                        [](const auto& e, py::ssize_t k) { return e.x[static_cast<std::size_t>(k)]; });
          },
          "Values of every evaluation, shape (evaluations, len(variables)) (units as named).")
      .def_property_readonly(
          "outcome", [](const ScheduleTuned& r) { return r.r.resimulated; },
          "The best schedule re-simulated, dopri5 at 1e-10 (mskstab.Outcome).")
      .def_property_readonly(
          "constant_outcome", [](const ScheduleTuned& r) { return r.r.constant; },
          "The configured constant FB+FF gains re-simulated the same way.")
      .def_readonly("config", &ScheduleTuned::config, "The configuration (mskstab.Config).")
      .def(
          "save",
          [](const ScheduleTuned& r, const fs::path& out, bool figures, const std::string& format, int dpi) {
            save_to(out, [&](const fs::path& d) {
              io::write_tune_schedule(d, r.r, r.config, figures_of(figures, format, dpi));
            });
          },
          py::arg("out"), py::arg("figures") = false, py::arg("format") = "png", py::arg("dpi") = 130,
          "Writes best.json, history.csv, schedule.csv, gradient_check.csv (and the figures) into `out`, as "
          "`mskstab tune-schedule`.");
  m.def(
      "tune_schedule",
      [](const py::object& config, const std::vector<std::string>& overrides, const std::optional<std::string>& solver,
         const std::optional<std::string>& algorithm, bool progress) {
        io::Config c = make_config(config, overrides);
        io::apply_command_options(c, {.solver = solver, .algorithm = algorithm}, "");
        return run_released([c, progress](const StopToken& stop) {
          auto report = [progress](std::size_t n, double s) {
            if (progress) progress_to_python(fmt::format("tune-schedule: {}\n", design::tuning_progress(n, s)));
          };
          return ScheduleTuned{c, within("design", [&] {
                                 return design::tune_schedule(c.setup, c.design, c.analysis.roots, report, stop);
                               })};
        });
      },
      py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{}, py::kw_only(),
      py::arg("solver") = py::none(), py::arg("algorithm") = py::none(), py::arg("progress") = false,
      (std::string(R"(Designs gamma(t), kp(t), kv(t) on the [design.schedule] knots: NLopt on the true settling
time, or Ipopt on a smooth objective with exact gradients, with the [design] constraints and
scenarios. Returns a mskstab.ScheduleTuneResult.

    solver: 'nlopt' or 'ipopt'; default: design.solver.
    algorithm: NLopt global algorithm by name (e.g. 'GN_DIRECT_L'); default: design.nlopt.algorithm.
    progress: report progress on sys.stderr (a notebook shows it).)") +
       kConfigArgs)
          .c_str());

  py::class_<ParetoResult>(m, "ParetoFront",
                           R"(Front of settling time against peak tension (mskstab pareto). Per point, shape (k,):
peak_max [N] (the bound), kp [N/m], kv [N s/m], gamma [N], settling_time_1mm [s] (nan when not
settled), peak_tension [N], feasible (bool).)")
      .def_property_readonly(
          "peak_max",
          [](const ParetoResult& r) { return column(r.f.points, [](const auto& p) { return p.peak_max; }); },
          "The bound P_max of each point [N].")
      .def_property_readonly(
          "kp", [](const ParetoResult& r) { return column(r.f.points, [](const auto& p) { return p.x[0]; }); },
          "kp [N/m].")
      .def_property_readonly(
          "kv", [](const ParetoResult& r) { return column(r.f.points, [](const auto& p) { return p.x[1]; }); },
          "kv [N s/m].")
      .def_property_readonly(
          "gamma", [](const ParetoResult& r) { return column(r.f.points, [](const auto& p) { return p.x[2]; }); },
          "gamma [N].")
      .def_property_readonly(
          "settling_time_1mm",
          [](const ParetoResult& r) {
            return column(r.f.points, [](const auto& p) { return value_or_nan(p.outcome.settling_time_1mm); });
          },
          "t_s(1 mm) re-simulated [s]; nan when not settled.")
      .def_property_readonly(
          "peak_tension",
          [](const ParetoResult& r) {
            return column(r.f.points, [](const auto& p) { return p.outcome.peak_tension; });
          },
          "Peak tension re-simulated [N].")
      .def_property_readonly(
          "feasible", [](const ParetoResult& r) { return flags(r.f.points, [](const auto& p) { return p.feasible; }); },
          "The point meets its constraints.")
      .def_property_readonly(
          "converged",
          [](const ParetoResult& r) { return flags(r.f.points, [](const auto& p) { return p.converged; }); },
          "The point's solver converged locally (status 'converged_locally'); False: it stopped at its budget "
          "or short of convergence.")
      .def_property_readonly(
          "status",
          [](const ParetoResult& r) {
            py::list out;
            for (const auto& p : r.f.points) out.append(to_string(p.status));
            return out;
          },
          "What each point's solver reached: 'converged_locally', 'budget_exhausted', 'stopped', 'infeasible' or "
          "'failed' (never a proof of optimality).")
      .def_property_readonly(
          "bound_active",
          [](const ParetoResult& r) { return flags(r.f.points, [](const auto& p) { return p.bound_active(); }); },
          "The re-simulated peak tension is within 1 % of the point's bound peak_max.")
      .def_property_readonly(
          "paper_fbff", [](const ParetoResult& r) { return r.f.paper_fbff; },
          "The configured FB+FF gains re-simulated (mskstab.Outcome).")
      .def_property_readonly(
          "paper_ff", [](const ParetoResult& r) { return r.f.paper_ff; },
          "FF at its configured gamma (mskstab.Outcome).")
      .def_property_readonly(
          "summary", [](const ParetoResult& r) { return to_python(io::pareto_json(r.f)); }, "pareto.json as a dict.")
      .def_readonly("config", &ParetoResult::config, "The configuration (mskstab.Config).")
      .def(
          "save",
          [](const ParetoResult& r, const fs::path& out, bool figures, const std::string& format, int dpi) {
            save_to(out, [&](const fs::path& d) { io::write_pareto(d, r.f, figures_of(figures, format, dpi)); });
          },
          py::arg("out"), py::arg("figures") = false, py::arg("format") = "png", py::arg("dpi") = 130,
          "Writes pareto.csv, pareto.json (and pareto.png) into `out`, as `mskstab pareto`.");
  m.def(
      "pareto",
      [](const py::object& config, const std::vector<std::string>& overrides, long long threads, bool progress) {
        const io::Config c = make_config(config, overrides);
        const sweep::SweepOptions sw = sweep_options(threads, progress);
        return run_released([c, sw, progress](const StopToken& stop) {
          auto report = [&](std::size_t i, const design::ParetoPoint& p, double s) {
            if (progress)
              progress_to_python(fmt::format("pareto: {}\n", design::progress_line(p, i, c.design.pareto_points, s)));
          };
          return ParetoResult{c, within("design", [&] {
                                return design::pareto_front(c.setup, c.design, c.analysis.roots, report,
                                                            with_stop(sw, stop));
                              })};
        });
      },
      py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{}, py::kw_only(),
      py::arg("threads") = 0, py::arg("progress") = false,
      (std::string("Front of settling time against peak tension by the epsilon-constraint method, with the paper's\n"
                   "FB+FF and FF points (design.pareto_points points). With design.pareto_warm_start = false the\n"
                   "points are solved independently, on `threads` threads. Returns a mskstab.ParetoFront.\n") +
       kSweepArgs + kConfigArgs)
          .c_str());

  py::class_<ForceDesigned>(m, "ForceDesignResult", "An internal-force design (mskstab design-force).")
      .def_property_readonly(
          "k_e", [](const ForceDesigned& r) { return to_python(io::matrix(r.r.design.k_e)); },
          "Designed internal-force gains, one per muscle of the arm, shape (m,) [N].")
      .def_property_readonly(
          "summary", [](const ForceDesigned& r) { return to_python(io::design_force_json(r.r)); },
          "design_force.json as a dict (k_e [N], per-target v_d [N] and K_ff eigenvalues [N m/rad], total_force [N], "
          "status, ...).")
      .def_readonly("config", &ForceDesigned::config, "The configuration (mskstab.Config).")
      .def(
          "save",
          [](const ForceDesigned& r, const fs::path& out, bool figures, const std::string& format, int dpi) {
            save_to(out, [&](const fs::path& d) { io::write_design_force(d, r.r, figures_of(figures, format, dpi)); });
          },
          py::arg("out"), py::arg("figures") = false, py::arg("format") = "png", py::arg("dpi") = 130,
          "Writes design_force.json (and the force figure) into `out`, as `mskstab design-force`.");
  m.def(
      "design_force",
      [](const py::object& config, const std::vector<std::string>& overrides) {
        const io::Config c = make_config(config, overrides);
        return run_released([c](const StopToken&) {
          return ForceDesigned{
              c, within("force_design", [&] { return design::force_design_analysis(c.setup, c.force_design); })};
        });
      },
      py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{},
      (std::string("Internal-force design with Ipopt: least total internal force k_e subject to v_d >= v_min and\n"
                   "K_ff >= kappa I ([force_design]). Returns a mskstab.ForceDesignResult.\n") +
       kConfigArgs)
          .c_str());
}

}  // namespace mskstab::python
