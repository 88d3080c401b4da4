#include "mskstab/io/region_output.hpp"

#include <cmath>

namespace mskstab::io {

namespace fs = std::filesystem;
using region::Map;

namespace {

double value_or_nan(const std::optional<double>& v) { return v ? *v : std::nan(""); }

nlohmann::json quantiles_json(const std::optional<region::Quantiles>& q) {
  if (!q) return nullptr;
  return {{"q10", number(q->q10)}, {"median", number(q->median)}, {"q90", number(q->q90)}, {"max", number(q->max)}};
}

double fraction(std::size_t n, std::size_t total) { return total ? double(n) / double(total) : 0.0; }

nlohmann::json map_json(const Map& m) {
  const auto& c = m.counts;
  return {{"delay", m.delay},
          {"points", c.total()},
          {"simulations", m.simulations},
          {"refinement_saving", region::refinement_saving(m)},
          {"excluded_targets", m.excluded_targets},
          {"counts", {{"settled", c.settled}, {"not_settled", c.not_settled}, {"diverged", c.diverged}}},
          {"fractions",
           {{"settled", fraction(c.settled, c.total())},
            {"not_settled", fraction(c.not_settled, c.total())},
            {"diverged", fraction(c.diverged, c.total())}}},
          {"all_settled", c.settled == c.total()},
          {"all_settled_radius", m.all_settled_radius ? number(*m.all_settled_radius) : nlohmann::json(nullptr)},
          {"settling_time_1mm", quantiles_json(m.settling_time_1mm)},
          {"peak_tension", quantiles_json(m.peak_tension)}};
}

}  // namespace

Csv basin_csv(const std::vector<Map>& maps) {
  Csv csv({"delay [s]", "x [m]", "y [m]", "status", "simulated [1]", "t_s_1mm [s]", "t_s_5mm [s]", "peak_tension [N]",
           "clamp_active_fraction [1]", "final_error [m]", "lk [1]"});
  for (const Map& m : maps)
    for (const region::Cell& c : m.cells)
      csv.row(std::vector<CsvCell>{m.delay, c.x[0], c.x[1], std::string(mskstab::to_string(c.status)),
                                   double(c.simulated), value_or_nan(c.settling_time_1mm),
                                   value_or_nan(c.settling_time_5mm), c.simulated ? c.peak_tension : std::nan(""),
                                   c.simulated ? c.clamp_active_fraction : std::nan(""),
                                   c.simulated ? c.final_error : std::nan(""),
                                   m.lk_defined ? double(c.lk) : std::nan("")});
  return csv;
}

nlohmann::json basin_summary(const region::BasinAnalysis& a) {
  const region::RegionOptions& o = a.options;
  const region::DelaySweep& d = a.sweep;
  nlohmann::json s;
  s["controller"] = mskstab::to_string(a.kind);
  s["gains"] = {{"Kp", matrix(a.gains.kp)}, {"Kv", matrix(a.gains.kv)}, {"gamma", a.gamma}};
  s["over"] = mskstab::to_string(o.over);
  s["x0"] = matrix(a.x0);
  s["x_d"] = matrix(a.x_d);
  s["t_final"] = a.t_final;
  s["settle_eps"] = a.settle_eps;
  s["grid_spacing"] = o.grid_spacing;
  s["min_spacing"] = o.min_spacing;
  s["tolerance"] = o.tolerance;
  s["maps"] = nlohmann::json::array();
  for (const Map& m : d.maps) s["maps"].push_back(map_json(m));
  s["regional_delay_margin"] = {
      {"value", d.regional_delay_margin ? number(*d.regional_delay_margin) : nlohmann::json(nullptr)},
      {"lower_bound_only", d.margin_is_lower_bound},
      {"non_monotone", d.non_monotone},
      {"ended_by_delay", d.first_failure_above ? nlohmann::json(d.maps[*d.first_failure_above].delay) : nlohmann::json(nullptr)},
      {"resolution", d.margin_resolution},
      {"region_radius", d.region_radius},
      {"region", d.region_radius > 0 ? "disc around the fixed end" : "whole grid"},
      {"bisection_simulations", d.bisection_simulations},
      {"swept", d.maps.size() > 1}};
  if (a.causes) {
    const region::FailureCauses& c = *a.causes;
    s["failure_causes"] = {{"delay", c.delay},
                           {"runs", c.runs},
                           {"diverged", c.diverged},
                           {"at_rest_elsewhere", c.at_rest_elsewhere},
                           {"still_moving", c.still_moving},
                           {"clamp_active", c.clamp_active},
                           {"longer_t_final", c.longer_t_final},
                           {"settle_later", c.settle_later}};
  }
  if (a.gains_map) {
    const region::GainMap& g = *a.gains_map;
    const region::GainTally t = region::tally(g);
    s["gain_map"] = {{"axes", mskstab::to_string(g.axes)},
                     {"delay", g.delay},
                     {"points", g.cells.size()},
                     {"with_controller", t.with_controller},
                     {"grid_spacing", g.grid_spacing},
                     {"simulations", g.simulations},
                     {"all_settle", t.all_settle},
                     {"linear_stable", t.linear_stable},
                     {"lk_at_target", t.lk_target},
                     {"all_settle_where_lk_fails", t.all_settle_where_lk_fails},
                     {"linear_stable_where_some_fail", t.stable_where_some_fail}};
  }
  s["simulations"] = a.simulations;
  s["wall_time"] = a.wall_time;
  s["simulations_per_second"] = a.wall_time > 0 ? double(a.simulations) / a.wall_time : 0.0;
  return s;
}

nlohmann::json write_basin(const fs::path& dir, const region::BasinAnalysis& a, bool figures) {
  ensure_directory(dir);
  basin_csv(a.sweep.maps).write(dir / "basin.csv");
  Csv delays({"delay [s]", "points", "simulations", "settled", "not_settled", "diverged", "fraction_settled [1]",
              "all_settled_radius [m]"});
  for (const Map& m : a.sweep.maps)
    delays.row({m.delay, double(m.counts.total()), double(m.simulations), double(m.counts.settled),
                double(m.counts.not_settled), double(m.counts.diverged), fraction(m.counts.settled, m.counts.total()),
                value_or_nan(m.all_settled_radius)});
  delays.write(dir / "delays.csv");
  if (a.gains_map) {
    const region::GainMap& g = *a.gains_map;
    const bool kv = g.axes == region::GainAxes::KpKv;
    Csv gains({"kp [N/m]", kv ? "kv [N s/m]" : "gamma [N]", "points", "settled", "not_settled", "diverged",
               "fraction_settled [1]", "all_settled_radius [m]", "simulations", "linear_stable [1]",
               "spectral_abscissa [1/s]", "lk_target [1]", "controller_exists [1]"});
    for (const region::GainCell& c : g.cells) {
      const double verdict = c.linear == stability::Verdict::Stable     ? 1.0
                             : c.linear == stability::Verdict::Unstable ? 0.0
                                                                        : std::nan("");
      gains.row({c.kp, c.second, double(c.counts.total()), double(c.counts.settled), double(c.counts.not_settled),
                 double(c.counts.diverged), fraction(c.counts.settled, c.counts.total()),
                 value_or_nan(c.all_settled_radius), double(c.simulations),
                 c.controller_exists ? verdict : std::nan(""), c.spectral_abscissa, double(c.lk_target),
                 double(c.controller_exists)});
    }
    gains.write(dir / "gains.csv");
  }
  nlohmann::json s = basin_summary(a);
  s["version"] = version();
  write_json(dir / "summary.json", s);
  if (figures) plot("basin", {dir.string()});
  return s;
}

}  // namespace mskstab::io
