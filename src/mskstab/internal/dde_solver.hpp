#pragma once
// Internal (not installed): the integrator is Boost.Odeint's, which no public header includes.
//
// Integration of a retarded delay-differential system y'(t) = f(t, y(t), y(t - T)) with Boost.Odeint
// steppers and our own history (odeint has no delays).
//
// The constant initial history makes y' jump at t = 0, and that kink travels to t = T, 2T, ...,
// smoothed by one order each time: at kT the derivative y^(k+1) jumps. These breakpoints (and any
// the system adds, e.g. camera frames) are step boundaries, never stepped across, as far as they
// matter to the method: RK4 (fixed steps per segment) stops at every kT, dopri5 at kT for
// k <= kDopri5Multiples, where y^(6) jumps; beyond, the jump is of an order that a 5th-order method
// does not see (Shampine & Thompson, dde23: discontinuities above the method's order are not
// tracked). Every step is at most T long (DdeOptions::max_step), so each stage's delayed time lies
// in the stored history.
//
// The System concept:
//   void operator()(const State<N>& y, State<N>& dydt, double t) const;   // reads the history it holds
//   void begin_segment(double t);                                         // at t0 and each breakpoint
//   void store_point(double t, const State<N>& y, const State<N>& f);     // optional: after each stored point
// The system's last evaluation before the observer sees an accepted point is at that point (RK4
// evaluates it after the step, Dormand-Prince's last stage is there, first-same-as-last), so a
// system that records what it applies in each evaluation holds the accepted point's values then.
#include <algorithm>
#include <cmath>
#include <limits>
#include <span>
#include <type_traits>
#include <vector>

#include <boost/numeric/odeint/stepper/controlled_runge_kutta.hpp>
#include <boost/numeric/odeint/stepper/generation.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta4.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta_dopri5.hpp>

#include "mskstab/simulation/dde_options.hpp"
#include "mskstab/simulation/history.hpp"

namespace mskstab::simulation {

// Merges breakpoints into a sorted list within (t0, tf], always ending at tf: the multiples kT,
// k <= multiples, and the `extra` ones the system supplies.
inline void make_breakpoints(double t0, double tf, double delay, std::span<const double> extra,
                             std::vector<double>& out, int multiples = std::numeric_limits<int>::max()) {
  out.clear();
  if (delay > 0) {
    for (int k = 1; k <= multiples; ++k) {
      const double b = t0 + k * delay;
      if (b >= tf) break;
      out.push_back(b);
    }
  }
  for (double b : extra)
    if (b > t0 && b < tf) out.push_back(b);
  out.push_back(tf);
  std::sort(out.begin(), out.end());
  const double tol = 1e-12 * std::max(1.0, std::abs(tf));
  out.erase(std::unique(out.begin(), out.end(), [tol](double a, double b) { return b - a < tol; }), out.end());
  out.back() = tf;
}

// A delayed run's solver options and breakpoints on (0, tf]: steps at most T long (so that each
// stage's delayed time lies in the stored history), the multiples kT that matter to the method (every
// one for RK4, k <= kDopri5Multiples for dopri5) and the system's `extra` ones (camera frames).
inline DdeOptions delayed_run(const DdeOptions& options, double tf, double delay, std::span<const double> extra,
                              std::vector<double>& breakpoints) {
  DdeOptions dde = options;
  if (delay > 0) dde.max_step = delay;
  make_breakpoints(0.0, tf, delay, extra, breakpoints,
                   dde.method == Method::Dopri5 ? kDopri5Multiples : std::numeric_limits<int>::max());
  return dde;
}

namespace detail {

// The 4th-order step-size rule shared by the controller's rejections and the interpolation check:
// the factor 0.9 err^(-1/4) by which a step of error `err` (in units of the tolerance) should change.
inline double step_factor(double err) { return 0.9 * (1.0 / std::sqrt(std::sqrt(err))); }

// One integration: the state, the steppers and the statistics, and the steps of the loop as members.
template <std::size_t N, class System, class Observer>
class DdeIntegrator {
 public:
  using S = State<N>;
  DdeIntegrator(System& system, History<N>& history, const DdeOptions& opt, Observer& observer)
      : system_(system),
        history_(history),
        opt_(opt),
        observer_(observer),
        dopri_(boost::numeric::odeint::make_controlled(opt.abs_tol, opt.rel_tol,
                                                       boost::numeric::odeint::runge_kutta_dopri5<S>())),
        dt_(opt.initial_step) {}

  DdeStats run(double t0, const S& y0, std::span<const double> breakpoints) {
    history_.reset(t0, y0);
    y_ = y0;
    t_ = t0;
    system_.begin_segment(t_);
    rhs(y_, dydt_, t_);
    store();
    if (!observe()) return finish();
    for (double segment_end : breakpoints) {
      if (!(opt_.method == Method::Rk4 ? rk4_segment(segment_end) : dopri_segment(segment_end))) return finish();
      if (segment_end == breakpoints.back()) break;
      // A breakpoint: the system may change its held inputs, so y' is evaluated afresh from the
      // right; where it jumps, the point is stored twice (left and right derivative) for the
      // interpolant.
      system_.begin_segment(t_);
      rhs(y_, dydt_, t_);
      if (dydt_ != history_.points().back().f) store();
    }
    return finish();
  }

