#pragma once
// The determinant of an n x n matrix (n <= 6) by Laplace's expansion along its rows, over any ring:
// every one of the n! terms of Leibniz's formula, summed through the 2^n minors of the leading
// rows. With `signs` false the same sum without signs: for matrices of entrywise bounds it is the
// permanent, which bounds every term of the determinant and so its rounding (characteristic.cpp,
// delay_margins.cpp). The ring is given by its unit and its product; sums are operator+=.
//
// Used for the characteristic function of an n-joint arm and its derivatives (the ring of
// truncated Taylor series: the product rule on every term at once) and for the Schur-Cohn
// determinant of the delay scan (the ring of polynomials), so that the value, its bounds and its
// derivatives are one expansion.
#include <array>
#include <bit>
#include <cstdint>

#include "mskstab/error.hpp"

namespace mskstab::stability::internal {

inline constexpr int kMaxLaplace = 6;

// entry(i, j) gives the ring element (i, j); neg(x) its negative.
template <class R, class Entry, class Mul, class Neg>
R laplace_determinant(int n, const R& one, Entry&& entry, Mul&& mul, Neg&& neg, bool signs = true) {
  MSKSTAB_DEMAND(n >= 1 && n <= kMaxLaplace);
  std::array<R, (1u << kMaxLaplace)> minor;  // minor[S]: rows 0..|S|-1 on the columns of S
  std::array<bool, (1u << kMaxLaplace)> set{};
  minor[0] = one;
  set[0] = true;
  const unsigned full = (1u << n) - 1;
  for (unsigned S = 0; S < full; ++S) {
    if (!set[S]) continue;
    const int row = std::popcount(S);
    for (int j = 0; j < n; ++j) {
      if (S & (1u << j)) continue;
      // Columns already taken right of j: each an inversion of the permutation being built.
      const bool odd = signs && (std::popcount(S >> (j + 1)) & 1);
      R term = mul(minor[S], entry(row, j));
      if (odd) term = neg(term);
      const unsigned T = S | (1u << j);
      if (set[T]) {
        minor[T] += term;
      } else {
        minor[T] = term;
        set[T] = true;
      }
    }
  }
  return minor[full];
}

}  // namespace mskstab::stability::internal
