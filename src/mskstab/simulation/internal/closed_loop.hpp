#pragma once
// The closed loop of the paper: the arm (17) driven by alpha = u_f + u_b (11), with u_f = v_d (12)
// and the delayed visual feedback u_b (16), through the tension clamp, tau = W(theta) alpha (6).
// State y = (theta1, theta2, thetadot1, thetadot2).
#include <cmath>
#include <limits>

#include "mskstab/control/controller.hpp"
#include "mskstab/model/arm_model.hpp"
#include "mskstab/simulation/history.hpp"
#include "mskstab/simulation/internal/arm_rhs.hpp"
#include "mskstab/simulation/simulator.hpp"

namespace mskstab::simulation {

// What the loop applies at one instant, for outcome measures and output files.
struct LoopOutputs {
  Vec6 demanded = Vec6::Zero();  // alpha = u_f + u_b before the clamp [N]
  Vec6 applied = Vec6::Zero();   // after the clamp [N]
  bool clamped = false;
};

// An odeint System. Holds references and the arm's constants (internal/arm_rhs.hpp). Allocates nothing once the histories are
// warmed up.
//
// The delayed feedback u_b(t) = a(theta_d) + B(theta_d) thetadot_d (16), (theta_d, thetadot_d) =
// y(t - T), with a = -Jhat Kp (x - x_d) and B = -Jhat Kv J, is not recomputed from the interpolated
// state at every stage: the loop stores a and B with their rates at every point of the state
// history (store_point, the integrator's hook) and interpolates them by the same cubic Hermite
// rule; the delayed velocity comes from the state's own interpolant, which the integrator checks.
// The factors' interpolant is checked too (check_feedback_interpolant): at the midpoint of each new
// interval, u_b from it against u_b of the state's interpolant there; where they differ by more
// than the tolerance the interval is halved (the history of a and B gets points of its own), so
// the delayed feedback is as accurate as if it were recomputed from the interpolated state.
// Unchecked, u_b moved by up to 0.18 N where the arm swings fast through a steep Jhat, and runs of
// the paper's map by up to 1.7e-5 m from tight runs. A stage costs two interpolations instead of
// kinematics, W and Jhat at the delayed state.
class ClosedLoop {
 public:
  ClosedLoop(const model::ArmModel& model, const control::Controller& controller, const History<4>& history,
             FeedbackHistory& feedback_history)
      : model_(&model), c_(&controller), history_(&history), feedback_history_(&feedback_history), rhs_(model) {}

  // y' = f(t, y, y(t - T)); records what the loop applies (see last_outputs()).
  void operator()(const ArmState& y, ArmState& dydt, double t) const { evaluate(y, dydt, t, &last_); }
  // What the last evaluation applied: at an accepted point, the point's own (see integrate_dde).
  const LoopOutputs& last_outputs() const { return last_; }

  // At the start of a run (the state history still empty) and at each breakpoint. At the start the
  // feedback history gets its constant part, u_b of the initial history; with a camera, the loop
  // holds the feedback of the newest delayed frame.
  void begin_segment(double t);
  // The integrator's hook after each point (t, y, y') it stores: appends a, B and their rates to
  // the feedback history. Only for a delayed feedback with the ideal camera.
  void store_point(double t, const ArmState& y, const ArmState& dydt);
  using FeedbackPoint = HistoryPoint<kFeedbackHistoryWidth>;
  // store_point in two halves, for a caller that computes the entry itself (BatchSimulator):
  // whether the point at the end of the state history gets an entry, and the entry stored, its
  // interval checked and refined unless the caller found its midpoint within the tolerance (the
  // first check of refine()).
  bool takes_point() const;
  void store_entry(const FeedbackPoint& entry, bool midpoint_within_tolerance);
  // Checks each new interval of the feedback history to |du_b|_inf <= abs_tol + rel_tol |u_b|_inf
  // [N] (dopri5's tolerances; unchecked by default, as for RK4's fixed steps).
  void check_feedback_interpolant(double abs_tol, double rel_tol) {
    abs_tol_ = abs_tol;
    rel_tol_ = rel_tol;
  }
  // The feedback history is read up to t - T for t <= t_final: once it reaches t_final - T it
  // takes no more points (the run's last T seconds are never fed back).
  void feedback_needed_until(double t) { needed_until_ = t; }

  void evaluate(const ArmState& y, ArmState& dydt, double t, LoopOutputs* out) const;
  // The tension applied at (t, y): alpha = u_f + u_b (11) through the clamp; `out` gets the
  // demanded and the applied tensions. The first half of evaluate(); arm_rhs is the second.
  Vec6 tension(double t, const ArmState& y, LoopOutputs* out) const;

  // The feedback tension u_b (16) of the controller's constant gains at time t, from the delayed (or
  // held camera) signal; tension() computes a schedule's.
  Vec6 feedback(double t, const ArmState& y) const;
  // u_b comes from the histories: a delayed feedback with the ideal camera.
  // With a gain schedule u_b is recomputed from the delayed state at every stage instead.
  bool interpolated_feedback() const {
    return c_->feedback() && c_->delay > 0 && c_->camera_rate <= 0 && !c_->schedule;
  }

 private:
  // Checks the feedback interpolant on (a.t, b.t), inside the state's interval (ya, yb), at its
  // midpoint; stores the midpoint and recurses on both halves where it fails.
  void refine(const HistoryPoint<4>& ya, const HistoryPoint<4>& yb, const FeedbackPoint& a, const FeedbackPoint& b,
              int depth);

  const model::ArmModel* model_;
  const control::Controller* c_;
  const History<4>* history_;
  FeedbackHistory* feedback_history_;
  ArmRhsConstants rhs_;
  Vec6 held_u_b_ = Vec6::Zero();  // camera model: u_b of the current frame
  double abs_tol_ = 0, rel_tol_ = std::numeric_limits<double>::infinity();
  double needed_until_ = std::numeric_limits<double>::infinity();
  mutable LoopOutputs last_;
};

// u_b (16) of a state: -Jhat(theta) {Kp (x - x_d) + Kv xdot}; with the gains given (a schedule's).
Vec6 feedback_of_state(const model::ArmModel& model, const control::Controller& c, const ArmState& y);
Vec6 feedback_of_state(const model::ArmModel& model, const control::Controller& c, const Vec2& kp, const Vec2& kv,
                       const ArmState& y);
// The feedback history's entry for a state: a, B and their rates along thetadot (see above).
void feedback_history_entry(const model::ArmModel& model, const control::Controller& c, const ArmState& y,
                            State<kFeedbackHistoryWidth>& value, State<kFeedbackHistoryWidth>& rate);

}  // namespace mskstab::simulation
