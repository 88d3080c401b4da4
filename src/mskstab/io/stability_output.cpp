#include "mskstab/io/stability_output.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "mskstab/error.hpp"

#include "mskstab/io/output.hpp"
#include "mskstab/stability/linearization.hpp"
#include "mskstab/stability/lk_conditions.hpp"
#include "mskstab/stability/maps.hpp"
#include "mskstab/stability/potential_scan.hpp"
#include "mskstab/stability/roots.hpp"

namespace mskstab::io {

namespace fs = std::filesystem;
using namespace stability;

namespace {

nlohmann::json lk_json(const LkResult& r) {
  return {{"c26", number(r.c26)}, {"c27", number(r.c27)}, {"delta", number(r.delta)}, {"eta", number(r.eta)},
          {"eta_over_delta", number(r.eta_over_delta)}, {"max_delay", number(r.max_delay)},
          {"lmin_Mx", number(r.lmin_Mx)}, {"lmax_Mx", number(r.lmax_Mx)}, {"lmin_Dx", number(r.lmin_Dx)},
          {"abs_lmin_B1", number(r.lmin_B1)}, {"abs_lmin_B1Kv", number(r.lmin_B1Kv)}, {"abs_lmin_B1Kp", number(r.lmin_B1Kp)}};
}

// 1 stable, 0 unstable, empty (NaN) undecided.
double verdict_value(Verdict v) { return v == Verdict::Stable ? 1.0 : v == Verdict::Unstable ? 0.0 : std::nan(""); }

nlohmann::json complex_list(const std::vector<Complex>& v) {
  nlohmann::json a = nlohmann::json::array();
  for (const Complex& z : v) a.push_back({number(z.real()), number(z.imag())});
  return a;
}

void finish(const RunOptions& run, const std::string& figure, nlohmann::json& summary) {
  summary["version"] = version();
  write_json(run.dir / "summary.json", summary);
  if (run.figures) plot(figure, {run.dir.string()});
}

}  // namespace

nlohmann::json write_lk_map(const Config& c, const RunOptions& run) {
  const model::ArmModel m = build_model(c);
  const auto& an = c.analysis;
  const control::Gains& g = c.controller.feedback_gains();
  const LkGains gains{g.kp, g.kv};
  const double T = c.controller.delay;
  require(T > 0, "Invalid controller: controller.delay = {} s; the LK conditions (26)-(27) need T > 0.", T);
  model::inverse_kinematics(m.arm, c.scenario.x_d, c.scenario.branch, "scenario.x_d");
  model::inverse_kinematics(m.arm, c.scenario.x0, c.scenario.branch, "scenario.x0");
  ensure_directory(run.dir);
  const auto grid = workspace_grid(m.arm, an.grid_spacing, an.singular_band, c.scenario.branch);
  sweep::SweepOptions so = run.sweep;
  so.label = "lk-map";
  const auto lk = lk_map(m, grid, gains, T, an.b1_radius, so);

  Csv csv({"x [m]", "y [m]", "theta1 [rad]", "theta2 [rad]", "c26 [N/m]", "c27 [N/m]", "delta [N/m]", "eta [N/m]",
           "eta_over_delta [1]", "max_delay [s]", "lmin_Mx [kg]", "lmax_Mx [kg]", "lmin_Dx [N s/m]", "abs_lmin_B1 [1]",
           "abs_lmin_B1Kv [N s/m]", "abs_lmin_B1Kp [N/m]"});
  std::size_t c26_pos = 0, both = 0;
  std::vector<double> ratio;
  for (std::size_t i = 0; i < grid.size(); ++i) {
    const auto& p = grid[i];
    const auto& r = lk[i];
    csv.row({p.x[0], p.x[1], p.theta[0], p.theta[1], r.c26, r.c27, r.delta, r.eta, r.eta_over_delta, r.max_delay,
             r.lmin_Mx, r.lmax_Mx, r.lmin_Dx, r.lmin_B1, r.lmin_B1Kv, r.lmin_B1Kp});
    c26_pos += r.c26 > 0;
    both += r.c26 > 0 && r.c27 > 0;
    if (r.delta > 0) ratio.push_back(r.eta_over_delta);
  }
  csv.write(run.dir / "lk_map.csv");
  std::sort(ratio.begin(), ratio.end());

  auto at = [&](const Vec2& x, const char* field) {
    const Vec2 th = model::inverse_kinematics(m.arm, x, c.scenario.branch, field);
    return an.b1_radius > 0 ? lk_conditions_worst_case(m, th, an.b1_radius, gains, T) : lk_conditions(lk_point(m, th), gains, T);
  };
  nlohmann::json s;
  s["gains"] = {{"Kp", matrix(g.kp)}, {"Kv", matrix(g.kv)}};
  s["delay"] = T;
  s["b1"] = an.b1_radius > 0 ? fmt::format("worst case within {} rad", an.b1_radius) : "identity (theta delayed = theta)";
  s["points"] = grid.size();
  s["grid_spacing"] = an.grid_spacing;
  s["fraction_c26_positive"] = grid.empty() ? 0.0 : static_cast<double>(c26_pos) / grid.size();
  s["fraction_both_positive"] = grid.empty() ? 0.0 : static_cast<double>(both) / grid.size();
  s["eta_over_delta"] = ratio.empty() ? nlohmann::json(nullptr)
                                      : nlohmann::json{{"min", ratio.front()}, {"median", ratio[ratio.size() / 2]}, {"max", ratio.back()}};
  s["at_target"] = lk_json(at(c.scenario.x_d, "scenario.x_d"));
  s["at_start"] = lk_json(at(c.scenario.x0, "scenario.x0"));
  s["x0"] = matrix(c.scenario.x0);
  s["x_d"] = matrix(c.scenario.x_d);

  // Admissible gains by the LK conditions (Kp = kp I, Kv = kv I, B1 = I) at this delay.
  {
    const std::optional<LkPoint> worst = worst_lk_point(m, grid, T);
    const LkPoint target = lk_point(m, model::inverse_kinematics(m.arm, c.scenario.x_d, c.scenario.branch));
    const auto kps = linspace(an.kp_min, an.kp_max, an.chart_points), kvs = linspace(an.kv_min, an.kv_max, an.chart_points);
    Csv gcsv({"kp [N/m]", "kv [N s/m]", "lk_target [1]", "lk_workspace [1]"});
    std::size_t n_target = 0, n_ws = 0;
    for (double kv : kvs)
      for (double kp : kps) {
        const LkGains gg{Vec2::Constant(kp), Vec2::Constant(kv)};
        const LkResult rt = lk_conditions(target, gg, T);
        const bool t_ok = rt.c26 > 0 && rt.c27 > 0;
        bool w_ok = false;
        if (worst) {
          const LkResult rw = lk_conditions(*worst, gg, T);
          w_ok = rw.c26 > 0 && rw.c27 > 0;
        }
        n_target += t_ok;
        n_ws += w_ok;
        gcsv.row({kp, kv, double(t_ok), double(w_ok)});
      }
    gcsv.write(run.dir / "lk_gains.csv");
    const double n = static_cast<double>(kps.size() * kvs.size());
    s["admissible_gains"] = {{"fraction_at_target", n_target / n}, {"fraction_workspace", n_ws / n},
                             {"kp_range", {an.kp_min, an.kp_max}}, {"kv_range", {an.kv_min, an.kv_max}}};
  }
  finish(run, "lk_map", s);
  return s;
}

nlohmann::json write_roots(const Config& c, const RunOptions& run) {
  const simulation::Scenario sc = build_scenario(c);
  ensure_directory(run.dir);
  const LinearDelaySystem lin = linearize(sc.model, sc.controller);
  const Roots r = characteristic_roots(lin, c.analysis.roots);
  const DelayMargins dm = delay_margins(lin, c.analysis.margin_t_max, c.analysis.roots);
  nlohmann::json j;
  j["controller"] = control::to_string(sc.controller.kind);
  j["delay"] = lin.T;
  j["verdict"] = to_string(r.verdict);
  j["stable"] = r.stable();  // only when complete and every root in the region has Re s < 0
  j["complete"] = r.complete;
  j["spectral_abscissa"] = number(r.spectral_abscissa);
  j["unstable_count"] = r.unstable_count ? nlohmann::json(*r.unstable_count) : nlohmann::json(nullptr);
  j["region"] = {{"sigma", r.region.sigma}, {"radius", r.region.radius}};
  j["count_in_region"] = r.count_in_region >= 0 ? nlohmann::json(r.count_in_region) : nlohmann::json(nullptr);
  j["found_in_region"] = r.found_in_region;
  j["collocation_points_used"] = r.collocation_points_used;
  j["contour_evaluations"] = r.contour_evaluations;
  j["roots"] = complex_list(r.roots);
  j["relative_residuals"] = r.residuals;
  // null when stable for every delay up to delay_scan_max; 0 when unstable without delay.
  j["delay_margin"] = dm.delay_margin ? number(*dm.delay_margin) : nlohmann::json(nullptr);
  j["delay_margin_certified"] = dm.margin_certified;
  j["delay_scan_certified_up_to"] = dm.certified_up_to;
  j["delay_scan_limited_by"] = dm.limited_by.empty() ? nlohmann::json(nullptr) : nlohmann::json(dm.limited_by);
  j["delay_independent"] = dm.delay_independent;
  j["stable_at_zero_delay"] = dm.stable_at_zero;
  j["crossing_omega_bound"] = dm.omega_bound;
  j["crossing_frequencies"] = dm.crossing_frequencies;
  nlohmann::json iv = nlohmann::json::array(), cr = nlohmann::json::array(), all = nlohmann::json::array();
  for (const auto& [a, b] : dm.stable_intervals) iv.push_back({a, b});
  for (const auto& x : dm.crossings) cr.push_back({{"delay", x.delay}, {"omega", x.omega}});
  for (const auto& x : dm.intervals)
    all.push_back({{"from", x.from}, {"to", x.to}, {"verdict", to_string(x.verdict)},
                   {"unstable_count", x.unstable_count >= 0 ? nlohmann::json(x.unstable_count) : nlohmann::json(nullptr)}});
  j["stable_delay_intervals"] = iv;
  j["delay_intervals"] = all;
  j["crossings"] = cr;
  j["delay_scan_max"] = c.analysis.margin_t_max;
  j["collocation_points"] = c.analysis.roots.collocation_points;
  j["max_collocation_points"] = c.analysis.roots.max_collocation_points;
  j["linearization"] = {{"M", matrix(lin.M)}, {"D", matrix(lin.D)}, {"K_ff", matrix(lin.K)}, {"Bv", matrix(lin.Bv)}, {"Bp", matrix(lin.Bp)}};
  j["units"] = {{"roots", "1/s"}, {"delay_margin", "s"}, {"omega", "rad/s"}, {"region", "1/s"}};
  j["version"] = version();
  write_json(run.dir / "roots.json", j);
  return j;
}

nlohmann::json write_charts(const Config& c, const RunOptions& run) {
  for (const char* kind : {"fbff", "fb"})  // validate both controllers before writing anything
    build_scenario(with_overrides(c, {std::string("controller.type=") + kind}));
  ensure_directory(run.dir);
  const auto& an = c.analysis;
  // The LK workspace flag, decided at the worst grid point (B1 = I); the same for both controllers.
  const model::ArmModel arm_model = build_model(c);
  const auto grid = workspace_grid(arm_model.arm, an.grid_spacing, an.singular_band, c.scenario.branch);
  const std::optional<LkPoint> worst = worst_lk_point(arm_model, grid, c.controller.delay);
  nlohmann::json s;
  for (const char* kind : {"fbff", "fb"}) {
    // FB+FF with its configured gamma; FB is gamma = 0 (K_ff = 0).
    const Config ck = with_overrides(c, {std::string("controller.type=") + kind});
    const simulation::Scenario sc = build_scenario(ck);
    const LinearDelaySystem lin = linearize(sc.model, sc.controller);
    const Mat2 J = model::jacobian(sc.model.arm, sc.controller.theta_d);
    const LkPoint target = lk_point(sc.model, sc.controller.theta_d);
    sweep::SweepOptions so = run.sweep;
    so.label = fmt::format("chart {} (kp, kv)", kind);
    const Chart gc = gain_chart(lin, J, target, worst ? std::vector<LkPoint>{*worst} : std::vector<LkPoint>{}, an, lin.T, so);
    const double kv = sc.controller.kv[0];
    so.label = fmt::format("chart {} (T, kp)", kind);
    const Chart dc = delay_chart(lin, J, target, kv, an, so);

    Csv g({"kp [N/m]", "kv [N s/m]", "spectral_abscissa [1/s]", "stable [1]", "lk_target [1]", "lk_workspace [1]",
           "collocation_points [1]"});
    std::size_t stable = 0, lk = 0, lk_unstable = 0, undecided = 0;
    int n_max = 0;
    for (std::size_t k = 0; k < gc.spectral_abscissa.size(); ++k) {
      const double sa = gc.spectral_abscissa[k];
      g.row({gc.xs[k % gc.xs.size()], gc.ys[k / gc.xs.size()], sa, verdict_value(gc.verdict[k]), double(gc.lk_target[k]),
             double(gc.lk_workspace[k]), double(gc.collocation_points[k])});
      stable += gc.verdict[k] == Verdict::Stable;
      undecided += gc.verdict[k] == Verdict::Undecided;
      lk += gc.lk_target[k];
      lk_unstable += gc.lk_target[k] && gc.verdict[k] != Verdict::Stable;
      n_max = std::max(n_max, gc.collocation_points[k]);
    }
    g.write(run.dir / fmt::format("chart_gains_{}.csv", kind));
    Csv d({"T [s]", "kp [N/m]", "spectral_abscissa [1/s]", "stable [1]", "lk_target [1]", "collocation_points [1]"});
    std::size_t undecided_delay = 0;
    for (std::size_t k = 0; k < dc.spectral_abscissa.size(); ++k) {
      d.row({dc.xs[k % dc.xs.size()], dc.ys[k / dc.xs.size()], dc.spectral_abscissa[k], verdict_value(dc.verdict[k]),
             double(dc.lk_target[k]), double(dc.collocation_points[k])});
      undecided_delay += dc.verdict[k] == Verdict::Undecided;
      n_max = std::max(n_max, dc.collocation_points[k]);
    }
    d.write(run.dir / fmt::format("chart_delay_{}.csv", kind));
    const double n = static_cast<double>(gc.spectral_abscissa.size());
    s[kind] = {{"delay", lin.T},
               {"kv_of_delay_chart", kv},
               {"gamma", control::has_feedforward(sc.controller.kind) ? ck.controller.gains().gamma : 0.0},
               {"fraction_exactly_stable", stable / n},
               {"fraction_lk_at_target", lk / n},
               {"lk_points_not_exactly_stable", lk_unstable},
               {"undecided_cells", undecided + undecided_delay},
               {"max_collocation_points_used", n_max},
               {"configured_gains", {{"kp", sc.controller.kp[0]}, {"kv", sc.controller.kv[0]}}}};
  }
  s["kp_range"] = {an.kp_min, an.kp_max};
  s["kv_range"] = {an.kv_min, an.kv_max};
  s["delay_range"] = {an.t_min, an.t_max};
  s["x0"] = matrix(c.scenario.x0);
  finish(run, "charts", s);
  return s;
}

namespace {

nlohmann::json point_json(const StationaryPoint& p) {
  return {{"theta", matrix(p.theta)}, {"x", matrix(p.x)}, {"type", to_string(p.type)}, {"P", number(p.P)},
          {"hessian_eigenvalues", matrix(p.hessian_eigenvalues)}};
}

}  // namespace

nlohmann::json write_potential(const Config& c, const RunOptions& run) {
  const model::ArmModel m = build_model(c);
  const Vec2 theta_d = model::inverse_kinematics(m.arm, c.scenario.x_d, c.scenario.branch, "scenario.x_d");
  ensure_directory(run.dir);
  const control::Gains& g = c.controller.feedforward_gains();
  const Vec6 k_e = g.feedforward_vector();
  const PotentialScan scan = scan_potential(m, theta_d, k_e, c.scenario.branch, c.analysis.potential);
  nlohmann::json j;
  j["arrangement"] = m.muscles.name;
  j["theta_d"] = matrix(theta_d);
  j["x_d"] = matrix(c.scenario.x_d);
  j["k_e"] = matrix(k_e);
  j["v_d"] = matrix(model::internal_force(model::muscle_jacobian(m.muscles, theta_d), k_e));
  j["v_d_positive"] = scan.v_d_positive;
  j["hessian_positive_definite_at_target"] = scan.hessian_pd_at_target;
  j["unique_minimum_at_target"] = scan.unique_minimum_at_target;
  j["stationary_points"] = nlohmann::json::array();
  for (const auto& p : scan.stationary) j["stationary_points"].push_back(point_json(p));
  j["boundary_minima"] = nlohmann::json::array();
  for (const auto& p : scan.boundary_minima) j["boundary_minima"].push_back(point_json(p));
  const double sign = c.scenario.branch == model::Branch::Up ? 1 : -1, e = c.analysis.potential.edge;
  j["box"] = {{"theta1", {-M_PI, M_PI}}, {"theta2", {sign * e, sign * (M_PI - e)}}};
  j["units"] = {{"theta", "rad"}, {"x", "m"}, {"P", "J"}, {"hessian_eigenvalues", "N m/rad"}};
  j["version"] = version();
  write_json(run.dir / "potential.json", j);
  // P over the box, for the contour plot.
  const model::Potential P = model::feedforward_potential(m, theta_d, k_e);
  Csv grid({"theta1 [rad]", "theta2 [rad]", "P [J]"});
  const int n1 = 181, n2 = 91;
  for (int b = 0; b < n2; ++b)
    for (int a = 0; a < n1; ++a) {
      const Vec2 th(-M_PI + 2 * M_PI * a / (n1 - 1), sign * (e + (M_PI - 2 * e) * b / (n2 - 1)));
      grid.row({th[0], th[1], P.value(th)});
    }
  grid.write(run.dir / "potential_grid.csv");
  if (run.figures) plot("potential", {run.dir.string()});
  return j;
}

nlohmann::json write_potential_map(const Config& c, const RunOptions& run) {
  model::inverse_kinematics(c.arm, c.scenario.x_d, c.scenario.branch, "scenario.x_d");
  ensure_directory(run.dir);
  nlohmann::json s;
  for (const char* arrangement : {"default", "paper-printed"}) {
    const Config ca = with_overrides(c, {std::string("muscles.arrangement=") + arrangement});
    const model::ArmModel m = build_model(ca);
    const control::Gains& g = c.controller.feedforward_gains();
    const Vec6 k_e = g.feedforward_vector();
    const auto targets = workspace_grid(m.arm, c.analysis.target_grid_spacing, c.analysis.singular_band, c.scenario.branch);
    struct Cell { bool v_pos, pd, unique; };
    sweep::SweepOptions so = run.sweep;
    so.label = fmt::format("potential map ({})", arrangement);
    const auto cells = sweep::map<Cell>(targets.size(), [&](std::size_t i, unsigned) {
      const PotentialScan p = scan_potential(m, targets[i].theta, k_e, c.scenario.branch, c.analysis.potential);
      return Cell{p.v_d_positive, p.hessian_pd_at_target, p.unique_minimum_at_target};
    }, so);
    Csv csv({"x [m]", "y [m]", "theta1 [rad]", "theta2 [rad]", "v_d_positive [1]", "hessian_pd [1]", "unique_minimum [1]"});
    std::size_t nv = 0, nh = 0, nu = 0, all = 0;
    for (std::size_t i = 0; i < targets.size(); ++i) {
      const auto& t = targets[i];
      const Cell& k = cells[i];
      csv.row({t.x[0], t.x[1], t.theta[0], t.theta[1], double(k.v_pos), double(k.pd), double(k.unique)});
      nv += k.v_pos;
      nh += k.pd;
      nu += k.unique;
      all += k.v_pos && k.unique;
    }
    const std::string name(arrangement);
    csv.write(run.dir / ("potential_map_" + name + ".csv"));
    const double n = std::max<std::size_t>(targets.size(), 1);
    s[name] = {{"targets", targets.size()}, {"fraction_v_d_positive", nv / n}, {"fraction_hessian_pd", nh / n},
               {"fraction_unique_minimum", nu / n}, {"fraction_v_d_positive_and_unique", all / n}};
  }
  s["gamma_or_k_e"] = "as configured (k_e = gamma [1..1] scales P without changing its shape)";
  s["target_grid_spacing"] = c.analysis.target_grid_spacing;
  s["x0"] = matrix(c.scenario.x0);
  s["x_d"] = matrix(c.scenario.x_d);
  finish(run, "potential_map", s);
  return s;
}

}  // namespace mskstab::io
