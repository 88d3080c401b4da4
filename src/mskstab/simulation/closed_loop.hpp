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

// What the loop applies at one instant, for outcome measures and output files.
struct LoopOutputs {
  Vec6 demanded = Vec6::Zero();  // alpha = u_f + u_b before the clamp [N]
  Vec6 applied = Vec6::Zero();   // after the clamp [N]
  bool clamped = false;
};

// An odeint System. Holds references; cheap to copy. Allocates nothing.
class ClosedLoop {
 public:
  ClosedLoop(const model::ArmModel& model, const control::Controller& controller, const History<4>& history)
      : model_(&model), c_(&controller), history_(&history) {
    D_ = Vec2(model.arm.D1, model.arm.D2);
  }

  // y' = f(t, y, y(t - T)); records what the loop applies (see last_outputs()).
  void operator()(const ArmState& y, ArmState& dydt, double t) const { evaluate(y, dydt, t, &last_); }
  // What the last evaluation applied: at an accepted point, the point's own (see integrate_dde).
  const LoopOutputs& last_outputs() const { return last_; }

  // Camera model: at each breakpoint, hold the feedback of the newest delayed frame.
  void begin_segment(double t);

  void evaluate(const ArmState& y, ArmState& dydt, double t, LoopOutputs* out) const;

  // The feedback tension u_b (16) at time t, from the delayed (or held camera) signal.
  Vec6 feedback(double t, const ArmState& y) const;

 private:
  const model::ArmModel* model_;
  const control::Controller* c_;
  const History<4>* history_;
  Vec2 D_;
  Vec6 held_u_b_ = Vec6::Zero();  // camera model: u_b of the current frame
  mutable LoopOutputs last_;
  // u_b at the two most recent delayed times: RK4's two mid-step stages, and a step's last stage
  // and the next step's first, ask for the same delayed instant.
  mutable double memo_t_[2] = {std::nan(""), std::nan("")};
  mutable Vec6 memo_u_[2];
  mutable int memo_next_ = 0;
};

}  // namespace mskstab::simulation
