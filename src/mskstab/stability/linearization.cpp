#include "mskstab/stability/linearization.hpp"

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

LinearDelaySystem with_gains(const LinearDelaySystem& base, const Mat2& J, const Vec2& kp, const Vec2& kv) {
  LinearDelaySystem s = base;
  s.Bv = J.transpose() * kv.asDiagonal() * J;  // W_d Jhat_d Kv J = J^T Kv J
  s.Bp = J.transpose() * kp.asDiagonal() * J;
  return s;
}

}  // namespace mskstab::stability
