#include "mskstab/io/study_output.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "mskstab/io/basin_output.hpp"
#include "mskstab/io/design_output.hpp"
#include "mskstab/io/output.hpp"
#include "mskstab/io/simulation_output.hpp"
#include "mskstab/io/stability_output.hpp"

namespace mskstab::io {

namespace fs = std::filesystem;

namespace {

// The committed coarse copy of an LK map keeps every fourth grid line.
constexpr double kCoarseFactor = 4;

std::string seconds(const std::optional<double>& t) { return simulation::format_seconds(t, 3); }
std::string seconds4(const std::optional<double>& t) { return simulation::format_seconds(t, 4); }

// The run's gains as the report and summary.json print them.
std::string gains_text(const study::StudyRun& r) {
  const control::ControllerOptions& c = r.config.setup.controller;
  const control::Gains& g = c.gains();
  std::string t;
  switch (c.kind) {
    case control::ControllerKind::FbFf:
      t = fmt::format("Kp = {} I, Kv = {} I, gamma = {}", g.kp[0], g.kv[0], g.gamma);
      break;
    case control::ControllerKind::Ff:
      t = fmt::format("gamma = {}", g.gamma);
      break;
    case control::ControllerKind::Fb:
      t = fmt::format("Kp = {} I, Kv = {} I", g.kp[0], g.kv[0]);
      break;
  }
  return r.reconstructed ? t + " (Table V, reconstructed)" : t;
}
std::string verdict(bool ok) { return ok ? "reproduced" : "**not reproduced**"; }
std::string yes_no(bool ok) { return ok ? "yes" : "**no**"; }
// A number for the report: "n/a" when not finite.
std::string num(double v, const char* f) {
  return std::isfinite(v) ? fmt::format(fmt::runtime(f), v) : std::string("n/a");
}
std::string g4(double v) { return num(v, "{:.4g}"); }

std::string outcomes_section(const study::PaperStudy& st, bool figures) {
  const auto& c = st.config.setup;
  std::string md = "# The paper's scenario, reproduced\n\n";
  md += fmt::format(
      "mskstab {}; configuration: the paper's (Tables I-IV) with docs/model.md's corrections{}. "
      "Start x0 = ({}, {}) m, target x_d = ({}, {}) m, delay T = {} s, t_f = {} s, solver {} "
      "(step {} s / tolerances {:g}). Files: `outcomes.csv`, `summary.json`, one folder per run.\n\n",
      version(), " (muscle 5 sign corrected, centres of mass at mid-link, tension clamp on)", c.scenario.x0[0],
      c.scenario.x0[1], c.scenario.x_d[0], c.scenario.x_d[1], c.controller.delay, c.scenario.t_final,
      mskstab::to_string(c.solver.method), c.solver.step, c.solver.rel_tol);
  md += "## Outcome measures\n\n";
  md +=
      "| run | gains | status | t_s(1 mm) [s] | t_s(5 mm) [s] | peak tension [N] | min tension [N] | clamp active | "
      "final error [mm] | max error, last 0.5 s [mm] |\n|---|---|---|---|---|---|---|---|---|---|\n";
  for (const study::StudyRun& r : st.runs) {
    const auto& o = r.result.outcome;
    md += fmt::format("| {} | {} | {} | {} | {} | {:.1f} | {:.1f} | {:.1f} % | {:.3f} | {:.3f} |\n", r.label,
                      gains_text(r), mskstab::to_string(o.status), seconds(o.settling_time_1mm),
                      seconds(o.settling_time_5mm), o.peak_tension, o.min_tension, 100 * o.clamp_active_fraction,
                      1e3 * o.final_error, 1e3 * o.max_error_last_half_second);
  }
  md +=
      "\nt_s(eps) is the earliest time after which the end point stays within eps of the target until t_f, "
      "located on the dense solution. Tensions are those applied to the arm, after the clamp to [0, inf).\n\n";
  if (figures) {
    md += "## Figures\n\n";
    md +=
        "![End-point position](fig3_position.png)\n\n![End-point loci](fig4_locus.png)\n\n"
        "![Muscle tensions](fig5_tensions.png)\n\n![High gains](fig6_high_gain.png)\n\n";
  }
  const auto& fbff = st.runs[0].result.outcome;
  const auto& ff = st.runs[1].result.outcome;
  const auto& fb = st.runs[2].result.outcome;
  md += "## Against the paper's claims\n\n| claim (Section IV) | here | verdict |\n|---|---|---|\n";
  const bool converge =
      fbff.settling_time_5mm && ff.settling_time_5mm && *fbff.settling_time_5mm < 1.6 && *ff.settling_time_5mm < 1.6;
  md += fmt::format(
      "| FB+FF and FF converge within about 1.5 s | t_s(5 mm) = {} s (FB+FF), {} s (FF); "
      "t_s(1 mm) = {} s, {} s | {} |\n",
      seconds(fbff.settling_time_5mm), seconds(ff.settling_time_5mm), seconds(fbff.settling_time_1mm),
      seconds(ff.settling_time_1mm), verdict(converge));
  md += fmt::format(
      "| FB becomes unstable with the delay T = 0.3 s | {}; error over the last 0.5 s up to {:.1f} mm | {} |\n",
      mskstab::to_string(fb.status), 1e3 * fb.max_error_last_half_second,
      verdict(fb.status != simulation::Status::Settled));
  const double ratio = ff.peak_tension / fbff.peak_tension;
  md += fmt::format("| FF needs almost twice the tension of FB+FF | peak {:.1f} N vs {:.1f} N: ratio {:.2f} | {} |\n",
                    ff.peak_tension, fbff.peak_tension, ratio,
                    ratio >= 1.3 && ratio <= 2.5
                        ? (ratio >= 1.8 ? "reproduced" : "reproduced in direction (ratio below 2)")
                        : "**not reproduced**");
  md += fmt::format(
      "| FB+FF never needs a push (alpha > 0) | least demanded tension {:.1f} N, clamp active {:.1f} % | {} |\n",
      fbff.min_demanded_tension, 100 * fbff.clamp_active_fraction, verdict(fbff.clamp_active_fraction == 0));
  const auto& fbff_h = st.runs[3].result.outcome;
  const auto& fb_h = st.runs[4].result.outcome;
  md += fmt::format(
      "| High gains: FB diverges, FB+FF converges with some oscillation | FB: {}; FB+FF: {} "
      "(error over the last 0.5 s up to {:.1f} mm) | see note |\n\n",
      mskstab::to_string(fb_h.status), mskstab::to_string(fbff_h.status), 1e3 * fbff_h.max_error_last_half_second);
  md +=
      "Notes. The paper's gains were hand-tuned on its own simulation, whose muscle-5 length has a sign error "
      "(docs/model.md, departure 1); with the corrected geometry the FF/FB+FF tension ratio comes out below the "
      "paper's "
      "\"almost twice\". Table V is illegible beyond Kp = 100 I; with docs/model.md's reconstruction "
      "(Kv = 10 I, gamma = 200) the linearisation at the target has roots in the right half plane for FB+FF as "
      "well as FB, so the high-gain claim is not asserted for these gains (docs/model.md, \"Scenario of the "
      "paper\").\n";
  return md;
}

std::string stability_section(const study::PaperStudy& st, bool figures) {
  std::string md = "\n## Stability\n\n";
  md += fmt::format(
      "Full-resolution tables (`stability/lk_map_*/lk_map.csv` on the {:g} mm grid, "
      "`stability/potential_*/potential_grid.csv`) are written by `make demo` (`mskstab study`) and not kept "
      "in the repository; `lk_map_coarse.csv` beside them holds the same map on the {:g} mm grid.\n\n",
      1e3 * st.lk_fbff.grid_spacing, 1e3 * kCoarseFactor * st.lk_fbff.grid_spacing);
  md += "### Lyapunov-Krasovskii conditions (26)-(27), evaluated literally (B1 = I)\n\n";
  md +=
      "| gains | where | c26 [N/m] | c27 [N/m] | delta | eta | eta/delta | largest T by (26)-(27) [s] "
      "|\n|---|---|---|---|---|---|---|---|\n";
  for (const auto* lk : {&st.lk_fbff, &st.lk_fb})
    for (const auto* r : {&lk->at_target, &lk->at_start})
      md += fmt::format("| {} (Kp = {} I, Kv = {} I) | {} | {} | {} | {} | {} | {} | {} |\n",
                        lk == &st.lk_fbff ? "FB+FF" : "FB", lk->gains.kp[0], lk->gains.kv[0],
                        r == &lk->at_target ? "target" : "start", g4(r->c26), g4(r->c27), g4(r->delta), g4(r->eta),
                        g4(r->eta_over_delta), g4(r->max_delay));
  md += fmt::format(
      "\nOver the workspace ({:g} mm grid, {} points), (26) holds at {:.1f} % of the points for the FB+FF "
      "gains and {:.1f} % for the FB gains; eta/delta has median {} (FB+FF). With equal diagonal gains, "
      "(27) is T < 1 s, as the paper states.\n\n",
      1e3 * st.lk_fbff.grid_spacing, st.lk_fbff.grid.size(), 100 * st.lk_fbff.fraction_both_positive,
      100 * st.lk_fb.fraction_both_positive,
      st.lk_fbff.eta_over_delta ? g4(st.lk_fbff.eta_over_delta->median) : std::string("n/a"));
  md += "### Exact characteristic roots of the linearisation at the target\n\n";
  md +=
      "| controller | verdict | spectral abscissa [1/s] | rightmost roots [1/s] | roots in Re s > 0 | certified "
      "region: sigma, "
      "radius [1/s], roots, N | exact delay margin [s] |\n|---|---|---|---|---|---|---|\n";
  for (int k = 0; k < 3; ++k) {
    const stability::RootsAnalysis& a = st.roots[k];
    const stability::Roots& r = a.roots;
    std::string rs;
    for (std::size_t i = 0; i < std::min<std::size_t>(4, r.roots.size()); ++i)
      rs += fmt::format("{}{:.4f}{:+.4f}i", i ? ", " : "", r.roots[i].real(), r.roots[i].imag());
    const auto& dm = a.margins.delay_margin;
    md += fmt::format(
        "| {} | {} | {} | {} | {} | {:.3f}, {:.1f}, {}, {} | {} |\n", st.runs[k].label, mskstab::to_string(r.verdict),
        num(r.spectral_abscissa, "{:.4f}"), rs,
        r.unstable_count ? std::to_string(*r.unstable_count) : std::string("n/a (incomplete)"), r.region.sigma,
        r.region.radius, r.count_in_region >= 0 ? std::to_string(r.count_in_region) : std::string("count failed"),
        r.collocation_points_used,
        (dm                           ? num(*dm, "{:.4f}")
         : a.margins.margin_certified ? std::string("none: stable for every delay")
                                      : a.margins.margin_reason) +
            (a.clamp_active_at_target ? " (of the unclamped linearisation: the clamp is active at the target)" : ""));
  }
  const auto& fb_margin = st.roots[2].margins.delay_margin;
  md += fmt::format(
      "\nThe LK conditions allow T < {} s at the target for the FB gains, the exact spectrum only T < {}; "
      "for FB+FF, LK allows T < {} s while the exact linearisation is stable for every delay. Over the "
      "(kp, kv) chart at T = {} s, {} FB+FF gain pairs satisfy (26)-(27) at the target although the "
      "linearisation is unstable there: as printed, (26)-(27) do not imply local stability (the B1 term of (26) "
      "grows with Kv), and the paper claims only ultimate boundedness from them.\n\n",
      g4(st.lk_fb.at_target.max_delay), fb_margin ? g4(*fb_margin) : std::string("inf"),
      g4(st.lk_fbff.at_target.max_delay), st.config.setup.controller.delay, st.charts.fbff.lk_not_stable);
  if (const auto& c = st.roots[2].clamped_target) {
    const auto& cm = c->margins.delay_margin;
    md += fmt::format(
        "FB has no internal force, so every tension is zero at the target and the clamp at zero cuts one muscle of "
        "each antagonist pair for any small error: the exact margin above is the unclamped arm's, not the arm's. To "
        "first order the clamped arm is the unclamped one with half its gains (tau = -J^T f / 2 + phi(f), "
        "`src/mskstab/stability/clamped_target.hpp`) plus a sector term phi of gain {:.4g} m. That mean-gain "
        "linearisation is {} at T = {:g} s and loses stability at T = {} s; the small-gain test (numerical, not "
        "certified: sector gain times the loop's H-infinity norm, {:.3g} at T) makes the clamped target locally "
        "stable at every delay scanned up to {} s{}.\n\n",
        c->sector_gain, mskstab::to_string(c->roots.verdict), st.config.setup.controller.delay,
        cm ? g4(*cm) : c->margins.margin_reason, c->sector_gain * c->hinf_norm,
        c->small_gain_delay ? g4(*c->small_gain_delay) : std::string("(none: it fails at T = 0)"),
        c->small_gain && !st.roots[2].roots.stable()
            ? fmt::format(": at T = {:g} s the FB arm's target is locally stable although the unclamped "
                          "linearisation is not",
                          st.config.setup.controller.delay)
            : std::string());
  }
  const auto& pd = st.potential_default.scan;
  const auto& pp = st.potential_printed.scan;
  md += "### Feedforward potential\n\n";
  md += fmt::format(
      "At the paper's target, arrangement \"default\": {} ({} interior stationary points); \"paper-printed\": {} "
      "({} stationary points, the target a saddle). Over a {} m grid of targets, P has its unique minimum "
      "at the target with v_d > 0 for {:.1f} % of targets (default) and {:.1f} % (paper-printed).\n\n",
      pd.unique_minimum_at_target ? "unique minimum at the target" : "NOT a unique minimum", pd.stationary.size(),
      pp.unique_minimum_at_target ? "unique minimum" : "not a unique minimum", pp.stationary.size(),
      st.potential_map.target_grid_spacing, 100 * st.potential_map.maps.at(0).fraction_positive_and_unique,
      100 * st.potential_map.maps.at(1).fraction_positive_and_unique);
  if (figures)
    md +=
        "![Exact chart FB+FF](stability/charts/chart_gains_fbff.png) ![Exact chart "
        "FB](stability/charts/chart_gains_fb.png)\n\n"
        "![Delay chart FB+FF](stability/charts/chart_delay_fbff.png) ![Delay chart "
        "FB](stability/charts/chart_delay_fb.png)\n\n"
        "![c26 over the workspace](stability/lk_map_fbff/lk_c26.png) "
        "![eta/delta](stability/lk_map_fbff/lk_eta_over_delta.png)\n\n"
        "![Potential, default](stability/potential_default/potential.png) ![Potential, "
        "printed](stability/potential_paper_printed/potential.png)\n\n"
        "![Uniqueness map](stability/potential_map/potential_map.png)\n";
  return md;
}

std::string margin_text(const basin::DelaySweep& d) {
  if (!d.swept) return "not looked for (one delay)";
  if (!d.regional_delay_margin) return "none in the sweep";
  return fmt::format("{}{:g} s{}", d.margin_is_lower_bound ? ">= " : "", *d.regional_delay_margin,
                     d.non_monotone ? " (non-monotone: some start does not converge at a smaller delay)" : "");
}

// n of total as a percentage that never rounds up to 100 % (nor down to 0 %) unless it is.
std::string share_text(std::size_t n, std::size_t total) {
  if (total == 0) return "n/a";
  if (n == total) return "100 %";
  if (n == 0) return "0 %";
  const double p = std::clamp(std::floor(1e4 * double(n) / double(total)) / 100, 0.01, 99.99);
  return fmt::format("{:.2f} %", p);
}
std::string converging_text(const basin::Map& m) { return share_text(m.counts.converging(), m.counts.total()); }
// The sweep's map at delay T (to rounding: linspace's 0.7999999999999999 is 0.8), or null when T was
// not swept.
const basin::Map* map_at_delay(const basin::BasinAnalysis& a, double T) {
  for (const basin::Map& m : a.sweep.maps)
    if (std::abs(m.delay - T) <= 1e-9 * std::max(1.0, std::abs(T))) return &m;
  return nullptr;
}
std::string settled_text(const basin::Map& m) {
  const std::string t = share_text(m.settled_by_t_final.settled, m.settled_by_t_final.total());
  return m.settled_by_t_final.unknown ? ">= " + t : t;  // not inferred where starts do not converge
}
std::string radius_text(const std::optional<double>& r) {
  return r ? fmt::format("{:.0f}", 1e3 * *r) : std::string("everywhere");
}

// Why a map's simulated starts did not converge, in words.
std::string failures_text(const basin::Map& m) {
  const basin::ConvergenceCounts& c = m.counts;
  std::vector<std::string> parts;
  auto part = [&](std::size_t n, const char* what) {
    if (n) parts.push_back(fmt::format("{} {}", n, what));
  };
  part(c.still_moving, "still moving at max_horizon (oscillating, or slower than that)");
  part(c.at_rest_elsewhere, "at rest away from the target");
  part(c.diverged, "diverged");
  part(c.in_band, "in the band at max_horizon without evidence of decay");
  std::string t;
  for (std::size_t i = 0; i < parts.size(); ++i) t += (i ? (i + 1 == parts.size() ? " and " : ", ") : "") + parts[i];
  return t.empty() ? std::string("none") : t;
}

// The regional delay margin and, where a map ends it, what its starts that do not converge did.
std::string region_margin_text(const basin::BasinAnalysis& a) {
  const basin::Map* f = a.sweep.ending_map();
  if (!f) return margin_text(a.sweep);
  return fmt::format("{} (at T = {:g} s: {})", margin_text(a.sweep), f->delay, failures_text(*f));
}

std::string regions_section(const study::PaperStudy& st, bool figures) {
  if (st.basin_fbff.sweep.maps.empty() || st.basin_fb.sweep.maps.empty()) return {};
  const basin::BasinAnalysis* b[2] = {&st.basin_fbff, &st.basin_fb};
  const basin::BasinOptions& o = st.basin_fbff.options;
  const double T = st.config.setup.controller.delay;
  std::string md = "\n## Nonlinear convergence regions\n\n";
  md += fmt::format(
      "Where does the delayed, clamped, nonlinear arm really reach the target? From every start point of the "
      "workspace (at rest, branch \"{}\", the LK map's grid outside the singular band), simulated with dopri5 at "
      "tolerance {:g}. Each start gets a verdict that does not depend on the horizon: *converged* (within {:g} mm "
      "of the target from some time up to t_f = {:g} s on, with evidence that it goes on to the target: the "
      "linearisation's certified decay at a target where no clamp acts, or an end within {:g} % of the band), "
      "*slow* (the same, but in the band only after t_f), or *not converged* by max_horizon = {:g} s (still "
      "moving, at rest elsewhere, diverged, or in the band without evidence of decay: known for the simulated "
      "starts); a start without a verdict at t_f is run again for 2, 4, ... times t_f, up to max_horizon. \"Settled by "
      "t_f\" is the time-limited status of the run to t_f. The "
      "{:g} mm grid is refined to {:g} mm where neighbouring starts disagree, settle near t_f, end near the band or "
      "enter it from directions more than {:g} degrees apart, so every map has {} points; the other points are "
      "inferred, and every map's inference is checked on seeded samples of {} inferred points until a sample finds "
      "none wrong. Delays: {} values in [{:g}, {:g}] s; the regional delay margin (the largest T at which every start "
      "converges) is bisected to {:g} s, and the bisection's maps are kept. Tables: `regions/*/delays.csv` and "
      "`summary.json`; `regions/*/basin.csv` (every cell of every map) is written by `make demo` and not kept in "
      "the repository.\n\n",
      mskstab::to_string(st.config.setup.scenario.branch), o.tolerance, 1e3 * st.basin_fbff.settle_eps, o.t_final,
      100 * basin::kDeepFraction, o.max_horizon, 1e3 * o.grid_spacing, 1e3 * o.min_spacing, o.entry_angle,
      st.basin_fbff.sweep.maps.front().cells.size(), o.check_samples, st.basin_fbff.sweep.maps.size(),
      o.delay_range.min, o.delay_range.max, o.margin_resolution);
  md +=
      "| controller (paper's gains) | LK bound on T at the target, (26)-(27) [s] | exact delay margin of the "
      "linearisation [s] | regional delay margin, every start converges | starts converging at T = " +
      fmt::format("{:g}", T) + " s | settled by t_f | nodes simulated (runs) |\n|---|---|---|---|---|---|---|\n";
  const stability::RootsAnalysis* roots[2] = {&st.roots[0], &st.roots[2]};
  const stability::LkMapAnalysis* lk[2] = {&st.lk_fbff, &st.lk_fb};
  const char* names[2] = {"FB+FF", "FB"};
  for (int k = 0; k < 2; ++k) {
    const auto& dm = roots[k]->margins.delay_margin;
    const basin::Map* at_T = map_at_delay(*b[k], T);
    md += fmt::format(
        "| {} (Kp = {:g} I, Kv = {:g} I{}) | {} | {}{} | {} | {} | {} | {} ({}) |\n", names[k], b[k]->gains.kp[0],
        b[k]->gains.kv[0], k == 0 ? fmt::format(", gamma = {:g} N", b[k]->gamma) : "", g4(lk[k]->at_target.max_delay),
        dm                                   ? num(*dm, "{:.4f}")
        : roots[k]->margins.margin_certified ? std::string("none: stable for every delay")
                                             : roots[k]->margins.margin_reason,
        roots[k]->clamp_active_at_target ? " (of the unclamped linearisation: the clamp acts at the target)" : "",
        margin_text(b[k]->sweep), at_T ? converging_text(*at_T) : std::string("(T not swept)"),
        at_T ? settled_text(*at_T) : std::string("-"), b[k]->simulations, b[k]->runs);
  }
  md +=
      "\n| T [s] | FB+FF: converging | FB+FF: all converge within [mm] | FB+FF: settled by t_f | FB: converging | "
      "FB: all converge within [mm] | FB: settled by t_f |\n|---|---|---|---|---|---|---|\n";
  for (std::size_t i = 0; i < st.basin_fbff.sweep.maps.size() && i < st.basin_fb.sweep.maps.size(); ++i) {
    const basin::Map &a = st.basin_fbff.sweep.maps[i], &c = st.basin_fb.sweep.maps[i];
    md += fmt::format("| {:g} | {} | {} | {} | {} | {} | {} |\n", a.delay, converging_text(a),
                      radius_text(a.all_converge_radius), settled_text(a), converging_text(c),
                      radius_text(c.all_converge_radius), settled_text(c));
  }
  md += "\n";
  std::size_t inferred = 0, samples = 0, wrong = 0, maps = 0;
  for (const basin::BasinAnalysis* a : b)
    for (const auto* list : {&a->sweep.maps, &a->sweep.bisection})
      for (const basin::Map& m : *list) {
        inferred += m.inferred;
        samples += m.check.samples;
        wrong += m.check.disagreements;
        ++maps;
      }
  md += fmt::format(
      "Inference: over the {} maps (sweep and bisection, both controllers), {} points were inferred from their "
      "neighbours; the checks simulated {} of them and found {} wrong, each followed by further refinement around it "
      "and a new sample, until a sample of {} found none.\n\n",
      maps, inferred, samples, wrong, o.check_samples);
  for (int k = 0; k < 2; ++k) {
    const basin::Map* f = b[k]->sweep.ending_map();
    const auto& dm = roots[k]->margins.delay_margin;
    const std::string linear = dm ? fmt::format("the linearisation{} loses stability at T = {:.4f} s",
                                                roots[k]->clamp_active_at_target ? " (of the unclamped arm)" : "", *dm)
                                  : std::string("the linearisation is stable for every delay");
    if (!f) {
      md += fmt::format("{}: {}; every start converges at every delay swept, up to {:g} s.\n\n", names[k], linear,
                        b[k]->sweep.maps.back().delay);
      continue;
    }
    const auto& margin = b[k]->sweep.regional_delay_margin;
    md += fmt::format(
        "{}: {}; {}. At T = {:g} s, {} of the starts converge ({} settle by t_f); {} do not, of which the "
        "simulated: {}; {} of these had the tension clamp act. The nearest start that does not converge is {:.0f} mm "
        "from the target.\n\n",
        names[k], linear,
        margin ? fmt::format("the nonlinear arm converges from every start up to T = {}", margin_text(b[k]->sweep))
               : std::string("at no delay of the sweep does the nonlinear arm converge from every start"),
        f->delay, converging_text(*f), settled_text(*f), f->counts.not_converged, failures_text(*f),
        f->clamp_active_not_converging, 1e3 * f->all_converge_radius.value_or(0));
  }
  if (figures)
    md +=
        "![Convergence regions FB+FF](regions/fbff/basin.png)\n\n![Over delays FB+FF](regions/fbff/delays.png) "
        "![Over delays FB](regions/fb/delays.png)\n\n![Convergence regions FB](regions/fb/basin.png)\n";
  if (const auto& g = st.basin_fbff.gains_map) {
    const basin::GainTally t = basin::tally(*g);
    md += fmt::format(
        "\nAcross gains (FB+FF, gamma = {:g} N, T = {:g} s; Kp = kp I, Kv = kv I on a {} x {} grid, kp in [{:g}, {:g}] "
        "N/m, kv in [{:g}, {:g}] N s/m; each point a start-point map on a {:g} mm grid, {} starts simulated; "
        "`regions/fbff/gains.csv`): every start converges at {} of {} gain pairs. The linearisation is "
        "certified stable at {}, and at {} of those some start does not converge: local stability does not give the "
        "region. (26)-(27) hold at the target at {}; at {} of the pairs where they fail every start converges all "
        "the same.\n",
        st.basin_fbff.gamma, g->delay, g->kps.size(), g->seconds.size(), g->kps.front(), g->kps.back(),
        g->seconds.front(), g->seconds.back(), 1e3 * g->grid_spacing, g->simulations, t.all_converge, t.with_controller,
        t.linear_stable, t.stable_where_some_fail, t.lk_target, t.all_converge_where_lk_fails);
    if (figures) md += "\n![Gain map FB+FF](regions/fbff/gains.png)\n";
  }
  return md;
}

// The peak tension the constant front needs to settle by t [N]: linear between its feasible points
// (sorted by settling time), nothing outside them.
std::optional<double> constant_peak_for(const design::ParetoFront& front, double t) {
  std::vector<std::pair<double, double>> pts;  // (t_s, peak)
  for (const design::ParetoPoint& p : front.points)
    if (p.feasible && p.outcome.settling_time_1mm)
      pts.emplace_back(*p.outcome.settling_time_1mm, p.outcome.peak_tension);
  std::sort(pts.begin(), pts.end());
  for (std::size_t i = 1; i < pts.size(); ++i)
    if (pts[i - 1].first <= t && t <= pts[i].first) {
      const double w = pts[i].first > pts[i - 1].first ? (t - pts[i - 1].first) / (pts[i].first - pts[i - 1].first) : 0;
      return pts[i - 1].second + w * (pts[i].second - pts[i - 1].second);
    }
  return std::nullopt;
}

std::string scheduled_section(const study::PaperStudy& st, bool figures) {
  const design::ScheduledFront& f = st.scheduled;
  if (f.points.empty()) return {};
  const design::TuningOptions& o = f.points.front().result.options;
  const auto& knots = o.schedule.knots;
  std::string md = "### Gain schedules (the paper's future work)\n\n";
  md += fmt::format(
      "The paper's conclusion proposes optimising the mix of feedforward and feedback during the movement. Here "
      "{} (the last values the final gains{}), "
      "designed by NLopt on the true t_s({:g} mm) at {} bounds of the constant-gain front, each starting from the "
      "front's gains at its bound, with the same constraints ({} simulations, {:.0f} s); the status column says "
      "what each search reached. Every figure is a re-simulation in the adaptive mode (dopri5, 1e-10).\n\n",
      o.schedule.by_error()
          ? fmt::format("gamma, kp and kv blend far and near values by the measured error at the scale {:g} mm",
                        1e3 * o.schedule.error_scale)
          : fmt::format("gamma(t), kp(t) and kv(t) are piecewise linear on the knots [{}] s", fmt::join(knots, ", ")),
      o.stability ? fmt::format(", constrained by the characteristic roots to decay at {} 1/s at least", o.decay_margin)
                  : "",
      1e3 * o.settle_eps, f.points.size(), f.simulations, f.wall_time);
  md += fmt::format(
      "| P_max [N] | constant: t_s(1 mm) [s] | peak [N] | scheduled: t_s(1 mm) [s] | peak [N] | sooner by [s] | "
      "constant gains' peak for the scheduled t_s [N] | gamma {} [N] | kp [N/m] | kv [N s/m] | status | "
      "found at P_max [N] |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
      o.schedule.by_error() ? "far, near" : "at the knots");
  const auto list = [](const std::vector<double>& v) {
    std::string t;
    for (std::size_t i = 0; i < v.size(); ++i) t += fmt::format("{}{:.1f}", i ? ", " : "", v[i]);
    return t;
  };
  for (const design::ScheduledFrontPoint& p : f.points) {
    const design::ScheduleTuneResult& r = p.result;
    const auto& a = r.constant.settling_time_1mm;
    const auto& b = r.resimulated.settling_time_1mm;
    const std::optional<double> need = b ? constant_peak_for(st.pareto, *b) : std::nullopt;
    md += fmt::format("| {:.0f} | {} | {:.1f} | {} | {:.1f} | {} | {} | {} | {} | {} | {} | {:.0f} |\n", p.peak_max,
                      seconds4(a), r.constant.peak_tension, seconds4(b), r.resimulated.peak_tension,
                      a && b ? fmt::format("{:.3f}", *a - *b) : "-",
                      need ? fmt::format("{:.1f}", *need) : "beyond the front", list(*r.schedule.gamma),
                      list(*r.schedule.kp), list(*r.schedule.kv), mskstab::to_string(r.summary.status), p.found_at);
  }
  md +=
      "\nThe column \"constant gains' peak for the scheduled t_s\" says what constant gains would need: the peak "
      "tension of the constant front "
      "where it settles as soon as the schedule does (linear between its points; \"beyond the front\" when the "
      "schedule settles sooner than any constant point). A search at one bound can miss a schedule that the search "
      "at a lower bound found; the front then carries that one up (\"found at P_max\"), as it meets the higher "
      "bound too. The schedules' values are in "
      "design/schedules/<P_max>/best.json, and the front's in design/schedules/front.csv.\n\n";
  if (figures)
    md += "![Scheduled front](design/schedules/scheduled_front.png) ![Schedules](design/schedules/schedules.png)\n\n";
  return md;
}

// A perturbed arm's label: "x1.1" when every factor is the same, else "draw k" (from 1).
std::string arm_label(const std::vector<design::LinkScale>& arm, std::size_t k) {
  bool uniform = true;
  for (const design::LinkScale& l : arm)
    uniform = uniform && l.mass == arm[0].mass && l.inertia == arm[0].mass && l.viscosity == arm[0].mass;
  return uniform && !arm.empty() ? fmt::format("x{:g}", arm[0].mass) : fmt::format("draw {}", k + 1);
}

// One row of the variants: a design's re-simulated outcomes on the nominal arm and each perturbed one.
struct VariantRow {
  std::string design;
  const simulation::Outcome* nominal;
  const std::vector<simulation::Outcome>* perturbed;
  std::size_t simulations;
  std::string key;  // variants.csv's name of the design, and its directory design/schedules/variants/<key>
};
std::vector<VariantRow> variant_rows(const study::ScheduleVariants& v) {
  return {
      {"constant gains (the front's at this bound)", &v.robust.constant, &v.robust.constant_perturbed, 0, "constant"},
      {"time schedule, designed on the nominal arm", &v.nominal.resimulated, &v.nominal_perturbed,
       v.nominal.simulations, "nominal"},
      {"time schedule, robust over the perturbed arms (worst)", &v.robust.resimulated, &v.robust.perturbed,
       v.robust.simulations, "robust"},
      {fmt::format("error blend (e0 = {:g} mm), designed on the nominal arm",
                   1e3 * v.blend.options.schedule.error_scale),
       &v.blend.resimulated, &v.blend_perturbed, v.blend.simulations, "blend"}};
}
// The worst settling time over the nominal and the perturbed arms (nothing when any does not settle).
std::optional<double> worst_settling(const VariantRow& r) {
  std::optional<double> w = r.nominal->settling_time_1mm;
  for (const simulation::Outcome& o : *r.perturbed)
    w = w && o.settling_time_1mm ? std::optional(std::max(*w, *o.settling_time_1mm)) : std::nullopt;
  return w;
}

std::string schedule_variants_section(const study::PaperStudy& st, bool figures) {
  const study::ScheduleVariants& v = st.schedule_variants;
  if (v.peak_max <= 0) return {};
  const double f = v.robust.options.perturbation.fraction;
  std::string md = fmt::format("#### Robust and error-driven schedules at P_max = {:.0f} N\n\n", v.peak_max);
  md += fmt::format(
      "From the constant front's gains at this bound, NLopt designs three schedules on the true t_s(1 mm): the "
      "time schedule on the nominal arm (as the front), the same robust over {} perturbed arms (each link's mass, "
      "inertia and joint viscosity scaled by factors in [{:g}, {:g}]; the geometry, and so the controller, nominal; "
      "the worst over the nominal and the perturbed arms), and the error blend, whose gains move from far values "
      "to near ones (the final gains) as the measured error shrinks. Each is re-simulated on every arm (dopri5, "
      "1e-10).\n\n",
      v.arms.size(), 1 - f, 1 + f);
  md += "| design | t_s(1 mm), nominal arm [s]";
  for (std::size_t k = 0; k < v.arms.size(); ++k) md += fmt::format(" | arm {} [s]", arm_label(v.arms[k], k));
  md += " | worst [s] | peak, nominal arm [N] | simulations |\n|---|---";
  for (std::size_t k = 0; k < v.arms.size(); ++k) md += "|---";
  md += "|---|---|---|\n";
  for (const VariantRow& r : variant_rows(v)) {
    md += fmt::format("| {} | {}", r.design, seconds4(r.nominal->settling_time_1mm));
    for (std::size_t k = 0; k < v.arms.size(); ++k)
      md += " | " + (k < r.perturbed->size() ? seconds4((*r.perturbed)[k].settling_time_1mm) : std::string("-"));
    md += fmt::format(" | {} | {:.1f} | {} |\n", seconds4(worst_settling(r)), r.nominal->peak_tension,
                      r.simulations ? fmt::format("{}", r.simulations) : std::string("-"));
  }
  md +=
      "\nThe schedules are in design/schedules/variants/<nominal, robust, blend>/best.json (the blend's gains "
      "against the measured error in its schedule.csv), the table in design/schedules/variants/variants.csv.\n\n";
  if (figures) md += "![Error blend](design/schedules/variants/blend/schedule.png)\n\n";
  return md;
}

// design/schedules/variants: variants.csv (one row a design and arm) and each design's tune-schedule
// files.
nlohmann::json write_schedule_variants(const fs::path& dir, const study::PaperStudy& st, const Figures& figures) {
  const study::ScheduleVariants& v = st.schedule_variants;
  nlohmann::json out;
  if (v.peak_max <= 0) return out;
  ensure_directory(dir);
  Csv csv({"design", "arm", "mass_factor [1]", "settling_time_1mm [s]", "peak_tension [N]", "status"});
  for (const VariantRow& r : variant_rows(v)) {
    const auto row = [&](const std::string& arm, double factor, const simulation::Outcome& o) {
      csv.row(std::vector<CsvCell>{r.key, arm, factor,
                                   o.settling_time_1mm ? CsvCell(*o.settling_time_1mm) : CsvCell(std::nan("")),
                                   o.peak_tension, mskstab::to_string(o.status)});
    };
    row("nominal", 1.0, *r.nominal);
    for (std::size_t k = 0; k < r.perturbed->size(); ++k)
      row(arm_label(v.arms[k], k), v.arms[k].empty() ? 1.0 : v.arms[k][0].mass, (*r.perturbed)[k]);
  }
  csv.write(dir / "variants.csv");
  out["peak_max"] = v.peak_max;
  for (auto [name, r] :
       {std::pair{"nominal", &v.nominal}, std::pair{"robust", &v.robust}, std::pair{"blend", &v.blend}}) {
    Figures only_blend = figures;  // the blend's figures (its gains against the error); the others are the front's kind
    only_blend.draw = figures.draw && r == &v.blend;
    nlohmann::json j = write_tune_schedule(dir / name, *r, st.config, only_blend);
    j.erase("config");
    out[name] = j;
  }
  return out;
}

std::string design_section(const study::PaperStudy& st, bool figures) {
  std::string md = "\n## Gain design\n\n";
  md +=
      "Tuning minimises the settling time to 1 mm subject to peak tension <= 98 % of the paper's FB+FF peak, no clamp "
      "activity and a spectral abscissa <= -0.5 1/s; every figure below is from a re-simulation of the gains in the "
      "adaptive mode (dopri5, tolerance 1e-10).\n\n";
  md +=
      "| gains | kp [N/m] | kv [N s/m] | gamma [N] | t_s(1 mm) [s] | t_s(5 mm) [s] | peak tension [N] | solver "
      "|\n|---|---|---|---|---|---|---|---|\n";
  const control::Gains& paper = st.tune_nlopt.paper_gains;
  md += fmt::format("| paper FB+FF (Table IV) | {} | {} | {} | {} | {} | {:.2f} | hand-tuned |\n", paper.kp[0],
                    paper.kv[0], paper.gamma, seconds4(st.tune_nlopt.paper.settling_time_1mm),
                    seconds4(st.tune_nlopt.paper.settling_time_5mm), st.tune_nlopt.paper.peak_tension);
  for (const design::TuneResult* t : {&st.tune_nlopt, &st.tune_ipopt}) {
    md += fmt::format(
        "| tuned ({}) | {:.3f} | {:.3f} | {:.2f} | {} | {} | {:.2f} | {}, {} ({}), {} simulations, "
        "{:.1f} s |\n",
        mskstab::to_string(t->options.solver), t->best.gains.kp[0], t->best.gains.kv[0], t->best.gains.gamma,
        seconds4(t->resimulated.settling_time_1mm), seconds4(t->resimulated.settling_time_5mm),
        t->resimulated.peak_tension, design::algorithm_name(t->options), mskstab::to_string(t->summary.status),
        t->summary.termination, t->simulations, t->wall_time);
  }
  md += fmt::format(
      "\nNLopt's gains beat the paper's on both criteria at once: {}. Ipopt optimises a smooth stand-in "
      "(time-weighted squared error, p-norm peak), so its gains are not expected to minimise t_s itself. "
      "The solver column says what each search reached (converged_locally: its last stage met a local "
      "convergence test, budget_exhausted: it ran out of evaluations); neither proves a global optimum.\n\n",
      yes_no(st.tune_nlopt.beats_paper_on_both));
  md += fmt::format(
      "The Pareto front (minimum t_s(1 mm) for peak tension <= P_max, {} points, {} simulations, {:.0f} s) "
      "passes at or below the paper's FB+FF point: {}.\n\n",
      st.pareto.points.size(), st.pareto.simulations, st.pareto.wall_time, yes_no(st.pareto.at_or_below_paper));
  if (figures) md += "![Pareto front](design/pareto/pareto.png) ![Convergence](design/tune/convergence.png)\n\n";
  md += scheduled_section(st, figures);
  md += schedule_variants_section(st, figures);
  const design::ForceDesign& f = st.force_design.design;
  std::string v;
  for (int i = 0; i < int(f.v_d.at(0).size()); ++i) v += fmt::format("{}{:.1f}", i ? ", " : "", f.v_d.at(0)[i]);
  md += fmt::format(
      "Internal-force design (Ipopt, exact derivatives): with v_d >= {} N and K_ff >= {} I N m/rad at the "
      "target, the least total internal force is {} N against {} N for k_e = gamma [1..1] "
      "(gamma = {}), {} % less; v_d = [{}] N.\n",
      st.force_design.options.v_min, st.force_design.options.kappa, num(f.total_force, "{:.1f}"),
      num(f.uniform_total_force, "{:.1f}"), num(f.uniform_gamma, "{:.1f}"), num(100 * f.reduction(), "{:.0f}"), v);
  return md;
}

// design/schedules: front.csv, each bound's tune-schedule files in <P_max>/ (no figures of their own),
// scheduled_front.png (both fronts) and schedules.png (gamma, kp, kv of time at every bound).
nlohmann::json write_scheduled_front(const fs::path& dir, const study::PaperStudy& st, const Figures& figures) {
  ensure_directory(dir);
  Csv csv({"peak_max [N]", "constant_settling_time_1mm [s]", "constant_peak_tension [N]",
           "scheduled_settling_time_1mm [s]", "scheduled_peak_tension [N]", "constant_peak_for_scheduled_t_s [N]",
           "status", "found_at_peak_max [N]", "dir"});
  nlohmann::json pts = nlohmann::json::array();
  for (const design::ScheduledFrontPoint& p : st.scheduled.points) {
    const design::ScheduleTuneResult& r = p.result;
    const std::string name = fmt::format("{:.6g}", p.peak_max);
    nlohmann::json j = write_tune_schedule(dir / name, r, st.config, Figures(false));
    j.erase("config");
    const auto& b = r.resimulated.settling_time_1mm;
    const std::optional<double> need = b ? constant_peak_for(st.pareto, *b) : std::nullopt;
    const auto cell = [](const std::optional<double>& v) { return v ? CsvCell(*v) : CsvCell(std::nan("")); };
    csv.row(std::vector<CsvCell>{p.peak_max, cell(r.constant.settling_time_1mm), r.constant.peak_tension, cell(b),
                                 r.resimulated.peak_tension, cell(need), mskstab::to_string(r.summary.status),
                                 p.found_at, name});
    j["peak_max"] = p.peak_max;
    j["found_at_peak_max"] = p.found_at;
    pts.push_back(j);
  }
  csv.write(dir / "front.csv");
  nlohmann::json out{{"points", pts}, {"simulations", st.scheduled.simulations}, {"wall_time", st.scheduled.wall_time}};
  if (figures.draw) plot("scheduled_front", {dir.string(), (dir.parent_path() / "pareto").string()}, figures);
  return out;
}

std::string arm_name(model::ArmPreset p) {
  return p == model::ArmPreset::Paper ? "paper (as a chain)" : mskstab::to_string(p);
}
std::string roots_text(const study::OtherArm& a) {
  if (!a.roots) return fmt::format("not computed (n = {})", a.joints);
  return fmt::format("{}, abscissa {}", mskstab::to_string(a.roots->roots.verdict),
                     num(a.roots->roots.spectral_abscissa, "{:.3g}"));
}
std::string margin_text(const study::OtherArm& a) {
  if (!a.roots) return "-";
  const stability::DelayMargins& m = a.roots->margins;
  if (m.delay_margin) return fmt::format("{:.3f}", *m.delay_margin);
  return m.margin_reason.empty() ? "-" : m.margin_reason;
}

// gamma, or the tuned k_e when the variables were "force": "k_e = [180.0, 175.2, ...]".
std::string feedforward_text(const control::Gains& g) {
  if (!g.k_e) return fmt::format("{:.2f}", g.gamma);
  std::string t;
  for (int i = 0; i < int(g.k_e->size()); ++i) t += fmt::format("{}{:.1f}", i ? ", " : "", (*g.k_e)[i]);
  return "k_e = [" + t + "]";
}

// A diagonal gain: "12.000" when both entries agree, else "12.000, 14.000".
std::string pair_text(const Vec2& v) {
  return v[0] == v[1] ? fmt::format("{:.3f}", v[0]) : fmt::format("{:.3f}, {:.3f}", v[0], v[1]);
}

// The stationary points of P (14) at the target: "1 minimum (at the target), 1 saddle".
std::string potential_text(const study::OtherArm& a) {
  if (!a.potential) return "not scanned: " + a.potential_not_run;
  int minima = 0, saddles = 0, others = 0;
  for (const stability::ChainStationaryPoint& p : a.potential->stationary)
    (p.type == stability::StationaryType::Minimum  ? minima
     : p.type == stability::StationaryType::Saddle ? saddles
                                                   : others)++;
  std::string t = fmt::format("{} {}, {} {}", minima, minima == 1 ? "minimum" : "minima", saddles,
                              saddles == 1 ? "saddle" : "saddles");
  if (others) t += fmt::format(", {} other", others);
  if (!a.potential->boundary_minima.empty())
    t += fmt::format(", {} on the box's faces", a.potential->boundary_minima.size());
  return t + (a.potential->unique_minimum_at_target ? " (unique minimum at the target)"
                                                    : " (**not** a unique minimum at the target)");
}

std::string other_arms_section(const study::PaperStudy& st) {
  if (st.other_arms.empty()) return {};
  std::string md = "\n## Other arms\n\n";
  const basin::BasinOptions maps = study::other_arm_basin_options(st.config.basin);
  const double T = st.config.setup.controller.delay;
  md += fmt::format(
      "The study's FB+FF gains and delay (kp = {}, kv = {}, gamma = {}, T = {} s) on each preset of docs/arms.md, "
      "simulated through the chain's closed loop from x0 to x_d over {} s; the roots and delay margins are "
      "certified (n x n for the three-link arm). The regional delay margin is that of the regions section on a "
      "coarser grid: every start of a {:g} cm grid the posture rule reaches (outside the band sqrt(det J J^T) < {:g} "
      "l_a l_b, the two longest links), not refined, converges, at {} delays in [{:g}, {:g}] s, bisected to {:g} s "
      "(`other_arms/regions/<arm>/`).\n\n",
      st.config.setup.controller.fbff.kp[0], st.config.setup.controller.fbff.kv[0],
      st.config.setup.controller.fbff.gamma, T, study::kOtherArmsHorizon, 100 * maps.grid_spacing, maps.singular_band,
      maps.delay_points, maps.delay_range.min, maps.delay_range.max, maps.margin_resolution);
  md += fmt::format(
      "| arm | n x m | status | t_s(1 mm) [s] | peak tension [N] | sum v_d [N] | min eig K_ff [N m/rad] | K_ff on "
      "null(J) | P: minima, saddles | roots | delay margin [s] | regional delay margin | starts converging at T = "
      "{:g} s |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
      T);
  for (const study::OtherArm& a : st.other_arms) {
    if (!a.not_run.empty()) {
      md += fmt::format("| {} | not run: {} | | | | | | | | | | | |\n", arm_name(a.preset), a.not_run);
      continue;
    }
    const basin::Map* at_T = a.region ? map_at_delay(*a.region, T) : nullptr;
    md += fmt::format("| {} | {} x {} | {} | {} | {:.1f} | {:.1f} | {} | {} | {} | {} | {} | {} | {} |\n",
                      arm_name(a.preset), a.joints, a.muscles, mskstab::to_string(a.outcome.status),
                      seconds(a.outcome.settling_time_1mm), a.outcome.peak_tension, a.internal_force,
                      num(a.k_ff_min, "{:.3g}"), a.k_ff_null_space_min ? num(*a.k_ff_null_space_min, "{:.3g}") : "-",
                      potential_text(a), roots_text(a), margin_text(a),
                      a.region ? region_margin_text(*a.region) : "not run: " + a.region_not_run,
                      at_T ? fmt::format("{} of {}", converging_text(*at_T), at_T->counts.total())
                           : std::string(a.region ? "(T not swept)" : "-"));
  }
  md +=
      "\nK_ff is the feedforward stiffness (the Hessian of P, (14)) at the target; a negative eigenvalue is a "
      "direction in which the internal force alone pushes the arm away, which the feedback must hold. On the "
      "three-link arm the task-space feedback does not see the motion in the null space of J; only K_ff restricted "
      "to that null space (its column) returns the arm to its target posture. The P column counts the stationary "
      "points of the feedforward potential (14) in the joint box (joint 1 all round, each later joint on the "
      "target's side of straight), from Newton's method on a grid of starts over the box and its faces "
      "(docs/arms.md).\n";
  md += fmt::format(
      "\nTuned FB+FF gains on each arm: the study's [design] options (the LK constraint on two-joint arms only; "
      "variables \"force\" tune the arm's m entries of k_e), peak tension <= {:.0f} % of the "
      "arm's own FB+FF run above, over the same {} s; the settling times and peaks are from re-simulations (dopri5, "
      "tolerance 1e-10), the abscissa is the tuner's certified bound at the tuned gains.\n\n",
      100 * study::kPeakBoundFraction, study::kOtherArmsHorizon);
  md +=
      "| arm | kp [N/m] | kv [N s/m] | gamma [N] | t_s(1 mm) [s]: configured, tuned | peak tension [N]: configured, "
      "tuned | spectral abscissa [1/s] | solver | sooner and lower |\n|---|---|---|---|---|---|---|---|---|\n";
  for (const study::OtherArm& a : st.other_arms) {
    if (!a.not_run.empty()) continue;
    if (!a.tuned) {
      md += fmt::format("| {} | not tuned: {} | | | | | | | |\n", arm_name(a.preset), a.tune_not_run);
      continue;
    }
    const design::TuneResult& t = *a.tuned;
    if (!t.best.valid) {
      md += fmt::format("| {} | no valid gains: {} | | | | | | | |\n", arm_name(a.preset), t.summary.message);
      continue;
    }
    const control::Gains& g = t.best.gains;
    md += fmt::format("| {} | {} | {} | {} | {}, {} | {:.1f}, {:.1f} | {} | {} ({}, {} simulations) | {} |\n",
                      arm_name(a.preset), pair_text(g.kp), pair_text(g.kv), feedforward_text(g),
                      seconds(t.paper.settling_time_1mm), seconds(t.resimulated.settling_time_1mm),
                      t.paper.peak_tension, t.resimulated.peak_tension, num(t.best.spectral_abscissa, "{:.3g}"),
                      mskstab::to_string(t.summary.status), design::algorithm_name(t.options), t.simulations,
                      yes_no(t.beats_paper_on_both));
  }
  md += fmt::format(
      "\nThe internal force each arm needs: the least sum of v_d at the target with v_d >= {} N in every muscle and "
      "K_ff >= {} I N m/rad ([force_design], Ipopt on exact derivatives; for n != 2 every principal minor of K_ff - "
      "kappa I >= 0), against the least uniform k_e = gamma [1..1] meeting the same bounds.\n\n",
      st.config.force_design.v_min, st.config.force_design.kappa);
  md +=
      "| arm | least sum v_d [N] | uniform: gamma [N], sum v_d [N] | saved | K_ff eigenvalues [N m/rad] | status |\n"
      "|---|---|---|---|---|---|\n";
  for (const study::OtherArm& a : st.other_arms) {
    if (!a.not_run.empty()) continue;
    if (!a.force) {
      md += fmt::format("| {} | not designed: {} | | | | |\n", arm_name(a.preset), a.force_not_run);
      continue;
    }
    const design::ForceDesign& f = a.force->design;
    const bool met = f.summary.status == design::SolverStatus::ConvergedLocally ||
                     f.summary.status == design::SolverStatus::BudgetExhausted ||
                     f.summary.status == design::SolverStatus::Stopped;
    std::string ev;
    for (int i = 0; i < int(f.stiffness_eigenvalues.at(0).size()); ++i)
      ev += fmt::format("{}{:.3g}", i ? ", " : "", f.stiffness_eigenvalues[0][i]);
    md += fmt::format("| {} | {} | {} | {} | {} | {} |\n", arm_name(a.preset),
                      met ? num(f.total_force, "{:.1f}") : "none meets the bounds",
                      std::isfinite(f.uniform_total_force)
                          ? fmt::format("{:.1f}, {:.1f}", f.uniform_gamma, f.uniform_total_force)
                          : "none meets the bounds",
                      met && std::isfinite(f.uniform_total_force) ? num(100 * f.reduction(), "{:.0f} %") : "-",
                      met ? ev : "-", mskstab::to_string(f.summary.status));
  }
  return md;
}

nlohmann::json other_arms_json(const study::PaperStudy& st) {
  nlohmann::json out = nlohmann::json::array();
  for (const study::OtherArm& a : st.other_arms) {
    if (!a.not_run.empty()) {
      out.push_back({{"arm", mskstab::to_string(a.preset)}, {"not_run", a.not_run}});
      continue;
    }
    nlohmann::json j = outcome_json(a.outcome);
    j["arm"] = mskstab::to_string(a.preset);
    j["joints"] = a.joints;
    j["muscles"] = a.muscles;
    j["internal_force"] = number(a.internal_force);
    j["min_v_d"] = number(a.min_v_d);
    j["k_ff_min_eigenvalue"] = number(a.k_ff_min);
    j["k_ff_null_space_min_eigenvalue"] =
        a.k_ff_null_space_min ? number(*a.k_ff_null_space_min) : nlohmann::json(nullptr);
    j["roots"] = a.roots ? roots_json(*a.roots) : nlohmann::json(nullptr);
    if (!a.region) j["region"] = {{"not_run", a.region_not_run}};  // else write_paper_study adds its summary
    if (a.potential) {
      j["potential"] = {{"unique_minimum_at_target", a.potential->unique_minimum_at_target},
                        {"hessian_positive_definite_at_target", a.potential->hessian_pd_at_target},
                        {"stationary_points", a.potential->stationary.size()},
                        {"boundary_minima", a.potential->boundary_minima.size()},
                        {"newton_starts", a.potential->starts}};
    }
    if (a.force) {
      j["force_design"] = design_force_json(*a.force);
      j["force_design"].erase("version");
    } else {
      j["force_design"] = {{"not_run", a.force_not_run}};
    }
    if (a.tuned) {
      j["tuned"] = tune_json(*a.tuned);
      j["tuned"].erase("version");
    } else {
      j["tuned"] = {{"not_run", a.tune_not_run}};
    }
    j["units"]["internal_force"] = "N";
    j["units"]["min_v_d"] = "N";
    j["units"]["k_ff_min_eigenvalue"] = "N m/rad";
    j["units"]["k_ff_null_space_min_eigenvalue"] = "N m/rad";
    out.push_back(j);
  }
  return out;
}

// The tuned gains of each other arm (those tuned with valid gains), with the configured gains' figures.
Csv other_arms_tuned_csv(const study::PaperStudy& st) {
  Csv csv({"arm", "kp1 [N/m]", "kp2 [N/m]", "kv1 [N s/m]", "kv2 [N s/m]", "gamma [N]", "k_e [N]",
           "configured_settling_time_1mm [s]", "settling_time_1mm [s]", "settling_time_5mm [s]",
           "configured_peak_tension [N]", "peak_tension [N]", "spectral_abscissa [1/s]", "status", "simulations"});
  const double nan = std::nan("");
  auto t = [&](const std::optional<double>& v) { return v ? *v : nan; };
  for (const study::OtherArm& a : st.other_arms) {
    if (!a.not_run.empty() || !a.tuned || !a.tuned->best.valid) continue;  // in report.md, with the reason
    const design::TuneResult& r = *a.tuned;
    const control::Gains& g = r.best.gains;
    std::string k_e;  // "k1 k2 ... km" with variables = "force" (gamma is then their mean), else empty
    if (g.k_e)
      for (int i = 0; i < int(g.k_e->size()); ++i) k_e += fmt::format("{}{}", i ? " " : "", (*g.k_e)[i]);
    csv.row(std::vector<CsvCell>{mskstab::to_string(a.preset), g.kp[0], g.kp[1], g.kv[0], g.kv[1], g.gamma, k_e,
                                 t(r.paper.settling_time_1mm), t(r.resimulated.settling_time_1mm),
                                 t(r.resimulated.settling_time_5mm), r.paper.peak_tension, r.resimulated.peak_tension,
                                 r.best.spectral_abscissa, mskstab::to_string(r.summary.status),
                                 static_cast<double>(r.simulations)});
  }
  return csv;
}

Csv other_arms_csv(const study::PaperStudy& st) {
  Csv csv({"arm", "joints", "muscles", "status", "settling_time_1mm [s]", "settling_time_5mm [s]", "peak_tension [N]",
           "internal_force [N]", "min_v_d [N]", "k_ff_min_eigenvalue [N m/rad]",
           "k_ff_null_space_min_eigenvalue [N m/rad]", "unique_minimum_of_P [1]", "roots_verdict",
           "spectral_abscissa [1/s]", "delay_margin [s]", "regional_delay_margin [s]",
           "regional_delay_margin_lower_bound_only [1]", "starts", "converging_share_at_T [1]"});
  const double nan = std::nan("");
  auto t = [&](const std::optional<double>& v) { return v ? *v : nan; };
  for (const study::OtherArm& a : st.other_arms) {
    if (!a.not_run.empty()) continue;  // in report.md and summary.json, with the reason
    const basin::Map* at_T = a.region ? map_at_delay(*a.region, st.config.setup.controller.delay) : nullptr;
    csv.row(std::vector<CsvCell>{
        mskstab::to_string(a.preset), static_cast<double>(a.joints), static_cast<double>(a.muscles),
        mskstab::to_string(a.outcome.status), t(a.outcome.settling_time_1mm), t(a.outcome.settling_time_5mm),
        a.outcome.peak_tension, a.internal_force, a.min_v_d, a.k_ff_min, t(a.k_ff_null_space_min),
        a.potential ? double(a.potential->unique_minimum_at_target) : nan,
        a.roots ? mskstab::to_string(a.roots->roots.verdict) : std::string("not computed"),
        a.roots ? a.roots->roots.spectral_abscissa : nan, a.roots ? t(a.roots->margins.delay_margin) : nan,
        a.region ? t(a.region->sweep.regional_delay_margin) : nan,
        a.region ? double(a.region->sweep.margin_is_lower_bound) : nan,
        at_T ? static_cast<double>(at_T->counts.total()) : nan,
        at_T ? double(at_T->counts.converging()) / double(at_T->counts.total()) : nan});  // a map has a cell
  }
  return csv;
}

}  // namespace

std::string study_report(const study::PaperStudy& st, bool figures) {
  return outcomes_section(st, figures) + stability_section(st, figures) + regions_section(st, figures) +
         design_section(st, figures) + other_arms_section(st);
}

void write_paper_study(const fs::path& dir, const study::PaperStudy& st, const Figures& figures) {
  ensure_directory(dir);
  nlohmann::json summary;
  Csv outcomes({"run", "controller", "status", "settling_time_1mm [s]", "settling_time_5mm [s]", "peak_tension [N]",
                "min_tension [N]", "clamp_active_fraction [1]", "final_error [m]", "max_error_last_0_5s [m]",
                "overshoot [m]", "path_length [m]"});
  for (const study::StudyRun& r : st.runs) {
    write_simulation(dir / r.name, r.config, r.scenario, r.result, figures);
    const simulation::Outcome& o = r.result.outcome;
    summary["runs"][r.name] = outcome_json(o);
    summary["runs"][r.name]["gains"] = gains_text(r);
    auto t = [](const std::optional<double>& v) { return v ? *v : std::nan(""); };
    outcomes.row(std::vector<CsvCell>{r.name, r.label, mskstab::to_string(o.status), t(o.settling_time_1mm),
                                      t(o.settling_time_5mm), o.peak_tension, o.min_tension, o.clamp_active_fraction,
                                      o.final_error, o.max_error_last_half_second, o.overshoot, o.path_length});
  }
  outcomes.write(dir / "outcomes.csv");
  summary["version"] = version();
  summary["config"] = to_json(st.config);
  bool drawn = false;
  if (figures.draw) {
    std::vector<std::string> args{dir.string()};
    for (const study::StudyRun& r : st.runs) args.push_back(r.label + "=" + r.name);
    drawn = plot("study", args, figures);
  }
  const fs::path s = dir / "stability", d = dir / "design";
  summary["stability"] = {{"lk_fbff", write_lk_map(s / "lk_map_fbff", st.lk_fbff, figures)},
                          {"lk_fb", write_lk_map(s / "lk_map_fb", st.lk_fb, figures)},
                          {"roots_fbff", write_roots(s / "roots_fbff", st.roots[0])},
                          {"roots_ff", write_roots(s / "roots_ff", st.roots[1])},
                          {"roots_fb", write_roots(s / "roots_fb", st.roots[2])},
                          {"charts", write_chart(s / "charts", st.charts, figures)},
                          {"potential_map", write_potential_map(s / "potential_map", st.potential_map, figures)}};
  // Coarse copies of the full-resolution LK maps (every fourth grid line), small enough to keep in
  // the repository.
  lk_map_csv(st.lk_fbff, kCoarseFactor * st.lk_fbff.grid_spacing).write(s / "lk_map_fbff" / "lk_map_coarse.csv");
  lk_map_csv(st.lk_fb, kCoarseFactor * st.lk_fb.grid_spacing).write(s / "lk_map_fb" / "lk_map_coarse.csv");
  summary["regions"] = {{"fbff", write_basin(dir / "regions" / "fbff", st.basin_fbff, figures)},
                        {"fb", write_basin(dir / "regions" / "fb", st.basin_fb, figures)}};
  write_potential(s / "potential_default", st.potential_default, figures);
  write_potential(s / "potential_paper_printed", st.potential_printed, figures);
  nlohmann::json tune = write_tune(d / "tune", st.tune_nlopt, st.config, figures);
  nlohmann::json tune_ipopt = write_tune(d / "tune_ipopt", st.tune_ipopt, st.config, figures);
  tune.erase("config");
  tune_ipopt.erase("config");
  summary["design"] = {{"tune", tune},
                       {"tune_ipopt", tune_ipopt},
                       {"pareto", write_pareto(d / "pareto", st.pareto, figures)},
                       {"scheduled", write_scheduled_front(d / "schedules", st, figures)},
                       {"schedule_variants", write_schedule_variants(d / "schedules" / "variants", st, figures)},
                       {"force", write_design_force(d / "force", st.force_design)}};
  if (!st.other_arms.empty()) {
    ensure_directory(dir / "other_arms");
    other_arms_csv(st).write(dir / "other_arms" / "other_arms.csv");
    other_arms_tuned_csv(st).write(dir / "other_arms" / "tuned_gains.csv");
    summary["other_arms"] = other_arms_json(st);
    for (std::size_t i = 0; i < st.other_arms.size(); ++i) {
      const study::OtherArm& a = st.other_arms[i];
      if (!a.region) continue;
      const std::string name = mskstab::to_string(a.preset);
      summary["other_arms"][i]["region"] = write_basin(dir / "other_arms" / "regions" / name, *a.region, figures);
      summary["other_arms"][i]["region"].erase("version");
    }
  }
  write_json(dir / "summary.json", summary);
  write_text(dir / "report.md", study_report(st, figures.draw && drawn));
}

}  // namespace mskstab::io
