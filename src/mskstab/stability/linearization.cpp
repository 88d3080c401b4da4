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

LinearDelaySystemX linearize(const model::PlanarArm& arm, const control::ChainController& c) {
  const model::Frames<double> f = model::frames(arm.chain, c.theta_d);
  const model::PointJacobian<double> J = model::jacobian(arm.chain, f);
  LinearDelaySystemX s;
  s.M = model::mass_matrix(arm.chain, f);
  s.D = model::damping_matrix(arm.chain);
  s.K = model::feedforward_stiffness(arm, c.theta_d, c.v_d);  // K_ff: W(theta) v_d = -grad P, linearised
  s.T = c.delay;
  s.Bv = J.transpose() * c.kv.asDiagonal() * J;  // W_d Jhat_d Kv J = J^T Kv J
  s.Bp = J.transpose() * c.kp.asDiagonal() * J;
  s.delayed_rank = std::min(arm.joints(), 2);  // J is 2 x n
  return s;
}

namespace {

template <int To, int From>
LinearDelaySystemOf<To> resized(const LinearDelaySystemOf<From>& y) {
  LinearDelaySystemOf<To> x;
  x.M = y.M;
  x.D = y.D;
  x.K = y.K;
  x.Bv = y.Bv;
  x.Bp = y.Bp;
  x.T = y.T;
  x.delayed_rank = y.delayed_rank;
  return x;
}

}  // namespace

template <int N>
void require_sized(const LinearDelaySystemOf<N>& y) {
  if constexpr (N != 2) {
    const int n = y.joints();
    require(n >= 1 && n <= model::kMaxJoints, "Invalid linear system: {} joints; it takes 1 to {}.", n,
            model::kMaxJoints);
    for (const auto* X : {&y.M, &y.D, &y.K, &y.Bv, &y.Bp})
      require(X->rows() == n && X->cols() == n, "Invalid linear system: a {} x {} matrix beside M of {} x {}.",
              X->rows(), X->cols(), n, n);
  }
}
template void require_sized(const LinearDelaySystem&);
template void require_sized(const LinearDelaySystemX&);

LinearDelaySystemX to_dynamic(const LinearDelaySystem& y) { return resized<Eigen::Dynamic>(y); }

LinearDelaySystem to_fixed(const LinearDelaySystemX& x) {
  require(x.joints() == 2, "Invalid linear system: {} joints where two are needed.", x.joints());
  return resized<2>(x);
}

LinearDelaySystem with_gains(const LinearDelaySystem& base, const Mat2& J, const Vec2& kp, const Vec2& kv) {
  LinearDelaySystem s = base;
  s.Bv = J.transpose() * kv.asDiagonal() * J;  // W_d Jhat_d Kv J = J^T Kv J
  s.Bp = J.transpose() * kp.asDiagonal() * J;
  return s;
}

LinearDelaySystemX with_gains(const LinearDelaySystemX& base, const model::PointJacobian<double>& J, const Vec2& kp,
                              const Vec2& kv) {
  LinearDelaySystemX s = base;  // delayed_rank kept: J^T K J has rank 2 at most
  s.Bv = J.transpose() * kv.asDiagonal() * J;
  s.Bp = J.transpose() * kp.asDiagonal() * J;
  return s;
}

}  // namespace mskstab::stability
