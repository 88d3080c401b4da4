#pragma once
// The paper's setup with typed changes, for the tests of the library below io (no configuration
// strings): test::scenario_of({test::controller(Fb), test::dopri5()}).
#include <cmath>
#include <functional>
#include <initializer_list>

#include "mskstab/scenario/setup.hpp"
#include "mskstab/stability/linearization.hpp"

namespace mskstab::test {

using Change = std::function<void(scenario::Setup&)>;
using control::ControllerKind;

inline scenario::Setup setup_of(std::initializer_list<Change> changes = {}) {
  scenario::Setup s = scenario::paper_setup();
  for (const Change& c : changes) c(s);
  return s;
}
inline simulation::Scenario scenario_of(std::initializer_list<Change> changes = {}) {
  return scenario::build_scenario(setup_of(changes));
}
// The linearisation at the target of the changed setup.
inline stability::LinearDelaySystem linearization_of(std::initializer_list<Change> changes = {}) {
  const simulation::Scenario s = scenario_of(changes);
  return stability::linearize(s.model, s.controller);
}

inline Change controller(ControllerKind k) {
  return [k](scenario::Setup& s) { s.set_controller(k); };
}
inline Change delay(double T) {
  return [T](scenario::Setup& s) { s.set_delay(T); };
}
inline Change target(Vec2 x) {
  return [x](scenario::Setup& s) { s.set_target(x); };
}
inline Change start(Vec2 x) {
  return [x](scenario::Setup& s) { s.set_start(x); };
}
inline Change t_final(double t) {
  return [t](scenario::Setup& s) { s.scenario.t_final = t; };
}
inline Change clamp(bool on) {
  return [on](scenario::Setup& s) { s.controller.clamp = on; };
}
inline Change camera_rate(double f) {
  return [f](scenario::Setup& s) { s.controller.camera_rate = f; };
}
inline Change rk4_step(double h) {
  return [h](scenario::Setup& s) { s.solver.step = h; };
}
// dopri5, at the configured tolerance (1e-10) unless one is given.
inline Change dopri5(double tol = 0) {
  return [tol](scenario::Setup& s) {
    s.solver.method = simulation::Method::Dopri5;
    if (tol > 0) s.solver.abs_tol = s.solver.rel_tol = tol;
  };
}
// Kp = kp I, Kv = kv I (and gamma, unless NaN) of controller k.
inline Change gains(ControllerKind k, double kp, double kv, double gamma = std::nan("")) {
  return [=](scenario::Setup& s) {
    control::Gains& g = s.gains(k);
    g.kp = Vec2::Constant(kp);
    g.kv = Vec2::Constant(kv);
    if (!std::isnan(gamma)) g.gamma = gamma;
  };
}
inline Change gamma(ControllerKind k, double value) {
  return [=](scenario::Setup& s) { s.gains(k).gamma = value; };
}

}  // namespace mskstab::test
