#include "mskstab/control/schedule.hpp"

#include <tuple>

#include <fmt/ranges.h>

#include "mskstab/control/controller.hpp"
#include "mskstab/error.hpp"

namespace mskstab::control {

namespace {

struct Scheduled {
  const char* key;
  const std::optional<std::vector<double>>* values;
};

}  // namespace

void ScheduleOptions::validate(ControllerKind kind, const Gains& gains, double camera_rate) const {
  const Scheduled gains_of_schedule[] = {{"gamma", &gamma}, {"kp", &kp}, {"kv", &kv}};
  int n = 0;  // values per gain
  if (by_error()) {
    require_field(!knots, "schedule.knots",
                  " is given with controller.schedule.driven_by = \"error\"; the error blend has two values per gain, "
                  "far and near (e.g. gamma = [100.0, 200.0]), and no knots.");
    require_field(error_scale.has_value(), "schedule.error_scale",
                  " is missing; driven_by = \"error\" blends far and near at the measured error error_scale [m].");
    require_field(has_feedback(kind), "schedule.driven_by",
                  " = \"error\" needs the measured error, and controller.kind = \"{}\" has no camera feedback.",
                  mskstab::to_string(kind));
    require_field(camera_rate <= 0, "schedule.driven_by",
                  " = \"error\" with controller.camera_rate = {} Hz; the error blend runs with the ideal camera "
                  "(camera_rate = 0) only, so far.",
                  camera_rate);
    n = 2;
  } else {
    require_field(!error_scale, "schedule.error_scale",
                  " = {} m is given with controller.schedule.driven_by = \"time\"; it belongs to the error blend "
                  "(driven_by = \"error\").",
                  error_scale.value_or(0.0));
    if (!knots) {
      for (const auto& [key, values] : gains_of_schedule)
        require_field(!*values, fmt::format("schedule.{}", key),
                      " is given without controller.schedule.knots; give the knots (times [s]) its values belong "
                      "to.");
      return;
    }
    const std::vector<double>& t = *knots;
    n = static_cast<int>(t.size());
    require_field(n >= 1 && n <= kMaxKnots, "schedule.knots", " = [{}] has {} knots; it must hold 1 to {}.",
                  fmt::join(t, ", "), n, kMaxKnots);
    for (int k = 1; k < n; ++k)
      require_field(t[k] > t[k - 1], fmt::format("schedule.knots[{}]", k + 1),
                    " = {} s is not after knots[{}] = {} s; the knots must increase.", t[k], k, t[k - 1]);
  }
  bool any = false;
  for (const auto& [key, values] : gains_of_schedule) {
    if (!*values) continue;
    any = true;
    if (by_error())
      require_field((*values)->size() == 2, fmt::format("schedule.{}", key),
                    " has {} values; driven_by = \"error\" takes two, far and near.", (*values)->size());
    else
      require_field(static_cast<int>((*values)->size()) == n, fmt::format("schedule.{}", key),
                    " has {} values for {} knots; give one value per knot.", (*values)->size(), n);
  }
  require_field(any, by_error() ? "schedule.driven_by" : "schedule.knots",
                " schedules no gain; give controller.schedule.gamma, kp or kv.");
  require_field(!gamma || has_feedforward(kind), "schedule.gamma",
                " is given, but controller.kind = \"{}\" has no feedforward.", mskstab::to_string(kind));
  require_field(!gamma || !gains.k_e, "schedule.gamma",
                " schedules k_e = gamma(t) [1..1], and controller.{}.k_e replaces gamma; remove one of them.",
                mskstab::to_string(kind));
  for (const auto& [key, values] : {gains_of_schedule[1], gains_of_schedule[2]}) {
    require_field(!*values || has_feedback(kind), fmt::format("schedule.{}", key),
                  " is given, but controller.kind = \"{}\" has no feedback.", mskstab::to_string(kind));
    require_field(!*values || camera_rate <= 0, fmt::format("schedule.{}", key),
                  " is given with controller.camera_rate = {} Hz; scheduled feedback gains run with the ideal "
                  "camera (camera_rate = 0) only, so far.",
                  camera_rate);
  }
  // After the last knot the gains are the controller's own, which every analysis at the target uses.
  // The blend's near values likewise: they are the gains at the target.
  const std::string kind_key = mskstab::to_string(kind);
  const char* where = by_error() ? "near the target (the second value)" : "after the last knot";
  if (gamma)
    require_field(gamma->back() == gains.gamma, "schedule.gamma",
                  " ends at {} N and controller.{}.gamma = {} N; {} the gains are the controller's: "
                  "end the schedule at {} N or set controller.{}.gamma = {}.",
                  gamma->back(), kind_key, gains.gamma, where, gains.gamma, kind_key, gamma->back());
  for (const auto& [key, values, fixed, unit] :
       {std::tuple{"kp", &kp, gains.kp, "N/m"}, std::tuple{"kv", &kv, gains.kv, "N s/m"}}) {
    if (!*values) continue;
    const double last = (*values)->back();
    require_field(fixed[0] == last && fixed[1] == last, fmt::format("schedule.{}", key),
                  " ends at {} {} and controller.{}.{} = [{}, {}] {}; {} the gains are the controller's: end the "
                  "schedule there or set controller.{}.{} = {}.",
                  last, unit, kind_key, key, fixed[0], fixed[1], unit, where, kind_key, key, last);
  }
}

std::optional<Schedule> resolve_schedule(const ScheduleOptions& o, const Gains& gains) {
  Schedule s;
  if (o.by_error()) {
    s.driven_by = ScheduleDriver::Error;
    s.t = blend_knots();
    s.error_scale = *o.error_scale;
  } else {
    if (!o.knots || o.knots->size() < 2) return std::nullopt;
    s.t = *o.knots;
  }
  if (o.gamma)
    for (double g : *o.gamma) s.ff_scale.push_back(g / gains.gamma);
  if (o.kp) s.kp = *o.kp;
  if (o.kv) s.kv = *o.kv;
  return s;
}

}  // namespace mskstab::control
