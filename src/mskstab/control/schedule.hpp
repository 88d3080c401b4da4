#pragma once
// Gain schedules (issue 29), the step the paper's conclusion names: "the combination of the feedback
// and feedforward manner would be optimized during movement". The feedforward gain gamma and the
// feedback gains Kp = kp I, Kv = kv I of (13) and (16) become functions of the movement, in one of
// two families (controller.schedule.driven_by):
//   "time"   functions of the time since the start: piecewise linear through values at configured
//            knots, the first value before the first knot and the last after the last knot;
//   "error"  a blend driven by the measured (delayed) error e = x(t - T) - x_d: between a value far
//            from the target and one near it, g(e) = g_near + (g_far - g_near) |e|^2 / (|e|^2 + e0^2),
//            e0 the configured error_scale. More feedforward as the error shrinks is gamma_far <
//            gamma_near. The weight is smooth in the state and flat at the target (its gradient
//            vanishes at e = 0), so the loop's linearisation at the target is exactly that of the
//            near gains: roots, margins and LK at the target hold for the scheduled loop as they are.
// Both are one formula, formulas::schedule_value, piecewise linear in an abscissa: the time, or for
// the blend the closeness c = e0^2 / (e0^2 + |e|^2) in (0, 1] with the knots {0, 1} (far, near).
// The last value (after the last knot; at the target) is the controller's own gain
// (controller.<kind>.kp, kv, gamma: validate() requires it), so that every analysis at the target
// describes the loop the movement ends in. A gain without values keeps the controller's own
// throughout. One knot is constant gains: it runs today's code and gives today's numbers bitwise.
//
// u_f = v_d gamma(.) / gamma: v_d of (12) is linear in k_e = gamma [1..1] (13), so the scheduled
// feedforward lies in the null space of W at the target at every instant, as v_d does. The gains act
// at the present time on the delayed signal: u_b(t) = -Jhat(theta(t - T)) {Kp(.) (x(t - T) - x_d) +
// Kv(.) xdot(t - T)}.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>

#include "mskstab/control/gain_limits.hpp"
#include "mskstab/enum_names.hpp"
#include "mskstab/fields.hpp"
#include "mskstab/types.hpp"

namespace mskstab::control {

enum class ControllerKind;
struct Gains;

// What drives a schedule: the time since the start, or the measured error (the blend).
enum class ScheduleDriver { Time, Error };

namespace formulas {
// A piecewise-linear schedule through (t[k], v[k]), k < n, t increasing, at the abscissa x: v[0]
// before t[0], v[n - 1] after t[n - 1]. Written once for any number type S of the values (double,
// and AutoDiffScalar for the gradients with respect to them) and A of the abscissa (the time, a
// double; or the closeness below, which carries the state's derivatives); the knots are data.
template <class S, class A>
S schedule_value(const double* t, const S* v, int n, const A& x) {
  if (x <= t[0]) return v[0];
  for (int k = 1; k < n; ++k)
    if (x < t[k]) {
      const A w = (x - t[k - 1]) / (t[k] - t[k - 1]);
      return v[k - 1] + (v[k] - v[k - 1]) * w;
    }
  return v[n - 1];
}
// The blend's abscissa: the closeness c = e0^2 / (e0^2 + |e|^2) of the measured squared error
// e2 = |e|^2 [m^2] at the scale e0 [m]; 1 at the target, 1/2 at |e| = e0, towards 0 far away.
template <class S>
S closeness(const S& e2, double e0) {
  return S(e0 * e0) / (e2 + e0 * e0);
}
}  // namespace formulas

// The blend's knots on the closeness: far (0) and near (1).
inline std::vector<double> blend_knots() { return {0.0, 1.0}; }
// The name of a scheduled gain's k-th value (from 0) of K: "kp[2]" (knots from 1), or "kp[far]",
// "kp[near]" (the blend).
inline std::string schedule_value_name(std::string_view gain, int k, ScheduleDriver by) {
  return by == ScheduleDriver::Error ? fmt::format("{}[{}]", gain, k == 0 ? "far" : "near")
                                     : fmt::format("{}[{}]", gain, k + 1);
}

// [controller.schedule]: the family, its knots (time) or error scale (error), and the values of the
// scheduled gains of the configured controller (controller.kind).
struct ScheduleOptions {
  static constexpr int kMaxKnots = 64;
  ScheduleDriver driven_by = ScheduleDriver::Time;
  std::optional<std::vector<double>> knots;  // [s] since the start (time); absent: no schedule
  std::optional<double> error_scale;         // e0 [m] (error)
  std::optional<std::vector<double>> gamma;  // [N], one per knot (time), or far and near (error)
  std::optional<std::vector<double>> kp;     // [N/m], likewise
  std::optional<std::vector<double>> kv;     // [N s/m], likewise

