#pragma once
// Integration of a retarded delay-differential system y'(t) = f(t, y(t), y(t - T)) with Boost.Odeint
// steppers and our own history (odeint has no delays).
//
// The constant initial history makes y' jump at t = 0, and that kink travels to t = T, 2T, ...;
// these breakpoints (and any the system adds, e.g. camera frames) are step boundaries, never stepped
// across. Every step is at most T long, so each stage's delayed time lies in the stored history.
//
// The System concept:
//   void operator()(const State<N>& y, State<N>& dydt, double t) const;   // reads the history it holds
//   void begin_segment(double t);                                         // called at each breakpoint
// and optionally
//   void at_point(const State<N>& y, State<N>& dydt, double t) const;     // y' at an accepted point
// which the solver calls (instead of operator()) at every accepted point, so that the system can
// record what it applies there.
#include <algorithm>
#include <cmath>
#include <limits>
#include <span>
#include <vector>

#include <boost/numeric/odeint/stepper/controlled_runge_kutta.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta4.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta_dopri5.hpp>
#include <boost/numeric/odeint/stepper/generation.hpp>

#include "mskstab/enum_names.hpp"
#include "mskstab/simulation/history.hpp"

namespace mskstab::simulation {

enum class Method { Rk4, Dopri5 };

struct DdeOptions {
  Method method = Method::Rk4;
  double step = 1e-3;         // RK4: largest step [s]; each segment takes equal steps no longer than this
  double abs_tol = 1e-10;     // Dopri5: absolute error tolerance per step
  double rel_tol = 1e-10;     // Dopri5: relative error tolerance per step
  double initial_step = 1e-3; // Dopri5: first trial step [s]
  double min_step = 1e-12;    // Dopri5: a step below this ends the run as failed [s]
  std::size_t max_steps = 5'000'000;  // accepted steps before the run ends as failed
};

enum class DdeStop { Completed, ObserverStopped, StepTooSmall, TooManySteps };

struct DdeStats {
  DdeStop stop = DdeStop::Completed;
  double t_end = 0.0;
  std::size_t accepted = 0;
  std::size_t rejected = 0;
  std::size_t rhs_calls = 0;
};

// Merges breakpoints into a sorted list within (t0, tf], always ending at tf: multiples of T and
// the `extra` ones the system supplies.
inline void make_breakpoints(double t0, double tf, double delay, std::span<const double> extra,
                             std::vector<double>& out) {
  out.clear();
  if (delay > 0) {
    for (int k = 1;; ++k) {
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

// Integrates from (t0, y0) to tf, pushing every accepted point (including t0) into `history`.
// `observer(t, y, f)` runs after each accepted step and returns false to stop the run.
// `breakpoints` must come from make_breakpoints.
template <std::size_t N, class System, class Observer>
DdeStats integrate_dde(System& system, History<N>& history, double t0, const State<N>& y0,
                       std::span<const double> breakpoints, const DdeOptions& opt, Observer&& observer) {
  namespace odeint = boost::numeric::odeint;
  using S = State<N>;
  DdeStats stats;
  auto rhs = [&](const S& y, S& dydt, double t) {
    ++stats.rhs_calls;
    system(y, dydt, t);
  };

  // y' at an accepted point, through at_point where the system has it.
  auto point_rhs = [&](const S& y, S& dydt, double t) {
    if constexpr (requires { system.at_point(y, dydt, t); }) {
      ++stats.rhs_calls;
      system.at_point(y, dydt, t);
    } else {
      rhs(y, dydt, t);
    }
  };

  history.reset(t0, y0);
  S y = y0, dydt{}, y_new{}, dydt_new{};
  double t = t0;
  system.begin_segment(t);
  point_rhs(y, dydt, t);
  history.push(t, y, dydt);
  if (!observer(t, y, dydt)) { stats.stop = DdeStop::ObserverStopped; stats.t_end = t; return stats; }

  odeint::runge_kutta4<S> rk4;
  auto dopri = odeint::make_controlled(opt.abs_tol, opt.rel_tol, odeint::runge_kutta_dopri5<S>());
  double dt = opt.initial_step;

  for (double segment_end : breakpoints) {
    if (opt.method == Method::Rk4) {
      const double length = segment_end - t;
      const auto n = static_cast<std::size_t>(std::ceil(length / opt.step * (1 - 1e-12)));
      const double h = length / static_cast<double>(std::max<std::size_t>(n, 1));
      const double t_start = t;
      for (std::size_t j = 1; j <= n; ++j) {
        rk4.do_step(rhs, y, dydt, t, h);
        t = (j == n) ? segment_end : t_start + static_cast<double>(j) * h;
        point_rhs(y, dydt, t);
        history.push(t, y, dydt);
        ++stats.accepted;
        if (!observer(t, y, dydt)) { stats.stop = DdeStop::ObserverStopped; stats.t_end = t; return stats; }
        if (stats.accepted >= opt.max_steps) { stats.stop = DdeStop::TooManySteps; stats.t_end = t; return stats; }
      }
    } else {
      while (t < segment_end) {
        const bool last = dt >= segment_end - t;
        double h = last ? segment_end - t : dt;
        double t_try = t;
        const auto result = dopri.try_step(rhs, y, dydt, t_try, y_new, dydt_new, h);
        if (result != odeint::success) {
          ++stats.rejected;
          dt = h;  // reduced by the controller
          if (!(dt >= opt.min_step)) { stats.stop = DdeStop::StepTooSmall; stats.t_end = t; return stats; }
          continue;
        }
        // The step's error estimate does not see the error of the history interpolant (for a
        // delayed term it may even vanish), so the cubic Hermite interpolant is checked at mid-step
        // against the stepper's own 4th-order dense output, with the same error weights.
        const double t_new = last ? segment_end : t_try;
        const double t_mid = 0.5 * (t + t_new);
        S y_dense{}, y_herm{};
        dopri.stepper().calc_state(t_mid, y_dense, y, dydt, t, y_new, dydt_new, t_new);
        History<N>::hermite({t, y, dydt}, {t_new, y_new, dydt_new}, t_mid, y_herm);
        double err = 0;
        for (std::size_t i = 0; i < N; ++i)
          err = std::max(err, std::abs(y_herm[i] - y_dense[i]) /
                                  (opt.abs_tol + opt.rel_tol * (std::abs(y_dense[i]) + 0.5 * (t_new - t) * std::abs(dydt[i]))));
        if (err > 1.0) {
          ++stats.rejected;
          dt = (t_new - t) * std::max(0.2, 0.9 * (1.0 / std::sqrt(std::sqrt(err))));
          if (!(dt >= opt.min_step)) { stats.stop = DdeStop::StepTooSmall; stats.t_end = t; return stats; }
          continue;
        }
        const double t_prev = t;
        y = y_new;
        t = t_new;
        if constexpr (requires { system.at_point(y, dydt, t); }) point_rhs(y, dydt, t);  // same value as FSAL's
        else dydt = dydt_new;
        history.push(t, y, dydt);
        ++stats.accepted;
        dt = last ? std::max(dt, h) : h;  // the controller's suggestion for the next step
        // ... no larger than the interpolation error allows (the same 4th-order rule).
        dt = std::min(dt, (t_new - t_prev) * std::min(5.0, 0.9 * (1.0 / std::sqrt(std::sqrt(std::max(err, 1e-10))))));
        if (!observer(t, y, dydt)) { stats.stop = DdeStop::ObserverStopped; stats.t_end = t; return stats; }
        if (stats.accepted >= opt.max_steps) { stats.stop = DdeStop::TooManySteps; stats.t_end = t; return stats; }
      }
    }
    if (segment_end == breakpoints.back()) break;
    // A breakpoint: the system may change its held inputs, so y' is evaluated afresh from the right;
    // where it jumps, the point is stored twice (left and right derivative) for the interpolant.
    system.begin_segment(t);
    point_rhs(y, dydt, t);
    if (dydt != history.points().back().f) history.push(t, y, dydt);
  }
  stats.t_end = t;
  return stats;
}

}  // namespace mskstab::simulation

MSKSTAB_ENUM_NAMES(mskstab::simulation::Method, {mskstab::simulation::Method::Rk4, "rk4"},
                   {mskstab::simulation::Method::Dopri5, "dopri5"});
