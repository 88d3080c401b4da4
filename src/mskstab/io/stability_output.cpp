#include "mskstab/io/stability_output.hpp"

#include <cmath>

#include <fmt/format.h>

namespace mskstab::io {

namespace fs = std::filesystem;
using namespace stability;

namespace {

nlohmann::json lk_json(const LkResult& r) {
  return {{"c26", number(r.c26)},
          {"c27", number(r.c27)},
          {"delta", number(r.delta)},
          {"eta", number(r.eta)},
          {"eta_over_delta", number(r.eta_over_delta)},
          {"max_delay", number(r.max_delay)},
          {"lmin_Mx", number(r.lmin_Mx)},
          {"lmax_Mx", number(r.lmax_Mx)},
          {"lmin_Dx", number(r.lmin_Dx)},
          {"abs_lmin_B1", number(r.lmin_B1)},
          {"abs_lmin_B1Kv", number(r.lmin_B1Kv)},
          {"abs_lmin_B1Kp", number(r.lmin_B1Kp)}};
}

nlohmann::json complex_list(const std::vector<Complex>& v) {
  nlohmann::json a = nlohmann::json::array();
  for (const Complex& z : v) a.push_back({number(z.real()), number(z.imag())});
  return a;
}

// 1 stable, 0 unstable, empty (NaN) undecided.
double verdict_value(Verdict v) { return v == Verdict::Stable ? 1.0 : v == Verdict::Unstable ? 0.0 : std::nan(""); }

template <class T>
nlohmann::json optional_json(const std::optional<T>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

void finish(const fs::path& dir, const std::string& figure, nlohmann::json& summary, const Figures& figures) {
  summary["version"] = version();
  write_json(dir / "summary.json", summary);
  if (figures.draw) plot(figure, {dir.string()}, figures);
}

constexpr const char* kCertifiedRoot = "certified";  // every root right of it was found
constexpr const char* kFoundRoot = "found, not certified complete";

}  // namespace

// The clamped arm at its target (stability/clamped_target.hpp): the mean-gain linearisation's proven
// verdict and margin, and the small-gain test (numerical, not certified).
nlohmann::json clamped_target_json(const ClampedTarget& c) {
  const DelayMargins& dm = c.margins;
  nlohmann::json z = nlohmann::json::array();
  for (int i : c.clamped_muscles) z.push_back(i);
  return {
      {"clamped_muscles", z},
      {"mean_gain_verdict", mskstab::to_string(c.roots.verdict)},
      {"mean_gain_spectral_abscissa", c.roots.complete ? number(c.roots.spectral_abscissa) : nlohmann::json(nullptr)},
      {"mean_gain_delay_margin", dm.delay_margin ? number(*dm.delay_margin) : nlohmann::json(nullptr)},
      {"mean_gain_delay_margin_certified", dm.margin_certified},
      {"mean_gain_delay_margin_reason", dm.delay_margin ? nlohmann::json(nullptr) : nlohmann::json(dm.margin_reason)},
      {"sector_gain", number(c.sector_gain)},
      {"loop_hinf_norm", number(c.hinf_norm)},
      {"small_gain_product", number(c.sector_gain * c.hinf_norm)},
      {"small_gain", c.small_gain},
      {"small_gain_up_to_delay", c.small_gain_delay ? number(*c.small_gain_delay) : nlohmann::json(nullptr)},
      {"small_gain_scan_step", c.scan_step},
      {"certified",
       "the mean-gain verdict and margin are; the sector gain, the H-infinity norm and so the "
       "small-gain test are numerical"},
      {"units",
       {{"sector_gain", "m"},
        {"loop_hinf_norm", "1/m"},
        {"mean_gain_delay_margin", "s"},
        {"small_gain_up_to_delay", "s"}}}};
}

std::string roots_message(const RootsAnalysis& a) {
  const Roots& r = a.roots;
  const DelayMargins& dm = a.margins;
  std::string m = mskstab::to_string(r.verdict);
  if (r.unstable_count)
    m += fmt::format(", {} roots in Re s > 0", *r.unstable_count);
  else if (r.unstable_count_at_least > 0)
    m += fmt::format(", at least {} roots in Re s > 0", r.unstable_count_at_least);
  if (a.verdict_from_delay_scan) m += " (by the delay scan)";
  const std::size_t n = r.roots.size();
  if (n == 0)
    m += "; no root found";
  else if (r.listed_certified == static_cast<int>(n))
    m += fmt::format("; the {} listed roots are the rightmost (certified complete down to Re s = {:.6g})", n,
                     *r.listed_complete_down_to);
  else if (r.listed_certified > 0)
    m += fmt::format(
        "; of the {} listed roots the first {} are the rightmost (certified complete down to Re s = "
        "{:.6g}), the others found, not certified complete",
        n, r.listed_certified, *r.listed_complete_down_to);
  else
    m += fmt::format("; the {} listed roots were found, not certified complete", n);
  const std::string of =
      a.clamp_active_at_target ? "exact delay margin of the unclamped linearisation" : "exact delay margin";
  m += dm.delay_margin ? fmt::format("; {}: {:.6g} s{}", of, *dm.delay_margin,
                                     *dm.delay_margin == 0 ? " (unstable without delay)" : "")
                       : fmt::format("; {}: {}", of, dm.margin_reason);
  if (a.clamp_active_at_target)
    m += fmt::format("; the linearisation describes the {}, not the clamped arm", a.linearisation_describes);
  if (const auto& c = a.clamped_target) {
    m += fmt::format("; the clamped arm's mean-gain linearisation is {} at T", mskstab::to_string(c->roots.verdict));
    m += c->margins.delay_margin ? fmt::format(", delay margin {:.6g} s", *c->margins.delay_margin)
                                 : fmt::format(", delay margin: {}", c->margins.margin_reason);
    m += c->small_gain_delay
             ? fmt::format(
                   "; the small-gain test (sector gain {:.4g} m; numerical) makes the target locally stable "
                   "at every delay scanned (step {:g} s) up to {:g} s{}",
                   c->sector_gain, c->scan_step, *c->small_gain_delay,
                   c->small_gain ? "" : ", and fails at the configured T")
             : std::string("; the small-gain test fails at T = 0");
  }
  return m;
}

Csv lk_map_csv(const LkMapAnalysis& a, double spacing) {
  Csv csv({"x [m]", "y [m]", "theta1 [rad]", "theta2 [rad]", "c26 [N/m]", "c27 [N/m]", "delta [N/m]", "eta [N/m]",
           "eta_over_delta [1]", "max_delay [s]", "lmin_Mx [kg]", "lmax_Mx [kg]", "lmin_Dx [N s/m]", "abs_lmin_B1 [1]",
           "abs_lmin_B1Kv [N s/m]", "abs_lmin_B1Kp [N/m]"});
  auto on_grid = [&](double v) { return std::abs(v / spacing - std::round(v / spacing)) < 1e-6; };
  for (std::size_t i = 0; i < a.grid.size(); ++i) {
    const auto& p = a.grid[i];
    const auto& r = a.points[i];
    if (!on_grid(p.x[0]) || !on_grid(p.x[1])) continue;
    csv.row({p.x[0], p.x[1], p.theta[0], p.theta[1], r.c26, r.c27, r.delta, r.eta, r.eta_over_delta, r.max_delay,
             r.lmin_Mx, r.lmax_Mx, r.lmin_Dx, r.lmin_B1, r.lmin_B1Kv, r.lmin_B1Kp});
  }
  return csv;
}

nlohmann::json lk_map_summary(const LkMapAnalysis& a) {
  const LkGainGrid& g = a.admissible;
  nlohmann::json s;
  s["gains"] = {{"Kp", matrix(a.gains.kp)}, {"Kv", matrix(a.gains.kv)}};
  s["delay"] = a.delay;
  s["b1"] = a.b1_radius > 0 ? fmt::format("worst case within {} rad", a.b1_radius) : "identity (theta delayed = theta)";
  s["points"] = a.grid.size();
  s["grid_spacing"] = a.grid_spacing;
  s["fraction_c26_positive"] = a.fraction_c26_positive;
  s["fraction_both_positive"] = a.fraction_both_positive;
  s["eta_over_delta"] = a.eta_over_delta ? nlohmann::json{{"min", a.eta_over_delta->min},
                                                          {"median", a.eta_over_delta->median},
                                                          {"max", a.eta_over_delta->max}}
                                         : nlohmann::json(nullptr);
  s["at_target"] = lk_json(a.at_target);
  s["at_start"] = lk_json(a.at_start);
  s["x0"] = matrix(a.x0);
  s["x_d"] = matrix(a.x_d);
  s["admissible_gains"] = {{"fraction_at_target", g.fraction_at_target},
                           {"fraction_workspace", g.fraction_workspace},
                           {"kp_range", g.kp_range},
                           {"kv_range", g.kv_range}};
  return s;
}

nlohmann::json write_lk_map(const fs::path& dir, const LkMapAnalysis& a, const Figures& figures) {
  ensure_directory(dir);
  lk_map_csv(a, a.grid_spacing).write(dir / "lk_map.csv");
  Csv gains({"kp [N/m]", "kv [N s/m]", "lk_target [1]", "lk_workspace [1]"});
  const LkGainGrid& g = a.admissible;
  for (std::size_t k = 0; k < g.at_target.size(); ++k)
    gains.row({g.kps[k % g.kps.size()], g.kvs[k / g.kps.size()], double(g.at_target[k]), double(g.workspace[k])});
  gains.write(dir / "lk_gains.csv");
  nlohmann::json s = lk_map_summary(a);
  finish(dir, "lk_map", s, figures);
  return s;
}

nlohmann::json roots_json(const RootsAnalysis& a) {
  const Roots& r = a.roots;
  const DelayMargins& dm = a.margins;
  const LinearDelaySystemX& lin = a.linearization;
  nlohmann::json j;
  j["controller"] = mskstab::to_string(a.kind);
  j["delay"] = lin.T;
  j["verdict"] = mskstab::to_string(r.verdict);
  j["verdict_from"] = a.verdict_from_delay_scan ? "delay scan" : "roots";
  j["stable"] = r.stable();  // proven: by a complete root search or by the delay scan
  j["complete"] = r.complete;
  j["spectral_abscissa"] = number(r.spectral_abscissa);
  j["unstable_count"] = optional_json(r.unstable_count);
  j["unstable_count_at_least"] = r.unstable_count_at_least;
  j["region"] = {{"sigma", r.region.sigma}, {"radius", r.region.radius}};
  j["count_in_region"] = r.count_in_region >= 0 ? nlohmann::json(r.count_in_region) : nlohmann::json(nullptr);
  j["found_in_region"] = r.found_in_region;
  j["collocation_points_used"] = r.collocation_points_used;
  j["contour_evaluations"] = r.contour_evaluations;
  j["list_contour_evaluations"] = r.list_contour_evaluations;
  j["roots"] = complex_list(r.roots);
  j["relative_residuals"] = r.residuals;
  j["roots_certified_complete_down_to"] =
      r.listed_complete_down_to ? number(*r.listed_complete_down_to) : nlohmann::json(nullptr);
  nlohmann::json status = nlohmann::json::array();
  for (std::size_t i = 0; i < r.roots.size(); ++i)
    status.push_back(static_cast<int>(i) < r.listed_certified ? kCertifiedRoot : kFoundRoot);
  j["roots_status"] = status;
  j["clamp_active_at_target"] = a.clamp_active_at_target;
  nlohmann::json clamped = nlohmann::json::array();
  for (int i : a.clamped_muscles) clamped.push_back(i + 1);
  j["clamped_muscles"] = clamped;
  j["linearisation_describes"] = a.linearisation_describes;
  // A number only when proven (0: unstable without delay); else null with its reason (stable for
  // every delay up to delay_scan_max, or not certified) and, when stable at zero, what is proven.
  j["delay_margin"] = dm.delay_margin ? number(*dm.delay_margin) : nlohmann::json(nullptr);
  j["delay_margin_certified"] = dm.margin_certified;
  j["delay_margin_reason"] = dm.delay_margin ? nlohmann::json(nullptr) : nlohmann::json(dm.margin_reason);
  j["delay_margin_at_least"] = dm.stable_below ? number(*dm.stable_below) : nlohmann::json(nullptr);
  j["delay_margin_at_most"] = dm.unstable_from ? number(*dm.unstable_from) : nlohmann::json(nullptr);
  j["delay_scan_certified_up_to"] = dm.certified_up_to;
  j["delay_scan_limited_by"] =
      dm.limited_by == ScanLimit::None ? nlohmann::json(nullptr) : nlohmann::json(mskstab::to_string(dm.limited_by));
  j["delay_independent"] = dm.delay_independent;
  j["stable_at_zero_delay"] = dm.stable_at_zero;
  j["crossing_omega_bound"] = dm.omega_bound;
  j["crossing_frequencies"] = dm.crossing_frequencies;
  nlohmann::json iv = nlohmann::json::array(), cr = nlohmann::json::array(), all = nlohmann::json::array();
  for (const auto& [from, to] : dm.stable_intervals) iv.push_back({from, to});
  for (const auto& x : dm.crossings) cr.push_back({{"delay", x.delay}, {"omega", x.omega}});
  for (const auto& x : dm.intervals)
    all.push_back(
        {{"from", x.from},
         {"to", x.to},
         {"verdict", mskstab::to_string(x.verdict)},
         {"unstable_count", x.unstable_count >= 0 ? nlohmann::json(x.unstable_count) : nlohmann::json(nullptr)}});
  j["stable_delay_intervals"] = iv;
  j["delay_intervals"] = all;
  j["crossings"] = cr;
  if (a.clamped_target) j["clamped_target"] = clamped_target_json(*a.clamped_target);
  j["delay_scan_max"] = a.delay_scan_max;
  j["collocation_points"] = a.options.collocation_points;
  j["max_collocation_points"] = a.options.max_collocation_points;
  j["linearization"] = {{"M", matrix(lin.M)},
                        {"D", matrix(lin.D)},
                        {"K_ff", matrix(lin.K)},
                        {"Bv", matrix(lin.Bv)},
                        {"Bp", matrix(lin.Bp)}};
  j["units"] = {{"roots", "1/s"}, {"delay_margin", "s"}, {"omega", "rad/s"}, {"region", "1/s"}};
  j["message"] = roots_message(a);
  j["version"] = version();
  return j;
}

nlohmann::json write_roots(const fs::path& dir, const RootsAnalysis& a, const Figures& figures) {
  ensure_directory(dir);
  const nlohmann::json j = roots_json(a);
  write_json(dir / "roots.json", j);
  if (figures.draw) plot("roots", {dir.string()}, figures);
  return j;
}

nlohmann::json chart_summary(const ChartAnalysis& a) {
  nlohmann::json s;
  for (const ControllerCharts* c : {&a.fbff, &a.fb})
    s[mskstab::to_string(c->kind)] = {
        {"delay", c->delay},
        {"kv_of_delay_chart", c->kv_of_delay_chart},
        {"gamma", c->gamma},
        {"fraction_exactly_stable", c->fraction_stable},
        {"fraction_lk_at_target", c->fraction_lk_at_target},
        {"lk_points_not_exactly_stable", c->lk_not_stable},
        {"undecided_cells", c->undecided},
        {"max_collocation_points_used", c->max_collocation_points},
        {"clamp_active_at_target", c->clamp_active_at_target},
        {"linearisation_describes", c->linearisation_describes},
        {"configured_gains", {{"kp", c->configured_gains[0]}, {"kv", c->configured_gains[1]}}}};
  for (const ControllerCharts* c : {&a.fbff, &a.fb})
    if (!c->lk) {  // n != 2 joints: no (26)-(27), so no LK figures at all
      auto& j = s[mskstab::to_string(c->kind)];
      j["fraction_lk_at_target"] = nullptr;
      j["lk_points_not_exactly_stable"] = nullptr;
      j["lk"] = "not derived for n != 2 joints (docs/arms.md)";
    }
  // What `mskstab chart` prints: which charts are of the unclamped arm.
  std::string message;
  for (const ControllerCharts* c : {&a.fbff, &a.fb})
    if (c->clamp_active_at_target)
      message += fmt::format("{}the {} charts are of the linearisation of the {}", message.empty() ? "" : "; ",
                             c->kind == control::ControllerKind::Fb ? "FB" : "FB+FF", c->linearisation_describes);
  if (!message.empty()) s["message"] = message;
  const AnalysisOptions& o = a.options;
  s["kp_range"] = {o.kp_range.min, o.kp_range.max};
  s["kv_range"] = {o.kv_range.min, o.kv_range.max};
  s["delay_range"] = {o.delay_range.min, o.delay_range.max};
  s["x0"] = matrix(a.x0);
  return s;
}

nlohmann::json write_chart(const fs::path& dir, const ChartAnalysis& a, const Figures& figures) {
  ensure_directory(dir);
  for (const ControllerCharts* c : {&a.fbff, &a.fb}) {
    const std::string kind = mskstab::to_string(c->kind);
    // Each chart's columns: the LK ones only where (26)-(27) are derived (two joints).
    auto write = [&](const Chart& ch, std::vector<std::string> axes, bool workspace, const std::string& file) {
      std::vector<std::string> header = std::move(axes);
      for (const char* h : {"spectral_abscissa [1/s]", "stable [1]"}) header.push_back(h);
      if (c->lk) header.push_back("lk_target [1]");
      if (c->lk && workspace) header.push_back("lk_workspace [1]");
      header.push_back("collocation_points [1]");
      Csv csv(header);
      for (std::size_t k = 0; k < ch.spectral_abscissa.size(); ++k) {
        std::vector<double> row{ch.xs[k % ch.xs.size()], ch.ys[k / ch.xs.size()], ch.spectral_abscissa[k],
                                verdict_value(ch.verdict[k])};
        if (c->lk) row.push_back(double(ch.lk_target[k]));
        if (c->lk && workspace) row.push_back(double(ch.lk_workspace[k]));
        row.push_back(double(ch.collocation_points[k]));
        csv.row(row);
      }
      csv.write(dir / file);
    };
    write(c->gains, {"kp [N/m]", "kv [N s/m]"}, true, fmt::format("chart_gains_{}.csv", kind));
    write(c->delays, {"T [s]", "kp [N/m]"}, false, fmt::format("chart_delay_{}.csv", kind));
  }
  nlohmann::json s = chart_summary(a);
  finish(dir, "charts", s, figures);
  return s;
}

namespace {

template <class Point>  // StationaryPoint or ChainStationaryPoint
nlohmann::json point_json(const Point& p) {
  return {{"theta", matrix(p.theta)},
          {"x", matrix(p.x)},
          {"type", mskstab::to_string(p.type)},
          {"P", number(p.P)},
          {"hessian_eigenvalues", matrix(p.hessian_eigenvalues)}};
}

// What the paper arm's and any arm's potential analyses share: the target, the forces, the verdicts
// and the points.
template <class Analysis>
void scan_json(const Analysis& a, nlohmann::json& j) {
  j["theta_d"] = matrix(a.theta_d);
  j["x_d"] = matrix(a.x_d);
  j["k_e"] = matrix(a.k_e);
  j["v_d"] = matrix(a.v_d);
  j["v_d_positive"] = a.scan.v_d_positive;
  j["hessian_positive_definite_at_target"] = a.scan.hessian_pd_at_target;
  j["unique_minimum_at_target"] = a.scan.unique_minimum_at_target;
  j["stationary_points"] = nlohmann::json::array();
  for (const auto& p : a.scan.stationary) j["stationary_points"].push_back(point_json(p));
  j["boundary_minima"] = nlohmann::json::array();
  for (const auto& p : a.scan.boundary_minima) j["boundary_minima"].push_back(point_json(p));
}

}  // namespace

nlohmann::json potential_json(const PotentialAnalysis& a) {
  nlohmann::json j;
  j["arrangement"] = mskstab::to_string(a.arrangement);
  scan_json(a, j);
  j["box"] = {{"theta1", {-M_PI, M_PI}}, {"theta2", {a.theta2_box[0], a.theta2_box[1]}}};
  j["units"] = {{"theta", "rad"}, {"x", "m"}, {"P", "J"}, {"hessian_eigenvalues", "N m/rad"}};
  return j;
}

nlohmann::json write_potential(const fs::path& dir, const PotentialAnalysis& a, const Figures& figures) {
  ensure_directory(dir);
  nlohmann::json j = potential_json(a);
  j["version"] = version();
  write_json(dir / "potential.json", j);
  Csv grid({"theta1 [rad]", "theta2 [rad]", "P [J]"});
  for (std::size_t b = 0; b < a.theta2.size(); ++b)
    for (std::size_t i = 0; i < a.theta1.size(); ++i)
      grid.row({a.theta1[i], a.theta2[b], a.P[b * a.theta1.size() + i]});
  grid.write(dir / "potential_grid.csv");
  if (figures.draw) plot("potential", {dir.string()}, figures);
  return j;
}

nlohmann::json chain_potential_json(const ChainPotentialAnalysis& a) {
  nlohmann::json j;
  j["arm"] = a.arm;
  j["muscles"] = a.muscle_names;
  scan_json(a, j);
  nlohmann::json box = {{"theta1", {-M_PI, M_PI}}};
  for (int i = 1; i < int(a.theta_d.size()); ++i)
    box[fmt::format("theta{}", i + 1)] = {a.scan.lower[i], a.scan.upper[i]};
  j["box"] = box;
  j["newton_starts"] = a.scan.starts;
  j["coverage"] =
      "Newton's method from every node of the grid over the box's interior and over each of its faces; a "
      "stationary point whose basin of attraction holds no node is missed";
  j["units"] = {{"theta", "rad"}, {"x", "m"}, {"P", "J"}, {"hessian_eigenvalues", "N m/rad"}};
  return j;
}

nlohmann::json write_chain_potential(const fs::path& dir, const ChainPotentialAnalysis& a) {
  ensure_directory(dir);
  nlohmann::json j = chain_potential_json(a);
  j["version"] = version();
  write_json(dir / "potential.json", j);
  const int n = int(a.theta_d.size());
  std::vector<std::string> header{"where"};
  for (int i = 0; i < n; ++i) header.push_back(fmt::format("theta{} [rad]", i + 1));
  for (const char* h : {"x [m]", "y [m]", "type", "P [J]"}) header.push_back(h);
  for (int i = 0; i < n; ++i) header.push_back(fmt::format("hessian_eigenvalue{} [N m/rad]", i + 1));
  Csv csv(header);
  for (const auto* list : {&a.scan.stationary, &a.scan.boundary_minima})
    for (const ChainStationaryPoint& p : *list) {
      // Cells built in place: GCC 12 warns of a moved-from variant otherwise (a false positive).
      std::vector<CsvCell> row;
      row.reserve(2 * static_cast<std::size_t>(n) + 5);
      row.emplace_back(std::in_place_type<std::string>, list == &a.scan.stationary ? "interior" : "face");
      for (int i = 0; i < n; ++i) row.emplace_back(std::in_place_type<double>, p.theta[i]);
      row.emplace_back(std::in_place_type<double>, p.x[0]);
      row.emplace_back(std::in_place_type<double>, p.x[1]);
      row.emplace_back(std::in_place_type<std::string>, mskstab::to_string(p.type));
      row.emplace_back(std::in_place_type<double>, p.P);
      for (int i = 0; i < n; ++i) row.emplace_back(std::in_place_type<double>, p.hessian_eigenvalues[i]);
      csv.row(row);
    }
  csv.write(dir / "stationary_points.csv");
  return j;
}

nlohmann::json potential_map_summary(const PotentialMapAnalysis& a) {
  nlohmann::json s;
  s["maps"] = nlohmann::json::array();
  for (const PotentialMap& m : a.maps) {
    s["maps"].push_back(m.name);
    s[m.name] = {{"targets", m.targets.size()},
                 {"fraction_v_d_positive", m.fraction_v_d_positive},
                 {"fraction_hessian_pd", m.fraction_hessian_pd},
                 {"fraction_unique_minimum", m.fraction_unique},
                 {"fraction_v_d_positive_and_unique", m.fraction_positive_and_unique}};
  }
  s["gamma_or_k_e"] = "as configured (k_e = gamma [1..1] scales P without changing its shape)";
  s["target_grid_spacing"] = a.target_grid_spacing;
  s["x0"] = matrix(a.x0);
  s["x_d"] = matrix(a.x_d);
  return s;
}

nlohmann::json write_potential_map(const fs::path& dir, const PotentialMapAnalysis& a, const Figures& figures) {
  ensure_directory(dir);
  for (const PotentialMap& m : a.maps) {
    const int n = m.targets.empty() ? 2 : int(m.targets.front().theta.size());
    std::vector<std::string> header{"x [m]", "y [m]"};
    for (int i = 0; i < n; ++i) header.push_back(fmt::format("theta{} [rad]", i + 1));
    for (const char* h : {"v_d_positive [1]", "hessian_pd [1]", "unique_minimum [1]"}) header.emplace_back(h);
    Csv csv(header);
    for (std::size_t i = 0; i < m.targets.size(); ++i) {
      const auto& t = m.targets[i];
      const auto& k = m.cells[i];
      std::vector<CsvCell> row{t.x[0], t.x[1]};
      for (int j = 0; j < n; ++j) row.emplace_back(std::in_place_type<double>, t.theta[j]);
      for (bool b : {k.v_d_positive, k.hessian_pd, k.unique_minimum}) row.emplace_back(std::in_place_type<double>, b);
      csv.row(row);
    }
    csv.write(dir / ("potential_map_" + m.name + ".csv"));
  }
  nlohmann::json s = potential_map_summary(a);
  finish(dir, "potential_map", s, figures);
  return s;
}

}  // namespace mskstab::io
