#pragma once
// The closed loop linearised about the target at rest (docs/model.md, "Local exact stability"):
//   M e'' + D e' + K e + Bv e'(t - T) + Bp e(t - T) = 0,   e = theta - theta_d,
// with K = K_ff (Hessian of P at theta_d), Bv = J^T Kv J, Bp = J^T Kp J, all at theta_d.
#include <algorithm>
#include <type_traits>

#include "mskstab/control/controller.hpp"
#include "mskstab/model/arm_model.hpp"
#include "mskstab/model/chain.hpp"
#include "mskstab/model/planar_arm.hpp"

namespace mskstab::stability {

// The system's matrices: 2 x 2 for the paper's arm (N = 2, fixed size), n x n for a chain of n
// joints (N = Eigen::Dynamic, at most model::kMaxJoints: no allocation).
template <int N>
using DelayMatrix = std::conditional_t<N == 2, Mat2, model::JointMatrix<double>>;

template <int N>
struct LinearDelaySystemOf {
  using Matrix = DelayMatrix<N>;
  Matrix M = Matrix::Identity(N == 2 ? 2 : 0, N == 2 ? 2 : 0);
  Matrix D = Matrix::Zero(M.rows(), M.cols());
  Matrix K = Matrix::Zero(M.rows(), M.cols());
  Matrix Bv = Matrix::Zero(M.rows(), M.cols());
  Matrix Bp = Matrix::Zero(M.rows(), M.cols());
  double T = 0.0;  // [s]
  // The rank of the delayed part s Bv + Bp by construction, when it is known to be below n: an arm's
  // Bv = J^T Kv J and Bp = J^T Kp J have rank 2 (J is 2 x n), so every minor of order 3 and more of
  // s Bv + Bp is zero in exact arithmetic (and of the order of rounding in the computed matrices).
  // The delay scan then takes det(P + z Q) as a polynomial of this degree in z (delay_margins.cpp);
  // 0: not known, the full n. Not used by the roots at one delay.
  int delayed_rank = 0;
  int joints() const { return static_cast<int>(M.rows()); }
  // The degree in z of det(P + z Q): delayed_rank when known, else n.
  int delayed_degree() const { return delayed_rank > 0 ? std::min(delayed_rank, joints()) : joints(); }
};
// Throws InputError unless the system has 1 to model::kMaxJoints joints and every matrix is n x n
// (the fixed size always has).
template <int N>
void require_sized(const LinearDelaySystemOf<N>& sys);

// Two joints, fixed size: what the paper's arm, its charts, the tuner and the basin's proof use.
using LinearDelaySystem = LinearDelaySystemOf<2>;
// Any number of joints (1 to model::kMaxJoints): the roots and delay margins of another arm.
using LinearDelaySystemX = LinearDelaySystemOf<Eigen::Dynamic>;

// The same system with the other size (n = 2 both ways; to the fixed size throws InputError
// for n != 2).
LinearDelaySystemX to_dynamic(const LinearDelaySystem& sys);
LinearDelaySystem to_fixed(const LinearDelaySystemX& sys);

// The linearisation for a resolved controller (K_ff from its v_d; zero for FB; Bv = Bp = 0 for FF).
LinearDelaySystem linearize(const model::ArmModel& model, const control::Controller& controller);

// The same for an arm other than the paper's (model/planar_arm.hpp), n joints, with the chain's M,
// D, J (2 x n) and K_ff = sum_i v_d,i d^2 q_i / dtheta^2 at theta_d; Bv = J^T Kv J and Bp = J^T Kp J
// have rank 2 at most, so for n > 2 the task-space feedback leaves the null space of J to K_ff.
LinearDelaySystemX linearize(const model::PlanarArm& arm, const control::ChainController& controller);

// The same system with other diagonal gains (the map from gains to Bv, Bp is linear).
LinearDelaySystem with_gains(const LinearDelaySystem& base, const Mat2& J, const Vec2& kp, const Vec2& kv);
// ... for n joints, J the 2 x n Jacobian of the end point at the target.
LinearDelaySystemX with_gains(const LinearDelaySystemX& base, const model::PointJacobian<double>& J, const Vec2& kp,
                              const Vec2& kv);

}  // namespace mskstab::stability
