#include "mskstab/study/paper_study.hpp"

#include <chrono>

#include <fmt/format.h>
#include <Eigen/Eigenvalues>

#include "mskstab/error.hpp"

namespace mskstab::study {

namespace {

using control::ControllerKind;

// One preset of the section on other arms: the study's FB+FF setup on that arm.
scenario::Setup other_arm_setup(const scenario::Setup& base, model::ArmPreset preset) {
  scenario::Setup setup = base;
  setup.set_controller(ControllerKind::FbFf);
  setup.arm_preset = preset;
  setup.arm_mjcf.clear();
  setup.imported_arm.reset();
  setup.scenario.t_final = kOtherArmsHorizon;
  setup.scenario.posture.reset();     // each arm's own
  setup.controller.fbff.k_e.reset();  // the paper's six entries: k_e = gamma [1..1] on every arm
  return setup;
}

// The presets of the section; the paper's arm as a chain unless its muscles are the printed ones.
std::vector<model::ArmPreset> other_arm_presets(const scenario::Setup& base) {
  using model::ArmPreset;
  std::vector<ArmPreset> out{ArmPreset::TwoLinkFour};
  if (base.muscles.arrangement != scenario::Arrangement::PaperPrinted) out.push_back(ArmPreset::Paper);
  out.push_back(ArmPreset::TwoLinkEight);
  out.push_back(ArmPreset::ThreeLinkTen);
  return out;
}

// A configuration the paper's arm takes may not suit another arm (its target out of reach, v_d <= 0
// there): that arm is then "not run", with the reason, and the study goes on.
OtherArm other_arm(const Config& config, model::ArmPreset preset, const sweep::SweepOptions& sweep) {
  const scenario::Setup& base = config.setup;
  const stability::AnalysisOptions& analysis = config.analysis;
  const StopToken& stop = sweep.context.stop;
  const scenario::Setup setup = other_arm_setup(base, preset);
  OtherArm a;
  a.preset = preset;
  try {
    const simulation::ChainScenario sc = scenario::build_chain_scenario(setup);
    a.joints = sc.arm.joints();
    a.muscles = sc.arm.muscle_count();
    simulation::ChainSimulator sim;
    a.outcome = sim.run(sc, stop);
    a.internal_force = sc.controller.v_d.sum();
    a.min_v_d = sc.controller.v_d.minCoeff();
    const model::JointMatrix<double> K = model::feedforward_stiffness(sc.arm, sc.controller.theta_d, sc.controller.v_d);
    a.k_ff_min = Eigen::SelfAdjointEigenSolver<model::JointMatrix<double>>(K).eigenvalues()[0];
    if (a.joints > 2) {
      const model::Frames<double> f = model::frames(sc.arm.chain, sc.controller.theta_d);
      a.k_ff_null_space_min = model::null_space_eigenvalues(model::jacobian(sc.arm.chain, f), K)[0];
    }
    a.roots = stability::roots_analysis(setup, analysis, stop);
    try {  // a grid the paper's arm takes may be too many starts in n dimensions: that column alone is "-"
      a.potential = within("analysis", [&] {
        return stability::scan_potential(sc.arm, sc.controller.theta_d, sc.controller.v_d, analysis.potential, stop);
      });
    } catch (const InputError& e) { a.potential_not_run = e.what(); }
    try {  // where every start converges, over the study's delays
      a.region = within("basin", [&] {
        return basin::basin_analysis(setup, other_arm_basin_options(config.basin), analysis.roots,
                                     sweep::labelled(sweep, fmt::format("other arms: {}", mskstab::to_string(preset))));
      });
    } catch (const InputError& e) { a.region_not_run = e.what(); }
    try {
      a.force = within("force_design", [&] { return design::force_design_analysis(setup, config.force_design); });
    } catch (const InputError& e) { a.force_not_run = e.what(); }
    // Tuned gains on this arm: sooner settling with less tension than its configured gains.
    try {
      a.tuned = design::tune(setup, other_arm_tuning_options(config.design, a.joints, a.outcome.peak_tension),
                             analysis.roots, {}, stop);
    } catch (const InputError& e) { a.tune_not_run = e.what(); }
  } catch (const InputError& e) { a.not_run = e.what(); }
  return a;
}

// ScheduleVariants (paper_study.hpp) at the feasible bound of `front` nearest `near`.
ScheduleVariants schedule_variants(const Config& base, const design::ParetoFront& front, double near,
                                   const StopToken& stop) {
  ScheduleVariants v;
  const design::ParetoPoint* at = nullptr;
  for (const design::ParetoPoint& p : front.points)
    if (p.feasible && (!at || std::abs(p.peak_max - near) < std::abs(at->peak_max - near))) at = &p;
  if (!at) return v;
  v.peak_max = at->peak_max;
  scenario::Setup start = base.setup;
  start.set_controller(ControllerKind::FbFf).set_gains(ControllerKind::FbFf, at->gains);
  design::TuningOptions o = base.design;
  o.solver = design::Solver::Nlopt;  // the true settling time
  o.peak_max = at->peak_max;
  o.perturbation.fraction = 0;
  design::TuningOptions robust = o, blend = o;
  robust.perturbation = base.design.perturbation;
  if (robust.perturbation.fraction == 0) robust.perturbation.fraction = kStudyPerturbation;
  blend.schedule.driven_by = control::ScheduleDriver::Error;
  const stability::RootOptions& roots = base.analysis.roots;
  v.nominal = design::tune_schedule(start, o, roots, {}, stop);
  v.robust = design::tune_schedule(start, robust, roots, {}, stop);
  v.blend = design::tune_schedule(start, blend, roots, {}, stop);
  v.arms = v.robust.perturbed_arms;
  for (auto [r, out] : {std::pair{&v.nominal, &v.nominal_perturbed}, std::pair{&v.blend, &v.blend_perturbed}})
    if (r->best.valid) *out = design::resimulate_on_arms(start, r->final_gains, r->schedule, v.arms, stop);
  return v;
}

}  // namespace

design::TuningOptions other_arm_tuning_options(const design::TuningOptions& base, int joints, double peak) {
  design::TuningOptions o = base;
  o.peak_max = kPeakBoundFraction * peak;
  if (joints != 2) o.lk_at_target = false;
  return o;
}

basin::BasinOptions other_arm_basin_options(const basin::BasinOptions& base) {
  basin::BasinOptions o = base;
  o.over = basin::Over::Starts;
  o.grid_spacing = o.min_spacing = kOtherArmsMapSpacing;
  o.gain_points = 0;
  return o;
}

PaperStudy run_paper_study(const Config& base, const StudyOptions& options) {
  base.validate();
  const auto report = [&](const std::string& line) {
    if (options.progress) options.progress(line);
  };
  auto variant = [&](ControllerKind kind) {
    Config c = base;
    c.setup.set_controller(kind);
    return c;
  };
  auto high_gain =
      [&](ControllerKind kind) {  // Table V is illegible beyond "Kp = 100 I": docs/model.md's reconstruction
        Config c = variant(kind);
        control::Gains& g = c.setup.gains(kind);
        g.kp = Vec2::Constant(100);
        g.kv = Vec2::Constant(10);
        if (kind == ControllerKind::FbFf) g.gamma = 200;
        // Fig. 6 draws these loci, which swing fast: sampled every 1 ms, not 10 ms, so that the figure
        // shows the path, not chords of it (the outcome comes from the dense solution either way).
        c.setup.solver.sample = 0.001;
        return c;
      };
  PaperStudy st;
  st.config = base;
  auto run = [](std::string name, std::string label, Config c, bool reconstructed) {
    StudyRun r;
    r.name = std::move(name);
    r.label = std::move(label);
    r.config = std::move(c);
    r.reconstructed = reconstructed;
    return r;
  };
  st.runs = {run("fbff", "FB+FF", variant(ControllerKind::FbFf), false),
             run("ff", "FF", variant(ControllerKind::Ff), false), run("fb", "FB", variant(ControllerKind::Fb), false),
             run("fbff_high", "FB+FF high gain", high_gain(ControllerKind::FbFf), true),
             run("fb_high", "FB high gain", high_gain(ControllerKind::Fb), true)};
  // Everything that can be checked is checked before any work.
  for (StudyRun& r : st.runs) r.scenario = scenario::build_scenario(r.config.setup);
  stability::require_lk_delay(base.setup);
  // Each section's errors name its keys (within), as the commands' do.
  within("design", [&] { design::design_scenarios(base.setup, base.design); });
  within("force_design", [&] { design::force_design_thetas(base.setup, base.force_design); });
  within("basin", [&] {  // the study's gain map is drawn whatever basin.gain_points says
    stability::require_grid(base.setup.arm, base.basin.gain_grid_spacing, "gain_grid_spacing",
                            stability::kConvergenceMapBytesPerCell + stability::kKeptMapBytesPerCell);
  });
  {  // the study holds two LK maps (FB+FF, FB) and two basin analyses at once
    const model::ArmParameters& arm = base.setup.arm;
    const double bytes =
        2 * stability::grid_cells(arm, base.analysis.grid_spacing) * stability::kLkMapBytesPerCell +
        2 * stability::grid_cells(arm, base.basin.min_spacing) *
            (stability::kConvergenceMapBytesPerCell + stability::kKeptMapBytesPerCell * base.basin.kept_maps());
    require(bytes <= stability::grid_memory_limit(),
            "Invalid study: analysis.grid_spacing = {} m and basin.min_spacing = {} m make grids whose tables need "
            "about {:.3g} GB in the study (two LK maps, two basin analyses); at most {:.3g} GB "
            "(MSKSTAB_MAX_MEMORY_GB): raise either.",
            base.analysis.grid_spacing, base.basin.min_spacing, bytes / 1e9, stability::grid_memory_limit() / 1e9);
  }
  const StopToken& stop = options.sweep.context.stop;
  for (std::size_t i = 0; i < st.runs.size(); ++i) {
    StudyRun& r = st.runs[i];
    const auto start = std::chrono::steady_clock::now();
    r.result = simulation::simulate_sampled(r.scenario, stop);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    report(fmt::format("[{}/{}] {:<16} {:<12} t_s(1 mm) = {:<12} peak {:.1f} N  ({:.0f} ms)", i + 1, st.runs.size(),
                       r.label, mskstab::to_string(r.result.outcome.status),
                       simulation::format_seconds(r.result.outcome.settling_time_1mm), r.result.outcome.peak_tension,
                       ms));
  }

  // Stability: LK conditions, certified roots, charts, the potential.
  const ControllerKind kinds[3] = {ControllerKind::FbFf, ControllerKind::Ff, ControllerKind::Fb};
  within("analysis", [&] {
    for (int k = 0; k < 3; ++k) st.roots[k] = stability::roots_analysis(variant(kinds[k]).setup, base.analysis, stop);
    st.lk_fbff = stability::lk_map_analysis(variant(ControllerKind::FbFf).setup, base.analysis, options.sweep);
    st.lk_fb = stability::lk_map_analysis(variant(ControllerKind::Fb).setup, base.analysis, options.sweep);
    report("stability: LK maps and roots done");
    st.charts = stability::chart_analysis(base.setup, base.analysis, options.sweep);
    report("stability: charts done");
    st.potential_default = stability::potential_analysis(
        scenario::Setup(base.setup).set_arrangement(scenario::Arrangement::Default), base.analysis, stop);
    st.potential_printed = stability::potential_analysis(
        scenario::Setup(base.setup).set_arrangement(scenario::Arrangement::PaperPrinted), base.analysis, stop);
    st.potential_map = stability::potential_map_analysis(base.setup, base.analysis, options.sweep);
    report("stability: potential done");
  });
  // Nonlinear convergence regions: where the delayed, clamped arm really settles, over delays.
  basin::BasinOptions with_gains = base.basin;
  if (with_gains.gain_points == 0) with_gains.gain_points = kStudyGainPoints;
  with_gains.gain_axes = basin::GainAxes::KpKv;
  basin::BasinOptions no_gains = base.basin;
  no_gains.gain_points = 0;
  within("basin", [&] {
    st.basin_fbff = basin::basin_analysis(variant(ControllerKind::FbFf).setup, with_gains, base.analysis.roots,
                                          sweep::labelled(options.sweep, "regions FB+FF"));
    st.basin_fb = basin::basin_analysis(variant(ControllerKind::Fb).setup, no_gains, base.analysis.roots,
                                        sweep::labelled(options.sweep, "regions FB"));
  });
  report(fmt::format("regions: {} simulations in {:.1f} s", st.basin_fbff.simulations + st.basin_fb.simulations,
                     st.basin_fbff.wall_time + st.basin_fb.wall_time));

  // Gain design: tuned gains against the paper's, the Pareto front, the internal-force design.
  st.peak_bound = kPeakBoundFraction * st.runs[0].result.outcome.peak_tension;
  design::TuningOptions bounded = base.design;
  bounded.peak_max = st.peak_bound;
  auto tune_progress = [&](std::size_t n, double s) { report(design::tuning_progress(n, s)); };
  within("design", [&] {
    st.tune_nlopt = design::tune(base.setup, bounded, base.analysis.roots, tune_progress, stop);
    report("design: tune done");
    bounded.solver = design::Solver::Ipopt;
    st.tune_ipopt = design::tune(base.setup, bounded, base.analysis.roots, tune_progress, stop);
    st.pareto = design::pareto_front(
        base.setup, base.design, base.analysis.roots,
        [&](std::size_t i, const design::ParetoPoint& p, double s) {
          report(design::progress_line(p, i, base.design.pareto_points, s));
        },
        options.sweep);
    report("design: pareto done");
    design::TuningOptions scheduled = base.design;
    scheduled.solver = design::Solver::Nlopt;  // the true settling time
    st.scheduled = design::scheduled_front(
        base.setup, scheduled, base.analysis.roots, st.pareto, design::spread_bounds(st.pareto, kScheduledBounds),
        [&](std::size_t i, const design::ScheduledFrontPoint& p) {
          report(fmt::format("design: schedule {} (P_max = {:.0f} N): t_s(1 mm) = {} (constant gains: {}) [s]", i + 1,
                             p.peak_max, simulation::format_seconds(p.result.resimulated.settling_time_1mm, 4),
                             simulation::format_seconds(p.result.constant.settling_time_1mm, 4)));
        },
        stop);
    st.schedule_variants = schedule_variants(base, st.pareto, st.peak_bound, stop);
    report(fmt::format("design: robust and error-driven schedules at P_max = {:.0f} N done",
                       st.schedule_variants.peak_max));
  });
  st.force_design =
      within("force_design", [&] { return design::force_design_analysis(base.setup, base.force_design); });

  // Other arms: what the number of muscles, the biarticular pairs and a via point change.
  for (model::ArmPreset p : other_arm_presets(base.setup)) {
    st.other_arms.push_back(other_arm(base, p, options.sweep));
    const OtherArm& a = st.other_arms.back();
    report(fmt::format(
        "other arms: {} done{}", mskstab::to_string(p),
        a.tuned ? fmt::format(" ({} tuning simulations, {:.1f} s)", a.tuned->simulations, a.tuned->wall_time) : ""));
  }
  return st;
}

}  // namespace mskstab::study
