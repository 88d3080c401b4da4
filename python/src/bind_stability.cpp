// Python bindings of the stability analyses: certified roots and margins, LK maps, charts, the
// feedforward potential and its map.
#include "common.hpp"

namespace mskstab::python {

namespace {

struct RootsResult {
  io::Config config;
  stability::RootsAnalysis a;
};
struct LkMapResult {
  io::Config config;
  stability::LkMapAnalysis a;
};
struct ChartResult {
  io::Config config;
  stability::ChartAnalysis a;
};
struct PotentialResult {
  io::Config config;
  stability::PotentialAnalysis a;
};
struct PotentialMapResult {
  io::Config config;
  stability::PotentialMapAnalysis a;
};

py::dict chart_dict(const stability::Chart& c, const char* x, const char* y) {
  const std::size_t nx = c.xs.size(), ny = c.ys.size();
  std::vector<double> stable(c.verdict.size());
  std::transform(c.verdict.begin(), c.verdict.end(), stable.begin(), verdict_value);
  auto d = py::dict(py::arg(x) = array1(c.xs), py::arg(y) = array1(c.ys),
                    "spectral_abscissa"_a = grid<double>(c.spectral_abscissa, nx, ny),
                    "stable"_a = grid<double>(stable, nx, ny),
                    "collocation_points"_a = grid<int>(c.collocation_points, nx, ny));
  // No LK columns on an arm of n != 2 joints ((26)-(27) are derived for two).
  if (!c.lk_target.empty()) d["lk_target"] = grid<bool>(c.lk_target, nx, ny);
  if (!c.lk_workspace.empty()) d["lk_workspace"] = grid<bool>(c.lk_workspace, nx, ny);  // gain charts only
  return d;
}

}  // namespace

void bind_stability(py::module_& m) {
  // ---- roots
  py::class_<RootsResult>(m, "RootsAnalysis",
                          "Certified characteristic roots and delay margins of the linearisation at the target.")
      .def_property_readonly(
          "verdict", [](const RootsResult& r) { return to_string(r.a.roots.verdict); },
          "'stable', 'unstable' or 'undecided' (a budget ran out; see summary['limited_by']); summary['verdict_from'] "
          "says whether the root search or the delay scan decided.")
      .def_property_readonly(
          "spectral_abscissa", [](const RootsResult& r) { return r.a.roots.spectral_abscissa; },
          "max Re s over the roots found [1/s]; exact when complete.")
      .def_property_readonly(
          "roots", [](const RootsResult& r) { return array1(r.a.roots.roots); },
          "Rightmost roots, complex, shape (count,) [1/s] (conjugates both listed).")
      .def_property_readonly(
          "residuals", [](const RootsResult& r) { return array1(r.a.roots.residuals); },
          "Relative residual of each root [1].")
      .def_property_readonly(
          "complete", [](const RootsResult& r) { return r.a.roots.complete; },
          "Every root in the certified region was found.")
      .def_property_readonly(
          "unstable_count", [](const RootsResult& r) { return r.a.roots.unstable_count; },
          "Roots with Re s > 0 (with multiplicity); None when not known (search incomplete, or a root too close to the "
          "axis to place).")
      .def_property_readonly(
          "unstable_count_at_least", [](const RootsResult& r) { return r.a.roots.unstable_count_at_least; },
          "Roots found with Re s > 0, each verified, with multiplicity: a proven lower bound, complete or not.")
      .def_property_readonly(
          "roots_status",
          [](const RootsResult& r) { return io::roots_json(r.a)["roots_status"].get<std::vector<std::string>>(); },
          "Per listed root: 'certified' (every root right of it was found: the true rightmost) or 'found, not "
          "certified complete'.")
      .def_property_readonly(
          "delay_margin", [](const RootsResult& r) { return r.a.margins.delay_margin; },
          "First delay at which stability is lost [s], only when proven (0: unstable without delay); None when "
          "stable up to analysis.margin_t_max or not certified: delay_margin_reason says which. Of the unclamped "
          "arm's linearisation when clamp_active_at_target.")
      .def_property_readonly(
          "delay_margin_reason",
          [](const RootsResult& r) -> std::optional<std::string> {
            if (r.a.margins.delay_margin) return std::nullopt;
            return r.a.margins.margin_reason;
          },
          "Why delay_margin is None; None when it holds the margin.")
      .def_property_readonly(
          "clamp_active_at_target", [](const RootsResult& r) { return r.a.clamp_active_at_target; },
          "The tension clamp is active at the target (FB: every tension is zero there): the linearisation, its "
          "roots and its delay margin describe the unclamped arm, not the clamped one.")
      .def_property_readonly(
          "linearisation_describes", [](const RootsResult& r) { return r.a.linearisation_describes; },
          "'arm', or 'unclamped arm (the tension clamp is active at the target: ...)'.")
      .def_property_readonly(
          "clamped_target",
          [](const RootsResult& r) -> py::object {
            if (!r.a.clamped_target) return py::none();
            return to_python(io::clamped_target_json(*r.a.clamped_target), false);
          },
          "Where the clamp cuts muscles at zero tension at the target (FB): a dict with the clamped arm's mean-gain "
          "linearisation (mean_gain_verdict, mean_gain_delay_margin [s]), sector_gain [m], loop_hinf_norm [1/m], "
          "small_gain (bool) and small_gain_up_to_delay [s] (numerical); else None.")
      .def_property_readonly(
          "stable_intervals",
          [](const RootsResult& r) {
            return rows(r.a.margins.stable_intervals, 2,
                        [](const std::pair<double, double>& p, py::ssize_t k) { return k == 0 ? p.first : p.second; });
          },
          "Certified stable delay intervals, shape (k, 2) [s].")
      .def_property_readonly(
          "crossings",
          [](const RootsResult& r) {
            return rows(r.a.margins.crossings, 2,
                        [](const stability::Crossing& c, py::ssize_t k) { return k == 0 ? c.delay : c.omega; });
          },
          "Crossings of the imaginary axis: (delay [s], omega [rad/s]), shape (k, 2), by delay.")
      .def_property_readonly(
          "summary", [](const RootsResult& r) { return to_python(io::roots_json(r.a)); }, "roots.json as a dict.")
      .def_readonly("config", &RootsResult::config, "The configuration (mskstab.Config).")
      .def(
          "save",
          [](const RootsResult& r, const fs::path& out, bool figures, const std::string& format, int dpi) {
            save_to(out, [&](const fs::path& d) { io::write_roots(d, r.a, figures_of(figures, format, dpi)); });
          },
          py::arg("out"), py::arg("figures") = false, py::arg("format") = "png", py::arg("dpi") = 130,
          "Writes roots.json (and the roots and delay-scan figure) into the directory `out`, as `mskstab roots "
          "--out` does.");
  m.def(
      "roots",
      [](const py::object& config, const std::vector<std::string>& overrides,
         const std::optional<std::string>& controller) {
        io::Config c = make_config(config, overrides);
        io::apply_command_options(c, {.controller = controller}, "");
        return run_released([c](const StopToken& stop) {
          return RootsResult{c,
                             within("analysis", [&] { return stability::roots_analysis(c.setup, c.analysis, stop); })};
        });
      },
      py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{}, py::kw_only(),
      py::arg("controller") = py::none(),
      (std::string(R"(Certified characteristic roots of the linearisation at the target and its delay margins
(mskstab roots): verdict, spectral_abscissa [1/s], roots (complex [1/s]), delay_margin [s],
stable_intervals (k, 2) [s], crossings (k, 2) [s, rad/s], summary (roots.json), save(out).

    controller: 'fbff', 'ff' or 'fb'; default: controller.kind.)") +
       kConfigArgs)
          .c_str());

  // ---- lk-map
  py::class_<LkMapResult>(m, "LkMapAnalysis",
                          R"(LK conditions (26)-(27) over the workspace grid, and LK-admissible diagonal gains.
Per grid point, shape (n,): c26, c27, delta, eta [N/m], eta_over_delta [1] (nan where delta <= 0),
max_delay [s] (inf where none binds); x, theta (n, 2) [m], [rad].
Gains: kp (nkp,) [N/m], kv (nkv,) [N s/m], lk_target, lk_workspace (nkv, nkp) bool.)")
      .def_property_readonly(
          "x",
          [](const LkMapResult& r) { return rows(r.a.grid, 2, [](const auto& p, py::ssize_t k) { return p.x[k]; }); },
          "Grid points (x, y), shape (n, 2) [m].")
      .def_property_readonly(
          "theta",
          [](const LkMapResult& r) {
            return rows(r.a.grid, 2, [](const auto& p, py::ssize_t k) { return p.theta[k]; });
          },
          "Joint angles of the grid points, shape (n, 2) [rad].")
      .def_property_readonly(
          "c26", [](const LkMapResult& r) { return column(r.a.points, [](const auto& p) { return p.c26; }); },
          "Left side of (26) at each point [N/m]; > 0 where it holds.")
      .def_property_readonly(
          "c27", [](const LkMapResult& r) { return column(r.a.points, [](const auto& p) { return p.c27; }); },
          "Left side of (27) [N/m].")
      .def_property_readonly(
          "delta", [](const LkMapResult& r) { return column(r.a.points, [](const auto& p) { return p.delta; }); },
          "delta of (28) [N/m].")
      .def_property_readonly(
          "eta", [](const LkMapResult& r) { return column(r.a.points, [](const auto& p) { return p.eta; }); },
          "eta of (28) [N/m].")
      .def_property_readonly(
          "eta_over_delta",
          [](const LkMapResult& r) { return column(r.a.points, [](const auto& p) { return p.eta_over_delta; }); },
          "eta / delta [1]; nan where delta <= 0.")
      .def_property_readonly(
          "max_delay",
          [](const LkMapResult& r) { return column(r.a.points, [](const auto& p) { return p.max_delay; }); },
          "Largest T with (26) and (27) [s]; inf where none binds.")
      .def_property_readonly(
          "kp", [](const LkMapResult& r) { return array1(r.a.admissible.kps); }, "Gain axis kp [N/m].")
      .def_property_readonly(
          "kv", [](const LkMapResult& r) { return array1(r.a.admissible.kvs); }, "Gain axis kv [N s/m].")
      .def_property_readonly(
          "lk_target",
          [](const LkMapResult& r) {
            return grid<bool>(r.a.admissible.at_target, r.a.admissible.kps.size(), r.a.admissible.kvs.size());
          },
          "(26) and (27) hold at the target, shape (nkv, nkp).")
      .def_property_readonly(
          "lk_workspace",
          [](const LkMapResult& r) {
            return grid<bool>(r.a.admissible.workspace, r.a.admissible.kps.size(), r.a.admissible.kvs.size());
          },
          "(26) and (27) hold over the whole workspace grid, shape (nkv, nkp).")
      .def_property_readonly(
          "summary", [](const LkMapResult& r) { return to_python(io::lk_map_summary(r.a)); }, "summary.json as a dict.")
      .def_readonly("config", &LkMapResult::config, "The configuration (mskstab.Config).")
      .def(
          "save",
          [](const LkMapResult& r, const fs::path& out, bool figures, const std::string& format, int dpi) {
            save_to(out, [&](const fs::path& d) { io::write_lk_map(d, r.a, figures_of(figures, format, dpi)); });
          },
          py::arg("out"), py::arg("figures") = false, py::arg("format") = "png", py::arg("dpi") = 130,
          "Writes lk_map.csv, lk_gains.csv, summary.json (and heat maps) into `out`, as `mskstab lk-map`.");
  m.def(
      "lk_map",
      [](const py::object& config, const std::vector<std::string>& overrides, long long threads, bool progress) {
        const io::Config c = make_config(config, overrides);
        const sweep::SweepOptions sw = sweep_options(threads, progress);
        return run_released([c, sw](const StopToken& stop) {
          return LkMapResult{c, within("analysis", [&] {
                               return stability::lk_map_analysis(c.setup, c.analysis, with_stop(sw, stop));
                             })};
        });
      },
      py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{}, py::kw_only(),
      py::arg("threads") = 0, py::arg("progress") = false,
      (std::string("LK conditions (26)-(27), delta, eta and the admissible delay over the workspace grid, and the\n"
                   "LK-admissible (kp, kv) (mskstab lk-map). Returns a mskstab.LkMapAnalysis.\n") +
       kSweepArgs + kConfigArgs)
          .c_str());

  // ---- charts
  const char* chart_doc = R"(
Each chart is a dict: 'gains' over kp (nx,) [N/m] x kv (ny,) [N s/m] at the configured delay, 'delays'
over T (nx,) [s] x kp (ny,) [N/m] at the configured kv; arrays of shape (ny, nx): spectral_abscissa
[1/s] (nan where undecided), stable (1, 0, nan = undecided), lk_target and (gains only) lk_workspace (two-joint arms only)
(bool), collocation_points. 'clamp_active_at_target' (bool) and 'linearisation_describes' (str): with the
clamp active at the target (FB: every tension zero there) the charts are of the unclamped arm.)";
  py::class_<ChartResult>(m, "ChartAnalysis",
                          (std::string("Stability charts of FB+FF and FB (mskstab chart).") + chart_doc).c_str())
      .def_property_readonly(
          "fbff",
          [](const ChartResult& r) {
            return py::dict("gains"_a = chart_dict(r.a.fbff.gains, "kp", "kv"),
                            "delays"_a = chart_dict(r.a.fbff.delays, "T", "kp"),
                            "clamp_active_at_target"_a = r.a.fbff.clamp_active_at_target,
                            "linearisation_describes"_a = r.a.fbff.linearisation_describes);
          },
          "FB+FF charts (configured gamma).")
      .def_property_readonly(
          "fb",
          [](const ChartResult& r) {
            return py::dict("gains"_a = chart_dict(r.a.fb.gains, "kp", "kv"),
                            "delays"_a = chart_dict(r.a.fb.delays, "T", "kp"),
                            "clamp_active_at_target"_a = r.a.fb.clamp_active_at_target,
                            "linearisation_describes"_a = r.a.fb.linearisation_describes);
          },
          "FB charts (K_ff = 0).")
      .def_property_readonly(
          "summary", [](const ChartResult& r) { return to_python(io::chart_summary(r.a)); }, "summary.json as a dict.")
      .def_readonly("config", &ChartResult::config, "The configuration (mskstab.Config).")
      .def(
          "save",
          [](const ChartResult& r, const fs::path& out, bool figures, const std::string& format, int dpi) {
            save_to(out, [&](const fs::path& d) { io::write_chart(d, r.a, figures_of(figures, format, dpi)); });
          },
          py::arg("out"), py::arg("figures") = false, py::arg("format") = "png", py::arg("dpi") = 130,
          "Writes chart_{gains,delay}_{fbff,fb}.csv, summary.json (and PNGs) into `out`, as `mskstab chart`.");
  m.def(
      "chart",
      [](const py::object& config, const std::vector<std::string>& overrides, long long threads, bool progress) {
        const io::Config c = make_config(config, overrides);
        const sweep::SweepOptions sw = sweep_options(threads, progress);
        return run_released([c, sw](const StopToken& stop) {
          return ChartResult{c, within("analysis", [&] {
                               return stability::chart_analysis(c.setup, c.analysis, with_stop(sw, stop));
                             })};
        });
      },
      py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{}, py::kw_only(),
      py::arg("threads") = 0, py::arg("progress") = false,
      (std::string("Certified spectral abscissa over (kp, kv) and (T, kp) for FB+FF and FB, with the LK boundary\n"
                   "(mskstab chart); analysis.chart_points per axis. Returns a mskstab.ChartAnalysis.\n") +
       chart_doc + "\n" + kSweepArgs + kConfigArgs)
          .c_str());

