#include "mskstab/simulation/sensitivity.hpp"

#include <cmath>
#include <limits>
#include <tuple>
#include <utility>

#include <fmt/format.h>
#include <boost/numeric/odeint/stepper/runge_kutta4.hpp>
#include <unsupported/Eigen/AutoDiff>

#include "mskstab/error.hpp"
#include "mskstab/internal/dde_solver.hpp"
#include "mskstab/simulation/internal/chain_loop.hpp"
#include "mskstab/simulation/internal/outcome.hpp"

namespace mskstab::simulation {

namespace {

// The derivative parts have a size fixed at compile time, the smallest of kSizes that holds the
// parameters (the rest zero): Eigen then unrolls them, and a run costs about 1.3 runs without
// sensitivities per derivative (bench: sensitivity_run), half again less than a dynamic size.
template <int N>
using AD = Eigen::AutoDiffScalar<Eigen::Matrix<double, N, 1>>;
constexpr int kSizes[] = {3, 9, 16, ScheduleParameters::kMax};

double value_of(double v) { return v; }
template <int N>
double value_of(const AD<N>& v) {
  return v.value();
}

// The gains from the parameters, of number type S (control/schedule.hpp's formula), at time t
// with the delayed state yd (which drives the error blend and carries its derivatives).
template <class S>
struct GainsOf {
  const control::ChainController& c;
  const ScheduleParameters& p;
  std::vector<S> gamma, kp, kv;  // per knot; empty: the controller's own

  GainsOf(const control::ChainController& c_, const ScheduleParameters& p_, const std::vector<S>& values)
      : c(c_), p(p_) {
    const int k = p.knot_count();
    int at = 0;
    for (auto [on, out] : {std::pair{p.gamma, &gamma}, std::pair{p.kp, &kp}, std::pair{p.kv, &kv}})
      if (on) {
        out->assign(values.begin() + at, values.begin() + at + k);
        at += k;
      }
  }
  // At the abscissa x: the time (a double), or the closeness of the measured error (an S).
  template <class A>
  internal::LoopGains<S> at(const A& x) const {
    const auto value = [&](const std::vector<S>& v) {
      return control::formulas::schedule_value(p.knots.data(), v.data(), p.knot_count(), x);
    };
    internal::LoopGains<S> g{S(1), c.kp.cast<S>(), c.kv.cast<S>()};
    if (!gamma.empty()) g.ff_scale = value(gamma) / c.gamma;  // u_f = v_d gamma(.) / gamma (13)
    if (!kp.empty()) g.kp = model::V2<S>::Constant(value(kp));
    if (!kv.empty()) g.kv = model::V2<S>::Constant(value(kv));
    return g;
  }
  internal::LoopGains<S> operator()(const model::PlanarArm& arm, double t, const internal::ChainStateOf<S>& yd) const {
    if (p.error_scale > 0)
      return at(control::formulas::closeness(internal::measured_error2(arm, c.x_d, yd), p.error_scale));
    return at(t);
  }
};

// A soft maximum (sign +1) or minimum (sign -1) of a stream of values, s ln sum exp(sign a / s),
// summed relative to the running extreme (no overflow; the shift cancels in the value and in its
// derivatives).
template <class S>
struct SoftExtreme {
  double sign = 1, shift = -std::numeric_limits<double>::infinity();
  S sum = S(0);
  void add(const S& a, double s) {
    using std::exp;
    const double v = sign * value_of(a) / s;
    if (v > shift) {
      if (std::isfinite(shift)) sum *= std::exp(shift - v);
      shift = v;
    }
    const S term = exp(sign * a / s - shift);
    sum += term;
  }
  S value(double s) const {
    using std::log;
    return sign * s * (shift + log(sum));
  }
};

// The tracking integrand's measure of the squared error e2: e2 itself, or with a band b > 0 the
// softplus ln(1 + exp(k (e2 / b^2 - 1))) / k, k = 4: about e2 / b^2 far outside the band, and
// vanishing (as exp(-k (1 - e2 / b^2))) inside it, as the settling time ignores the error there.
template <class S>
S band_measure(const S& e2, double band) {
  if (band <= 0) return e2;
  using std::exp, std::log;
  constexpr double k = 4;
  const S z = k * (e2 / (band * band) - 1.0);
  if (z > 30.0) return S(z / k);  // ln(1 + e^z) = z to double precision
  return S(log(1.0 + exp(z)) / k);
}

// The objectives' sums over the steps' points.
template <class S>
struct Integrals {
  S tracking = S(0), error2 = S(0);
  SoftExtreme<S> peak{1}, least{-1};
  double t_last = 0;
  S g_last = S(0);
  bool first = true;

