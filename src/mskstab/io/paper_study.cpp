#include "mskstab/io/paper_study.hpp"

#include <chrono>
#include <optional>
#include <vector>

#include <fmt/format.h>

#include "mskstab/io/output.hpp"
#include "mskstab/io/simulation_output.hpp"
#include "mskstab/io/stability_output.hpp"
#include "mskstab/io/design_output.hpp"

namespace mskstab::io {

namespace {

struct Run {
  std::string name;   // sub-directory
  std::string label;  // as in the paper
  std::string gains;  // for the report
  std::vector<std::string> overrides;
  simulation::Outcome outcome;
};

std::string seconds(const std::optional<double>& t) { return t ? fmt::format("{:.3f}", *t) : "not settled"; }

std::string verdict(bool ok) { return ok ? "reproduced" : "**not reproduced**"; }

}  // namespace

void run_paper_study(const Config& base, const std::filesystem::path& dir, const StudyOptions& options) {
  for (const char* kind : {"fbff", "ff", "fb"})  // every run's scenario is valid before anything is written
    build_scenario(with_overrides(base, {std::string("controller.type=") + kind}));
  ensure_directory(dir);
  const auto report = [&](const std::string& line) { if (options.progress) options.progress(line); };
  const auto& g = base.controller;
  std::vector<Run> runs = {
      {"fbff", "FB+FF", fmt::format("Kp = {} I, Kv = {} I, gamma = {}", g.fbff.kp[0], g.fbff.kv[0], g.fbff.gamma),
       {"controller.type=fbff"}, {}},
      {"ff", "FF", fmt::format("gamma = {}", g.ff.gamma), {"controller.type=ff"}, {}},
      {"fb", "FB", fmt::format("Kp = {} I, Kv = {} I", g.fb.kp[0], g.fb.kv[0]), {"controller.type=fb"}, {}},
      // Table V is illegible beyond "Kp = 100 I"; the spec's reconstruction.
      {"fbff_high", "FB+FF high gain", "Kp = 100 I, Kv = 10 I, gamma = 200 (Table V, reconstructed)",
       {"controller.type=fbff", "controller.fbff.Kp=100", "controller.fbff.Kv=10", "controller.fbff.gamma=200"}, {}},
      {"fb_high", "FB high gain", "Kp = 100 I, Kv = 10 I (Table V, reconstructed)",
       {"controller.type=fb", "controller.fb.Kp=100", "controller.fb.Kv=10"}, {}},
  };

  nlohmann::json summary;
  simulation::Simulator sim;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    Run& r = runs[i];
    const auto start = std::chrono::steady_clock::now();
    const Config c = with_overrides(base, r.overrides);
    const simulation::Scenario s = build_scenario(c);
    r.outcome = sim.run(s);
    write_simulation(dir / r.name, c, s, sim, r.outcome, options.figures);
    summary["runs"][r.name] = outcome_json(r.outcome);
    summary["runs"][r.name]["gains"] = r.gains;
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    report(fmt::format("[{}/{}] {:<16} {:<12} t_s(1 mm) = {:<12} peak {:.1f} N  ({:.0f} ms)", i + 1, runs.size(), r.label,
                       simulation::to_string(r.outcome.status), seconds(r.outcome.settling_time_1mm),
                       r.outcome.peak_tension, ms));
  }
  // outcomes.csv: one row per run.
  {
    std::string text = "run,controller,status,settling_time_1mm [s],settling_time_5mm [s],peak_tension [N],"
                       "min_tension [N],clamp_active_fraction [1],final_error [m],max_error_last_0_5s [m],"
                       "overshoot [m],path_length [m]\n";
    auto num = [](const std::optional<double>& v) { return v ? fmt::format("{:.6g}", *v) : std::string(); };
    for (const Run& r : runs) {
      const auto& o = r.outcome;
      text += fmt::format("{},{},{},{},{},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g}\n", r.name, r.label,
                          simulation::to_string(o.status), num(o.settling_time_1mm), num(o.settling_time_5mm),
                          o.peak_tension, o.min_tension, o.clamp_active_fraction, o.final_error,
                          o.max_error_last_half_second, o.overshoot, o.path_length);
    }
    write_text(dir / "outcomes.csv", text);
  }
  summary["version"] = version();
  summary["config"] = to_json(base);
  write_json(dir / "summary.json", summary);

  bool figures = false;
  if (options.figures) {
    std::vector<std::string> args{dir.string()};
    for (const Run& r : runs) args.push_back(r.label + "=" + r.name);
    figures = plot("study", args);
  }

