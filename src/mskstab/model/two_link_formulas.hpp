#pragma once
// The paper's two-link formulas, written once for any number type D: double (the one-run path and
// the public Eigen functions of model/arm.hpp and model/muscles.hpp, which call these), a packed
// vector of doubles (BatchSimulator's lanes, one run per lane) or Eigen's AutoDiffScalar (exact
// gradients). Each is the operation order of the Eigen expression it replaced, so that the numbers
// stayed bitwise as they were; a lane then computes exactly what a run alone computes because it
// runs the same source. The library is built without floating-point contraction (-ffp-contract=off)
// and without -ffast-math, so that every operation rounds alike in every instantiation.
//
// K is the type of the arm's constants (lengths, packed muscle coefficients): double for one run,
// the lanes' broadcast vector for the lanes (a double multiplying packed doubles would be broadcast
// anew at every use).
#include <cmath>
#include <type_traits>

namespace mskstab::model::formulas {

// Whether D is a GCC vector of doubles (the lanes).
template <class D>
constexpr bool is_lane_vector = !std::is_class_v<D> && !std::is_arithmetic_v<D>;

// The square root, lane by lane for packed doubles; by argument-dependent lookup for class types
// (Eigen::AutoDiffScalar).
template <class D>
[[gnu::always_inline]] inline D sqrt_of(const D& x) {
  if constexpr (std::is_arithmetic_v<D>) {
    return std::sqrt(x);
  } else if constexpr (is_lane_vector<D>) {
    D r;
    for (int l = 0; l < int(sizeof(D) / sizeof(double)); ++l) r[l] = std::sqrt(x[l]);
    return r;
  } else {
    using std::sqrt;
    return sqrt(x);
  }
}

// A sum of six terms in the order Eigen 3.4 sums a row of six doubles with SSE2 packets.
template <class D>
[[gnu::always_inline]] inline D sum6(const D (&t)[6]) {
  return (t[0] + (t[2] + t[4])) + (t[1] + (t[3] + t[5]));
}

// Sines and cosines of theta1, theta2 and, by the angle-sum formulas, of theta1 + theta2.
template <class D>
struct AngleTrig {
  D s1, c1, s2, c2, s12, c12;
  [[gnu::always_inline]] AngleTrig(const D& s1, const D& c1, const D& s2, const D& c2)
      : s1(s1), c1(c1), s2(s2), c2(c2), s12(s1 * c2 + c1 * s2), c12(c1 * c2 - s1 * s2) {}
};

// (1): the end point.
template <class K, class D, class T>
[[gnu::always_inline]] inline void end_point(const K& L1, const K& L2, const T& t, D (&x)[2]) {
  x[0] = L1 * t.c1 + L2 * t.c12;
  x[1] = L1 * t.s1 + L2 * t.s12;
}

// (2): xdot = J thetadot, J[row][column].
template <class K, class D, class T>
[[gnu::always_inline]] inline void jacobian(const K& L1, const K& L2, const T& t, D (&J)[2][2]) {
  J[0][0] = -L1 * t.s1 - L2 * t.s12, J[0][1] = -L2 * t.s12;
  J[1][0] = L1 * t.c1 + L2 * t.c12, J[1][1] = L2 * t.c12;
}

// dJ/dt along thetadot = (w0, w1).
template <class K, class D, class T>
[[gnu::always_inline]] inline void jacobian_rate(const K& L1, const K& L2, const T& t, const D& w0, const D& w1,
                                                 D (&Jd)[2][2]) {
  const D w12 = w0 + w1;
  Jd[0][0] = -L1 * t.c1 * w0 - L2 * t.c12 * w12, Jd[0][1] = -L2 * t.c12 * w12;
  Jd[1][0] = -L1 * t.s1 * w0 - L2 * t.s12 * w12, Jd[1][1] = -L2 * t.s12 * w12;
}

// The packed form of muscle i's squared length (model::PackedLines, model/muscles.hpp):
// q^2 = A + sum_phi (B_phi cos phi + C_phi sin phi) over phi = theta1, theta2, theta1 + theta2 (4),
// and its derivatives. P holds A[6], B[3][6], C[3][6] of type K.
template <class D>
struct PackedTerms {
  D u1, u2, u12;  // B_phi cos phi + C_phi sin phi
  D q2, g1, g2;   // q^2, d(q^2)/dtheta1, d(q^2)/dtheta2
};
template <class D, class P, class T>
[[gnu::always_inline]] inline PackedTerms<D> packed_terms(const P& p, int i, const T& t) {
  PackedTerms<D> e;
  e.u1 = p.B[0][i] * t.c1 + p.C[0][i] * t.s1, e.u2 = p.B[1][i] * t.c2 + p.C[1][i] * t.s2;
  e.u12 = p.B[2][i] * t.c12 + p.C[2][i] * t.s12;
  const D d1 = p.C[0][i] * t.c1 - p.B[0][i] * t.s1, d2 = p.C[1][i] * t.c2 - p.B[1][i] * t.s2;
  const D d12 = p.C[2][i] * t.c12 - p.B[2][i] * t.s12;
  e.q2 = p.A[i] + e.u1 + e.u2 + e.u12;
  e.g1 = d1 + d12;
  e.g2 = d2 + d12;
  return e;
}

// W = -(dq/dtheta)^T (5) of muscle i from its packed terms, dq = d(q^2) / (2 q); W[row][muscle].
// With Wd, also dW/dt along thetadot = (w0, w1).
template <class D, class P, class T>
[[gnu::always_inline]] inline void packed_muscle_jacobian_column(const P& p, int i, const T& t, const D& w0,
                                                                 const D& w1, D (&W)[2][6], D (*Wd)[6]) {
  const PackedTerms<D> e = packed_terms<D>(p, i, t);
  const D s = -0.5 / sqrt_of(e.q2);
  W[0][i] = e.g1 * s;
  W[1][i] = e.g2 * s;
  if (!Wd) return;
  const D Q1dot = -(e.u1 + e.u12) * w0 - e.u12 * w1, Q2dot = -e.u12 * w0 - (e.u2 + e.u12) * w1;
  const D Qdot_over_2Q = (e.g1 * w0 + e.g2 * w1) * (2.0 * s * s);  // 1 / (2 q^2) = 2 s^2
  Wd[0][i] = (Q1dot - e.g1 * Qdot_over_2Q) * s;
  Wd[1][i] = (Q2dot - e.g2 * Qdot_over_2Q) * s;
}

// All six columns; Wd null: W alone.
template <class D, class P, class T>
[[gnu::always_inline]] inline void packed_muscle_jacobian(const P& p, const T& t, const D& w0, const D& w1,
                                                          D (&W)[2][6], D (*Wd)[6] = nullptr) {
  for (int i = 0; i < 6; ++i) packed_muscle_jacobian_column(p, i, t, w0, w1, W, Wd);
}

}  // namespace mskstab::model::formulas
