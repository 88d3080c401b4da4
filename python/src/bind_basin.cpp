// Python bindings of the convergence regions (basin::, mskstab basin).
#include "common.hpp"

namespace mskstab::python {

namespace {

struct BasinResult {
  io::Config config;
  basin::BasinAnalysis a;
};

py::dict basin_map_dict(const basin::Map& m) {
  py::list status, convergence, why, evidence;
  for (const auto& c : m.cells) {
    status.append(c.status_known ? std::string(to_string(c.status)) : std::string("not inferred"));
    convergence.append(to_string(c.convergence));
    why.append(c.simulated ? std::string(to_string(c.why)) : std::string("not simulated"));
    evidence.append(to_string(c.evidence));
  }
  const py::object array = py::module_::import("numpy").attr("array");
  return py::dict(
      "delay"_a = m.delay, "fixed_end"_a = to_python(io::matrix(m.fixed_end)), "spacing"_a = m.spacing,
      "x"_a = rows(m.cells, 2, [](const basin::Cell& c, py::ssize_t k) { return c.x[k]; }),
      "convergence"_a = array(convergence),
      "convergence_code"_a = codes(m.cells, [](const basin::Cell& c) { return c.convergence; }),
      "convergence_names"_a = names<basin::Convergence>(), "why_not_converged"_a = array(why),
      "evidence"_a = array(evidence), "status_at_t_final"_a = array(status),
      "simulated"_a = flags(m.cells, [](const basin::Cell& c) { return c.simulated; }),
      "horizon"_a = column(m.cells, [](const basin::Cell& c) { return c.simulated ? c.horizon : std::nan(""); }),
      "settling_time"_a = column(m.cells, [](const basin::Cell& c) { return value_or_nan(c.settling_time); }),
      "settling_time_1mm"_a = column(m.cells, [](const basin::Cell& c) { return value_or_nan(c.settling_time_1mm); }),
      "settling_time_5mm"_a = column(m.cells, [](const basin::Cell& c) { return value_or_nan(c.settling_time_5mm); }),
      "peak_tension"_a = column(m.cells, [](const basin::Cell& c) { return c.peak_tension; }),
      "final_error"_a = column(m.cells, [](const basin::Cell& c) { return c.final_error; }),
      "lk"_a = flags(m.cells, [](const basin::Cell& c) { return c.lk; }),
      "all_converge_radius"_a = m.all_converge_radius, "all_settled_radius"_a = m.all_settled_radius);
}

}  // namespace

void bind_basin(py::module_& m) {
  // ---- basin
  py::class_<BasinResult>(m, "BasinAnalysis",
                          R"(Convergence regions of the nonlinear delayed arm by simulation (mskstab basin).
maps: one dict per delay of the sweep (increasing): delay [s], fixed_end (2,) [m], spacing [m],
x (n, 2) [m] (start points, or targets with basin.over = 'targets'), convergence (n,) str (the verdict:
'converged', 'slow', 'not_converged'), convergence_code (n,) int8 (the index of the verdict in
convergence_names, for maps: BasinAnalysis.grid('convergence_code')), why_not_converged (n,) str ('still_moving', 'at_rest_elsewhere',
'in_band_without_evidence', 'diverged', '' when converged, 'not simulated' for inferred cells), evidence
(n,) str ('local_decay', 'deep_in_band', 'none'), status_at_t_final (n,) str ('settled', 'not_settled',
'diverged'; inferred cells are 'settled' or 'not_settled' where they converge, else 'not inferred'), simulated (n,) bool, horizon (n,) [s] (the run the verdict comes from), settling_time (n,)
[s] (of that run), settling_time_1mm, settling_time_5mm (n,) [s] (of the run to t_final; nan when not
settled or not simulated), peak_tension (n,) [N], final_error (n,) [m], lk (n,) bool,
all_converge_radius and all_settled_radius [m] or None.
bisection_maps: the regional margin's bisection, in the order made, as maps.)")
      .def_property_readonly(
          "maps",
          [](const BasinResult& r) {
            py::list l;
            for (const auto& mp : r.a.sweep.maps) l.append(basin_map_dict(mp));
            return l;
          },
          "The maps, one per delay.")
      .def_property_readonly(
          "bisection_maps",
          [](const BasinResult& r) {
            py::list l;
            for (const auto& mp : r.a.sweep.bisection) l.append(basin_map_dict(mp));
            return l;
          },
          "The maps of the regional margin's bisection, in the order made.")
      .def_property_readonly(
          "regional_delay_margin", [](const BasinResult& r) { return r.a.sweep.regional_delay_margin; },
          "Largest delay up to which every start of the region converges [s]; None when there is none or none was "
          "looked for (one delay: summary['regional_delay_margin']['swept'] is False).")
      .def_property_readonly(
          "summary", [](const BasinResult& r) { return to_python(io::basin_summary(r.a)); }, "summary.json as a dict.")
      .def_readonly("config", &BasinResult::config, "The configuration (mskstab.Config).")
      .def(
          "save",
          [](const BasinResult& r, const fs::path& out, bool figures, const std::string& format, int dpi) {
            save_to(out, [&](const fs::path& d) { io::write_basin(d, r.a, figures_of(figures, format, dpi)); });
          },
          py::arg("out"), py::arg("figures") = false, py::arg("format") = "png", py::arg("dpi") = 130,
          "Writes basin.csv, delays.csv, gains.csv, summary.json (and PNGs) into `out`, as `mskstab basin`.");
  m.def(
      "basin",
      [](const py::object& config, const std::vector<std::string>& overrides,
         const std::optional<std::string>& controller, const std::optional<std::string>& over, long long threads,
         bool progress) {
        io::Config c = make_config(config, overrides);
        io::apply_command_options(c, {.controller = controller, .over = over}, "");
        const sweep::SweepOptions sw = sweep_options(threads, progress);
        return run_released([c, sw](const StopToken& stop) {
          return BasinResult{c, within("basin", [&] {
                               return basin::basin_analysis(c.setup, c.basin, c.analysis.roots, with_stop(sw, stop));
                             })};
        });
      },
      py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{}, py::kw_only(),
      py::arg("controller") = py::none(), py::arg("over") = py::none(), py::arg("threads") = 0,
      py::arg("progress") = false,
      (std::string(R"(Convergence regions by simulation over a sweep of delays ([basin] keys), with the regional delay
margin and the optional gain map. Returns a mskstab.BasinAnalysis.

    controller: 'fbff', 'ff' or 'fb'; default: controller.kind.
    over: 'starts' or 'targets'; default: basin.over.)") +
       kSweepArgs + kConfigArgs)
          .c_str());
}

}  // namespace mskstab::python
