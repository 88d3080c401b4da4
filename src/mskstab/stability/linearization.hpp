#pragma once
// The closed loop linearised about the target at rest (spec, "Local exact stability"):
//   M e'' + D e' + K e + Bv e'(t - T) + Bp e(t - T) = 0,   e = theta - theta_d,
// with K = K_ff (Hessian of P at theta_d), Bv = J^T Kv J, Bp = J^T Kp J, all at theta_d.
#include "mskstab/control/controller.hpp"
#include "mskstab/model/arm_model.hpp"

namespace mskstab::stability {

struct LinearDelaySystem {
  Mat2 M = Mat2::Identity();
  Mat2 D = Mat2::Zero();
  Mat2 K = Mat2::Zero();
  Mat2 Bv = Mat2::Zero();
  Mat2 Bp = Mat2::Zero();
  double T = 0.0;  // [s]
};

// The linearisation for a resolved controller (K_ff from its v_d; zero for FB; Bv = Bp = 0 for FF).
LinearDelaySystem linearize(const model::ArmModel& model, const control::Controller& controller);

// The same for an arm other than the paper's (model/planar_arm.hpp), with the chain's M, D, J and
// K_ff = sum_i v_d,i d^2 q_i / dtheta^2 at theta_d. The characteristic function of this module is
// the 2 x 2 one: throws InputError for n != 2 (naming the arm and n).
LinearDelaySystem linearize(const model::PlanarArm& arm, const control::ChainController& controller);

// The same system with other diagonal gains (the map from gains to Bv, Bp is linear).
LinearDelaySystem with_gains(const LinearDelaySystem& base, const Mat2& J, const Vec2& kp, const Vec2& kv);

}  // namespace mskstab::stability