  bool by_error() const { return driven_by == ScheduleDriver::Error; }
  bool active() const { return knots.has_value() || by_error(); }
  template <class A>
  void describe(A& a);
  // The rules that tie the fields together and to the controller (kind, gains, camera); throws
  // InputError naming controller.schedule.<key>.
  void validate(ControllerKind kind, const Gains& gains, double camera_rate) const;
};

// A schedule resolved for the closed loop: its abscissa's knots (the times, or {0, 1}: far and near
// for the blend) and, per scheduled gain, its values (empty: the gain is constant). The feedforward's
// values are gamma_k / gamma, the scale of v_d.
struct Schedule {
  ScheduleDriver driven_by = ScheduleDriver::Time;
  std::vector<double> t;
  double error_scale = 0;  // e0 [m] of the blend
  std::vector<double> ff_scale, kp, kv;

  bool by_error() const { return driven_by == ScheduleDriver::Error; }
  int knots() const { return static_cast<int>(t.size()); }
  // The abscissa at time `time` with the measured squared error e2 [m^2]: the time, or the closeness.
  double abscissa(double time, double e2) const { return by_error() ? formulas::closeness(e2, error_scale) : time; }
  // u_f / v_d [1] at the abscissa x.
  double feedforward_scale(double x) const {
    return ff_scale.empty() ? 1.0 : formulas::schedule_value(t.data(), ff_scale.data(), knots(), x);
  }
  // Kp, Kv at the abscissa x: the scheduled value on both axes, or the controller's own.
  Vec2 kp_at(double x, const Vec2& fixed) const { return at(kp, x, fixed); }
  Vec2 kv_at(double x, const Vec2& fixed) const { return at(kv, x, fixed); }

 private:
  Vec2 at(const std::vector<double>& v, double x, const Vec2& fixed) const {
    return v.empty() ? fixed : Vec2::Constant(formulas::schedule_value(t.data(), v.data(), knots(), x));
  }
};

template <class A>
void ScheduleOptions::describe(A& a) {
  a.choice("driven_by", driven_by,
           {"",
            {},
            "\"time\" (piecewise linear in the time since the start, on the knots) or \"error\" (a blend of "
            "the two values far and near by the measured error: g_near + (g_far - g_near) |e|^2 / (|e|^2 + "
            "error_scale^2))"});
  a.optional_numbers("knots", knots,
                     Doc("s", non_negative(),
                         "driven_by = \"time\": times since the start at which the scheduled gains take the values "
                         "below, increasing; piecewise linear between them, constant after the last; one knot = "
                         "constant gains")
                         .with_example("[0.0, 0.5, 1.5]"));
  a.optional_number("error_scale", error_scale,
                    Doc("m", open_closed(0, 1),
                        "driven_by = \"error\": e0, the measured error |x(t - T) - x_d| at which the gains are "
                        "halfway between far and near")
                        .with_example("0.05"));
  a.optional_numbers("gamma", gamma,
                     Doc("N", open_closed(0, kMaxForce),
                         "gamma at each knot (time) or far and near (error): k_e = gamma [1..1] (13), the last the "
                         "controller's gamma; default: the controller's gamma throughout")
                         .with_example("[350.0, 250.0, 200.0]"));
  a.optional_numbers("kp", kp,
                     Doc("N/m", open_closed(0, kMaxKp),
                         "kp at each knot (time) or far and near (error): Kp = kp I (16), the last the "
                         "controller's kp; default: the controller's Kp throughout")
                         .with_example("[4.0, 8.0, 12.0]"));
  a.optional_numbers("kv", kv,
                     Doc("N s/m", open_closed(0, kMaxKv),
                         "kv at each knot (time) or far and near (error): Kv = kv I (16), the last the "
                         "controller's kv; default: the controller's Kv throughout")
                         .with_example("[1.0, 2.0, 2.5]"));
}

// The schedule of `options` for the controller with gains `gains` (validated): nothing when no
// schedule is configured or it has one knot (constant gains, which are the controller's own).
std::optional<Schedule> resolve_schedule(const ScheduleOptions& options, const Gains& gains);

}  // namespace mskstab::control

MSKSTAB_ENUM_NAMES(mskstab::control::ScheduleDriver, {mskstab::control::ScheduleDriver::Time, "time"},
                   {mskstab::control::ScheduleDriver::Error, "error"});
