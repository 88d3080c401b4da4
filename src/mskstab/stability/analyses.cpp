#include "mskstab/stability/analyses.hpp"

#include <algorithm>
#include <cmath>
#include <type_traits>

#include <fmt/format.h>

#include "mskstab/error.hpp"

namespace mskstab::stability {

namespace {

double fraction(std::size_t count, std::size_t n) {
  return n ? static_cast<double>(count) / static_cast<double>(n) : 0.0;
}

// The map's fractions and the spread of eta/delta, from its points.
void summarise_lk_map(LkMapAnalysis& a) {
  std::size_t c26 = 0, both = 0;
  std::vector<double> ratio;
  for (const LkResult& r : a.points) {
    c26 += r.c26 > 0;
    both += r.c26 > 0 && r.c27 > 0;
    if (r.delta > 0) ratio.push_back(r.eta_over_delta);
  }
  a.fraction_c26_positive = fraction(c26, a.points.size());
  a.fraction_both_positive = fraction(both, a.points.size());
  if (!ratio.empty()) {
    std::sort(ratio.begin(), ratio.end());
    a.eta_over_delta = Spread{ratio.front(), ratio[ratio.size() / 2], ratio.back()};
  }
}

// The map over `grid` on the paper's arm (model::ArmModel) or another two-joint arm
// (model::PlanarArm): the LK conditions at every point, at the target and the start, and the
// admissible gains.
template <class Model>
LkMapAnalysis lk_map_over(const scenario::Setup& setup, const AnalysisOptions& o, const sweep::SweepOptions& s,
                          const Model& m, std::vector<WorkspacePoint> grid, const Vec2& theta_d, const Vec2& theta_0) {
  const control::Gains& g = setup.controller.feedback_gains();
  const double T = setup.controller.delay;
  LkMapAnalysis a;
  a.gains = {g.kp, g.kv};
  a.delay = T;
  a.b1_radius = o.b1_radius;
  a.grid_spacing = o.grid_spacing;
  a.x0 = setup.scenario.x0;
  a.x_d = setup.scenario.x_d;
  a.grid = std::move(grid);
  a.points = lk_map(m, a.grid, a.gains, T, o.b1_radius, sweep::labelled(s, "lk-map"));
  summarise_lk_map(a);
  a.at_target = lk_conditions_worst_case(m, theta_d, o.b1_radius, a.gains, T);
  a.at_start = lk_conditions_worst_case(m, theta_0, o.b1_radius, a.gains, T);
  a.admissible = lk_gain_grid(lk_point(m, theta_d), worst_lk_point(m, a.grid, T), o, T);
  return a;
}

}  // namespace

void require_lk_delay(const scenario::Setup& setup) {
  require(setup.controller.delay > 0,
          "Invalid controller: controller.delay = {} s; the LK conditions (26)-(27) need T > 0.",
          setup.controller.delay);
}

LkMapAnalysis lk_map_analysis(const scenario::Setup& setup, const AnalysisOptions& o, const sweep::SweepOptions& s) {
  setup.validate();
  o.validate();
  require(control::has_feedback(setup.controller.kind),
          "Invalid controller: controller.kind = {}; the LK conditions (26)-(27) are about the delayed feedback, "
          "which it has not: use fbff or fb.",
          mskstab::to_string(setup.controller.kind));
  require_lk_delay(setup);
  if (scenario::uses_planar_arm(setup)) {  // another arm: two joints (J invertible), any m
    const simulation::ChainScenario cs = scenario::build_chain_scenario(setup);
    require(cs.arm.joints() == 2,
            "Invalid arm: {} has {} joints; the LK conditions (26)-(27) and eta/delta are derived in task space "
            "with J invertible, which takes two joints (`mskstab roots` certifies the roots and delay margins of "
            "any n).",
            scenario::arm_key(setup), cs.arm.joints());
    require_grid(two_joint_reach(cs.arm), o.grid_spacing, "grid_spacing", kLkMapBytesPerCell);
    const Vec2 theta_d(cs.controller.theta_d[0], cs.controller.theta_d[1]), theta_0(cs.theta0[0], cs.theta0[1]);
    // The grid's postures by the posture rule with the setup's branch.
    auto posture = [&](const Vec2& x) { return scenario::planar_posture(setup, cs.arm, x, "analysis.grid_spacing"); };
    return lk_map_over(setup, o, s, cs.arm, workspace_grid(cs.arm, o.grid_spacing, o.singular_band, posture), theta_d,
                       theta_0);
  }
  require_grid(setup.arm, o.grid_spacing, "grid_spacing", kLkMapBytesPerCell);
  const model::ArmModel m = scenario::build_model(setup);
  const Vec2 theta_d = scenario::target_angles(setup);
  const Vec2 theta_0 = scenario::start_angles(setup);
  return lk_map_over(setup, o, s, m, workspace_grid(m.arm, o.grid_spacing, o.singular_band, setup.scenario.branch),
                     theta_d, theta_0);
}

RootsAnalysis roots_analysis(const scenario::Setup& setup, const AnalysisOptions& o, const StopToken& stop) {
  o.validate();
  const RootOptions roots = stopping(o.roots, stop);
  RootsAnalysis a;
  a.delay_scan_max = o.margin_t_max;
  a.options = o.roots;
  std::optional<simulation::Scenario> sc;  // the paper's arm
  if (scenario::uses_planar_arm(setup)) {  // another arm, of n joints
    const simulation::ChainScenario cs = scenario::build_chain_scenario(setup);
    a.kind = cs.controller.kind;
    a.linearization = from_root([&] { return linearize(cs.arm, cs.controller); });
    a.clamped_muscles = control::muscles_clamped_at_target(cs.controller);
    a.linearisation_describes = control::linearisation_describes(cs.controller);
  } else {
    sc = scenario::build_scenario(setup);
    a.kind = sc->controller.kind;
    a.linearization = to_dynamic(linearize(sc->model, sc->controller));
    a.clamped_muscles = control::muscles_clamped_at_target(sc->controller);
    a.linearisation_describes = control::linearisation_describes(sc->controller);
  }
  a.clamp_active_at_target = !a.clamped_muscles.empty();
  RootOptions listed = roots;  // the rightmost roots reported: certified as such where N allows
  listed.certify_listed = true;
  // Two joints (the paper's arm among them): the closed-form 2 x 2 functions; else n x n.
  if (a.linearization.joints() == 2) {
    const LinearDelaySystem two = to_fixed(a.linearization);
    a.roots = characteristic_roots(two, listed);
    a.margins = delay_margins(two, o.margin_t_max, roots);
  } else {
    a.roots = characteristic_roots(a.linearization, listed);
    a.margins = delay_margins(a.linearization, o.margin_t_max, roots);
  }
  // A root search that cannot decide at T is decided by the delay scan when no root crosses the
  // imaginary axis between T and a delay the scan counted: with no crossing for any delay, the count
  // at T = 0; otherwise the count of the scan's interval that holds T inside.
  if (a.roots.verdict == Verdict::Undecided) {
    const double T = a.linearization.T;
    std::optional<DelayInterval> holder;
    if (a.margins.delay_independent && a.margins.at_zero != Verdict::Undecided) holder = a.margins.intervals.front();
    for (const DelayInterval& iv : a.margins.intervals)
      if (!holder && iv.verdict != Verdict::Undecided && iv.from < T && T < iv.to) holder = iv;
    if (holder) {
      a.roots.verdict = holder->verdict;
      a.roots.unstable_count = holder->unstable_count;
      a.verdict_from_delay_scan = true;
    }
  }
  // The clamped arm's analysis is the paper's arm's only (stability/clamped_target.hpp).
  if (a.clamp_active_at_target && sc)
    if (ClampedTarget ct = clamped_target(sc->model, sc->controller, roots, o.margin_t_max); ct.clamp_acts)
      a.clamped_target = std::move(ct);
  return a;
}

namespace {

// One controller's charts, from its linearisation at the target `lin` (fixed 2 x 2 or n x n), the
// Jacobian J there and, for two joints, the LK ingredients (target null: no LK columns).
template <class System, class Jacobian, class C>
void fill_charts(ControllerCharts& c, const scenario::Setup& setup, const C& controller, const System& lin,
                 const Jacobian& J, const LkPoint* target, const std::optional<LkPoint>& worst,
                 const AnalysisOptions& o, const sweep::SweepOptions& s) {
  const std::string name = mskstab::to_string(controller.kind);
  c.kind = controller.kind;
  c.delay = lin.T;
  c.kv_of_delay_chart = controller.kv[0];
  c.gamma = control::has_feedforward(c.kind) ? setup.controller.gains_of(c.kind).gamma : 0.0;
  c.configured_gains = Vec2(controller.kp[0], controller.kv[0]);
  c.clamp_active_at_target = control::clamp_active_at_target(controller);
  c.linearisation_describes = control::linearisation_describes(controller);
  c.lk = target != nullptr;
  const auto gains = sweep::labelled(s, fmt::format("chart {} (kp, kv)", name));
  const auto delays = sweep::labelled(s, fmt::format("chart {} (T, kp)", name));
  if constexpr (std::is_same_v<System, LinearDelaySystem>) {
    c.gains =
        gain_chart(lin, J, *target, worst ? std::vector<LkPoint>{*worst} : std::vector<LkPoint>{}, o, lin.T, gains);
    c.delays = delay_chart(lin, J, *target, c.kv_of_delay_chart, o, delays);
  } else {
    c.gains = gain_chart(lin, J, o, lin.T, gains);
    c.delays = delay_chart(lin, J, c.kv_of_delay_chart, o, delays);
  }
  std::size_t stable = 0, lk = 0;
  for (std::size_t i = 0; i < c.gains.verdict.size(); ++i) {
    stable += c.gains.verdict[i] == Verdict::Stable;
    if (!c.lk) continue;
    lk += c.gains.lk_target[i];
    c.lk_not_stable += c.gains.lk_target[i] && c.gains.verdict[i] != Verdict::Stable;
  }
  for (const Chart* ch : {&c.gains, &c.delays}) {
    c.undecided += std::count(ch->verdict.begin(), ch->verdict.end(), Verdict::Undecided);
    for (int n : ch->collocation_points) c.max_collocation_points = std::max(c.max_collocation_points, n);
  }
  c.fraction_stable = fraction(stable, c.gains.verdict.size());
  c.fraction_lk_at_target = fraction(lk, c.gains.verdict.size());
}

// Another arm's charts: two joints as the paper's (the closed forms, the LK boundary over the
// annulus the posture rule reaches); n joints n x n, without the LK columns.
ChartAnalysis chain_chart_analysis(const scenario::Setup& setup, const AnalysisOptions& o,
                                   const sweep::SweepOptions& s) {
  using control::ControllerKind;
  const auto variant = [&](ControllerKind kind) { return scenario::Setup(setup).set_controller(kind); };
  const simulation::ChainScenario scenarios[2] = {scenario::build_chain_scenario(variant(ControllerKind::FbFf)),
                                                  scenario::build_chain_scenario(variant(ControllerKind::Fb))};
  const model::PlanarArm& arm = scenarios[0].arm;
  const bool two = arm.joints() == 2;
  std::optional<LkPoint> worst;
  if (two) {
    require_grid(two_joint_reach(arm), o.grid_spacing, "grid_spacing", kLkMapBytesPerCell);
    auto posture = [&](const Vec2& x) { return scenario::planar_posture(setup, arm, x, "analysis.grid_spacing"); };
    worst = worst_lk_point(arm, workspace_grid(arm, o.grid_spacing, o.singular_band, posture), setup.controller.delay);
  }
  ChartAnalysis a;
  a.options = o;
  a.x0 = setup.scenario.x0;
  for (int k = 0; k < 2; ++k) {
    const simulation::ChainScenario& sc = scenarios[k];
    ControllerCharts& c = k == 0 ? a.fbff : a.fb;
    const LinearDelaySystemX lin = linearize(sc.arm, sc.controller);
    const model::PointJacobian<double> J =
        model::jacobian(sc.arm.chain, model::frames(sc.arm.chain, sc.controller.theta_d));
    if (two) {
      const Vec2 theta_d(sc.controller.theta_d[0], sc.controller.theta_d[1]);
      const LkPoint target = lk_point(sc.arm, theta_d);
      fill_charts(c, setup, sc.controller, to_fixed(lin), Mat2(J), &target, worst, o, s);
    } else {
      fill_charts(c, setup, sc.controller, lin, J, nullptr, std::nullopt, o, s);
    }
  }
  return a;
}

}  // namespace

ChartAnalysis chart_analysis(const scenario::Setup& setup, const AnalysisOptions& o, const sweep::SweepOptions& s) {
  o.validate();
  if (scenario::uses_planar_arm(setup)) return chain_chart_analysis(setup, o, s);
  require_grid(setup.arm, o.grid_spacing, "grid_spacing", kLkMapBytesPerCell);
  using control::ControllerKind;
  const auto variant = [&](ControllerKind kind) { return scenario::Setup(setup).set_controller(kind); };
  const simulation::Scenario scenarios[2] = {scenario::build_scenario(variant(ControllerKind::FbFf)),
                                             scenario::build_scenario(variant(ControllerKind::Fb))};
  // The LK workspace flag, decided at the worst grid point (B1 = I); the same for both controllers.
  const model::ArmModel& m = scenarios[0].model;
  const auto grid = workspace_grid(m.arm, o.grid_spacing, o.singular_band, setup.scenario.branch);
  const std::optional<LkPoint> worst = worst_lk_point(m, grid, setup.controller.delay);
  ChartAnalysis a;
  a.options = o;
  a.x0 = setup.scenario.x0;
  for (int k = 0; k < 2; ++k) {
    const simulation::Scenario& sc = scenarios[k];
    const LkPoint target = lk_point(sc.model, sc.controller.theta_d);
    fill_charts(k == 0 ? a.fbff : a.fb, setup, sc.controller, linearize(sc.model, sc.controller),
                model::jacobian(sc.model.arm, sc.controller.theta_d), &target, worst, o, s);
  }
  return a;
}

PotentialAnalysis potential_analysis(const scenario::Setup& setup, const AnalysisOptions& o, const StopToken& stop) {
  setup.validate();
  o.validate();
  // The feedforward's own checks (reachable target, W of full rank, v_d > 0 in every muscle).
  const control::ControllerKind kind = setup.controller.kind;
  const simulation::Scenario sc = scenario::build_scenario(
      scenario::Setup(setup).set_controller(control::has_feedforward(kind) ? kind : control::ControllerKind::FbFf));
  const model::ArmModel& m = sc.model;
  const model::Branch branch = setup.scenario.branch;
  PotentialAnalysis a;
  a.arrangement = setup.muscles.arrangement;
  a.x_d = setup.scenario.x_d;
  a.theta_d = scenario::target_angles(setup);
  a.k_e = setup.controller.feedforward_gains().feedforward_vector();
  a.v_d = model::internal_force(model::muscle_jacobian(m.muscles, a.theta_d), a.k_e);
  a.scan = scan_potential(m, a.theta_d, a.k_e, branch, o.potential, stop);
  const double sign = branch == model::Branch::Up ? 1 : -1, e = o.potential.edge;
  a.theta2_box = {sign * e, sign * (M_PI - e)};
  // P over the box, for the contour plot.
  constexpr int kTheta1 = 181, kTheta2 = 91;  // 2 degrees along theta1, the box in 90 steps along theta2
  const model::Potential P = model::feedforward_potential(m, a.theta_d, a.k_e);
  for (int i = 0; i < kTheta1; ++i) a.theta1.push_back(-M_PI + 2 * M_PI * i / (kTheta1 - 1));
  for (int j = 0; j < kTheta2; ++j) a.theta2.push_back(sign * (e + (M_PI - 2 * e) * j / (kTheta2 - 1)));
  for (double t2 : a.theta2)
    for (double t1 : a.theta1) a.P.push_back(P.value(Vec2(t1, t2)));
  return a;
}

ChainPotentialAnalysis chain_potential_analysis(const scenario::Setup& setup, const AnalysisOptions& o,
                                                const StopToken& stop) {
  setup.validate();
  o.validate();
  const control::ControllerKind kind = setup.controller.kind;
  const control::ControllerKind ff = control::has_feedforward(kind) ? kind : control::ControllerKind::FbFf;
  // The feedforward's own checks (reachable target, W of full rank, v_d > 0 in every muscle).
  const simulation::ChainScenario sc = scenario::build_chain_scenario(scenario::Setup(setup).set_controller(ff));
  ChainPotentialAnalysis a;
  a.arm = sc.arm.name;
  a.muscle_names = sc.arm.muscle_names;
  a.theta_d = sc.controller.theta_d;
  a.x_d = setup.scenario.x_d;
  a.k_e = control::chain_feedforward_vector(sc.arm, ff, setup.controller.gains_of(ff));
  a.v_d = sc.controller.v_d;
  a.scan = scan_potential(sc.arm, a.theta_d, a.v_d, o.potential, stop);
  return a;
}

namespace {

// The shares of a map's targets, from its cells.
void tally_potential_map(PotentialMap& p) {
  std::size_t nv = 0, nh = 0, nu = 0, all = 0;
  for (const PotentialMapCell& c : p.cells) {
    nv += c.v_d_positive;
    nh += c.hessian_pd;
    nu += c.unique_minimum;
    all += c.v_d_positive && c.unique_minimum;
  }
  const std::size_t n = std::max<std::size_t>(p.targets.size(), 1);
  p.fraction_v_d_positive = fraction(nv, n);
  p.fraction_hessian_pd = fraction(nh, n);
  p.fraction_unique = fraction(nu, n);
  p.fraction_positive_and_unique = fraction(all, n);
}

// Another arm: k_e of the configured feedforward (FB+FF's for FB), v_d (12) at each target's posture.
PotentialMap chain_potential_map(const scenario::Setup& setup, const AnalysisOptions& o, const sweep::SweepOptions& s) {
  const control::ControllerKind kind = setup.controller.kind;
  const control::ControllerKind ff = control::has_feedforward(kind) ? kind : control::ControllerKind::FbFf;
  const simulation::ChainScenario sc = scenario::build_chain_scenario(scenario::Setup(setup).set_controller(ff));
  const model::PlanarArm& arm = sc.arm;
  require(arm.joints() >= 2,
          "Invalid arm: {} has one joint; the potential map is drawn over the plane the end point reaches, which "
          "takes at least two.",
          scenario::arm_key(setup));
  require_grid(chain_reach(arm).max, o.target_grid_spacing, "target_grid_spacing");
  const model::MuscleVector<double> k_e = control::chain_feedforward_vector(arm, ff, setup.controller.gains_of(ff));
  PotentialMap p;
  // The map's name keys summary.json beside its own keys: an arm named like one of them is renamed.
  p.name = arm.name;
  for (const char* key : {"maps", "gamma_or_k_e", "target_grid_spacing", "x0", "x_d", "version", "config"})
    if (p.name == key) p.name = "arm " + p.name;
  p.targets = workspace_grid_n(arm, o.target_grid_spacing, o.singular_band, [&](const Vec2& x) {
    return scenario::planar_posture(setup, arm, x, "analysis.target_grid_spacing");
  });
  p.cells = sweep::map<PotentialMapCell>(
      p.targets.size(),
      [&](std::size_t i, unsigned) {
        const model::JointVector<double>& theta = p.targets[i].theta;
        model::MuscleVector<double> q;
        model::MuscleJacobianMatrix<double> W;
        model::muscle_lengths(arm.muscles, model::frames(arm.chain, theta), q, W);
        const ChainPotentialScan scan =
            scan_potential(arm, theta, model::internal_force(W, k_e), o.potential, s.context.stop);
        return PotentialMapCell{scan.v_d_positive, scan.hessian_pd_at_target, scan.unique_minimum_at_target};
      },
      sweep::labelled(s, fmt::format("potential map ({})", arm.name)));
  tally_potential_map(p);
  return p;
}

}  // namespace

PotentialMapAnalysis potential_map_analysis(const scenario::Setup& setup, const AnalysisOptions& o,
                                            const sweep::SweepOptions& s) {
  setup.validate();
  o.validate();
  PotentialMapAnalysis a;
  a.target_grid_spacing = o.target_grid_spacing;
  a.x0 = setup.scenario.x0;
  a.x_d = setup.scenario.x_d;
  if (scenario::uses_planar_arm(setup)) {
    a.maps.push_back(chain_potential_map(setup, o, s));
    return a;
  }
  scenario::target_angles(setup);
  require_grid(setup.arm, o.target_grid_spacing, "target_grid_spacing");
  const Vec6 k_e = setup.controller.feedforward_gains().feedforward_vector();
  for (scenario::Arrangement arrangement : {scenario::Arrangement::Default, scenario::Arrangement::PaperPrinted}) {
    PotentialMap& p = a.maps.emplace_back();
    const model::ArmModel m = scenario::build_model(scenario::Setup(setup).set_arrangement(arrangement));
    p.name = mskstab::to_string(arrangement);
    const std::vector<WorkspacePoint> targets =
        workspace_grid(m.arm, o.target_grid_spacing, o.singular_band, setup.scenario.branch);
    p.targets = to_chain_points(targets);
    p.cells = sweep::map<PotentialMapCell>(
        targets.size(),
        [&](std::size_t i, unsigned) {
          const PotentialScan scan =
              scan_potential(m, targets[i].theta, k_e, setup.scenario.branch, o.potential, s.context.stop);
          return PotentialMapCell{scan.v_d_positive, scan.hessian_pd_at_target, scan.unique_minimum_at_target};
        },
        sweep::labelled(s, fmt::format("potential map ({})", p.name)));
    tally_potential_map(p);
  }
  return a;
}

}  // namespace mskstab::stability
