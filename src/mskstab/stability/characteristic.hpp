#pragma once
// The characteristic function of the linearised delay system (docs/model.md, "Local exact stability"),
//   f(s) = det Delta(s),   Delta(s) = s^2 M + s D + K + e^{-sT} (s Bv + Bp),
// with what a certified root search needs beside its value: the first two derivatives (Newton),
// a bound on the rounding error of a computed value, and a bound on |f'| over a set (argument
// principle with a proven step): for two joints in closed form, for n joints by Laplace's expansion.
#include <complex>

#include "mskstab/stability/linearization.hpp"

namespace mskstab::stability {

using Complex = std::complex<double>;

// N = 2: the paper's arm and every two-joint arm, in closed form; N = Eigen::Dynamic: n joints
// (1 to 6), by Laplace's expansion (internal/laplace.hpp), whose unsigned form (the permanent of
// the entrywise bounds) gives the bounds below for any n.
template <int N>
class CharacteristicFunctionOf {
 public:
  using System = LinearDelaySystemOf<N>;
  using Bounds = Eigen::Array<double, N, N, 0, N == 2 ? 2 : model::kMaxJoints, N == 2 ? 2 : model::kMaxJoints>;

  explicit CharacteristicFunctionOf(const System& sys);

  const System& system() const { return sys_; }

  Complex operator()(Complex s) const;  // det Delta(s)
  // f, f' and f'' at s (f = Delta11 Delta22 - Delta12 Delta21 for n = 2, differentiated entrywise;
  // for n joints every term of Leibniz's formula, differentiated by the product rule).
  void derivatives(Complex s, Complex& f, Complex& f1, Complex& f2) const;
  void value_and_slope(Complex s, Complex& f, Complex& f1) const;  // f and f' only
  // dF/dT at s: the derivative in the delay (the crossing of a root at s = i w, delay_margins.cpp).
  Complex delay_derivative(Complex s) const;

  // A bound on |computed f(s) - f(s)| from the rounding of each entry of Delta: 16 units of
  // roundoff relative to the sum of the moduli of its terms, plus the phase error of e^{-sT}
  // (its argument is rounded to within u |s| T), carried through the determinant; generous, and
  // tested against long double. For n joints: the permanent of the entry bounds with their errors
  // added, less that without them, plus 8 (n + 1) units of roundoff of the former (the expansion).
  double rounding_bound(Complex s) const;
  // A bound on |f'(s)| over every s with |s| <= s_max and Re s >= re_min, from the moduli of the
  // entries: |Delta_ij| <= s_max^2 |M_ij| + s_max |D_ij| + |K_ij| + E (s_max |Bv_ij| + |Bp_ij|) and
  // |Delta_ij'| <= 2 s_max |M_ij| + |D_ij| + E (|Bv_ij| + T (s_max |Bv_ij| + |Bp_ij|)),
  // E = e^{-re_min T}, and the product rule on the determinant's terms (2 x 2: in closed form;
  // n joints: the unsigned expansion over truncated Taylor series of the bounds).
  double derivative_bound(double s_max, double re_min) const;
  // The same for |f''|, with |Delta_ij''| <= 2 |M_ij| + E T (2 |Bv_ij| + T (s_max |Bv_ij| + |Bp_ij|)).
  double second_derivative_bound(double s_max, double re_min) const;
  // A bound on the rounding error of a computed f'(s): (32 + 4 |s| T) units of roundoff on the
  // moduli of the terms of f' for two joints, (16 n + n^2 + 2 n |s| T) for n (as rounding_bound,
  // phase error included).
  double slope_rounding_bound(Complex s) const;

  // |f(s)| relative to the scale of its terms: |det Delta(s)| / ||[|Delta|](s)||_F^2 for two joints,
  // / perm([|Delta|](s)) (the sum of the moduli of the terms) for n.
  double relative_residual(Complex s) const;

 private:
  // Entrywise moduli bound of Delta at |s| = r with |e^{-sT}| = e.
  Bounds entry_bound(double r, double e) const;
  Bounds slope_bound(double r, double e) const;  // of |Delta_ij'|
  Bounds curve_bound(double r, double e) const;  // of |Delta_ij''|

  System sys_;
  Bounds aM_, aD_, aK_, aBv_, aBp_;  // entrywise moduli
};

using CharacteristicFunction = CharacteristicFunctionOf<2>;
using CharacteristicFunctionX = CharacteristicFunctionOf<Eigen::Dynamic>;

}  // namespace mskstab::stability
