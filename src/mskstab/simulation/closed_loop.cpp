#include "mskstab/simulation/internal/closed_loop.hpp"

#include "mskstab/model/internal/muscle_jacobian.hpp"
#include "mskstab/model/internal/trig.hpp"

namespace mskstab::simulation {

Vec6 feedback_of_state(const model::ArmModel& m, const control::Controller& c, const ArmState& y) {
  return feedback_of_state(m, c, c.kp, c.kv, y);
}

Vec6 feedback_of_state(const model::ArmModel& m, const control::Controller& c, const Vec2& kp, const Vec2& kv,
                       const ArmState& y) {
  const model::Trig tr = model::internal::trig(Vec2(y[0], y[1]));
  const Mat2 J = model::jacobian(m.arm, tr);
  const Vec2 f = control::feedback_force(kp, kv, c.x_d, model::end_point(m.arm, tr), J * Vec2(y[2], y[3]));
  return control::feedback_tension(model::internal::muscle_jacobian(m.muscles, tr), J, f);
}

namespace {
// u_b = a + B thetadot (16) from a feedback-history entry f and the state y.
Vec6 split_feedback(const State<kFeedbackHistoryWidth>& f, const ArmState& y) {
  double ub[6];
  control::formulas::split_feedback(f, y[2], y[3], ub);
  return Eigen::Map<const Vec6>(ub);
}
}  // namespace

void feedback_history_entry(const model::ArmModel& m, const control::Controller& c, const ArmState& y,
                            State<kFeedbackHistoryWidth>& value, State<kFeedbackHistoryWidth>& rate) {
  const model::Trig tr = model::internal::trig(Vec2(y[0], y[1]));
  const Vec2 w(y[2], y[3]);
  const Mat2 J = model::jacobian(m.arm, tr), Jdot = model::jacobian_rate(m.arm, tr, w);
  Mat26 W, Wdot;
  model::muscle_jacobian_and_rate(m.muscles, tr, w, W, Wdot);
  const control::FeedbackSplit f =
      control::feedback_split(W, Wdot, J, Jdot, model::end_point(m.arm, tr) - c.x_d, J * w, c.kp, c.kv);
  Eigen::Map<Vec6>(value.data()) = f.a;
  Eigen::Map<Mat62>(value.data() + 6) = f.B;
  Eigen::Map<Vec6>(rate.data()) = f.a_rate;
  Eigen::Map<Mat62>(rate.data() + 6) = f.B_rate;
}

void ClosedLoop::begin_segment(double t) {
  if (history_->size() == 0 && interpolated_feedback()) {  // a run starts: before t0, the initial history's
    State<kFeedbackHistoryWidth> value, rate;
    feedback_history_entry(*model_, *c_, history_->initial(), value, rate);
    feedback_history_->reset(history_->t0(), value);
  }
  if (!c_->feedback() || c_->camera_rate <= 0) return;
  // Frame j is taken at s_j = j / f_cam and arrives at s_j + T; the newest one arrived by t.
  const double f = c_->camera_rate;
  const double j = std::floor((t - c_->delay) * f + 1e-9);
  ArmState now{}, before{};
  history_->eval(j / f, now);
  history_->eval((j - 1) / f, before);
  const model::Trig tr = model::internal::trig(Vec2(now[0], now[1]));
  const Mat2 J = model::jacobian(model_->arm, tr);
  const Vec2 x_now = model::end_point(model_->arm, tr);
  const Vec2 x_before = model::end_point(model_->arm, Vec2(before[0], before[1]));
  const Vec2 force = control::feedback_force(*c_, x_now, (x_now - x_before) * f);  // finite difference of frames
  held_u_b_ = control::feedback_tension(model::internal::muscle_jacobian(model_->muscles, tr), J, force);
}

bool ClosedLoop::takes_point() const {
  return interpolated_feedback() &&
         !(feedback_history_->size() > 0 && feedback_history_->points().back().t >= needed_until_);
}

void ClosedLoop::store_point(double t, const ArmState& y, const ArmState&) {
  if (!takes_point()) return;
  FeedbackPoint point{t, {}, {}};
  feedback_history_entry(*model_, *c_, y, point.y, point.f);
  store_entry(point, false);
}

void ClosedLoop::store_entry(const FeedbackPoint& point, bool midpoint_within_tolerance) {
  const auto& p = history_->points();
  const std::size_t n = p.size();
  if (!midpoint_within_tolerance && std::isfinite(rel_tol_) && n >= 2 && p[n - 2].t < point.t &&
      feedback_history_->size() > 0) {
    const FeedbackPoint last = feedback_history_->points().back();  // a copy: refine() appends
    refine(p[n - 2], p[n - 1], last, point, 0);
  }
  feedback_history_->push(point.t, point.y, point.f);
}

void ClosedLoop::refine(const HistoryPoint<4>& ya, const HistoryPoint<4>& yb, const FeedbackPoint& a,
                        const FeedbackPoint& b, int depth) {
  constexpr int kMaxDepth = 8;  // 256 pieces per step at most
  const double t_mid = 0.5 * (a.t + b.t);
  ArmState y;
  History<4>::hermite(ya, yb, t_mid, y);
  State<kFeedbackHistoryWidth> f;
  FeedbackHistory::hermite(a, b, t_mid, f);
  const Vec6 exact = feedback_of_state(*model_, *c_, y);
  const Vec6 interpolated = split_feedback(f, y);
  if (depth >= kMaxDepth ||
      (interpolated - exact).cwiseAbs().maxCoeff() <= abs_tol_ + rel_tol_ * exact.cwiseAbs().maxCoeff())
    return;
  FeedbackPoint mid{t_mid, {}, {}};
  feedback_history_entry(*model_, *c_, y, mid.y, mid.f);
  refine(ya, yb, a, mid, depth + 1);
  feedback_history_->push(mid.t, mid.y, mid.f);
  refine(ya, yb, mid, b, depth + 1);
}

Vec6 ClosedLoop::feedback(double t, const ArmState& y) const {
  if (c_->camera_rate > 0) return held_u_b_;
  if (c_->delay == 0) return feedback_of_state(*model_, *c_, y);
  const double td = t - c_->delay;
  ArmState yd;
  State<kFeedbackHistoryWidth> f;
  history_->eval(td, yd);
  feedback_history_->eval(td, f);
  return split_feedback(f, yd);
}

Vec6 ClosedLoop::tension(double t, const ArmState& y, LoopOutputs* out) const {
  Vec6 alpha = c_->v_d;  // u_f (12)
  if (!c_->schedule) {
    if (c_->feedback()) alpha += feedback(t, y);  // + u_b (16), (11)
  } else if (!c_->feedback() || c_->camera_rate > 0) {
    alpha *= c_->schedule->feedforward_scale(t);  // gamma(t) / gamma (13): a time schedule
    if (c_->feedback()) alpha += held_u_b_;
  } else {
    // The gains of the present time (or of the measured error) on the delayed state, recomputed at
    // every stage: u_f = v_d gamma(.) / gamma (13), u_b (16) with Kp(.), Kv(.).
    const control::Schedule& s = *c_->schedule;
    ArmState yd = y;
    if (c_->delay > 0) history_->eval(t - c_->delay, yd);
    const double e2 = s.by_error() ? (model::end_point(model_->arm, Vec2(yd[0], yd[1])) - c_->x_d).squaredNorm() : 0.0;
    const double x = s.abscissa(t, e2);
    alpha *= s.feedforward_scale(x);
    alpha += feedback_of_state(*model_, *c_, s.kp_at(x, c_->kp), s.kv_at(x, c_->kv), yd);
  }
  if (out) out->demanded = alpha;
  const bool clamped = control::apply_clamp(*c_, alpha);
  if (out) {
    out->applied = alpha;
    out->clamped = clamped;
  }
  return alpha;
}

void ClosedLoop::evaluate(const ArmState& y, ArmState& dydt, double t, LoopOutputs* out) const {
  const model::Trig tr = model::internal::trig(Vec2(y[0], y[1]));
  const Vec6 alpha = tension(t, y, out);
  if (rhs_.usable) {
    arm_rhs<double>(rhs_, tr.s1, tr.c1, tr.s2, tr.c2, y.data(), alpha.data(), dydt.data());  // (6), (17)
    return;
  }
  const Vec2 tau = model::internal::muscle_jacobian(model_->muscles, tr) * alpha;  // (6)
  dydt[0] = y[2];
  dydt[1] = y[3];
  joint_acceleration(rhs_, tr.s2, tr.c2, y[2], y[3], tau[0], tau[1], dydt[2], dydt[3]);  // (17)
}

}  // namespace mskstab::simulation
