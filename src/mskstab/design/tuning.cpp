#include "mskstab/design/tuning.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <random>
#include <variant>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <Eigen/Eigenvalues>

#include "mskstab/design/internal/criteria.hpp"
#include "mskstab/error.hpp"
#include "mskstab/simulation/chain_simulator.hpp"
#include "mskstab/simulation/simulator.hpp"
#include "mskstab/stability/linearization.hpp"
#include "mskstab/stability/lk_conditions.hpp"
#include "mskstab/stability/roots.hpp"

namespace mskstab::design {

void TuningOptions::validate() const {
  validate_fields(*this);
  require_field(weights[0] + weights[1] > 0, "weights", " = [{}, {}]; they must be >= 0, not both 0.", weights[0],
                weights[1]);
  within("nlopt", [&] { nlopt.validate(); });
  within("schedule", [&] { schedule.validate(); });
}

void ScheduleDesignOptions::validate() const {
  if (by_error()) return;  // two values per gain, far and near; error_scale's rule is its field's
  const int n = static_cast<int>(knots.size());
  require_field(n >= 1 && n <= 10, "knots", " = [{}] has {} knots; the design takes 1 to 10 (3 values each).",
                fmt::join(knots, ", "), n);
  for (int k = 1; k < n; ++k)
    require_field(knots[k] > knots[k - 1], fmt::format("knots[{}]", k + 1),
                  " = {} s is not after knots[{}] = {} s; the knots must increase.", knots[k], k, knots[k - 1]);
}

void ForceDesignOptions::validate() const { validate_fields(*this); }

std::vector<std::string> variable_names(const TuningOptions& o, int muscles) {
  switch (o.variables) {
    case Variables::Uniform:
      return {"kp", "kv", "gamma"};
    case Variables::Diagonal:
      return {"kp1", "kp2", "kv1", "kv2", "gamma"};
    case Variables::Force: {
      std::vector<std::string> names{"kp", "kv"};
      for (int i = 0; i < muscles; ++i) names.push_back(fmt::format("k_e{}", i + 1));
      return names;
    }
  }
  return {};
}

control::Gains decode(const TuningOptions& o, const Vector& x) {
  control::Gains g;
  switch (o.variables) {
    case Variables::Uniform:
      g.kp = Vec2::Constant(x[0]);
      g.kv = Vec2::Constant(x[1]);
      g.gamma = x[2];
      break;
    case Variables::Diagonal:
      g.kp = Vec2(x[0], x[1]);
      g.kv = Vec2(x[2], x[3]);
      g.gamma = x[4];
      break;
    case Variables::Force: {  // k_e: one entry per muscle, the rest of x
      g.kp = Vec2::Constant(x[0]);
      g.kv = Vec2::Constant(x[1]);
      g.k_e = std::vector<double>(x.begin() + 2, x.end());
      // Their mean; six entries summed as the fixed-size vector always was (Eigen's order of sums).
      g.gamma = g.k_e->size() == 6
                    ? Eigen::Map<const Vec6>(g.k_e->data()).mean()
                    : Eigen::Map<const Eigen::VectorXd>(g.k_e->data(), Eigen::Index(g.k_e->size())).mean();
      break;
    }
  }
  return g;
}

std::vector<std::vector<LinkScale>> perturbed_arms(const PerturbationOptions& p, int links) {
  std::vector<std::vector<LinkScale>> arms;
  if (p.fraction == 0) return arms;
  const double f = p.fraction;
  const auto n = static_cast<std::size_t>(links);
  arms.emplace_back(n, LinkScale{1 + f, 1 + f, 1 + f});
  if (p.draws >= 2) arms.emplace_back(n, LinkScale{1 - f, 1 - f, 1 - f});
  std::mt19937_64 g(p.seed);
  const auto factor = [&] { return 1 + f * (2 * static_cast<double>(g() >> 11) * 0x1.0p-53 - 1); };
  for (int k = 2; k < p.draws; ++k) {
    std::vector<LinkScale>& arm = arms.emplace_back(n);
    for (LinkScale& l : arm) {  // each factor its own statement: the order of the draws is fixed
      l.mass = factor();
      l.inertia = factor();
      l.viscosity = factor();
    }
  }
  return arms;
}

std::vector<std::vector<LinkScale>> perturbed_arms(const PerturbationOptions& p, const scenario::Setup& setup) {
  if (p.fraction == 0) return {};
  return perturbed_arms(p, scenario::uses_planar_arm(setup) ? scenario::build_planar_arm(setup).joints() : 2);
}

void scale_dynamics(model::Chain& chain, const std::vector<LinkScale>& scales) {
  for (std::size_t i = 0; i < scales.size(); ++i) {
    model::Link& l = chain.links.at(i);
    l.mass *= scales[i].mass;
    l.inertia *= scales[i].inertia;
    l.viscosity *= scales[i].viscosity;
  }
}

void scale_dynamics(model::ArmParameters& arm, const std::vector<LinkScale>& scales) {
  model::Chain chain = model::chain_of(arm);  // its two links, scaled as any chain's
  scale_dynamics(chain, scales);
  arm.m1 = chain.links[0].mass;
  arm.I1 = chain.links[0].inertia;
  arm.D1 = chain.links[0].viscosity;
  arm.m2 = chain.links[1].mass;
  arm.I2 = chain.links[1].inertia;
  arm.D2 = chain.links[1].viscosity;
}

std::vector<ResolvedScenario> design_scenarios(const scenario::Setup& base, const TuningOptions& o) {
  std::vector<ResolvedScenario> out;
  std::optional<model::PlanarArm> arm;  // another arm than the paper's: its ends are posed by the posture rule
  if (!o.scenarios.empty() && scenario::uses_planar_arm(base)) arm = scenario::build_planar_arm(base);
  auto check = [&](const Vec2& x, const std::string& key) {
    if (arm)
      scenario::planar_posture(base, *arm, x, key);
    else
      model::inverse_kinematics(base.arm, x, base.scenario.branch, key);
  };
  for (std::size_t i = 0; i < o.scenarios.size(); ++i) {
    const DesignScenario& s = o.scenarios[i];
    out.push_back({s.x0.value_or(base.scenario.x0),
                   s.x_d.value_or(base.scenario.x_d),
                   s.delay.value_or(base.controller.delay),
                   {}});
    check(out.back().x0, fmt::format("scenarios[{}].x0", i + 1));
    check(out.back().x_d, fmt::format("scenarios[{}].x_d", i + 1));
  }
  if (out.empty()) out.push_back({base.scenario.x0, base.scenario.x_d, base.controller.delay, {}});
  const std::vector<std::vector<LinkScale>> arms = perturbed_arms(o.perturbation, base);
  if (arms.empty()) return out;
  std::vector<ResolvedScenario> all;  // each scenario on the nominal arm, then on each perturbed one
  for (const ResolvedScenario& sc : out) {
    all.push_back(sc);
    for (const std::vector<LinkScale>& arm : arms) all.push_back({sc.x0, sc.x_d, sc.delay, arm});
  }
  return all;
}

std::string algorithm_name(const TuningOptions& o) {
  return o.solver == Solver::Nlopt ? o.nlopt.algorithm + " + " + o.nlopt.local_algorithm
                                   : "ipopt (smooth reformulation, finite differences)";
}

std::string tuning_progress(std::size_t simulations, double seconds) {
  return fmt::format("{} simulation{}, {:.1f} s", simulations, simulations == 1 ? "" : "s", seconds);
}

Vector paper_start(const TuningOptions& o, const control::Gains& g, int muscles) {
  Vector x;
  switch (o.variables) {
    case Variables::Uniform:
      x = {g.kp[0], g.kv[0], g.gamma};
      break;
    case Variables::Diagonal:
      x = {g.kp[0], g.kp[1], g.kv[0], g.kv[1], g.gamma};
      break;
    case Variables::Force: {  // the configured k_e, or gamma in every muscle
      x = {g.kp[0], g.kv[0]};
      require_field(!g.k_e || int(g.k_e->size()) == muscles, "controller.fbff.k_e",
                    " has {} entries and the arm has {} muscles; variables = \"force\" starts from it.",
                    g.k_e ? g.k_e->size() : 0, muscles);
      const std::vector<double> k = g.k_e ? *g.k_e : std::vector<double>(std::size_t(muscles), g.gamma);
      x.insert(x.end(), k.begin(), k.end());
      break;
    }
  }
  return x;
}

namespace {

using internal::aggregate, internal::kInvalidSettlingFactor, internal::kInvalidPeak, internal::kInvalidMinTension,
    internal::kUnprovenAbscissa;

// Smoothing constants of the tuner's smooth criteria (Ipopt).
constexpr double kDivergedItse = 1e3;   // [m^2 s^2]
constexpr double kSmoothSample = 0.01;  // tensions of the smooth criteria sampled every 10 ms [s]
// The p-norm of the samples bounds their maximum from above (by at most count^(1/p), 1.8 % here),
// the soft minimum exp(-beta alpha) bounds the minimum from below.
constexpr double kPNorm = 400;
constexpr double kSoftMinBeta = 0.5;  // [1/N]

// The paper's arm, or any planar arm as a chain: each with its scenario and simulator, and the
// overloads below that measure a run on it. build() makes the controller on the nominal arm, then
// scales the plant's dynamics by the scenario's factors (design.perturbation).
struct PaperArm {
  model::ArmModel model;
  simulation::Simulator sim;
  simulation::Scenario build(const scenario::Setup& c, const std::vector<LinkScale>& scales) const {
    simulation::Scenario s = scenario::build_scenario(c, model);
    scale_dynamics(s.model.arm, scales);
    return s;
  }
};
struct ChainArm {
  model::PlanarArm arm;
  simulation::ChainSimulator sim;
  simulation::ChainScenario build(const scenario::Setup& c, const std::vector<LinkScale>& scales) const {
    simulation::ChainScenario s = scenario::build_chain_scenario(c, arm);
    scale_dynamics(s.arm.chain, scales);
    return s;
  }
};

Vec2 end_point_at(const simulation::Scenario& s, const simulation::ArmState& y) {
  return model::end_point(s.model.arm, Vec2(y[0], y[1]));
}
Vec2 end_point_at(const simulation::ChainScenario& s, const simulation::ChainState& y) {
  return simulation::end_point_of(s.arm, y);
}
std::optional<double> settling_time(PaperArm& a, const simulation::Scenario& s, const Vec2& x_d, double band) {
  return simulation::settling_time(s.model.arm, a.sim.history(), x_d, band);
}
std::optional<double> settling_time(ChainArm& a, const simulation::ChainScenario& s, const Vec2& x_d, double band) {
  return simulation::settling_time(s.arm, a.sim.history(), x_d, band);
}
// The certified upper bound of the spectral abscissa of the linearisation at the target.
double abscissa_bound(const simulation::Scenario& s, const stability::RootOptions& roots) {
  return stability::characteristic_roots(stability::linearize(s.model, s.controller), roots).abscissa_upper_bound();
}
double abscissa_bound(const simulation::ChainScenario& s, const stability::RootOptions& roots) {
  return stability::arm_roots(stability::linearize(s.arm, s.controller), roots).abscissa_upper_bound();
}
// (26), (27) at the target: on two-joint arms only (task space, J invertible).
std::optional<stability::LkResult> lk_at_target(const simulation::Scenario& s, const stability::LkGains& g, double T) {
  return stability::lk_conditions(stability::lk_point(s.model, s.controller.theta_d), g, T);
}
std::optional<stability::LkResult> lk_at_target(const simulation::ChainScenario& s, const stability::LkGains& g,
                                                double T) {
  if (s.arm.joints() != 2) return std::nullopt;
  const Vec2 theta_d(s.controller.theta_d[0], s.controller.theta_d[1]);
  return stability::lk_conditions(stability::lk_point(s.arm, theta_d), g, T);
}

}  // namespace

struct Tuner::Plant {
  std::variant<PaperArm, ChainArm> arm;
};

Tuner::~Tuner() = default;
Tuner::Tuner(Tuner&&) noexcept = default;
Tuner& Tuner::operator=(Tuner&&) noexcept = default;

Tuner::Tuner(const scenario::Setup& base, TuningOptions options, stability::RootOptions roots, StopToken stop)
    : base_(base), plant_(std::make_unique<Plant>()), o_(std::move(options)), roots_(std::move(roots)) {
  roots_.stop = std::move(stop);
  o_.validate();
  roots_.validate();
  if (scenario::uses_planar_arm(base)) {
    ChainArm& a = plant_->arm.emplace<ChainArm>(ChainArm{scenario::build_planar_arm(base), {}});
    const int n = a.arm.joints();
    muscles_ = a.arm.muscle_count();
    require_field(!o_.lk_at_target || n == 2, "lk_at_target",
                  " = true; (26) and (27) are derived in task space with J invertible, and the arm \"{}\" has {} "
                  "joints.",
                  a.arm.name, n);
  } else {
    plant_->arm.emplace<PaperArm>(PaperArm{scenario::build_model(base), {}});
  }
  base_.controller.kind = control::ControllerKind::FbFf;
  // tune and pareto design constant gains (tune-schedule designs schedules): a configured schedule,
  // whose last values would have to follow every candidate's gains, is not used, here or in the
  // re-simulations (resimulate).
  base_.controller.schedule = {};
  base_.solver.method = o_.method;
  base_.solver.step = o_.step;
  require(base.scenario.t_final / kSmoothSample <= simulation::kMaxSamples,
          "Invalid design: scenario.t_final = {} s is too long for the tuner's {} s sampling of the tensions; at most "
          "{:g} s.",
          base.scenario.t_final, kSmoothSample, simulation::kMaxSamples * kSmoothSample);
  scenarios_ = design_scenarios(base, o_);
  for (const ResolvedScenario& sc : scenarios_)
    require_field(sc.delay == 0 || o_.step <= sc.delay, "step",  // as solver.step, whatever the method
                  " = {} s; it must not exceed the delay of every design scenario ({} s).", o_.step, sc.delay);
}

// One scenario's simulation and linearisation, aggregated into d; returns the scenario's penalised
// settling time, or nothing when the gains are rejected there (d.valid is then false).
std::optional<double> Tuner::evaluate_scenario(const ResolvedScenario& sc, DesignPoint& d, bool first) {
  scenario::Setup c = base_;
  c.set_gains(control::ControllerKind::FbFf, d.gains).set_delay(sc.delay).set_start(sc.x0).set_target(sc.x_d);
  return std::visit([&](auto& arm) { return evaluate_on(arm, c, sc, d, first); }, plant_->arm);
}

template <class Arm>
std::optional<double> Tuner::evaluate_on(Arm& arm, const scenario::Setup& c, const ResolvedScenario& sc, DesignPoint& d,
                                         bool first) {
  const double tf = base_.scenario.t_final;
  decltype(arm.build(c, sc.scales)) s;
  try {
    s = arm.build(c, sc.scales);
  } catch (const InputError& e) {
    d.valid = false;
    d.reason = e.what();
    return std::nullopt;
  }
  ++simulations_;
  const simulation::Outcome out = arm.sim.run(s, roots_.stop);
  if (progress) {
    const double now = std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
    if (now - last_report_ > 1.0) {
      last_report_ = now;
      progress(simulations_);
    }
  }
  const bool diverged = out.status == simulation::Status::Diverged;
  // Penalised settling time: t_f plus the residual error for a run that does not settle (so the
  // optimiser sees a slope), 3 t_f for a diverged one.
  const double band = internal::settling_band(o_);
  const double t = internal::penalised_settling_time(settling_time(arm, s, sc.x_d, band), out, band, tf);
  // Smooth criteria (for Ipopt): ITSE from the stored points, p-norm maximum and soft minimum of
  // the tensions from a 10 ms sampling.
  double itse = 0;
  const auto& pts = arm.sim.history().points();
  for (std::size_t k = 1; k < pts.size(); ++k) {
    const double dt = pts[k].t - pts[k - 1].t;
    if (dt <= 0) continue;
    const Vec2 e = end_point_at(s, pts[k].y) - sc.x_d;
    itse += pts[k].t * e.squaredNorm() * dt;
  }
  if (diverged) itse = kDivergedItse;
  const auto samples = arm.sim.sample(s, kSmoothSample);
  double top = 1e-9, bottom = 1e300, acc_max = 0, acc_min = 0;
  for (const auto& smp : samples) {
    top = std::max(top, smp.alpha.maxCoeff());
    bottom = std::min(bottom, smp.alpha.minCoeff());
  }
  for (const auto& smp : samples)
    for (int i = 0; i < int(smp.alpha.size()); ++i) {
      acc_max += std::pow(std::max(smp.alpha[i], 0.0) / top, kPNorm);  // scaled by the maximum: no overflow
      acc_min += std::exp(-kSoftMinBeta * (smp.alpha[i] - bottom));
    }
  const double pmax = top * std::pow(acc_max, 1 / kPNorm), smin = bottom - std::log(acc_min) / kSoftMinBeta;
  // Certified: a search that cannot prove its abscissa counts as violating any decay margin.
  d.clamp_active_at_target = d.clamp_active_at_target || control::clamp_active_at_target(s.controller);
  const double sa = std::min(abscissa_bound(s, roots_), kUnprovenAbscissa);
  const std::optional<stability::LkResult> lk = lk_at_target(s, {d.gains.kp, d.gains.kv}, std::max(sc.delay, 1e-9));
  const Aggregate how = o_.aggregate;
  aggregate(d.peak_tension, out.peak_tension, true, first, how);
  aggregate(d.min_demanded_tension, out.min_demanded_tension, false, first, how);
  aggregate(d.spectral_abscissa, sa, true, first, how);
  aggregate(d.itse, itse, true, first, how);
  aggregate(d.smooth_peak, pmax, true, first, how);
  aggregate(d.smooth_min, smin, false, first, how);
  if (lk) {
    aggregate(d.c26, lk->c26, false, first, how);
    aggregate(d.c27, lk->c27, false, first, how);
  }
  if (first) {
    d.settling_time_1mm = out.settling_time_1mm;
    d.settling_time_5mm = out.settling_time_5mm;
  }
  return t;
}

DesignPoint Tuner::evaluate(const Vector& x) {
  roots_.stop.throw_if_stopped();  // between evaluations: NLopt and Ipopt hand it back (see the back ends)
  for (const auto& [cx, p] : cache_)
    if (cx == x) return p;
  DesignPoint d;
  d.gains = decode(o_, x);
  double sum_ts = 0;
  for (std::size_t i = 0; i < scenarios_.size() && d.valid; ++i) {
    const std::optional<double> t = evaluate_scenario(scenarios_[i], d, i == 0);
    if (!t) break;
    d.settling_time = i == 0 ? *t : std::max(d.settling_time, *t);  // the mean is taken from the sum below
    sum_ts += *t;
  }
  if (!d.valid) {  // rejected gains: very bad, finite criteria
    const double tf = base_.scenario.t_final;
    d.settling_time = kInvalidSettlingFactor * tf;
    d.peak_tension = d.smooth_peak = kInvalidPeak;
    d.min_demanded_tension = d.smooth_min = kInvalidMinTension;
    d.spectral_abscissa = kUnprovenAbscissa;
  } else if (o_.aggregate == Aggregate::Mean) {
    const double n = static_cast<double>(scenarios_.size());
    d.settling_time = sum_ts / n;
    for (double* v : {&d.peak_tension, &d.min_demanded_tension, &d.spectral_abscissa, &d.itse, &d.smooth_peak,
                      &d.smooth_min, &d.c26, &d.c27})
      *v /= n;
  }
  cache_.emplace_back(x, d);
  if (cache_.size() > 64) cache_.erase(cache_.begin());
  return d;
}

Problem Tuner::problem() {
  Problem p;
  p.names = variable_names(o_, muscles_);
  const bool smooth = o_.solver == Solver::Ipopt;
  switch (o_.variables) {
    case Variables::Uniform:
      p.lower = {o_.kp_range.min, o_.kv_range.min, o_.gamma_range.min};
      p.upper = {o_.kp_range.max, o_.kv_range.max, o_.gamma_range.max};
      break;
    case Variables::Diagonal:
      p.lower = {o_.kp_range.min, o_.kp_range.min, o_.kv_range.min, o_.kv_range.min, o_.gamma_range.min};
      p.upper = {o_.kp_range.max, o_.kp_range.max, o_.kv_range.max, o_.kv_range.max, o_.gamma_range.max};
      break;
    case Variables::Force:
      p.lower = {o_.kp_range.min, o_.kv_range.min};
      p.upper = {o_.kp_range.max, o_.kv_range.max};
      for (int i = 0; i < muscles_; ++i) {
        p.lower.push_back(o_.k_e_range.min);
        p.upper.push_back(o_.k_e_range.max);
      }
      break;
  }
  p.start = paper_start(o_, base_.controller.fbff, muscles_);
  for (std::size_t i = 0; i < p.start.size(); ++i) p.start[i] = std::clamp(p.start[i], p.lower[i], p.upper[i]);
  const double tf = base_.scenario.t_final;
  // Criterion: the simulated one for NLopt, a smooth stand-in for Ipopt (ITSE for settling,
  // the p-norm maximum for peak tension).
  p.objective = [this, smooth, tf](const Vector& x) {
    const DesignPoint d = evaluate(x);
    const double time = smooth ? d.itse / 1e-3 : d.settling_time / tf;
    const double peak = (smooth ? d.smooth_peak : d.peak_tension) / 100.0;
    switch (o_.criterion) {
      case Criterion::Settling:
        return time;
      case Criterion::Peak:
        return peak;
      case Criterion::Weighted:
        return o_.weights[0] * time + o_.weights[1] * peak;
    }
    return time;
  };
  std::vector<std::function<double(const DesignPoint&)>> g;
  if (o_.criterion == Criterion::Settling && std::isfinite(o_.peak_max)) {
    p.constraint_names.push_back("peak_tension <= peak_max");
    g.push_back([this, smooth](const DesignPoint& d) {
      return ((smooth ? d.smooth_peak : d.peak_tension) - o_.peak_max) / o_.peak_max;
    });
  }
  if (o_.criterion == Criterion::Peak && std::isfinite(o_.settling_max)) {
    p.constraint_names.push_back("settling_time <= settling_max");
    g.push_back([this](const DesignPoint& d) { return (d.settling_time - o_.settling_max) / o_.settling_max; });
  }
  if (o_.no_clamp) {
    p.constraint_names.push_back("demanded tension >= clamp_margin");
    g.push_back([this, smooth](const DesignPoint& d) {
      return (o_.clamp_margin - (smooth ? d.smooth_min : d.min_demanded_tension)) / 100.0;
    });
  }
  if (o_.stability) {
    p.constraint_names.push_back("spectral_abscissa <= -decay_margin");
    g.push_back([this](const DesignPoint& d) { return d.spectral_abscissa + o_.decay_margin; });
  }
  if (o_.lk_at_target) {
    p.constraint_names.push_back("c26 > 0");
    g.push_back([](const DesignPoint& d) { return -d.c26 / 10.0; });
    p.constraint_names.push_back("c27 > 0");
    g.push_back([](const DesignPoint& d) { return -d.c27 / 10.0; });
  }
  p.constraints = [this, g](const Vector& x, Vector& out) {
    const DesignPoint d = evaluate(x);
    out.resize(g.size());
    for (std::size_t i = 0; i < g.size(); ++i) out[i] = g[i](d);
  };
  return p;
}

SolverSummary Tuner::solve() {
  const Problem p = problem();
  return o_.solver == Solver::Ipopt ? solve_ipopt(p, o_.ipopt) : solve_nlopt(p, o_.nlopt);
}

simulation::Outcome resimulate(const scenario::Setup& base, const control::Gains& gains, const StopToken& stop) {
  return resimulate(base, gains, {}, {}, stop);
}

simulation::Outcome resimulate(const scenario::Setup& base, const control::Gains& gains,
                               const control::ScheduleOptions& schedule, const std::vector<LinkScale>& scales,
                               const StopToken& stop) {
  scenario::Setup c = base;
  c.set_controller(control::ControllerKind::FbFf).set_gains(control::ControllerKind::FbFf, gains);
  c.controller.schedule = schedule;
  c.solver.method = simulation::Method::Dopri5;
  c.solver.abs_tol = c.solver.rel_tol = 1e-10;
  if (scales.empty()) return scenario::simulate(c, stop);
  if (scenario::uses_planar_arm(c)) {
    const ChainArm arm{scenario::build_planar_arm(c), {}};
    const simulation::ChainScenario s = arm.build(c, scales);
    s.options.validate(s.controller.delay);
    return simulation::ChainSimulator().run(s, stop);
  }
  const PaperArm arm{scenario::build_model(c), {}};
  return simulation::simulate(arm.build(c, scales), stop);
}

std::vector<simulation::Outcome> resimulate_on_arms(const scenario::Setup& base, const control::Gains& gains,
                                                    const control::ScheduleOptions& schedule,
                                                    const std::vector<std::vector<LinkScale>>& arms,
                                                    const StopToken& stop) {
  std::vector<simulation::Outcome> out;
  for (const std::vector<LinkScale>& scales : arms) out.push_back(resimulate(base, gains, schedule, scales, stop));
  return out;
}

TuneResult tune(const scenario::Setup& setup, const TuningOptions& o, const stability::RootOptions& roots,
                const std::function<void(std::size_t, double)>& progress, const StopToken& stop) {
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  scenario::validate_scenario(setup);  // reachable ends, v_d > 0 at the configured gains
  Tuner tuner(setup, o, roots, stop);
  if (progress) tuner.progress = [&](std::size_t n) { progress(n, elapsed()); };
  TuneResult r;
  r.options = o;
  r.muscles = tuner.muscles();
  r.summary = tuner.solve();
  r.wall_time = elapsed();
  r.best = tuner.evaluate(r.summary.x);
  r.simulations = tuner.simulations();
  if (r.best.valid) {
    r.resimulated = resimulate(setup, r.best.gains, stop);
  } else {  // no evaluated gains passed: the "best" point is a rejected one, not a result
    r.summary.status = SolverStatus::Failed;
    r.summary.message = "no valid gains were found; the best point was rejected: " + r.best.reason;
  }
  if (o.stability && r.best.valid && r.best.clamp_active_at_target)
    r.decay_constraint_note =
        "the decay constraint bounds the spectral abscissa of the unclamped arm's linearisation: the tension clamp "
        "is active at the target of some design scenario";
  r.paper_gains = setup.controller.fbff;
  r.paper = resimulate(setup, r.paper_gains, stop);
  const auto& a = r.resimulated.settling_time_1mm;
  const auto& b = r.paper.settling_time_1mm;
  r.beats_paper_on_both = a && b && *a < *b && r.resimulated.peak_tension < r.paper.peak_tension;
  return r;
}

}  // namespace mskstab::design