 private:
  void rhs(const S& y, S& dydt, double t) {
    ++stats_.rhs_calls;
    system_(y, dydt, t);
  }
  // The point (t_, y_, dydt_) into the history, and to the system's hook.
  void store() {
    history_.push(t_, y_, dydt_);
    if constexpr (requires { system_.store_point(t_, y_, dydt_); }) system_.store_point(t_, y_, dydt_);
  }
  DdeStats finish() {
    stats_.t_end = t_;
    return stats_;
  }
  // The observer's verdict on the point just stored; false (with the reason) ends the run.
  bool observe() {
    if (!observer_(t_, y_, dydt_)) {
      stats_.stop = DdeStop::ObserverStopped;
      return false;
    }
    return true;
  }
  // An accepted step to (t_, y_, dydt_): store it, count it, observe it.
  bool accept() {
    store();
    ++stats_.accepted;
    if (!observe()) return false;
    if (stats_.accepted >= opt_.max_steps) {
      stats_.stop = DdeStop::TooManySteps;
      return false;
    }
    return true;
  }
  // A rejected step: retry with dt; false when that falls below the least step.
  bool reject(double dt) {
    ++stats_.rejected;
    dt_ = dt;
    if (!(dt_ >= opt_.min_step)) {
      stats_.stop = DdeStop::StepTooSmall;
      return false;
    }
    return true;
  }

  // Equal RK4 steps no longer than opt.step up to the breakpoint.
  bool rk4_segment(double segment_end) {
    const double length = segment_end - t_;
    const auto n = static_cast<std::size_t>(std::ceil(length / opt_.step * (1 - 1e-12)));
    const double h = length / static_cast<double>(std::max<std::size_t>(n, 1));
    const double t_start = t_;
    auto f = [this](const S& y, S& dydt, double t) { rhs(y, dydt, t); };
    for (std::size_t j = 1; j <= n; ++j) {
      rk4_.do_step(f, y_, dydt_, t_, h);
      t_ = (j == n) ? segment_end : t_start + static_cast<double>(j) * h;
      rhs(y_, dydt_, t_);
      if (!accept()) return false;
    }
    return true;
  }

  // The cubic Hermite interpolant against the stepper's own 4th-order dense output at mid-step,
  // with the step's error weights (in units of the tolerance).
  double interpolation_error(const S& y_new, const S& dydt_new, double t_new) {
    const double t_mid = 0.5 * (t_ + t_new);
    S y_dense{}, y_herm{};
    dopri_.stepper().calc_state(t_mid, y_dense, y_, dydt_, t_, y_new, dydt_new, t_new);
    History<N>::hermite({t_, y_, dydt_}, {t_new, y_new, dydt_new}, t_mid, y_herm);
    double err = 0;
    for (std::size_t i = 0; i < N; ++i)
      err = std::max(
          err, std::abs(y_herm[i] - y_dense[i]) /
                   (opt_.abs_tol + opt_.rel_tol * (std::abs(y_dense[i]) + 0.5 * (t_new - t_) * std::abs(dydt_[i]))));
    return err;
  }

  // Dormand-Prince steps with error control up to the breakpoint.
  bool dopri_segment(double segment_end) {
    namespace odeint = boost::numeric::odeint;
    auto f = [this](const S& y, S& dydt, double t) { rhs(y, dydt, t); };
    S y_new{}, dydt_new{};
    while (t_ < segment_end) {
      dt_ = std::min(dt_, opt_.max_step);
      const bool last = dt_ >= segment_end - t_;
      double h = last ? segment_end - t_ : dt_;
      double t_try = t_;
      if (dopri_.try_step(f, y_, dydt_, t_try, y_new, dydt_new, h) != odeint::success) {
        if (!reject(h)) return false;  // h reduced by the controller
        continue;
      }
      // The step's error estimate does not see the error of the history interpolant (for a
      // delayed term it may even vanish), so the interpolant is checked as well.
      const double t_new = last ? segment_end : t_try;
      const double err = interpolation_error(y_new, dydt_new, t_new);
      if (err > 1.0) {
        if (!reject((t_new - t_) * std::max(0.2, step_factor(err)))) return false;
        continue;
      }
      const double t_prev = t_;
      y_ = y_new;
      dydt_ = dydt_new;  // FSAL: the last stage, the system's last evaluation
      t_ = t_new;
      // The controller's suggestion for the next step, no larger than the interpolation error allows.
      dt_ = last ? std::max(dt_, h) : h;
      dt_ = std::min(dt_, (t_new - t_prev) * std::min(5.0, step_factor(std::max(err, 1e-10))));
      if (!accept()) return false;
    }
    return true;
  }

  System& system_;
  History<N>& history_;
  const DdeOptions& opt_;
  Observer& observer_;
  boost::numeric::odeint::runge_kutta4<S> rk4_;
  decltype(boost::numeric::odeint::make_controlled(0.0, 0.0, boost::numeric::odeint::runge_kutta_dopri5<S>())) dopri_;
  DdeStats stats_;
  S y_{}, dydt_{};
  double t_ = 0;
  double dt_;
};

}  // namespace detail

// Integrates from (t0, y0) to tf, pushing every accepted point (including t0) into `history`.
// `observer(t, y, f)` runs after each accepted step and returns false to stop the run.
// `breakpoints` must come from make_breakpoints.
template <std::size_t N, class System, class Observer>
DdeStats integrate_dde(System& system, History<N>& history, double t0, const State<N>& y0,
                       std::span<const double> breakpoints, const DdeOptions& opt, Observer&& observer) {
  detail::DdeIntegrator<N, System, std::remove_reference_t<Observer>> integrator(system, history, opt, observer);
  return integrator.run(t0, y0, breakpoints);
}

}  // namespace mskstab::simulation
