#include "mskstab/simulation/closed_loop.hpp"

namespace mskstab::simulation {

namespace {

// u_b (16) from a delayed configuration and its velocity: -Jhat(theta) {Kp (x - x_d) + Kv xdot}.
Vec6 feedback_from_state(const model::ArmModel& m, const control::Controller& c, const Vec2& theta,
                         const Vec2& thetadot) {
  const model::Trig tr(theta);
  const Mat2 J = model::jacobian(m.arm, tr);
  const Vec2 f = control::feedback_force(c, model::end_point(m.arm, tr), J * thetadot);
  return control::feedback_tension(model::muscle_jacobian(m.muscles, tr), J, f);
}

}  // namespace

void ClosedLoop::begin_segment(double t) {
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

Vec6 ClosedLoop::feedback(double t, const ArmState& y) const {
  if (c_->camera_rate > 0) return held_u_b_;
  if (c_->delay == 0) return feedback_from_state(*model_, *c_, Vec2(y[0], y[1]), Vec2(y[2], y[3]));
  const double td = t - c_->delay;
  for (int i = 0; i < 2; ++i)
    if (std::abs(td - memo_t_[i]) <= 1e-13 * std::max(1.0, std::abs(td))) return memo_u_[i];
  ArmState yd;
  history_->eval(td, yd);
  const int slot = memo_next_;
  memo_next_ ^= 1;
  memo_t_[slot] = td;
  memo_u_[slot] = feedback_from_state(*model_, *c_, Vec2(yd[0], yd[1]), Vec2(yd[2], yd[3]));
  return memo_u_[slot];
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
