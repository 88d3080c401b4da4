#include "mskstab/io/basin_output.hpp"

#include <cmath>

namespace mskstab::io {

namespace fs = std::filesystem;
using basin::Map;

namespace {

double value_or_nan(const std::optional<double>& v) { return v ? *v : std::nan(""); }
nlohmann::json value_or_null(const std::optional<double>& v) { return v ? number(*v) : nlohmann::json(nullptr); }

nlohmann::json quantiles_json(const std::optional<basin::Quantiles>& q) {
  if (!q) return nullptr;
  return {{"q10", number(q->q10)}, {"median", number(q->median)}, {"q90", number(q->q90)}, {"max", number(q->max)}};
}

double fraction(std::size_t n, std::size_t total) { return total ? double(n) / double(total) : 0.0; }

nlohmann::json convergence_counts(const basin::ConvergenceCounts& c) {
  return {{"converged", c.converged},
          {"slow", c.slow},
          {"not_converged", c.not_converged},
          {"simulated_not_converged",
           {{"still_moving", c.still_moving},
            {"at_rest_elsewhere", c.at_rest_elsewhere},
            {"in_band_without_evidence", c.in_band},
            {"diverged", c.diverged}}}};
}
nlohmann::json status_counts(const basin::StatusCounts& c) {
  return {
      {"settled", c.settled}, {"not_settled", c.not_settled}, {"diverged", c.diverged}, {"not_inferred", c.unknown}};
}

nlohmann::json map_json(const Map& m, const char* role) {
  const auto& c = m.counts;
  nlohmann::json j = {{"delay", m.delay},
                      {"map", role},
                      {"points", c.total()},
                      {"simulations", m.simulations},
                      {"runs", m.runs},
                      {"wall_time", m.wall_time},
                      {"inferred", m.inferred},
                      {"refinement_saving", basin::refinement_saving(m)},
                      {"inference_check",
                       {{"rounds", m.check.rounds},
                        {"samples", m.check.samples},
                        {"disagreements", m.check.disagreements},
                        {"last_round_samples", m.check.last_samples},
                        {"wrong_inferred_share_95", m.check.error_bound}}},
                      {"excluded_targets", m.excluded_targets},
                      {"convergence", convergence_counts(c)},
                      {"converging_share", fraction(c.converging(), c.total())},
                      {"all_converge", m.all_converge()},
                      {"all_converge_radius", value_or_null(m.all_converge_radius)},
                      {"settled_by_t_final", status_counts(m.settled_by_t_final)},
                      {"settled_share", fraction(m.settled_by_t_final.settled, m.settled_by_t_final.total())},
                      {"all_settled_radius", value_or_null(m.all_settled_radius)},
                      {"clamp_active_not_converging", m.clamp_active_not_converging},
                      {"settling_time_1mm", quantiles_json(m.settling_time_1mm)},
                      {"peak_tension", quantiles_json(m.peak_tension)}};
  if (m.over == basin::Over::Starts)
    j["local_decay"] = {
        {"available", m.local.available},
        {"linearisation", mskstab::to_string(m.local.linear)},
        {"spectral_abscissa", number(m.local.spectral_abscissa)},
        {"clamp_active_at_target", m.local.clamp_at_target},
        {"mean_gain_linearisation",
         m.local.clamp_at_target ? nlohmann::json(mskstab::to_string(m.local.mean_gain)) : nlohmann::json(nullptr)},
        {"small_gain_product", number(m.local.small_gain_product)}};
  return j;
}

void cells_rows(Csv& csv, const Map& m, const std::string& role) {
  for (const basin::Cell& c : m.cells)
    csv.row(std::vector<CsvCell>{
        m.delay, role, c.x[0], c.x[1], std::string(mskstab::to_string(c.convergence)),
        std::string(c.simulated ? mskstab::to_string(c.why) : "not simulated"),
        std::string(mskstab::to_string(c.evidence)),
        std::string(c.status_known ? mskstab::to_string(c.status) : "not inferred"), double(c.simulated),
        double(c.checked), c.simulated ? c.horizon : std::nan(""), value_or_nan(c.settling_time),
        value_or_nan(c.settling_time_1mm), value_or_nan(c.settling_time_5mm),
        c.simulated ? c.peak_tension : std::nan(""), c.simulated ? c.clamp_active_fraction : std::nan(""),
        c.simulated ? c.final_error : std::nan(""), m.lk_defined ? double(c.lk) : std::nan("")});
}

}  // namespace

Csv basin_csv(const basin::DelaySweep& d) {
  Csv csv({"delay [s]", "map", "x [m]", "y [m]", "convergence", "why_not_converged", "evidence", "status_at_t_final",
           "simulated [1]", "checked [1]", "horizon [s]", "t_s [s]", "t_s_1mm [s]", "t_s_5mm [s]", "peak_tension [N]",
           "clamp_active_fraction [1]", "final_error [m]", "lk [1]"});
  for (const Map& m : d.maps) cells_rows(csv, m, "sweep");
  for (const Map& m : d.bisection) cells_rows(csv, m, "bisection");
  return csv;
}

nlohmann::json basin_summary(const basin::BasinAnalysis& a) {
  const basin::BasinOptions& o = a.options;
  const basin::DelaySweep& d = a.sweep;
  nlohmann::json s;
  s["arm"] = a.arm;
  s["arm_model"] = a.chain ? "chain" : "paper's closed forms";
  s["lk_derived"] = a.lk_derived;
  s["controller"] = mskstab::to_string(a.kind);
  s["gains"] = {{"Kp", matrix(a.gains.kp)}, {"Kv", matrix(a.gains.kv)}, {"gamma", a.gamma}};
  s["over"] = mskstab::to_string(o.over);
  s["x0"] = matrix(a.x0);
  s["x_d"] = matrix(a.x_d);
  s["delay"] = a.delay;
  s["t_final"] = a.t_final;
  s["max_horizon"] = o.max_horizon;
  s["settle_eps"] = a.settle_eps;
  s["grid_spacing"] = o.grid_spacing;
  s["min_spacing"] = o.min_spacing;
  s["tolerance"] = o.tolerance;
  s["maps"] = nlohmann::json::array();
  for (const Map& m : d.maps) s["maps"].push_back(map_json(m, "sweep"));
  s["bisection_maps"] = nlohmann::json::array();
  for (const Map& m : d.bisection) s["bisection_maps"].push_back(map_json(m, "bisection"));
  // null means one thing: no margin. Whether one was looked for is "swept".
  s["regional_delay_margin"] = {
      {"value", value_or_null(d.regional_delay_margin)},
      {"defined_on", "convergence (every start of the region converged or slow)"},
      {"swept", d.swept},
      {"lower_bound_only", d.margin_is_lower_bound},
      {"non_monotone", d.non_monotone},
      {"ended_by_delay",
       d.first_failure_above ? nlohmann::json(d.maps[*d.first_failure_above].delay) : nlohmann::json(nullptr)},
      {"resolution", d.margin_resolution},
      {"region_radius", d.region_radius},
      {"region", d.region_radius > 0 ? "disc around the fixed end" : "whole grid"},
      {"bisection_simulations", d.bisection_simulations}};
  if (a.gains_map) {
    const basin::GainMap& g = *a.gains_map;
    const basin::GainTally t = basin::tally(g);
    s["gain_map"] = {{"axes", mskstab::to_string(g.axes)},
                     {"delay", g.delay},
                     {"points", g.cells.size()},
                     {"with_controller", t.with_controller},
                     {"grid_spacing", g.grid_spacing},
                     {"simulations", g.simulations},
                     {"runs", g.runs},
                     {"all_converge", t.all_converge},
                     {"linear_stable", t.linear_stable},
                     {"lk_at_target", g.lk_defined ? nlohmann::json(t.lk_target) : nlohmann::json(nullptr)},
                     {"all_converge_where_lk_fails",
                      g.lk_defined ? nlohmann::json(t.all_converge_where_lk_fails) : nlohmann::json(nullptr)},
                     {"linear_stable_where_some_do_not_converge", t.stable_where_some_fail}};
  }
  s["simulations"] = a.simulations;
  s["runs"] = a.runs;
  s["wall_time"] = {
      {"sweep", a.sweep_time}, {"bisection", a.bisection_time}, {"gain_map", a.gain_map_time}, {"total", a.wall_time}};
  s["runs_per_second"] = a.wall_time > 0 ? double(a.runs) / a.wall_time : 0.0;
  return s;
}

nlohmann::json write_basin(const fs::path& dir, const basin::BasinAnalysis& a, const Figures& figures) {
  ensure_directory(dir);
  basin_csv(a.sweep).write(dir / "basin.csv");
  Csv delays({"delay [s]",
              "map",
              "points",
              "simulations",
              "runs",
              "inferred",
              "check_samples",
              "check_disagreements",
              "converged",
              "slow",
              "not_converged",
              "still_moving",
              "at_rest_elsewhere",
              "in_band_without_evidence",
              "diverged",
              "converging_share [1]",
              "all_converge_radius [m]",
              "settled_by_t_final",
              "settled_share [1]",
              "all_settled_radius [m]"});
  auto delay_row = [&](const Map& m, const char* role) {
    const auto& c = m.counts;
    delays.row(std::vector<CsvCell>{m.delay,
                                    std::string(role),
                                    double(c.total()),
                                    double(m.simulations),
                                    double(m.runs),
                                    double(m.inferred),
                                    double(m.check.samples),
                                    double(m.check.disagreements),
                                    double(c.converged),
                                    double(c.slow),
                                    double(c.not_converged),
                                    double(c.still_moving),
                                    double(c.at_rest_elsewhere),
                                    double(c.in_band),
                                    double(c.diverged),
                                    fraction(c.converging(), c.total()),
                                    value_or_nan(m.all_converge_radius),
                                    double(m.settled_by_t_final.settled),
                                    fraction(m.settled_by_t_final.settled, m.settled_by_t_final.total()),
                                    value_or_nan(m.all_settled_radius)});
  };
  for (const Map& m : a.sweep.maps) delay_row(m, "sweep");
  for (const Map& m : a.sweep.bisection) delay_row(m, "bisection");
  delays.write(dir / "delays.csv");
  if (a.gains_map) {
    const basin::GainMap& g = *a.gains_map;
    const bool kv = g.axes == basin::GainAxes::KpKv;
    Csv gains({"kp [N/m]", kv ? "kv [N s/m]" : "gamma [N]", "points", "converged", "slow", "not_converged", "diverged",
               "converging_share [1]", "all_converge_radius [m]", "settled_share [1]", "simulations",
               "linear_stable [1]", "spectral_abscissa [1/s]", "lk_target [1]", "controller_exists [1]"});
    for (const basin::GainCell& c : g.cells) {
      const double verdict = c.linear == stability::Verdict::Stable     ? 1.0
                             : c.linear == stability::Verdict::Unstable ? 0.0
                                                                        : std::nan("");
      const auto& n = c.counts;
      gains.row({c.kp, c.second, double(n.total()), double(n.converged), double(n.slow), double(n.not_converged),
                 double(n.diverged), fraction(n.converging(), n.total()), value_or_nan(c.all_converge_radius),
                 fraction(c.settled_by_t_final.settled, c.settled_by_t_final.total()), double(c.simulations),
                 c.controller_exists ? verdict : std::nan(""), c.spectral_abscissa,
                 g.lk_defined ? double(c.lk_target) : std::nan(""), double(c.controller_exists)});
    }
    gains.write(dir / "gains.csv");
  }
  nlohmann::json s = basin_summary(a);
  s["version"] = version();
  write_json(dir / "summary.json", s);
  if (figures.draw) plot("basin", {dir.string()}, figures);
  return s;
}

}  // namespace mskstab::io
