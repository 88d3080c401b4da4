#pragma once
// Gain schedules (issue 29), the step the paper's conclusion names: "the combination of the feedback
// and feedforward manner would be optimized during movement". The feedforward gain gamma(t) and the
// feedback gains Kp(t) = kp(t) I, Kv(t) = kv(t) I of (13) and (16) become functions of the time
// since the start of the movement: piecewise linear through values at configured knots, the first
// value before the first knot and the last after the last knot. That final constant segment is the
// controller's own gains (controller.<kind>.kp, kv, gamma: validate() requires the last values to
// equal them), so that every analysis at the target (roots, margins, LK) describes the loop the
// movement ends in. A gain without values keeps the controller's own throughout. One knot is
// constant gains: it runs today's code and gives today's numbers bitwise.
//
// u_f(t) = v_d gamma(t) / gamma: v_d of (12) is linear in k_e = gamma [1..1] (13), so the scheduled
// feedforward lies in the null space of W at the target at every t, as v_d does. The gains act at
// the present time on the delayed signal: u_b(t) = -Jhat(theta(t - T)) {Kp(t) (x(t - T) - x_d) +
// Kv(t) xdot(t - T)}.
#include <optional>
#include <string>
#include <vector>

#include "mskstab/control/gain_limits.hpp"
#include "mskstab/fields.hpp"
#include "mskstab/types.hpp"

namespace mskstab::control {

enum class ControllerKind;
struct Gains;

namespace formulas {
// A piecewise-linear schedule through (t[k], v[k]), k < n, t increasing: v[0] before t[0], v[n - 1]
// after t[n - 1]. Written once for any number type S of the values (double, and AutoDiffScalar for
// the gradients with respect to them); the knots are data.
template <class S>
S schedule_value(const double* t, const S* v, int n, double time) {
  if (time <= t[0]) return v[0];
  for (int k = 1; k < n; ++k)
    if (time < t[k]) {
      const double w = (time - t[k - 1]) / (t[k] - t[k - 1]);
      return v[k - 1] + (v[k] - v[k - 1]) * w;
    }
  return v[n - 1];
}
}  // namespace formulas

// [controller.schedule]: the knots and the values of the scheduled gains of the configured
// controller (controller.kind).
struct ScheduleOptions {
  static constexpr int kMaxKnots = 64;
  std::optional<std::vector<double>> knots;  // [s] since the start; absent: no schedule
  std::optional<std::vector<double>> gamma;  // [N], one per knot
  std::optional<std::vector<double>> kp;     // [N/m], one per knot
  std::optional<std::vector<double>> kv;     // [N s/m], one per knot

  bool active() const { return knots.has_value(); }
  template <class A>
  void describe(A& a);
  // The rules that tie the fields together and to the controller (kind, gains, camera); throws
  // InputError naming controller.schedule.<key>.
  void validate(ControllerKind kind, const Gains& gains, double camera_rate) const;
};

// A schedule resolved for the closed loop: the knots and, per scheduled gain, its values (empty: the
// gain is constant). The feedforward's values are gamma(t_k) / gamma, the scale of v_d.
struct Schedule {
  std::vector<double> t;
  std::vector<double> ff_scale, kp, kv;

  int knots() const { return static_cast<int>(t.size()); }
  // u_f(t) / v_d [1].
  double feedforward_scale(double time) const {
    return ff_scale.empty() ? 1.0 : formulas::schedule_value(t.data(), ff_scale.data(), knots(), time);
  }
  // Kp(t), Kv(t): the scheduled value on both axes, or the controller's own.
  Vec2 kp_at(double time, const Vec2& fixed) const { return at(kp, time, fixed); }
  Vec2 kv_at(double time, const Vec2& fixed) const { return at(kv, time, fixed); }

 private:
  Vec2 at(const std::vector<double>& v, double time, const Vec2& fixed) const {
    return v.empty() ? fixed : Vec2::Constant(formulas::schedule_value(t.data(), v.data(), knots(), time));
  }
};

template <class A>
void ScheduleOptions::describe(A& a) {
  a.optional_numbers("knots", knots,
                     Doc("s", non_negative(),
                         "times since the start at which the scheduled gains take the values below, increasing; "
                         "piecewise linear between them, constant after the last; one knot = constant gains")
                         .with_example("[0.0, 0.5, 1.5]"));
  a.optional_numbers("gamma", gamma,
                     Doc("N", open_closed(0, kMaxForce),
                         "gamma at each knot: k_e(t) = gamma(t) [1..1] (13), the last the controller's gamma; "
                         "default: the controller's gamma throughout")
                         .with_example("[350.0, 250.0, 200.0]"));
  a.optional_numbers("kp", kp,
                     Doc("N/m", open_closed(0, kMaxKp),
                         "kp at each knot: Kp(t) = kp(t) I (16), the last the controller's kp; default: the "
                         "controller's Kp throughout")
                         .with_example("[4.0, 8.0, 12.0]"));
  a.optional_numbers("kv", kv,
                     Doc("N s/m", open_closed(0, kMaxKv),
                         "kv at each knot: Kv(t) = kv(t) I (16), the last the controller's kv; default: the "
                         "controller's Kv throughout")
                         .with_example("[1.0, 2.0, 2.5]"));
}

// The schedule of `options` for the controller with gains `gains` (validated): nothing when no
// schedule is configured or it has one knot (constant gains, which are the controller's own).
std::optional<Schedule> resolve_schedule(const ScheduleOptions& options, const Gains& gains);

}  // namespace mskstab::control
