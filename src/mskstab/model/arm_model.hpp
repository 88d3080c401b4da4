#pragma once
// The whole arm: rigid bodies plus muscles, and the muscle-space quantities the paper builds on
// them: W+ (7), Jhat (10), the internal force v_d (8), (12)-(13), and the feedforward potential
// P (14) with its gradient and Hessian.
#include "mskstab/model/arm.hpp"
#include "mskstab/model/muscles.hpp"

namespace mskstab::model {

// Immutable description of an arm (Pinocchio's "Model"): build once, share between threads.
struct ArmModel {
  ArmParameters arm;
  MuscleArrangement muscles;
};

ArmModel paper_model();  // Table I + docs/model.md's default arrangement

// W+ = W^T (W W^T)^-1 (7). Requires W of full row rank.
Mat62 pseudo_inverse(const Mat26& W);
// Jhat = W+ J^T (10): task-space force -> muscle tension.
Mat62 jhat(const Mat26& W, const Mat2& J);
Mat62 jhat(const ArmModel& model, const Vec2& theta);
// Internal force v = (I6 - W+ W) k_e (8), (12) with W = W_d.
Vec6 internal_force(const Mat26& Wd, const Vec6& k_e);
// k_e = gamma [1 ... 1]^T (13).
inline Vec6 uniform_k_e(double gamma) { return Vec6::Constant(gamma); }

// Smallest singular value of W relative to its largest: W loses rank when this is ~0.
double muscle_jacobian_conditioning(const Mat26& W);

// The feedforward potential P(theta) = v_d^T (q(theta) - q_d) (14), for a fixed v_d and q_d.
// Its gradient is -W(theta) v_d (the feedforward torque with the sign reversed) and its Hessian is
// sum_i v_d,i d^2 q_i/dtheta^2, the feedforward stiffness K_ff.
struct Potential {
  const MuscleArrangement* muscles;
  Vec6 v_d;
  Vec6 q_d;

  double value(const Vec2& theta) const;
  Vec2 gradient(const Vec2& theta) const;
  Mat2 hessian(const Vec2& theta) const;
};

// The potential of the internal force for target theta_d and vector k_e.
Potential feedforward_potential(const ArmModel& model, const Vec2& theta_d, const Vec6& k_e);

}  // namespace mskstab::model