  // ---- potential
  py::class_<PotentialResult>(m, "PotentialAnalysis",
                              "Stationary points of the feedforward potential P (mskstab potential).")
      .def_property_readonly(
          "theta1", [](const PotentialResult& r) { return array1(r.a.theta1); }, "Grid axis theta1 [rad].")
      .def_property_readonly(
          "theta2", [](const PotentialResult& r) { return array1(r.a.theta2); }, "Grid axis theta2 [rad].")
      .def_property_readonly(
          "P", [](const PotentialResult& r) { return grid<double>(r.a.P, r.a.theta1.size(), r.a.theta2.size()); },
          "P on the grid, shape (n_theta2, n_theta1) [J].")
      .def_property_readonly(
          "unique_minimum", [](const PotentialResult& r) { return r.a.scan.unique_minimum_at_target; },
          "The target is P's unique minimum in the box.")
      .def_property_readonly(
          "summary", [](const PotentialResult& r) { return to_python(io::potential_json(r.a)); },
          "potential.json as a dict (stationary_points with theta [rad], x [m], type, P [J], ...).")
      .def_readonly("config", &PotentialResult::config, "The configuration (mskstab.Config).")
      .def(
          "save",
          [](const PotentialResult& r, const fs::path& out, bool figures, const std::string& format, int dpi) {
            save_to(out, [&](const fs::path& d) { io::write_potential(d, r.a, figures_of(figures, format, dpi)); });
          },
          py::arg("out"), py::arg("figures") = false, py::arg("format") = "png", py::arg("dpi") = 130,
          "Writes potential.json, potential_grid.csv (and the contour plot) into `out`, as `mskstab potential`.");
  m.def(
      "potential",
      [](const py::object& config, const std::vector<std::string>& overrides) {
        const io::Config c = make_config(config, overrides);
        return run_released([c](const StopToken& stop) {
          return PotentialResult{
              c, within("analysis", [&] { return stability::potential_analysis(c.setup, c.analysis, stop); })};
        });
      },
      py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{},
      (std::string("Every stationary point of P in the joint box, classified, and P on a grid (mskstab potential).\n"
                   "Returns a mskstab.PotentialAnalysis.\n") +
       kConfigArgs)
          .c_str());

