#include "mskstab/design/schedule_design.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "mskstab/design/internal/criteria.hpp"
#include "mskstab/design/tuning.hpp"
#include "mskstab/error.hpp"
#include "mskstab/simulation/chain_simulator.hpp"
#include "mskstab/stability/linearization.hpp"

namespace mskstab::design {

namespace {

using internal::aggregate, internal::kInvalidSettlingFactor, internal::kInvalidPeak, internal::kInvalidMinTension,
    internal::kUnprovenAbscissa;
constexpr double kAbscissaStep = 1e-4;  // relative central-difference step of the abscissa

// The smooth measures of the ipopt back end ([design.schedule], and the design's settling band).
simulation::SensitivityOptions sensitivity_options(const TuningOptions& o) {
  simulation::SensitivityOptions so;
  so.soft_scale = o.schedule.soft_scale;
  so.time_power = o.schedule.time_power;
  so.band = internal::settling_band(o);
  return so;
}

std::vector<double> slice(const Vector& x, int from, int count) { return {x.begin() + from, x.begin() + from + count}; }

// Ipopt's answer is its last iterate, which on this nonconvex problem may be infeasible, or worse
// than an iterate it passed: two runs whose difference quotients differed in the 11th digit ended at
// violations of 1e-4 and 0.4, and both had passed the same feasible point (objective 0.2966 and
// 0.2968). The result is the best evaluation that met every constraint, when it beats the last
// iterate; the message says so.
void take_best_feasible(SolverSummary& s, double tol) {
  const Evaluation* best = nullptr;
  for (const Evaluation& e : s.history)
    if (e.max_violation <= tol && std::isfinite(e.objective) && (!best || e.objective < best->objective)) best = &e;
  if (!best || (s.feasible && s.objective <= best->objective)) return;
  const std::size_t index = static_cast<std::size_t>(best - s.history.data()) + 1;
  s.message = fmt::format("the best feasible evaluation, {} of {} (objective {:.6g}); the last iterate: {}", index,
                          s.history.size(), best->objective, s.message);
  s.x = best->x;
  s.objective = best->objective;
  s.max_violation = best->max_violation;
  s.feasible = true;
  s.converged = false;
  s.status = s.termination == "Maximum_Iterations_Exceeded" || s.termination == "Maximum_CpuTime_Exceeded"
                 ? SolverStatus::BudgetExhausted
                 : SolverStatus::Stopped;
}

}  // namespace

control::ScheduleOptions decode_schedule(const ScheduleDesignOptions& o, const Vector& x) {
  const int k = static_cast<int>(o.levels().size());
  control::ScheduleOptions s;
  s.driven_by = o.driven_by;
  if (o.by_error())
    s.error_scale = o.error_scale;
  else
    s.knots = o.knots;
  s.gamma = slice(x, 0, k);
  s.kp = slice(x, k, k);
  s.kv = slice(x, 2 * k, k);
  return s;
}

control::Gains final_gains(const control::ScheduleOptions& s) {
  control::Gains g;
  g.gamma = s.gamma->back();
  g.kp = Vec2::Constant(s.kp->back());
  g.kv = Vec2::Constant(s.kv->back());
  return g;
}

std::vector<std::string> schedule_variable_names(const ScheduleDesignOptions& o) {
  std::vector<std::string> names;
  const int k = static_cast<int>(o.levels().size());
  for (const char* gain : {"gamma", "kp", "kv"})
    for (int i = 0; i < k; ++i) names.push_back(control::schedule_value_name(gain, i, o.driven_by));
  return names;
}

struct ScheduleTuner::Plant {
  model::PlanarArm arm;
  simulation::ChainSimulator sim;
};

ScheduleTuner::~ScheduleTuner() = default;
ScheduleTuner::ScheduleTuner(ScheduleTuner&&) noexcept = default;
ScheduleTuner& ScheduleTuner::operator=(ScheduleTuner&&) noexcept = default;

ScheduleTuner::ScheduleTuner(const scenario::Setup& base, TuningOptions options, stability::RootOptions roots,
                             StopToken stop)
    : base_(base), plant_(std::make_unique<Plant>()), o_(std::move(options)), roots_(std::move(roots)) {
  roots_.stop = std::move(stop);
  o_.validate();
  roots_.validate();
  require_field(o_.variables == Variables::Uniform, "variables",
                " = \"{}\"; a schedule takes one kp, kv and gamma per knot (variables = \"uniform\").",
                mskstab::to_string(o_.variables));
  require_field(!o_.lk_at_target, "lk_at_target", " = true; tune-schedule certifies its final gains by the roots.");
  require_field(o_.criterion == Criterion::Settling, "criterion",
                " = \"{}\"; tune-schedule minimises the settling time (criterion = \"settling\").",
                mskstab::to_string(o_.criterion));
  from_root([&] {  // a field of the controller, not of [design]
    require_field(base.controller.camera_rate <= 0, "controller.camera_rate",
                  " = {} Hz; scheduled feedback gains run with the ideal camera (camera_rate = 0) only.",
                  base.controller.camera_rate);
  });
  plant_->arm = scenario::build_planar_arm(base);
  base_.controller.kind = control::ControllerKind::FbFf;
  base_.controller.fbff.k_e.reset();
  base_.controller.schedule = {};  // the designed schedule replaces any configured one
  base_.solver.method = simulation::Method::Rk4;
  base_.solver.step = o_.step;
  scenarios_ = design_scenarios(base, o_);
  for (const ResolvedScenario& sc : scenarios_)
    require_field(sc.delay == 0 || o_.step <= sc.delay, "step",
                  " = {} s; it must not exceed the delay of every design scenario ({} s).", o_.step, sc.delay);
}

Vector ScheduleTuner::start() const {
  const control::Gains& g = base_.controller.fbff;
  const std::size_t k = o_.schedule.levels().size();
  Vector x;
  for (auto [value, range] :
       {std::pair{g.gamma, o_.gamma_range}, std::pair{g.kp[0], o_.kp_range}, std::pair{g.kv[0], o_.kv_range}})
    x.insert(x.end(), k, std::clamp(value, range.min, range.max));
  return x;
}

scenario::Setup ScheduleTuner::setup_of(const ResolvedScenario& sc, const control::Gains& final) const {
  scenario::Setup c = base_;
  c.set_gains(control::ControllerKind::FbFf, final).set_delay(sc.delay).set_start(sc.x0).set_target(sc.x_d);
  return c;
}

simulation::ChainScenario ScheduleTuner::chain_scenario(const scenario::Setup& c, const ResolvedScenario& sc) const {
  simulation::ChainScenario s = scenario::build_chain_scenario(c, plant_->arm);  // the controller: nominal
  scale_dynamics(s.arm.chain, sc.scales);                                        // the plant: perturbed
  return s;
}

double ScheduleTuner::abscissa(const control::Gains& final) {
  // The worst over the scenarios (their delays, targets and perturbed arms differ); capped, so that a
  // search that cannot prove its abscissa counts as violating any decay margin.
  double worst = -std::numeric_limits<double>::infinity();
  for (const ResolvedScenario& sc : scenarios_) {
    const simulation::ChainScenario s = chain_scenario(setup_of(sc, final), sc);
    const double a = stability::arm_roots(stability::linearize(s.arm, s.controller), roots_).abscissa_upper_bound();
    worst = std::max(worst, std::min(a, kUnprovenAbscissa));
  }
  return worst;
}

SchedulePoint ScheduleTuner::evaluate(const Vector& x) {
  roots_.stop.throw_if_stopped();
  for (const auto& [cx, p] : cache_)
    if (cx == x) return p;
  const bool smooth = o_.solver == Solver::Ipopt;
  const double tf = base_.scenario.t_final;
  SchedulePoint d;
  d.schedule = decode_schedule(o_.schedule, x);
  d.gradient = Eigen::MatrixXd::Zero(simulation::SmoothObjectives::kCount, static_cast<Eigen::Index>(x.size()));
  const control::Gains final = final_gains(d.schedule);
  const Aggregate how = o_.aggregate;
  double sum_ts = 0;
  for (std::size_t i = 0; i < scenarios_.size() && d.valid; ++i) {
    const ResolvedScenario& sc = scenarios_[i];
    const bool first = i == 0;
    scenario::Setup c = setup_of(sc, final);
    c.controller.schedule = d.schedule;
    simulation::ChainScenario s;
    try {
      s = chain_scenario(c, sc);
    } catch (const InputError& e) {
      d.valid = false;
      d.reason = e.what();
      break;
    }
    ++simulations_;
    if (progress) {
      const double now = std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
      if (now - last_report_ > 1.0) {
        last_report_ = now;
        progress(simulations_);
      }
    }
    if (smooth) {
      const simulation::Sensitivities r = simulation::simulate_sensitivities(s, sensitivity_options(o_), roots_.stop);
      const simulation::SmoothObjectives& m = r.objectives;
      // Each objective's aggregate and its gradient row: the sum (mean), or the worst scenario's own
      // row (worst: larger is worse but for the least demand).
      double* values[] = {&d.smooth.tracking, &d.smooth.peak_tension, &d.smooth.least_demand, &d.smooth.final_error};
      for (int row = 0; row < simulation::SmoothObjectives::kCount; ++row) {
        const bool larger_is_worse = row != 2;
        const bool worse = first || (larger_is_worse ? m[row] > *values[row] : m[row] < *values[row]);
        if (how == Aggregate::Mean)
          d.gradient.row(row) += r.gradient.row(row);
        else if (worse)
          d.gradient.row(row) = r.gradient.row(row);
        aggregate(*values[row], m[row], larger_is_worse, first, how);
      }
    } else {
      const simulation::Outcome out = plant_->sim.run(s, roots_.stop);
      const double band = internal::settling_band(o_);
      const double t = internal::penalised_settling_time(
          simulation::settling_time(s.arm, plant_->sim.history(), sc.x_d, band), out, band, tf);
      d.settling_time = first ? t : std::max(d.settling_time, t);
      sum_ts += t;
      aggregate(d.peak_tension, out.peak_tension, true, first, how);
      aggregate(d.min_demanded_tension, out.min_demanded_tension, false, first, how);
    }
  }
  if (d.valid) d.spectral_abscissa = abscissa(final);
  const double n = static_cast<double>(scenarios_.size());
  if (!d.valid) {
    d.settling_time = kInvalidSettlingFactor * tf;
    d.peak_tension = d.smooth.peak_tension = kInvalidPeak;
    d.min_demanded_tension = d.smooth.least_demand = kInvalidMinTension;
    d.smooth.tracking = d.smooth.final_error = std::numeric_limits<double>::infinity();
    d.spectral_abscissa = kUnprovenAbscissa;
  } else if (how == Aggregate::Mean) {
    d.settling_time = sum_ts / n;
    for (double* v : {&d.peak_tension, &d.min_demanded_tension, &d.smooth.tracking, &d.smooth.peak_tension,
                      &d.smooth.least_demand, &d.smooth.final_error})
      *v /= n;
    d.gradient /= n;
  }
  cache_.emplace_back(x, d);
  if (cache_.size() > 64) cache_.erase(cache_.begin());
  return d;
}

Problem ScheduleTuner::problem() {
  Problem p;
  const int k = static_cast<int>(o_.schedule.levels().size());
  p.names = schedule_variable_names(o_.schedule);
  for (const Range& r : {o_.gamma_range, o_.kp_range, o_.kv_range}) {
    p.lower.insert(p.lower.end(), static_cast<std::size_t>(k), r.min);
    p.upper.insert(p.upper.end(), static_cast<std::size_t>(k), r.max);
  }
  p.start = start();
  for (std::size_t i = 0; i < p.lower.size(); ++i) p.scale.push_back(p.upper[i] - p.lower[i]);  // Ipopt on [0, 1]
  const bool smooth = o_.solver == Solver::Ipopt;
  const double tf = base_.scenario.t_final;
  // The smooth objective in units of its value at the start (of order 1 for Ipopt).
  const double start_tracking = smooth ? evaluate(p.start).smooth.tracking : 1.0;
  const double tracking_scale = std::isfinite(start_tracking) && start_tracking > 0 ? start_tracking : 1.0;
  p.objective = [this, smooth, tf, tracking_scale](const Vector& x) {
    const SchedulePoint d = evaluate(x);
    return smooth ? d.smooth.tracking / tracking_scale : d.settling_time / tf;
  };
  // g(x) <= 0, each with its row of exact derivatives (the smooth ones) or none (the abscissa).
  struct Constraint {
    std::function<double(const SchedulePoint&)> g;
    std::function<Eigen::RowVectorXd(const SchedulePoint&)> row;  // null: the abscissa's differences
  };
  std::vector<Constraint> cs;
  if (std::isfinite(o_.peak_max)) {
    p.constraint_names.push_back("peak_tension <= peak_max");
    cs.push_back({[this, smooth](const SchedulePoint& d) {
                    return ((smooth ? d.smooth.peak_tension : d.peak_tension) - o_.peak_max) / o_.peak_max;
                  },
                  [this](const SchedulePoint& d) { return Eigen::RowVectorXd(d.gradient.row(1) / o_.peak_max); }});
  }
  if (o_.no_clamp) {
    p.constraint_names.push_back("demanded tension >= clamp_margin");
    cs.push_back({[this, smooth](const SchedulePoint& d) {
                    return (o_.clamp_margin - (smooth ? d.smooth.least_demand : d.min_demanded_tension)) / 100.0;
                  },
                  [](const SchedulePoint& d) { return Eigen::RowVectorXd(-d.gradient.row(2) / 100.0); }});
  }
  if (o_.stability) {
    p.constraint_names.push_back("spectral_abscissa <= -decay_margin");
    cs.push_back({[this](const SchedulePoint& d) { return d.spectral_abscissa + o_.decay_margin; }, nullptr});
  }
  p.constraints = [this, cs](const Vector& x, Vector& out) {
    const SchedulePoint d = evaluate(x);
    out.resize(cs.size());
    for (std::size_t i = 0; i < cs.size(); ++i) out[i] = cs[i].g(d);
  };
  if (smooth) {
    p.objective_gradient = [this, tracking_scale](const Vector& x, Vector& grad) {
      const SchedulePoint d = evaluate(x);
      grad.resize(x.size());
      for (std::size_t j = 0; j < x.size(); ++j) grad[j] = d.gradient(0, static_cast<Eigen::Index>(j)) / tracking_scale;
    };
    // The abscissa depends on the final gains alone: central differences over the last value of each
    // gain, by root searches (no simulation).
    p.constraint_jacobian = [this, cs, k, lower = p.lower, upper = p.upper](const Vector& x, std::vector<Vector>& jac) {
      const SchedulePoint d = evaluate(x);
      jac.assign(cs.size(), Vector(x.size(), 0.0));
      for (std::size_t i = 0; i < cs.size(); ++i) {
        if (cs[i].row) {
          const Eigen::RowVectorXd r = cs[i].row(d);
          for (std::size_t j = 0; j < x.size(); ++j) jac[i][j] = r[static_cast<Eigen::Index>(j)];
          continue;
        }
        for (int gain = 0; gain < 3; ++gain) {
          const std::size_t j = static_cast<std::size_t>(gain * k + k - 1);
          const double h = kAbscissaStep * std::max(1.0, std::abs(x[j]));
          Vector xp = x, xm = x;  // within the bounds: one-sided at an active one
          xp[j] = std::min(x[j] + h, upper[j]);
          xm[j] = std::max(x[j] - h, lower[j]);
          const auto at = [&](const Vector& v) { return abscissa(final_gains(decode_schedule(o_.schedule, v))); };
          jac[i][j] = xp[j] > xm[j] ? (at(xp) - at(xm)) / (xp[j] - xm[j]) : 0.0;
        }
      }
    };
  }
  return p;
}

SolverSummary ScheduleTuner::solve() {
  const Problem p = problem();
  return o_.solver == Solver::Ipopt ? solve_ipopt(p, o_.ipopt) : solve_nlopt(p, o_.nlopt);
}

GradientCheck check_gradients(const simulation::ChainScenario& s, const std::vector<double>& steps,
                              const simulation::SensitivityOptions& o, const StopToken& stop) {
  GradientCheck c;
  c.steps = steps;
  const simulation::Sensitivities exact = simulation::simulate_sensitivities(s, o, stop);
  c.parameters = exact.parameters.names();
  c.exact = exact.gradient;
  const simulation::ScheduleParameters& p = exact.parameters;
  const int rows = simulation::SmoothObjectives::kCount;
  double least = std::numeric_limits<double>::infinity();
  for (double rel : steps) {
    Eigen::MatrixXd err = Eigen::MatrixXd::Zero(rows, p.size());
    for (int j = 0; j < p.size(); ++j) {
      const double h = rel * std::max(1.0, std::abs(p.values[j]));
      simulation::SmoothObjectives side[2];
      for (int k = 0; k < 2; ++k) {
        Eigen::VectorXd v = p.values;
        v[j] += k == 0 ? h : -h;
        simulation::ChainScenario sp = s;
        sp.controller = simulation::with_parameters(s.controller, p, v);
        side[k] = simulation::simulate_smooth(sp, o, stop).objectives;
      }
      for (int i = 0; i < rows; ++i) {
        // Relative to the row's size; a row of zeros (an objective that does not depend on the
        // parameters) compares absolutely. A diverged side gives no finite difference: +inf.
        const double scale = exact.gradient.row(i).cwiseAbs().maxCoeff();
        const double e =
            std::abs((side[0][i] - side[1][i]) / (2 * h) - exact.gradient(i, j)) / (scale > 0 ? scale : 1.0);
        err(i, j) = std::isfinite(e) ? e : std::numeric_limits<double>::infinity();
      }
    }
    const double worst = err.maxCoeff();
    if (worst < least) least = worst, c.best_step = rel;
    c.error.push_back(std::move(err));
  }
  c.worst_at_best_step = least;
  return c;
}

ScheduleTuneResult tune_schedule(const scenario::Setup& setup, const TuningOptions& o,
                                 const stability::RootOptions& roots,
                                 const std::function<void(std::size_t, double)>& progress, const StopToken& stop) {
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  scenario::validate_scenario(setup);
  ScheduleTuner tuner(setup, o, roots, stop);
  if (progress) tuner.progress = [&](std::size_t n) { progress(n, elapsed()); };
  ScheduleTuneResult r;
  r.options = o;
  r.constant_gains = setup.controller.fbff;
  // The gradients of the start, against central differences (ipopt, which relies on them).
  scenario::Setup start = setup;
  start.set_controller(control::ControllerKind::FbFf);
  start.controller.schedule = decode_schedule(o.schedule, tuner.start());
  start.set_gains(control::ControllerKind::FbFf, final_gains(start.controller.schedule));
  start.solver.method = simulation::Method::Rk4;
  start.solver.step = o.step;
  if (o.solver == Solver::Ipopt)
    r.gradient_check = check_gradients(scenario::build_chain_scenario(start),
                                       {1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8}, sensitivity_options(o), stop);
  r.summary = tuner.solve();
  if (o.solver == Solver::Ipopt) take_best_feasible(r.summary, o.ipopt.constraint_tol);
  r.wall_time = elapsed();
  r.best = tuner.evaluate(r.summary.x);
  r.simulations = tuner.simulations();
  r.schedule = r.best.schedule;
  r.final_gains = final_gains(r.schedule);
  if (r.best.valid) {
    r.resimulated = resimulate(setup, r.final_gains, r.schedule, {}, stop);
  } else {
    r.summary.status = SolverStatus::Failed;
    r.summary.message = "no valid schedule was found; the best point was rejected: " + r.best.reason;
  }
  r.constant = resimulate(setup, r.constant_gains, stop);
  // The perturbed arms the design was robust over, each re-simulated the same way.
  r.perturbed_arms = perturbed_arms(o.perturbation, setup);
  if (r.best.valid) r.perturbed = resimulate_on_arms(setup, r.final_gains, r.schedule, r.perturbed_arms, stop);
  r.constant_perturbed = resimulate_on_arms(setup, r.constant_gains, {}, r.perturbed_arms, stop);
  return r;
}

std::vector<double> spread_bounds(const ParetoFront& front, std::size_t count) {
  std::vector<double> feasible;
  for (const ParetoPoint& p : front.points)
    if (p.feasible && p.outcome.settling_time_1mm) feasible.push_back(p.peak_max);
  if (feasible.size() <= count) return feasible;
  if (count < 2) return std::vector<double>(feasible.begin(), feasible.begin() + static_cast<std::ptrdiff_t>(count));
  std::vector<double> out;
  for (std::size_t i = 0; i < count; ++i)
    out.push_back(feasible[(i * (feasible.size() - 1) + (count - 1) / 2) / (count - 1)]);
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

ScheduledFront scheduled_front(const scenario::Setup& setup, const TuningOptions& o,
                               const stability::RootOptions& roots, const ParetoFront& constant,
                               const std::vector<double>& bounds,
                               const std::function<void(std::size_t, const ScheduledFrontPoint&)>& progress,
                               const StopToken& stop) {
  const auto t0 = std::chrono::steady_clock::now();
  ScheduledFront f;
  for (std::size_t i = 0; i < bounds.size(); ++i) {
    const auto at = std::find_if(constant.points.begin(), constant.points.end(),
                                 [&](const ParetoPoint& p) { return p.peak_max == bounds[i]; });
    require(at != constant.points.end() && at->feasible,
            "Invalid scheduled front: P_max = {} N is not the bound of a feasible point of the constant front.",
            bounds[i]);
    scenario::Setup start = setup;
    start.set_controller(control::ControllerKind::FbFf).set_gains(control::ControllerKind::FbFf, at->gains);
    TuningOptions bounded = o;
    bounded.peak_max = bounds[i];
    ScheduledFrontPoint p{bounds[i], tune_schedule(start, bounded, roots, {}, stop), bounds[i]};
    f.simulations += p.result.simulations;
    f.points.push_back(std::move(p));
    if (progress) progress(i, f.points.back());
  }
  // Carry a sooner schedule found at a lower bound (it meets the higher one: its re-simulated peak is
  // within the bound) up the front.
  // Only a feasible schedule is carried: its search met every constraint (the tuner's peak over the
  // scenarios, the demand, the final gains' decay margin) and its re-simulation settles.
  const auto settles = [](const ScheduleTuneResult& r) {
    const bool sound = r.best.valid && r.summary.feasible && r.summary.status != SolverStatus::Failed &&
                       (!r.options.stability || r.best.spectral_abscissa <= -r.options.decay_margin);
    return sound && r.resimulated.settling_time_1mm ? *r.resimulated.settling_time_1mm
                                                    : std::numeric_limits<double>::infinity();
  };
  for (std::size_t i = 0; i < f.points.size(); ++i)
    for (std::size_t j = 0; j < f.points.size(); ++j) {
      ScheduledFrontPoint& p = f.points[i];
      const ScheduledFrontPoint& q = f.points[j];
      if (q.found_at != q.peak_max || q.peak_max >= p.peak_max) continue;  // q: a lower bound's own result
      if (q.result.resimulated.peak_tension <= p.peak_max && q.result.best.peak_tension <= p.peak_max &&
          settles(q.result) < settles(p.result)) {
        const simulation::Outcome constant = p.result.constant;
        const control::Gains constant_gains = p.result.constant_gains;
        const TuningOptions options = p.result.options;
        p.result = q.result;
        p.result.constant = constant;
        p.result.constant_gains = constant_gains;
        p.result.options = options;
        p.found_at = q.peak_max;
      }
    }
  f.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return f;
}

}  // namespace mskstab::design
