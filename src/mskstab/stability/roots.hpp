#pragma once
// Exact local stability of the linearised delay system (spec, "Local exact stability"):
//   det Delta(s) = 0,  Delta(s) = s^2 M + s D + K + e^{-sT} (s Bv + Bp).
// Rightmost roots: eigenvalues of a Chebyshev collocation of the infinitesimal generator of the
// delay system (Breda, Maset, Vermiglio), each polished by Newton's method on det Delta(s) in
// Schroeder's form s <- s - f f' / (f'^2 - f f''), which converges fast for double roots too.
// Delay margins: imaginary-axis crossings s = i w, from det(P(w) + z Q(w)) = 0 with |z| = 1.
#include <complex>
#include <optional>
#include <vector>

#include "mskstab/stability/linearization.hpp"

namespace mskstab::stability {

using Complex = std::complex<double>;

struct RootOptions {
  int collocation_points = 12;  // N: Chebyshev nodes on [-T, 0] (the generator has size 4(N+1)), >= 4
  int count = 8;                // rightmost roots to report (with multiplicity), >= 1
  int newton_iterations = 40;   // per root
  void validate() const;
};

struct Roots {
  std::vector<Complex> roots;      // rightmost first (conjugates both listed)
  std::vector<double> residuals;   // relative residual |det Delta(s)| / |Delta|_scale^2 of each
  double spectral_abscissa = 0.0;  // max Re s over the roots found [1/s]
  int unstable_count = 0;          // roots with Re s > 0, with multiplicity
};

Roots characteristic_roots(const LinearDelaySystem& sys, const RootOptions& options = {});

// det Delta(s) and its relative residual scale, exposed for tests.
Complex characteristic_function(const LinearDelaySystem& sys, Complex s);
double relative_residual(const LinearDelaySystem& sys, Complex s);

// An imaginary-axis crossing: roots +-i omega at delay T.
struct Crossing {
  double delay;  // [s]
  double omega;  // [rad/s]
};

struct DelayMargins {
  bool stable_at_zero = false;          // every root of the undelayed system in Re s < 0
  std::vector<Crossing> crossings;      // every crossing with delay in (0, t_max], sorted by delay
  // Closed intervals of T in [0, t_max] on which the linearisation is stable.
  std::vector<std::pair<double, double>> stable_intervals;
  std::optional<double> delay_margin;   // first T at which stability is lost; empty if never (any T)
  bool delay_independent = false;       // no crossing for any delay at all
};

// Crossings by the quadratic in z = e^{-i w T}; stability between them from the roots.
DelayMargins delay_margins(const LinearDelaySystem& sys, double t_max, const RootOptions& options = {});

}  // namespace mskstab::stability
