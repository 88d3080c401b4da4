#pragma once
// The inline form of model::muscle_jacobian (5), for the simulator's right-hand side and feedback
// history (simulation/, model/arm_model.cpp): the public function is out of line and calls it, so
// both compute the same numbers, bitwise.
#include <cmath>

#include "mskstab/model/muscles.hpp"
#include "mskstab/model/two_link_formulas.hpp"

namespace mskstab::model::internal {

// q^2 and its gradient for all six muscles from the packed form (model::PackedLines).
struct PackedEval {
  alignas(32) double q2[6], g1[6], g2[6];  // q^2, d(q^2)/dtheta1, d(q^2)/dtheta2
};

inline void eval_packed(const PackedLines& p, const Trig& t, PackedEval& e) {
  for (int i = 0; i < 6; ++i) {
    const formulas::PackedTerms<double> u = formulas::packed_terms<double>(p, i, t);
    e.q2[i] = u.q2, e.g1[i] = u.g1, e.g2[i] = u.g2;
  }
}

// The columns of W for the muscles flagged general, from their MuscleLine (model/muscles.cpp).
void general_jacobian_columns(const MuscleArrangement& muscles, const Trig& t, Mat26& W);

// model::muscle_jacobian: W = -(dq/dtheta)^T (5).
inline Mat26 muscle_jacobian(const MuscleArrangement& muscles, const Trig& t) {
  double w[2][6];
  formulas::packed_muscle_jacobian(muscles.packed(), t, 0.0, 0.0, w);
  Mat26 W = Eigen::Map<const Mat26>(&w[0][0]);  // row-major, as w
  if (muscles.packed().any_general) general_jacobian_columns(muscles, t, W);
  return W;
}

}  // namespace mskstab::model::internal
