#include "mskstab/stability/linearization.hpp"

#include "mskstab/error.hpp"

namespace mskstab::stability {

LinearDelaySystem linearize(const model::ArmModel& m, const control::Controller& c) {
  LinearDelaySystem s;
  const model::Trig tr(c.theta_d);
  const Mat2 J = model::jacobian(m.arm, tr);
  s.M = model::mass_matrix(m.arm, tr);
  s.D = model::damping_matrix(m.arm);
  const model::Potential P{&m.muscles, c.v_d, model::muscle_lengths(m.muscles, tr)};
  s.K = P.hessian(c.theta_d);  // K_ff: W(theta) v_d = -grad P, linearised
  s.T = c.delay;
  return with_gains(s, J, c.kp, c.kv);
}

LinearDelaySystem linearize(const model::PlanarArm& arm, const control::ChainController& c) {
  require(arm.joints() == 2,
          "Invalid arm: \"{}\" has {} joints; the certified roots and delay margins take two-joint arms only so far "
          "(the characteristic function det(s^2 M + s D + K + e^(-sT) (s Bv + Bp)) is written for 2 x 2).",
          arm.name, arm.joints());
  const model::Frames<double> f = model::frames(arm.chain, c.theta_d);
  LinearDelaySystem s;
  s.M = model::mass_matrix(arm.chain, f);
  s.D = model::damping_matrix(arm.chain);
  s.K = model::feedforward_stiffness(arm, c.theta_d, c.v_d);  // K_ff: W(theta) v_d = -grad P, linearised
  s.T = c.delay;
  return with_gains(s, model::jacobian(arm.chain, f), c.kp, c.kv);
}

LinearDelaySystem with_gains(const LinearDelaySystem& base, const Mat2& J, const Vec2& kp, const Vec2& kv) {
  LinearDelaySystem s = base;
  s.Bv = J.transpose() * kv.asDiagonal() * J;  // W_d Jhat_d Kv J = J^T Kv J
  s.Bp = J.transpose() * kp.asDiagonal() * J;
  return s;
}

}  // namespace mskstab::stability
