#pragma once
// The delayed closed loop on any planar arm, (6), (10)-(17), written once for any number type S:
// double for ChainSimulator's runs, Eigen's AutoDiffScalar for the forward sensitivities of
// simulation/sensitivity.hpp, whose derivatives are thus those of the very formulas the simulator
// integrates (and whose values are the simulator's, operation for operation).
#include <Eigen/Cholesky>

#include "mskstab/simulation/chain_simulator.hpp"

namespace mskstab::simulation::internal {

template <class S>
using ChainStateOf = State<kChainStateWidth, S>;  // ChainState's layout, of S

// theta and thetadot of a state.
template <class S>
struct JointsOf {
  model::JointVector<S> theta, w;
  JointsOf(const ChainStateOf<S>& y, int n)
      : theta(Eigen::Map<const model::VecX<S>>(y.data(), n)), w(Eigen::Map<const model::VecX<S>>(y.data() + n, n)) {}
};

// The arm's kinematics at a posture, which the feedback reads: frames, end point x, its Jacobian J
// and the muscle Jacobian W (4), (5).
template <class S>
struct KinematicsOf {
  model::Frames<S> f;
  model::MuscleVector<S> q;
  model::MuscleJacobianMatrix<S> W;
  model::PointJacobian<S> J;
  model::V2<S> x;
  KinematicsOf(const model::PlanarArm& arm, const model::JointVector<S>& theta)
      : f(model::frames(arm.chain, theta)), J(model::jacobian(arm.chain, f)), x(model::end_point(arm.chain, f)) {
    model::muscle_lengths(arm.muscles, f, q, W);  // (4), (5)
  }
};

// The gains at one instant: u_f = ff_scale v_d, ff_scale = gamma(t) / gamma (13); Kp = diag(kp),
// Kv = diag(kv) (16).
template <class S>
struct LoopGains {
  S ff_scale;
  model::V2<S> kp, kv;
};
// The measured squared error |x(y) - x_d|^2 [m^2] of the (delayed) state y, which drives the error
// blend (control/schedule.hpp).
template <class S>
S measured_error2(const model::PlanarArm& arm, const Vec2& x_d, const ChainStateOf<S>& y) {
  const JointsOf<S> j(y, arm.joints());
  return (model::end_point(arm.chain, model::frames(arm.chain, j.theta)) - x_d.cast<S>()).squaredNorm();
}
// A controller's gains at time t with the delayed state yd: its schedule's, or its own.
inline LoopGains<double> gains_at(const model::PlanarArm& arm, const control::ChainController& c, double t,
                                  const ChainStateOf<double>& yd) {
  if (!c.schedule) return {1.0, c.kp, c.kv};
  const control::Schedule& s = *c.schedule;
  const double x = s.by_error() ? s.abscissa(t, measured_error2(arm, c.x_d, yd)) : t;
  return {s.feedforward_scale(x), s.kp_at(x, c.kp), s.kv_at(x, c.kv)};
}

// u_b = -W+ J^T f (10), (16) for the task-space force f.
template <class S>
model::MuscleVector<S> feedback_tension(const KinematicsOf<S>& k, const model::V2<S>& force) {
  const model::JointVector<S> tau = k.J.transpose() * force;
  return -model::pseudo_inverse_times(k.W, tau);
}

// u_b (16) of the (delayed) state y with the gains g: -W+ J^T {Kp (x - x_d) + Kv J thetadot}.
template <class S>
model::MuscleVector<S> feedback_of_state(const model::PlanarArm& arm, const Vec2& x_d, const LoopGains<S>& g,
                                         const ChainStateOf<S>& y) {
  const JointsOf<S> j(y, arm.joints());
  const KinematicsOf<S> k(arm, j.theta);
  const model::V2<S> xdot = k.J * j.w;
  const S kp[2] = {g.kp[0], g.kp[1]}, kv[2] = {g.kv[0], g.kv[1]}, xd[2] = {S(x_d[0]), S(x_d[1])};
  const S x[2] = {k.x[0], k.x[1]}, v[2] = {xdot[0], xdot[1]};
  S force[2];
  control::formulas::feedback_force(kp, kv, xd, x, v, force);  // (16)
  return feedback_tension(k, model::V2<S>(force[0], force[1]));
}

// What the loop applies at one instant: the demand u_f + u_b (11) and the tensions after the clamp.
template <class S>
struct LoopOutputs {
  model::MuscleVector<S> demand, applied;
  bool clamped = false;
};

// y' from y and u_b (null without feedback): alpha = ff_scale v_d + u_b (11), (12), (13) through the
// clamp, tau = W alpha (6), and M thetaddot = tau - C thetadot - D thetadot (17).
template <class S>
void loop_derivative(const model::PlanarArm& arm, const control::ChainController& c, const S& ff_scale,
                     const ChainStateOf<S>& y, const model::MuscleVector<S>* u_b, ChainStateOf<S>& dydt,
                     LoopOutputs<S>& out) {
  const int n = arm.joints();
  const JointsOf<S> j(y, n);
  const model::Frames<S> f = model::frames(arm.chain, j.theta);  // the arm's half needs no J or x
  model::MuscleVector<S> q;
  model::MuscleJacobianMatrix<S> W;
  model::muscle_lengths(arm.muscles, f, q, W);                         // (4), (5)
  model::MuscleVector<S> alpha = c.v_d.template cast<S>() * ff_scale;  // u_f (12), (13)
  if (u_b) alpha += *u_b;                                              // + u_b (16), (11)
  out.demand = alpha;
  out.clamped = control::apply_clamp(c, alpha);
  out.applied = alpha;
  const model::JointVector<S> tau = W * alpha;  // (6)
  const model::JointMatrix<S> M = model::mass_matrix(arm.chain, f);
  model::JointVector<S> r = tau - model::coriolis_term(arm.chain, f, j.w);
  for (int i = 0; i < n; ++i) r[i] -= arm.chain.links[i].viscosity * j.w[i];
  const model::JointVector<S> acc = M.llt().solve(r);  // (17)
  for (S& v : dydt) v = S(0);
  for (int i = 0; i < n; ++i) {
    dydt[i] = j.w[i];
    dydt[n + i] = acc[i];
  }
}

}  // namespace mskstab::simulation::internal