  void add(const model::PlanarArm& arm, const control::ChainController& c, double soft, double power, double band,
           double t, const internal::ChainStateOf<S>& y, const internal::LoopOutputs<S>& out) {
    const internal::JointsOf<S> j(y, arm.joints());
    const model::V2<S> e = model::end_point(arm.chain, model::frames(arm.chain, j.theta)) - c.x_d.cast<S>();
    error2 = e.squaredNorm();
    const S g = std::pow(t, power) * band_measure(error2, band);
    if (!first) tracking += 0.5 * (t - t_last) * (g_last + g);
    first = false;
    t_last = t, g_last = g;
    for (int i = 0; i < out.applied.size(); ++i) peak.add(out.applied[i], soft);
    for (int i = 0; i < out.demand.size(); ++i) least.add(out.demand[i], soft);
  }
};

template <class S>
struct Run {
  SmoothRun smooth;
  Integrals<S> sums;
  internal::ChainStateOf<S> y;
  S peak = S(0), least = S(0), final_error = S(0);
};

// The method of steps on S (sensitivity.hpp): ChainSimulator's RK4 mode, its breakpoints and its
// history, on the gains `gains`.
template <class S>
Run<S> integrate(const ChainScenario& s, const GainsOf<S>& gains, const SensitivityOptions& o, const StopToken& stop) {
  using State = internal::ChainStateOf<S>;
  const control::ChainController& c = s.controller;
  const int n = s.arm.joints();
  std::vector<double> knots, breakpoints;
  internal::loop_breakpoints(c, s.t_final, knots);
  make_breakpoints(0.0, s.t_final, c.delay, knots, breakpoints);  // every multiple of T (RK4)
  History<kChainStateWidth, S> history;
  internal::LoopOutputs<S> out;
  const auto rhs = [&](const State& y, State& dydt, double t) {
    if (!c.feedback()) {
      internal::loop_derivative<S>(s.arm, c, gains.at(t).ff_scale, y, nullptr, dydt, out);
      return;
    }
    State yd = y;
    if (c.delay > 0) history.eval(t - c.delay, yd);
    const internal::LoopGains<S> g = gains(s.arm, t, yd);
    const model::MuscleVector<S> u_b = internal::feedback_of_state(s.arm, c.x_d, g, yd);
    internal::loop_derivative(s.arm, c, g.ff_scale, y, &u_b, dydt, out);
  };

  Run<S> r;
  r.y.fill(S(0));
  for (int i = 0; i < n; ++i) r.y[i] = S(s.theta0[i]);
  history.reset(0.0, r.y);
  State dydt;
  double t = 0.0;
  rhs(r.y, dydt, t);
  history.push(t, r.y, dydt);
  r.sums.add(s.arm, c, o.soft_scale, o.time_power, o.band, t, r.y, out);
  boost::numeric::odeint::runge_kutta4<State> rk4;
  const double step = s.options.step;
  for (double segment_end : breakpoints) {
    const double length = segment_end - t, t_start = t;
    const auto count = static_cast<std::size_t>(std::max(1.0, std::ceil(length / step * (1 - 1e-12))));
    const double h = length / static_cast<double>(count);
    for (std::size_t k = 1; k <= count; ++k) {
      rk4.do_step(rhs, r.y, dydt, t, h);
      t = (k == count) ? segment_end : t_start + static_cast<double>(k) * h;
      rhs(r.y, dydt, t);
      history.push(t, r.y, dydt);
      r.sums.add(s.arm, c, o.soft_scale, o.time_power, o.band, t, r.y, out);
      if ((++r.smooth.steps & 255) == 0) stop.throw_if_stopped();
      double fastest = 0;
      bool finite = true;
      for (int i = 0; i < 2 * n; ++i) finite = finite && std::isfinite(value_of(r.y[i]));
      for (int i = 0; i < n; ++i) fastest = std::max(fastest, std::abs(value_of(r.y[n + i])));
      if (!finite)
        r.smooth.diverged = fmt::format("non-finite state at t = {:.6g} s", t);
      else if (fastest > s.options.max_joint_speed)
        r.smooth.diverged =
            fmt::format("joint speed {:.4g} rad/s exceeds solver.max_joint_speed = {} rad/s at t = {:.6g} s", fastest,
                        s.options.max_joint_speed, t);
      if (!r.smooth.diverged.empty()) return r;
    }
  }
  using std::sqrt;
  r.peak = r.sums.peak.value(o.soft_scale);
  r.least = r.sums.least.value(o.soft_scale);
  r.final_error = sqrt(r.sums.error2);
  SmoothObjectives& m = r.smooth.objectives;
  m.tracking = value_of(r.sums.tracking);
  m.peak_tension = value_of(r.peak);
  m.least_demand = value_of(r.least);
  m.final_error = value_of(r.final_error);
  r.smooth.final_state.resize(2 * n);
  for (int i = 0; i < 2 * n; ++i) r.smooth.final_state[i] = value_of(r.y[i]);
  return r;
}

// A diverged run's measures: no finite value, so that no design takes it for a good one.
void mark_diverged(SmoothRun& r) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  r.objectives = {inf, inf, -inf, inf};
}

// The run on AD<N>, N >= the parameters, seeded with their unit vectors.
template <int N>
void run_with_derivatives(const ChainScenario& s, const SensitivityOptions& o, const StopToken& stop,
                          Sensitivities& out) {
  const int np = out.parameters.size(), n = s.arm.joints();
  std::vector<AD<N>> values;
  for (int i = 0; i < np; ++i) values.emplace_back(out.parameters.values[i], N, i);
  Run<AD<N>> r = integrate(s, GainsOf<AD<N>>(s.controller, out.parameters, values), o, stop);
  static_cast<SmoothRun&>(out) = r.smooth;
  out.gradient = Eigen::MatrixXd::Zero(SmoothObjectives::kCount, np);
  out.final_state_sensitivity = Eigen::MatrixXd::Zero(2 * n, np);
  if (!out.diverged.empty()) return mark_diverged(out);
  const AD<N>* objectives[] = {&r.sums.tracking, &r.peak, &r.least, &r.final_error};
  for (int i = 0; i < SmoothObjectives::kCount; ++i) out.gradient.row(i) = objectives[i]->derivatives().head(np);
  for (int i = 0; i < 2 * n; ++i) out.final_state_sensitivity.row(i) = r.y[i].derivatives().head(np);
}

template <std::size_t... I>
void dispatch(std::index_sequence<I...>, const ChainScenario& s, const SensitivityOptions& o, const StopToken& stop,
              Sensitivities& out) {
  const int np = out.parameters.size();
  // The first size that holds the parameters runs; the fold stops there.
  (void)((np <= kSizes[I] && (run_with_derivatives<kSizes[I]>(s, o, stop, out), true)) || ...);
}

}  // namespace

