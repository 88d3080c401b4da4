#include "mskstab/control/controller.hpp"

#include <cmath>

#include <fmt/ranges.h>

#include "mskstab/error.hpp"

namespace mskstab::control {

ControllerKind parse_controller(const std::string& name, const std::string& field) {
  if (name == "fbff") return ControllerKind::FbFf;
  if (name == "ff") return ControllerKind::Ff;
  if (name == "fb") return ControllerKind::Fb;
  throw InputError(fmt::format("Invalid controller: {} = \"{}\"; it must be \"fbff\", \"ff\" or \"fb\".", field, name));
}

std::string to_string(ControllerKind kind) {
  switch (kind) {
    case ControllerKind::FbFf: return "fbff";
    case ControllerKind::Ff: return "ff";
    case ControllerKind::Fb: return "fb";
  }
  return "?";
}

const Gains& ControllerOptions::gains_of(ControllerKind k) const {
  switch (k) {
    case ControllerKind::FbFf: return fbff;
    case ControllerKind::Ff: return ff;
    case ControllerKind::Fb: return fb;
  }
  return fbff;
}

namespace {

void validate_gains(const Gains& g, ControllerKind kind) {
  const std::string table = "controller." + to_string(kind);
  if (has_feedback(kind)) {
    for (int i = 0; i < 2; ++i) {
      require(std::isfinite(g.kp[i]) && g.kp[i] > 0,
              "Invalid controller: {}.Kp[{}] = {} N/m; Kp must be positive definite (every diagonal entry > 0).",
              table, i + 1, g.kp[i]);
      require(std::isfinite(g.kv[i]) && g.kv[i] > 0,
              "Invalid controller: {}.Kv[{}] = {} N s/m; Kv must be positive definite (every diagonal entry > 0).",
              table, i + 1, g.kv[i]);
    }
  }
  if (has_feedforward(kind)) {
    if (g.k_e) {
      for (int i = 0; i < 6; ++i)
        require(std::isfinite((*g.k_e)[i]), "Invalid controller: {}.k_e[{}] = {} N; it must be finite.", table, i + 1,
                (*g.k_e)[i]);
    } else {
      require(std::isfinite(g.gamma) && g.gamma > 0, "Invalid controller: {}.gamma = {} N; it must be > 0.", table,
              g.gamma);
    }
  }
}

}  // namespace

void ControllerOptions::validate() const {
  validate_gains(fbff, ControllerKind::FbFf);
  validate_gains(ff, ControllerKind::Ff);
  validate_gains(fb, ControllerKind::Fb);
  require(std::isfinite(delay) && delay >= 0, "Invalid controller: controller.delay = {} s; it must be >= 0.", delay);
  require(!std::isnan(tension_max) && tension_max > 0,
          "Invalid controller: controller.tension_max = {} N; it must be > 0 (omit it for no upper limit).", tension_max);
  require(std::isfinite(camera_rate) && camera_rate >= 0,
          "Invalid controller: controller.camera_rate = {} Hz; it must be >= 0 (0 = ideal camera).", camera_rate);
}

Controller make_controller(const model::ArmModel& model, const ControllerOptions& o, const Vec2& x_d,
                           model::Branch branch) {
  o.validate();
  Controller c;
  c.kind = o.kind;
  c.x_d = x_d;
  c.theta_d = model::inverse_kinematics(model.arm, x_d, branch, "scenario.x_d");
  c.delay = o.delay;
  c.clamp = o.clamp;
  c.tension_max = o.tension_max;
  c.camera_rate = o.camera_rate;
  const Gains& g = o.gains();
  const Mat26 Wd = model::muscle_jacobian(model.muscles, c.theta_d);
  const double cond = model::muscle_jacobian_conditioning(Wd);
  require(cond > 1e-8,
          "Invalid muscles: arrangement \"{}\" has W of rank < 2 at the target theta_d = ({:.6g}, {:.6g}) rad "
          "(singular-value ratio {:.3g}); W must have full row rank.",
          model.muscles.name, c.theta_d[0], c.theta_d[1], cond);
  if (has_feedback(o.kind)) {
    c.kp = g.kp;
    c.kv = g.kv;
  }
  if (has_feedforward(o.kind)) {
    c.v_d = model::internal_force(Wd, g.feedforward_vector());  // (12)
    const std::string key = "controller." + to_string(o.kind) + (g.k_e ? ".k_e" : ".gamma");
    for (int i = 0; i < 6; ++i)
      require(c.v_d[i] > 0,
              "Invalid controller: {} gives v_d[{}] = {:.6g} N at the target; the internal force v_d must be > 0 "
              "in every muscle (v_d = [{:.6g}]).",
              key, i + 1, c.v_d[i], fmt::join(c.v_d, ", "));
  }
  return c;
}

}  // namespace mskstab::control
