#pragma once
// The arm's half of the closed loop's right-hand side: from the state and the applied tensions
// alpha to y', through tau = W(theta) alpha (6) and M thetaddot = tau - C thetadot - D thetadot (17).
//
// Written once, for a number type D that is either double (ClosedLoop::evaluate, one run) or a
// packed vector of doubles (BatchSimulator, one run per lane), on the muscle formulas of
// model/two_link_formulas.hpp, so that a lane computes exactly what the scalar loop computes: the
// same operations in the same order, each rounded by IEEE arithmetic alone (the library is built
// without -ffast-math and without floating-point contraction). The operation order is the one of
// the Eigen expressions it replaced (W alpha summed as Eigen 3.4 sums a row of six with SSE2
// packets), so that every result stayed bitwise as it was.
#include "mskstab/model/arm_model.hpp"
#include "mskstab/model/two_link_formulas.hpp"

namespace mskstab::simulation {

// The constants of the arm's right-hand side: the packed muscle lines (model::PackedLines) and the
// factors of M and C (17), as numbers of type D. The lanes take them broadcast (broadcast()):
// a double multiplying packed doubles would be broadcast anew at every use.
template <class D>
struct ArmRhsCoefficients {
  D A[6], B[3][6], C[3][6];
  D k, two_k, m22, m11_0, D1, D2;
  D L1, L2;  // for the kinematics (1)-(2) of the lanes' feedback (BatchSimulator)
};

// From one ArmModel. `usable` is false for an arrangement without the packed form.
struct ArmRhsConstants : ArmRhsCoefficients<double> {
  explicit ArmRhsConstants(const model::ArmModel& m) {
    const model::PackedLines& lines = m.muscles.packed();
    usable = !lines.any_general;
    for (int i = 0; i < 6; ++i) {
      A[i] = lines.A[i];
      for (int j = 0; j < 3; ++j) B[j][i] = lines.B[j][i], C[j][i] = lines.C[j][i];
    }
    const model::ArmParameters& a = m.arm;
    k = a.m2 * a.L1 * a.lc2;  // the factor of cos theta2 in M and of sin theta2 in C (17)
    two_k = 2 * k;
    m22 = a.I2 + a.m2 * a.lc2 * a.lc2;
    m11_0 = a.I1 + a.m1 * a.lc1 * a.lc1 + a.I2 + a.m2 * (a.L1 * a.L1 + a.lc2 * a.lc2);
    D1 = a.D1;
    D2 = a.D2;
    L1 = a.L1;
    L2 = a.L2;
  }
  bool usable = false;
};

// Every coefficient in every lane.
template <class V>
ArmRhsCoefficients<V> broadcast(const ArmRhsCoefficients<double>& c) {
  ArmRhsCoefficients<V> v;
  for (int i = 0; i < 6; ++i) {
    v.A[i] = V{} + c.A[i];
    for (int j = 0; j < 3; ++j) v.B[j][i] = V{} + c.B[j][i], v.C[j][i] = V{} + c.C[j][i];
  }
  v.k = V{} + c.k, v.two_k = V{} + c.two_k, v.m22 = V{} + c.m22, v.m11_0 = V{} + c.m11_0;
  v.D1 = V{} + c.D1, v.D2 = V{} + c.D2, v.L1 = V{} + c.L1, v.L2 = V{} + c.L2;
  return v;
}

// thetaddot from (17), given sin and cos theta2 and tau.
template <class D>
[[gnu::always_inline]] inline void joint_acceleration(const ArmRhsCoefficients<D>& p, const D& s2, const D& c2,
                                                      const D& w0, const D& w1, const D& tau0, const D& tau1, D& acc0,
                                                      D& acc1) {
  const D h = p.k * s2;
  const D cor0 = -h * (2 * w0 * w1 + w1 * w1), cor1 = h * w0 * w0;  // C thetadot
  const D r0 = tau0 - cor0 - p.D1 * w0, r1 = tau1 - cor1 - p.D2 * w1;
  const D m12 = p.m22 + p.k * c2, m11 = p.m11_0 + p.two_k * c2;
  const D det = m11 * p.m22 - m12 * m12;
  acc0 = (p.m22 * r0 - m12 * r1) / det;
  acc1 = (m11 * r1 - m12 * r0) / det;
}

// y' of the arm for state y and applied tensions alpha, with s, c = sin, cos of theta1, theta2
// (model::Trig's). Only for the packed form (ArmRhsConstants::usable).
template <class D>
[[gnu::always_inline]] inline void arm_rhs(const ArmRhsCoefficients<D>& p, const D& s1, const D& c1, const D& s2,
                                           const D& c2, const D y[4], const D alpha[6], D dydt[4]) {
  const model::formulas::AngleTrig<D> t(s1, c1, s2, c2);
  D W[2][6], t0[6], t1[6];  // W_ri alpha_i (5), (6)
  model::formulas::packed_muscle_jacobian(p, t, y[2], y[3], W);
  for (int i = 0; i < 6; ++i) t0[i] = W[0][i] * alpha[i], t1[i] = W[1][i] * alpha[i];
  const D tau0 = model::formulas::sum6(t0), tau1 = model::formulas::sum6(t1);
  dydt[0] = y[2];
  dydt[1] = y[3];
  joint_acceleration(p, s2, c2, y[2], y[3], tau0, tau1, dydt[2], dydt[3]);
}

}  // namespace mskstab::simulation
