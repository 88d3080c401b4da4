#include "mskstab/simulation/closed_loop.hpp"

namespace mskstab::simulation {

Vec6 feedback_of_state(const model::ArmModel& m, const control::Controller& c, const ArmState& y) {
  const model::Trig tr(Vec2(y[0], y[1]));
  const Mat2 J = model::jacobian(m.arm, tr);
  const Vec2 f = control::feedback_force(c, model::end_point(m.arm, tr), J * Vec2(y[2], y[3]));
  return control::feedback_tension(model::muscle_jacobian(m.muscles, tr), J, f);
}

void feedback_of_state_and_rate(const model::ArmModel& m, const control::Controller& c, const ArmState& y,
                                const ArmState& dydt, Vec6& u, Vec6& udot) {
  const model::Trig tr(Vec2(y[0], y[1]));
  const Vec2 w(y[2], y[3]), wdot(dydt[2], dydt[3]);
  const Mat2 J = model::jacobian(m.arm, tr), Jdot = model::jacobian_rate(m.arm, tr, w);
  const Vec2 xdot = J * w, xddot = J * wdot + Jdot * w;
  const Vec2 f = control::feedback_force(c, model::end_point(m.arm, tr), xdot);
  const Vec2 fdot = c.kp.cwiseProduct(xdot) + c.kv.cwiseProduct(xddot);  // d/dt of (16)'s Kp (x - x_d) + Kv xdot
  Mat26 W, Wdot;
  model::muscle_jacobian_and_rate(m.muscles, tr, w, W, Wdot);
  control::feedback_tension_and_rate(W, Wdot, J, Jdot, f, fdot, u, udot);
}

void ClosedLoop::begin_segment(double t) {
  if (history_->size() == 0 && interpolated_feedback()) {  // a run starts: u_b before t0 is the rest state's
    State<6> g0;
    Eigen::Map<Vec6>(g0.data()) = feedback_of_state(*model_, *c_, history_->initial());
    feedback_history_->reset(history_->t0(), g0);
  }
  if (!c_->feedback() || c_->camera_rate <= 0) return;
  // Frame j is taken at s_j = j / f_cam and arrives at s_j + T; the newest one arrived by t.
  const double f = c_->camera_rate;
  const double j = std::floor((t - c_->delay) * f + 1e-9);
  ArmState now{}, before{};
  history_->eval(j / f, now);
  history_->eval((j - 1) / f, before);
  const model::Trig tr(Vec2(now[0], now[1]));
  const Mat2 J = model::jacobian(model_->arm, tr);
  const Vec2 x_now = model::end_point(model_->arm, tr);
  const Vec2 x_before = model::end_point(model_->arm, Vec2(before[0], before[1]));
  const Vec2 force = control::feedback_force(*c_, x_now, (x_now - x_before) * f);  // finite difference of frames
  held_u_b_ = control::feedback_tension(model::muscle_jacobian(model_->muscles, tr), J, force);
}

void ClosedLoop::store_point(double t, const ArmState& y, const ArmState& dydt) {
  if (!interpolated_feedback()) return;
  Vec6 u, udot;
  feedback_of_state_and_rate(*model_, *c_, y, dydt, u, udot);
  State<6> g, gdot;
  Eigen::Map<Vec6>(g.data()) = u;
  Eigen::Map<Vec6>(gdot.data()) = udot;
  feedback_history_->push(t, g, gdot);
}

Vec6 ClosedLoop::feedback(double t, const ArmState& y) const {
  if (c_->camera_rate > 0) return held_u_b_;
  if (c_->delay == 0) return feedback_of_state(*model_, *c_, y);
  State<6> u;
  feedback_history_->eval(t - c_->delay, u);
  return Eigen::Map<const Vec6>(u.data());
}

void ClosedLoop::evaluate(const ArmState& y, ArmState& dydt, double t, LoopOutputs* out) const {
  const Vec2 theta(y[0], y[1]), w(y[2], y[3]);
  const model::Trig tr(theta);
  Vec6 alpha = c_->v_d;                         // u_f (12)
  if (c_->feedback()) alpha += feedback(t, y);  // + u_b (16), (11)
  if (out) out->demanded = alpha;
  const bool clamped = control::apply_clamp(*c_, alpha);
  if (out) {
    out->applied = alpha;
    out->clamped = clamped;
  }
  const Vec2 tau = model::muscle_jacobian(model_->muscles, tr) * alpha;                  // (6)
  const Vec2 rhs = tau - model::coriolis_term(model_->arm, tr, w) - D_.cwiseProduct(w);  // (17)
  const Mat2 M = model::mass_matrix(model_->arm, tr);
  const double det = M(0, 0) * M(1, 1) - M(0, 1) * M(1, 0);
  dydt[0] = w[0];
  dydt[1] = w[1];
  dydt[2] = (M(1, 1) * rhs[0] - M(0, 1) * rhs[1]) / det;
  dydt[3] = (M(0, 0) * rhs[1] - M(1, 0) * rhs[0]) / det;
}

}  // namespace mskstab::simulation
