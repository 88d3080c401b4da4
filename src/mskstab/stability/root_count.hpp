#pragma once
// Where the characteristic roots that matter can be, and how many there are, independently of any
// discretisation.
//
// Region. For the retarded system M e'' + D e' + K e + Bv e'(t - T) + Bp e(t - T) = 0 every root s
// of det Delta(s) with Re s >= sigma satisfies |s| <= R(sigma) (root_modulus_bound; derivation in
// the README, "Certified roots"): with M = L L^T, X~ = L^-1 X L^-T and a unit w = L^T v for a null
// vector v of Delta(s),
//   s (s + d) = -k - e^{-sT} (s bv + bp),   d = w* D~ w, k = w* K~ w, bv = w* Bv~ w, bp = w* Bp~ w,
// |e^{-sT}| <= e^{-sigma T}, |k| <= ||K~||, |bv| <= ||Bv~||, |bp| <= ||Bp~||, and, for a symmetric
// positive semidefinite D (d in [d_min, d_max], d >= 0), |s + d|^2 >= |s|^2 + c(sigma) with
// c(sigma) = min_{d in [d_min, d_max]} d (2 sigma + d). Hence |s|^2 (|s|^2 + c) <= (a + b |s|)^2,
// a = ||K~|| + e^{-sigma T} ||Bp~||, b = e^{-sigma T} ||Bv~||, whose left side outgrows the right:
// R(sigma) is its one positive crossing (or sqrt(-c) if larger). Without the damping's sign the
// plain bound |s|^2 <= (||D~|| + b) |s| + a is used.
//
// Count. The argument principle on the boundary of the rectangle [sigma, H] x [-H, H], H > R, which
// holds the same roots as the region. Each straight boundary piece [p, q] with midpoint m is
// accepted only when
//   |f(m)| > |f'(m)| h + L2 h^2 / 2 + (rounding bounds of f(m), f'(m) h, f(p), f(q)),  h = |q - p| / 2,
// where L2 bounds |f''| on the piece (CharacteristicFunction::second_derivative_bound): by Taylor's
// theorem along the segment |f(s) - f(m)| is then below |f(m)| on the whole piece, so f(s) / f(m)
// has positive real part, f has no zero there, and the change of arg f along the piece is exactly
// Arg(f(q) / f(p)). Pieces that fail are halved. The count is therefore proven, up to the rounding
// bounds, or reported as failed (a root on or too near the contour, or the evaluation budget spent).
#include <cstddef>

#include "mskstab/stability/characteristic.hpp"
#include "mskstab/stop.hpp"

namespace mskstab::stability {

// {s : Re s >= sigma, |s| <= radius}.
struct RootRegion {
  double sigma = 0;   // [1/s]
  double radius = 0;  // [1/s]
};

// R(sigma): every root with Re s >= sigma has |s| <= R(sigma). Requires M invertible (symmetric
// positive definite for the sharper form). N = 2 or Eigen::Dynamic (n joints), as for
// CharacteristicFunctionOf.
template <int N>
double root_modulus_bound(const LinearDelaySystemOf<N>& sys, double sigma);
template <int N>
RootRegion root_region(const LinearDelaySystemOf<N>& sys, double sigma) {
  return {sigma, root_modulus_bound(sys, sigma)};
}

struct RootCount {
  int count = 0;    // roots inside, with multiplicity (valid when ok)
  bool ok = false;  // false: a root on or near the contour, or the budget spent
  std::size_t evaluations = 0;
};

// Roots in the region (a rectangle around it, by the conjugate symmetry of f only its upper half).
template <int N>
RootCount count_roots(const CharacteristicFunctionOf<N>& f, const RootRegion& region, std::size_t max_evaluations,
                      const StopToken& stop = {});
// Roots in the open square |Re(s - centre)| < h, |Im(s - centre)| < h.
template <int N>
RootCount count_roots_in_square(const CharacteristicFunctionOf<N>& f, Complex centre, double h,
                                std::size_t max_evaluations, const StopToken& stop = {});

}  // namespace mskstab::stability
