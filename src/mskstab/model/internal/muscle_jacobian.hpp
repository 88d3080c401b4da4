#pragma once
// The inline form of model::muscle_jacobian (5), for the simulator's right-hand side and feedback
// history (simulation/, model/arm_model.cpp): the public function is out of line and calls it, so
// both compute the same numbers, bitwise.
#include <cmath>

#include "mskstab/model/muscles.hpp"

namespace mskstab::model::internal {

// q^2 and its gradient for all six muscles from the packed form (model::PackedLines).
struct PackedEval {
  alignas(32) double q2[6], g1[6], g2[6];  // q^2, d(q^2)/dtheta1, d(q^2)/dtheta2
};

inline void eval_packed(const PackedLines& p, const Trig& t, PackedEval& e) {
  for (int i = 0; i < 6; ++i) {
    const double u1 = p.B[0][i] * t.c1 + p.C[0][i] * t.s1, u2 = p.B[1][i] * t.c2 + p.C[1][i] * t.s2;
    const double u12 = p.B[2][i] * t.c12 + p.C[2][i] * t.s12;
    const double d1 = p.C[0][i] * t.c1 - p.B[0][i] * t.s1, d2 = p.C[1][i] * t.c2 - p.B[1][i] * t.s2;
    const double d12 = p.C[2][i] * t.c12 - p.B[2][i] * t.s12;
    e.q2[i] = p.A[i] + u1 + u2 + u12;
    e.g1[i] = d1 + d12;
    e.g2[i] = d2 + d12;
  }
}

// The columns of W for the muscles flagged general, from their MuscleLine (model/muscles.cpp).
void general_jacobian_columns(const MuscleArrangement& muscles, const Trig& t, Mat26& W);

// model::muscle_jacobian: W = -(dq/dtheta)^T (5).
inline Mat26 muscle_jacobian(const MuscleArrangement& muscles, const Trig& t) {
  PackedEval e;
  eval_packed(muscles.packed(), t, e);
  Mat26 W;
  double* w1 = W.data();  // row-major: row 0, then row 1
  double* w2 = W.data() + 6;
  for (int i = 0; i < 6; ++i) {
    const double s = -0.5 / std::sqrt(e.q2[i]);  // (5): W = -(dq/dtheta)^T, dq = d(q^2) / (2 q)
    w1[i] = e.g1[i] * s;
    w2[i] = e.g2[i] * s;
  }
  if (muscles.packed().any_general) general_jacobian_columns(muscles, t, W);
  return W;
}

}  // namespace mskstab::model::internal