std::vector<std::string> ScheduleParameters::names() const {
  std::vector<std::string> out;
  for (auto [on, name] : {std::pair{gamma, "gamma"}, std::pair{kp, "kp"}, std::pair{kv, "kv"}})
    if (on)
      for (int k = 0; k < knot_count(); ++k)
        out.push_back(control::schedule_value_name(
            name, k, error_scale > 0 ? control::ScheduleDriver::Error : control::ScheduleDriver::Time));
  return out;
}

ScheduleParameters schedule_parameters(const control::ChainController& c) {
  const std::string kind = mskstab::to_string(c.kind);
  require_field(c.camera_rate <= 0 || !c.feedback(), "camera_rate",
                " = {} Hz holds the feedback between frames; exact gradients need the ideal camera (camera_rate = "
                "0).",
                c.camera_rate);
  ScheduleParameters p;
  std::vector<double> values;
  if (c.schedule) {
    const control::Schedule& s = *c.schedule;
    p.knots = s.t;
    if (s.by_error()) p.error_scale = s.error_scale;
    p.gamma = !s.ff_scale.empty(), p.kp = !s.kp.empty(), p.kv = !s.kv.empty();
    for (double v : s.ff_scale) values.push_back(v * c.gamma);
    values.insert(values.end(), s.kp.begin(), s.kp.end());
    values.insert(values.end(), s.kv.begin(), s.kv.end());
  } else {
    p.knots = {0.0};
    const bool ff = control::has_feedforward(c.kind), fb = c.feedback();
    require_field(!ff || c.gamma > 0, kind + ".k_e",
                  " sets the feedforward muscle by muscle; exact gradients follow gamma of k_e = gamma [1..1] only.");
    p.gamma = ff, p.kp = fb, p.kv = fb;
    if (ff) values.push_back(c.gamma);
    for (auto [on, gain, key] : {std::tuple{fb, c.kp, "kp"}, std::tuple{fb, c.kv, "kv"}}) {
      if (!on) continue;
      require_field(gain[0] == gain[1], fmt::format("{}.{}", kind, key),
                    " = [{}, {}] differs between the axes; exact gradients follow one {} for both.", gain[0], gain[1],
                    key);
      values.push_back(gain[0]);
    }
  }
  require_field(p.gamma || p.kp || p.kv, kind, " has no gain to differentiate with respect to.");
  require_field(static_cast<int>(values.size()) <= ScheduleParameters::kMax, "schedule.knots",
                " gives {} schedule values; exact gradients follow at most {}.", values.size(),
                ScheduleParameters::kMax);
  p.values = Eigen::Map<const Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size()));
  return p;
}

