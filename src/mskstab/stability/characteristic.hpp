#pragma once
// The characteristic function of the linearised delay system (spec, "Local exact stability"),
//   f(s) = det Delta(s),   Delta(s) = s^2 M + s D + K + e^{-sT} (s Bv + Bp),
// with what a certified root search needs beside its value: the first two derivatives (Newton),
// a bound on the rounding error of a computed value, and a bound on |f'| over a set (argument
// principle with a proven step), all for the 2 x 2 case in closed form.
#include <complex>

#include "mskstab/stability/linearization.hpp"

namespace mskstab::stability {

using Complex = std::complex<double>;

class CharacteristicFunction {
 public:
  explicit CharacteristicFunction(const LinearDelaySystem& sys);

  const LinearDelaySystem& system() const { return sys_; }

  Complex operator()(Complex s) const;  // det Delta(s)
  // f, f' and f'' at s (f = Delta11 Delta22 - Delta12 Delta21, differentiated entrywise).
  void derivatives(Complex s, Complex& f, Complex& f1, Complex& f2) const;
  void value_and_slope(Complex s, Complex& f, Complex& f1) const;  // f and f' only

  // A bound on |computed f(s) - f(s)| from the rounding of each entry of Delta: 16 units of
  // roundoff relative to the sum of the moduli of its terms, plus the phase error of e^{-sT}
  // (its argument is rounded to within u |s| T), carried through the determinant; generous, and
  // tested against long double.
  double rounding_bound(Complex s) const;
  // A bound on |f'(s)| over every s with |s| <= s_max and Re s >= re_min, from the moduli of the
  // entries: |Delta_ij| <= s_max^2 |M_ij| + s_max |D_ij| + |K_ij| + E (s_max |Bv_ij| + |Bp_ij|) and
  // |Delta_ij'| <= 2 s_max |M_ij| + |D_ij| + E (|Bv_ij| + T (s_max |Bv_ij| + |Bp_ij|)),
  // E = e^{-re_min T}, and the product rule on the 2 x 2 determinant.
  double derivative_bound(double s_max, double re_min) const;
  // The same for |f''|, with |Delta_ij''| <= 2 |M_ij| + E T (2 |Bv_ij| + T (s_max |Bv_ij| + |Bp_ij|)).
  double second_derivative_bound(double s_max, double re_min) const;
  // A bound on the rounding error of a computed f'(s): (32 + 4 |s| T) units of roundoff on the
  // moduli of the terms of f' (as rounding_bound, phase error included).
  double slope_rounding_bound(Complex s) const;

  // |f(s)| relative to the scale of its terms: |det Delta(s)| / ||[|Delta|](s)||_F^2.
  double relative_residual(Complex s) const;

 private:
  // Entrywise moduli bound of Delta at |s| = r with |e^{-sT}| = e.
  Eigen::Array22d entry_bound(double r, double e) const;
  Eigen::Array22d slope_bound(double r, double e) const;  // of |Delta_ij'|
  Eigen::Array22d curve_bound(double r, double e) const;  // of |Delta_ij''|

  LinearDelaySystem sys_;
  Eigen::Array22d aM_, aD_, aK_, aBv_, aBp_;  // entrywise moduli
};

}  // namespace mskstab::stability