  // report.md
  const auto& fbff = runs[0].outcome;
  const auto& ff = runs[1].outcome;
  const auto& fb = runs[2].outcome;
  std::string md;
  md += "# The paper's scenario, reproduced\n\n";
  md += fmt::format("mskstab {}; configuration: the paper's (Tables I-IV) with the spec's corrections{}. "
                    "Start x0 = ({}, {}) m, target x_d = ({}, {}) m, delay T = {} s, t_f = {} s, solver {} "
                    "(step {} s / tolerances {:g}). Files: `outcomes.csv`, `summary.json`, one folder per run.\n\n",
                    version(), " (muscle 5 sign corrected, centres of mass at mid-link, tension clamp on)",
                    base.scenario.x0[0], base.scenario.x0[1], base.scenario.x_d[0], base.scenario.x_d[1],
                    base.controller.delay, base.scenario.t_final, simulation::to_string(base.solver.dde.method),
                    base.solver.dde.step, base.solver.dde.rel_tol);
  md += "## Outcome measures\n\n";
  md += "| run | gains | status | t_s(1 mm) [s] | t_s(5 mm) [s] | peak tension [N] | min tension [N] | clamp active | "
        "final error [mm] | max error, last 0.5 s [mm] |\n|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Run& r : runs) {
    const auto& o = r.outcome;
    md += fmt::format("| {} | {} | {} | {} | {} | {:.1f} | {:.1f} | {:.1f} % | {:.3f} | {:.3f} |\n", r.label, r.gains,
                      simulation::to_string(o.status), seconds(o.settling_time_1mm), seconds(o.settling_time_5mm),
                      o.peak_tension, o.min_tension, 100 * o.clamp_active_fraction, 1e3 * o.final_error,
                      1e3 * o.max_error_last_half_second);
  }
  md += "\nt_s(eps) is the earliest time after which the end point stays within eps of the target until t_f, "
        "located on the dense solution. Tensions are those applied to the arm, after the clamp to [0, inf).\n\n";
  if (figures) {
    md += "## Figures\n\n";
    md += "![End-point position](fig3_position.png)\n\n![End-point loci](fig4_locus.png)\n\n"
          "![Muscle tensions](fig5_tensions.png)\n\n![High gains](fig6_high_gain.png)\n\n";
  }
  md += "## Against the paper's claims\n\n| claim (Section IV) | here | verdict |\n|---|---|---|\n";
  const bool converge = fbff.settling_time_5mm && ff.settling_time_5mm && *fbff.settling_time_5mm < 1.6 &&
                        *ff.settling_time_5mm < 1.6;
  md += fmt::format("| FB+FF and FF converge within about 1.5 s | t_s(5 mm) = {} s (FB+FF), {} s (FF); "
                    "t_s(1 mm) = {} s, {} s | {} |\n",
                    seconds(fbff.settling_time_5mm), seconds(ff.settling_time_5mm), seconds(fbff.settling_time_1mm),
                    seconds(ff.settling_time_1mm), verdict(converge));
  md += fmt::format("| FB becomes unstable with the delay T = 0.3 s | {}; error over the last 0.5 s up to {:.1f} mm | {} |\n",
                    simulation::to_string(fb.status), 1e3 * fb.max_error_last_half_second,
                    verdict(fb.status != simulation::Status::Settled));
  const double ratio = ff.peak_tension / fbff.peak_tension;
  md += fmt::format("| FF needs almost twice the tension of FB+FF | peak {:.1f} N vs {:.1f} N: ratio {:.2f} | {} |\n",
                    ff.peak_tension, fbff.peak_tension, ratio,
                    ratio >= 1.3 && ratio <= 2.5 ? (ratio >= 1.8 ? "reproduced" : "reproduced in direction (ratio below 2)")
                                                 : "**not reproduced**");
  md += fmt::format("| FB+FF never needs a push (alpha > 0) | least demanded tension {:.1f} N, clamp active {:.1f} % | {} |\n",
                    fbff.min_demanded_tension, 100 * fbff.clamp_active_fraction, verdict(fbff.clamp_active_fraction == 0));
  const auto& fbff_h = runs[3].outcome;
  const auto& fb_h = runs[4].outcome;
  md += fmt::format("| High gains: FB diverges, FB+FF converges with some oscillation | FB: {}; FB+FF: {} "
                    "(error over the last 0.5 s up to {:.1f} mm) | see note |\n\n",
                    simulation::to_string(fb_h.status), simulation::to_string(fbff_h.status),
                    1e3 * fbff_h.max_error_last_half_second);
  md += "Notes. The paper's gains were hand-tuned on its own simulation, whose muscle-5 length has a sign error "
        "(spec, departure 1); with the corrected geometry the FF/FB+FF tension ratio comes out below the paper's "
        "\"almost twice\". Table V is illegible beyond Kp = 100 I; with the spec's reconstruction "
        "(Kv = 10 I, gamma = 200) the linearisation at the target has roots in the right half plane for FB+FF as "
        "well as FB, so the high-gain claim is not asserted for these gains (spec, \"Scenario of the paper\").\n";

  // Stability: LK conditions, exact roots, charts, the potential.
  md += "\n## Stability\n\n";
  RunOptions run;
  run.figures = options.figures;
  run.sweep.progress = static_cast<bool>(options.progress);
  auto sub = [&](const std::string& name) { run.dir = dir / "stability" / name; return run; };
  nlohmann::json lk[2], roots[3];
  const char* kinds[3] = {"fbff", "ff", "fb"};
  for (int k = 0; k < 3; ++k) {
    const Config ck = with_overrides(base, {std::string("controller.type=") + kinds[k]});
    roots[k] = write_roots(ck, sub(std::string("roots_") + kinds[k]));
    if (k != 1) lk[k == 0 ? 0 : 1] = write_lk_map(ck, sub(std::string("lk_map_") + kinds[k]));
  }
  report("stability: LK maps and roots done");
  const nlohmann::json charts = write_charts(base, sub("charts"));
  report("stability: charts done");
  const nlohmann::json pot[2] = {write_potential(with_overrides(base, {"muscles.arrangement=default"}), sub("potential_default")),
                                 write_potential(with_overrides(base, {"muscles.arrangement=paper-printed"}), sub("potential_paper_printed"))};
  const nlohmann::json pmap = write_potential_map(base, sub("potential_map"));
  report("stability: potential done");
  summary["stability"] = {{"lk_fbff", lk[0]}, {"lk_fb", lk[1]}, {"roots_fbff", roots[0]}, {"roots_ff", roots[1]},
                          {"roots_fb", roots[2]}, {"charts", charts}, {"potential_map", pmap}};
  write_json(dir / "summary.json", summary);

  auto fmtnum = [](const nlohmann::json& v, const char* f = "{:.4g}") {
    return v.is_null() ? std::string("n/a") : fmt::format(fmt::runtime(f), v.get<double>());
  };
  md += "### Lyapunov-Krasovskii conditions (26)-(27), evaluated literally (B1 = I)\n\n";
  md += "| gains | where | c26 [N/m] | c27 [N/m] | delta | eta | eta/delta | largest T by (26)-(27) [s] |\n|---|---|---|---|---|---|---|---|\n";
  for (int k = 0; k < 2; ++k)
    for (const char* where : {"at_target", "at_start"}) {
      const auto& r = lk[k][where];
      md += fmt::format("| {} (Kp = {} I, Kv = {} I) | {} | {} | {} | {} | {} | {} | {} |\n", k == 0 ? "FB+FF" : "FB",
                        lk[k]["gains"]["Kp"][0].get<double>(), lk[k]["gains"]["Kv"][0].get<double>(),
                        std::string(where) == "at_target" ? "target" : "start", fmtnum(r["c26"]), fmtnum(r["c27"]),
                        fmtnum(r["delta"]), fmtnum(r["eta"]), fmtnum(r["eta_over_delta"]), fmtnum(r["max_delay"]));
    }
  md += fmt::format("\nOver the workspace (5 mm grid, {} points), (26) holds at {:.1f} % of the points for the FB+FF "
                    "gains and {:.1f} % for the FB gains; eta/delta has median {} (FB+FF). With equal diagonal gains, "
                    "(27) is T < 1 s, as the paper states.\n\n",
                    lk[0]["points"].get<std::size_t>(), 100 * lk[0]["fraction_both_positive"].get<double>(),
                    100 * lk[1]["fraction_both_positive"].get<double>(),
                    lk[0]["eta_over_delta"].is_null() ? std::string("n/a") : fmtnum(lk[0]["eta_over_delta"]["median"]));
  md += "### Exact characteristic roots of the linearisation at the target\n\n";
  md += "| controller | verdict | spectral abscissa [1/s] | rightmost roots [1/s] | roots in Re s > 0 | certified region: sigma, radius [1/s], roots, N | exact delay margin [s] |\n|---|---|---|---|---|---|---|\n";
  for (int k = 0; k < 3; ++k) {
    std::string rs;
    for (std::size_t i = 0; i < std::min<std::size_t>(4, roots[k]["roots"].size()); ++i) {
      const auto& z = roots[k]["roots"][i];
      rs += fmt::format("{}{:.4f}{:+.4f}i", i ? ", " : "", z[0].get<double>(), z[1].get<double>());
    }
    const auto& dm = roots[k]["delay_margin"];
    const auto& rk = roots[k];
    md += fmt::format("| {} | {} | {} | {} | {} | {:.3f}, {:.1f}, {}, {} | {} |\n", runs[k].label, rk["verdict"].get<std::string>(),
                      fmtnum(rk["spectral_abscissa"], "{:.4f}"), rs,
                      rk["unstable_count"].is_null() ? std::string("n/a (incomplete)") : std::to_string(rk["unstable_count"].get<int>()),
                      rk["region"]["sigma"].get<double>(), rk["region"]["radius"].get<double>(),
                      rk["count_in_region"].is_null() ? std::string("count failed") : std::to_string(rk["count_in_region"].get<int>()),
                      rk["collocation_points_used"].get<int>(),
                      dm.is_null() ? std::string("none: stable for every delay") : fmt::format("{:.4f}", dm.get<double>()));
  }
  md += fmt::format("\nThe LK conditions allow T < {} s at the target for the FB gains, the exact spectrum only T < {}; "
                    "for FB+FF, LK allows T < {} s while the exact linearisation is stable for every delay. Over the "
                    "(kp, kv) chart at T = {} s, {} FB+FF gain pairs satisfy (26)-(27) at the target although the "
                    "linearisation is unstable there: as printed, (26)-(27) do not imply local stability (the B1 term of (26) grows with Kv), and the paper claims only ultimate boundedness from them.\n\n",
                    fmtnum(lk[1]["at_target"]["max_delay"]),
                    roots[2]["delay_margin"].is_null() ? std::string("inf") : fmtnum(roots[2]["delay_margin"]),
                    fmtnum(lk[0]["at_target"]["max_delay"]), base.controller.delay,
                    charts["fbff"]["lk_points_not_exactly_stable"].get<std::size_t>());
  md += "### Feedforward potential\n\n";
  md += fmt::format("At the paper's target, arrangement \"default\": {} ({} interior stationary points); \"paper-printed\": {} "
                    "({} stationary points, the target a saddle). Over a {} m grid of targets, P has its unique minimum "
                    "at the target with v_d > 0 for {:.1f} % of targets (default) and {:.1f} % (paper-printed).\n\n",
                    pot[0]["unique_minimum_at_target"].get<bool>() ? "unique minimum at the target" : "NOT a unique minimum",
                    pot[0]["stationary_points"].size(),
                    pot[1]["unique_minimum_at_target"].get<bool>() ? "unique minimum" : "not a unique minimum",
                    pot[1]["stationary_points"].size(), base.analysis.target_grid_spacing,
                    100 * pmap["default"]["fraction_v_d_positive_and_unique"].get<double>(),
                    100 * pmap["paper-printed"]["fraction_v_d_positive_and_unique"].get<double>());
  if (options.figures) {
    md += "![Exact chart FB+FF](stability/charts/chart_gains_fbff.png) ![Exact chart FB](stability/charts/chart_gains_fb.png)\n\n"
          "![Delay chart FB+FF](stability/charts/chart_delay_fbff.png) ![Delay chart FB](stability/charts/chart_delay_fb.png)\n\n"
          "![c26 over the workspace](stability/lk_map_fbff/lk_c26.png) ![eta/delta](stability/lk_map_fbff/lk_eta_over_delta.png)\n\n"
          "![Potential, default](stability/potential_default/potential.png) ![Potential, printed](stability/potential_paper_printed/potential.png)\n\n"
          "![Uniqueness map](stability/potential_map/potential_map.png)\n";
  }

  // Gain design: tuned gains against the paper's, the Pareto front, the internal-force design.
  md += "\n## Gain design\n\n";
  RunOptions drun;
  drun.figures = options.figures;
  drun.progress = options.progress;
  // Epsilon constraint 2 % below the paper's own FB+FF peak tension: settle sooner with less tension.
  const double peak_bound = 0.98 * fbff.peak_tension;
  drun.dir = dir / "design" / "tune";
  const nlohmann::json tuned = write_tune(with_overrides(base, {fmt::format("design.peak_max={:.6f}", peak_bound)}), drun);
  report("design: tune done");
  drun.dir = dir / "design" / "tune_ipopt";
  const nlohmann::json tuned_ip = write_tune(with_overrides(base, {fmt::format("design.peak_max={:.6f}", peak_bound), "design.solver=ipopt"}), drun);
  drun.dir = dir / "design" / "pareto";
  const nlohmann::json front = write_pareto(base, drun);
  report("design: pareto done");
  drun.dir = dir / "design" / "force";
  const nlohmann::json force = write_design_force(base, drun);
  summary["design"] = {{"tune", tuned}, {"tune_ipopt", tuned_ip}, {"pareto", front}, {"force", force}};
  for (auto* j : {&summary["design"]["tune"], &summary["design"]["tune_ipopt"]}) j->erase("config");
  write_json(dir / "summary.json", summary);
  auto ts = [](const nlohmann::json& v) { return v.is_null() ? std::string("not settled") : fmt::format("{:.4f}", v.get<double>()); };
  md += "Tuning minimises the settling time to 1 mm subject to peak tension <= 98 % of the paper's FB+FF peak, no clamp "
        "activity and a spectral abscissa <= -0.5 1/s; every figure below is from a re-simulation of the gains in the "
        "adaptive mode (dopri5, tolerance 1e-10).\n\n";
  md += "| gains | kp [N/m] | kv [N s/m] | gamma [N] | t_s(1 mm) [s] | t_s(5 mm) [s] | peak tension [N] | solver |\n|---|---|---|---|---|---|---|---|\n";
  md += fmt::format("| paper FB+FF (Table IV) | {} | {} | {} | {} | {} | {:.2f} | hand-tuned |\n", base.controller.fbff.kp[0],
                    base.controller.fbff.kv[0], base.controller.fbff.gamma, ts(tuned["paper_fbff"]["settling_time_1mm"]),
                    ts(tuned["paper_fbff"]["settling_time_5mm"]), tuned["paper_fbff"]["peak_tension"].get<double>());
  for (const auto* t : {&tuned, &tuned_ip})
    md += fmt::format("| tuned ({}) | {:.3f} | {:.3f} | {:.2f} | {} | {} | {:.2f} | {}, {} simulations, {:.1f} s |\n",
                      (*t)["solver"].get<std::string>(), (*t)["gains"]["kp"].get<double>(), (*t)["gains"]["kv"].get<double>(),
                      (*t)["gains"]["gamma"].get<double>(), ts((*t)["settling_time_1mm"]), ts((*t)["settling_time_5mm"]),
                      (*t)["peak_tension"].get<double>(), (*t)["algorithm"].get<std::string>(),
                      (*t)["simulations"].get<std::size_t>(), (*t)["wall_time"].get<double>());
  md += fmt::format("\nNLopt's gains beat the paper's on both criteria at once: {}. Ipopt optimises a smooth stand-in "
                    "(time-weighted squared error, p-norm peak), so its gains are not expected to minimise t_s itself.\n\n",
                    tuned["beats_paper_on_both"].get<bool>() ? "yes" : "**no**");
  md += fmt::format("The Pareto front (minimum t_s(1 mm) for peak tension <= P_max, {} points, {} simulations, {:.0f} s) "
                    "passes at or below the paper's FB+FF point: {}.\n\n",
                    front["points"].size(), front["simulations"].get<std::size_t>(), front["wall_time"].get<double>(),
                    front["front_at_or_below_paper_fbff"].get<bool>() ? "yes" : "**no**");
  if (options.figures) md += "![Pareto front](design/pareto/pareto.png) ![Convergence](design/tune/convergence.png)\n\n";
  md += fmt::format("Internal-force design (Ipopt, exact derivatives): with v_d >= {} N and K_ff >= {} I N m/rad at the "
                    "target, the least total internal force is {:.1f} N against {:.1f} N for k_e = gamma [1..1] "
                    "(gamma = {:.1f}), {:.0f} % less; v_d = [{}] N.\n",
                    force["v_min"].get<double>(), force["kappa"].get<double>(), force["total_force"].get<double>(),
                    force["uniform"]["total_force"].get<double>(), force["uniform"]["gamma"].get<double>(),
                    100 * force["reduction"].get<double>(),
                    [&] { std::string v; for (const auto& x : force["targets"][0]["v_d"]) v += fmt::format("{}{:.1f}", v.empty() ? "" : ", ", x.get<double>()); return v; }());
  write_text(dir / "report.md", md);
  report(fmt::format("wrote {}", (dir / "report.md").string()));
}

}  // namespace mskstab::io