control::ChainController with_parameters(const control::ChainController& c, const ScheduleParameters& of,
                                         const Eigen::VectorXd& p) {
  control::ChainController out = c;
  const int k = of.knot_count();
  int at = 0;
  const auto take = [&](bool on) {
    std::vector<double> v;
    if (on) {
      v.assign(p.data() + at, p.data() + at + k);
      at += k;
    }
    return v;
  };
  const std::vector<double> gamma = take(of.gamma), kp = take(of.kp), kv = take(of.kv);
  if (!gamma.empty()) {  // v_d is linear in gamma (12), (13)
    out.v_d = c.v_d * (gamma.back() / c.gamma);
    out.gamma = gamma.back();
  }
  if (!kp.empty()) out.kp = Vec2::Constant(kp.back());
  if (!kv.empty()) out.kv = Vec2::Constant(kv.back());
  if (c.schedule) {
    control::Schedule& s = *out.schedule;
    if (!gamma.empty())
      for (int i = 0; i < k; ++i) s.ff_scale[i] = gamma[i] / out.gamma;
    if (!kp.empty()) s.kp = kp;
    if (!kv.empty()) s.kv = kv;
  }
  return out;
}

const char* SmoothObjectives::name(int i) {
  static constexpr const char* names[kCount] = {"tracking", "peak_tension", "least_demand", "final_error"};
  return names[i];
}

double SmoothObjectives::operator[](int i) const {
  const double v[kCount] = {tracking, peak_tension, least_demand, final_error};
  return v[i];
}

void SensitivityOptions::validate() const {
  require_field(soft_scale >= 1e-3 && soft_scale <= 100, "soft_scale",
                " = {} N; it must be in [0.001, 100] (the scale of the soft maximum and minimum).", soft_scale);
  require_field(time_power >= 0 && time_power <= 8, "time_power",
                " = {}; it must be in [0, 8] (the power q of t in the tracking integral).", time_power);
  require_field(band >= 0 && band <= 1, "band", " = {} m; it must be in [0, 1] (0: the squared error itself).", band);
}

SmoothRun simulate_smooth(const ChainScenario& s, const SensitivityOptions& o, const StopToken& stop) {
  o.validate();
  s.options.validate(s.controller.delay);
  const ScheduleParameters p = schedule_parameters(s.controller);
  const std::vector<double> values(p.values.begin(), p.values.end());
  Run<double> r = integrate(s, GainsOf<double>(s.controller, p, values), o, stop);
  if (!r.smooth.diverged.empty()) mark_diverged(r.smooth);
  return r.smooth;
}

Sensitivities simulate_sensitivities(const ChainScenario& s, const SensitivityOptions& o, const StopToken& stop) {
  o.validate();
  s.options.validate(s.controller.delay);
  Sensitivities out;
  out.parameters = schedule_parameters(s.controller);
  dispatch(std::make_index_sequence<std::size(kSizes)>(), s, o, stop, out);
  return out;
}

}  // namespace mskstab::simulation
