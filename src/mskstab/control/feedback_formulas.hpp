#pragma once
// The feedback law of the two-link, six-muscle arm, written once for any number type D (as
// model/two_link_formulas.hpp, whose conventions these follow): double for one run and for the
// Eigen functions of control/controller.hpp, which call these; packed doubles for BatchSimulator's
// lanes; Eigen::AutoDiffScalar for exact gradients (gains included: every input is a D). Each is
// the operation order of the Eigen expression it replaced, so that the numbers stayed bitwise as
// they were. W[row][muscle], J[row][column]; B of u_b = a + B thetadot is stored column-major
// after a, as the feedback history holds it: value[0..5] = a, value[6 + 6 c + i] = B(i, c).
#include "mskstab/model/two_link_formulas.hpp"

namespace mskstab::control::formulas {

using model::formulas::sum6;

// Task-space PD force of (16): f = Kp (x - x_d) + Kv xdot.
template <class D>
[[gnu::always_inline]] inline void feedback_force(const D (&kp)[2], const D (&kv)[2], const D (&x_d)[2],
                                                  const D (&x)[2], const D (&xdot)[2], D (&f)[2]) {
  for (int r = 0; r < 2; ++r) f[r] = kp[r] * (x[r] - x_d[r]) + kv[r] * xdot[r];
}

// u_b = -Jhat f (16), Jhat = W^T (W W^T)^-1 J^T (10), written out on W's two rows.
template <class D>
[[gnu::always_inline]] inline void feedback_tension(const D (&W)[2][6], const D (&J)[2][2], const D (&f)[2],
                                                    D (&ub)[6]) {
  D aa[6], ab[6], bb[6];
  for (int i = 0; i < 6; ++i) aa[i] = W[0][i] * W[0][i], ab[i] = W[0][i] * W[1][i], bb[i] = W[1][i] * W[1][i];
  const D a = sum6(aa), b = sum6(ab), c = sum6(bb);                                        // W W^T
  const D tau0 = J[0][0] * f[0] + J[1][0] * f[1], tau1 = J[0][1] * f[0] + J[1][1] * f[1];  // J^T f
  const D inv_det = 1.0 / (a * c - b * b);
  const D y0 = (c * tau0 - b * tau1) * inv_det, y1 = (a * tau1 - b * tau0) * inv_det;  // (W W^T)^-1 J^T f
  for (int i = 0; i < 6; ++i) ub[i] = -(W[0][i] * y0 + W[1][i] * y1);
}

// u_b (16) split by the delayed velocity: u_b = a + B thetadot with a = -Jhat Kp (x - x_d) and
// B = -Jhat Kv J, which depend on theta alone (the feedback history interpolates them and takes
// thetadot from the state's own, checked, interpolant). With their rates along thetadot = w, from
// dJhat/dt = (dW^T - W^T A^-1 dA) A^-1 J^T + W^T A^-1 dJ^T, A = W W^T, dA = dW W^T + W dW^T, and
// xdot = J w.
template <class D>
[[gnu::always_inline]] inline void feedback_split(const D (&W)[2][6], const D (&Wd)[2][6], const D (&J)[2][2],
                                                  const D (&Jd)[2][2], const D (&x_error)[2], const D (&xdot)[2],
                                                  const D (&kp)[2], const D (&kv)[2], D (&value)[18], D (&rate)[18]) {
  D A[2][2], Ad[2][2];
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 2; ++c) {
      D ww[6], dw[6], wd[6];
      for (int i = 0; i < 6; ++i) ww[i] = W[r][i] * W[c][i], dw[i] = Wd[r][i] * W[c][i], wd[i] = W[r][i] * Wd[c][i];
      A[r][c] = sum6(ww);
      Ad[r][c] = sum6(dw) + sum6(wd);
    }
  const D inv_det = 1.0 / (A[0][0] * A[1][1] - A[0][1] * A[1][0]);
  const D Ai[2][2] = {{A[1][1] * inv_det, -A[0][1] * inv_det}, {-A[1][0] * inv_det, A[0][0] * inv_det}};
  D M[2][2], N[2][2], T1[2][2];  // Ainv J^T, Ainv Jdot^T, Ainv Adot
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 2; ++c) {
      M[r][c] = Ai[r][0] * J[c][0] + Ai[r][1] * J[c][1];
      N[r][c] = Ai[r][0] * Jd[c][0] + Ai[r][1] * Jd[c][1];
      T1[r][c] = Ai[r][0] * Ad[0][c] + Ai[r][1] * Ad[1][c];
    }
  const D pp[2] = {kp[0] * x_error[0], kp[1] * x_error[1]};  // Kp (x - x_d)
  const D q[2] = {kp[0] * xdot[0], kp[1] * xdot[1]};
  D KvJ[2][2], KvJd[2][2];
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 2; ++c) KvJ[r][c] = kv[r] * J[r][c], KvJd[r][c] = kv[r] * Jd[r][c];
  for (int i = 0; i < 6; ++i) {
    const D T3[2] = {Wd[0][i] - (W[0][i] * T1[0][0] + W[1][i] * T1[1][0]),
                     Wd[1][i] - (W[0][i] * T1[0][1] + W[1][i] * T1[1][1])};
    D JH[2], JR[2];  // row i of Jhat and of its rate
    for (int c = 0; c < 2; ++c) {
      JH[c] = W[0][i] * M[0][c] + W[1][i] * M[1][c];
      JR[c] = (T3[0] * M[0][c] + T3[1] * M[1][c]) + (W[0][i] * N[0][c] + W[1][i] * N[1][c]);
    }
    value[i] = -JH[0] * pp[0] + -JH[1] * pp[1];
    rate[i] = (-JR[0] * pp[0] + -JR[1] * pp[1]) - (JH[0] * q[0] + JH[1] * q[1]);
    for (int c = 0; c < 2; ++c) {
      value[6 + 6 * c + i] = -JH[0] * KvJ[0][c] + -JH[1] * KvJ[1][c];
      rate[6 + 6 * c + i] = (-JR[0] * KvJ[0][c] + -JR[1] * KvJ[1][c]) - (JH[0] * KvJd[0][c] + JH[1] * KvJd[1][c]);
    }
  }
}

// u_b = a + B thetadot (16) from a split (interpolated or not) and the delayed velocity.
template <class D, class S>
[[gnu::always_inline]] inline void split_feedback(const S& split, const D& w0, const D& w1, D (&ub)[6]) {
  for (int i = 0; i < 6; ++i) ub[i] = split[i] + (split[6 + i] * w0 + split[12 + i] * w1);
}

// One tension clamped to [lo, hi] (control::apply_clamp; lo = -inf, hi = +inf without the clamp).
// A NaN passes unchanged.
template <class D>
[[gnu::always_inline]] inline D clamp(const D& a, const D& lo, const D& hi) {
  const D c = a < lo ? lo : a;
  return c > hi ? hi : c;
}

}  // namespace mskstab::control::formulas