  py::class_<PotentialMapResult>(
      m, "PotentialMapAnalysis",
      "Uniqueness of P's minimum over a grid of targets, both arrangements (mskstab potential-map).")
      .def_property_readonly(
          "maps",
          [](const PotentialMapResult& r) {
            py::dict d;
            for (const auto& pm : r.a.maps) {
              const py::ssize_t joints = pm.targets.empty() ? 2 : pm.targets.front().theta.size();
              d[py::str(pm.name)] = py::dict(
                  "x"_a = rows(pm.targets, 2, [](const auto& p, py::ssize_t k) { return p.x[k]; }),
                  "theta"_a = rows(pm.targets, joints, [](const auto& p, py::ssize_t k) { return p.theta[k]; }),
                  "v_d_positive"_a = flags(pm.cells, [](const auto& c) { return c.v_d_positive; }),
                  "hessian_pd"_a = flags(pm.cells, [](const auto& c) { return c.hessian_pd; }),
                  "unique_minimum"_a = flags(pm.cells, [](const auto& c) { return c.unique_minimum; }));
            }
            return d;
          },
          "{'default': ..., 'paper-printed': ...} (another arm: {its name: ...}): x (n, 2) [m], theta (n, joints) "
          "[rad]; v_d_positive, hessian_pd, unique_minimum (n,) bool.")
      .def_property_readonly(
          "summary", [](const PotentialMapResult& r) { return to_python(io::potential_map_summary(r.a)); },
          "summary.json as a dict.")
      .def_readonly("config", &PotentialMapResult::config, "The configuration (mskstab.Config).")
      .def(
          "save",
          [](const PotentialMapResult& r, const fs::path& out, bool figures, const std::string& format, int dpi) {
            save_to(out, [&](const fs::path& d) { io::write_potential_map(d, r.a, figures_of(figures, format, dpi)); });
          },
          py::arg("out"), py::arg("figures") = false, py::arg("format") = "png", py::arg("dpi") = 130,
          "Writes the files of `mskstab potential-map` into `out`.");
  m.def(
      "potential_map",
      [](const py::object& config, const std::vector<std::string>& overrides, long long threads, bool progress) {
        const io::Config c = make_config(config, overrides);
        const sweep::SweepOptions sw = sweep_options(threads, progress);
        return run_released([c, sw](const StopToken& stop) {
          return PotentialMapResult{
              c, within("analysis",
                        [&] { return stability::potential_map_analysis(c.setup, c.analysis, with_stop(sw, stop)); })};
        });
      },
      py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{}, py::kw_only(),
      py::arg("threads") = 0, py::arg("progress") = false,
      (std::string("Uniqueness of P's minimum for every target of a grid (analysis.target_grid_spacing [m]), for the\n"
                   "default and the paper-printed arrangements (another arm: its own muscles). Returns a\n"
                   "mskstab.PotentialMapAnalysis.\n") +
       kSweepArgs + kConfigArgs)
          .c_str());
}

}  // namespace mskstab::python
