#pragma once
// The closed loop of the paper: the arm (17) driven by alpha = u_f + u_b (11), with u_f = v_d (12)
// and the delayed visual feedback u_b (16), through the tension clamp, tau = W(theta) alpha (6).
// State y = (theta1, theta2, thetadot1, thetadot2).
#include <cmath>

#include "mskstab/control/controller.hpp"
#include "mskstab/model/arm_model.hpp"
#include "mskstab/simulation/history.hpp"

namespace mskstab::simulation {

using ArmState = State<4>;
// u_b (16) of every stored state and its rate: what the delayed loop applies T later.
using FeedbackHistory = History<6>;

// What the loop applies at one instant, for outcome measures and output files.
struct LoopOutputs {
  Vec6 demanded = Vec6::Zero();  // alpha = u_f + u_b before the clamp [N]
  Vec6 applied = Vec6::Zero();   // after the clamp [N]
  bool clamped = false;
};

// An odeint System. Holds references; cheap to copy. Allocates nothing once the histories are
// warmed up.
//
// The delayed feedback u_b(t) = g(y(t - T)) (16), with g the map from a state to its feedback
// tension, is not recomputed from the interpolated state at every stage: the loop stores g and its
// rate dg/dt = Dg(y) y' at every point of the state history (store_point, the integrator's hook)
// and interpolates them by the same cubic Hermite rule, O(h^4) like the state's own interpolant.
// A stage then costs one interpolation instead of kinematics, W and Jhat at the delayed state.
class ClosedLoop {
 public:
  ClosedLoop(const model::ArmModel& model, const control::Controller& controller, const History<4>& history,
             FeedbackHistory& feedback_history)
      : model_(&model), c_(&controller), history_(&history), feedback_history_(&feedback_history) {
    D_ = Vec2(model.arm.D1, model.arm.D2);
  }

  // y' = f(t, y, y(t - T)); records what the loop applies (see last_outputs()).
  void operator()(const ArmState& y, ArmState& dydt, double t) const { evaluate(y, dydt, t, &last_); }
  // What the last evaluation applied: at an accepted point, the point's own (see integrate_dde).
  const LoopOutputs& last_outputs() const { return last_; }

  // At the start of a run (the state history still empty) and at each breakpoint. At the start the
  // feedback history gets its constant part, u_b of the initial history; with a camera, the loop
  // holds the feedback of the newest delayed frame.
  void begin_segment(double t);
  // The integrator's hook after each point (t, y, y') it stores: appends g(y) and its rate to the
  // feedback history. Only for a delayed feedback with the ideal camera.
  void store_point(double t, const ArmState& y, const ArmState& dydt);

  void evaluate(const ArmState& y, ArmState& dydt, double t, LoopOutputs* out) const;

  // The feedback tension u_b (16) at time t, from the delayed (or held camera) signal.
  Vec6 feedback(double t, const ArmState& y) const;

 private:
  bool interpolated_feedback() const { return c_->feedback() && c_->delay > 0 && c_->camera_rate <= 0; }

  const model::ArmModel* model_;
  const control::Controller* c_;
  const History<4>* history_;
  FeedbackHistory* feedback_history_;
  Vec2 D_;
  Vec6 held_u_b_ = Vec6::Zero();  // camera model: u_b of the current frame
  mutable LoopOutputs last_;
};

// u_b (16) of a state: -Jhat(theta) {Kp (x - x_d) + Kv xdot}; and the same with its rate along
// y' = dydt (from the rates of W, J, x and xdot).
Vec6 feedback_of_state(const model::ArmModel& model, const control::Controller& c, const ArmState& y);
void feedback_of_state_and_rate(const model::ArmModel& model, const control::Controller& c, const ArmState& y,
                                const ArmState& dydt, Vec6& u, Vec6& udot);

}  // namespace mskstab::simulation
