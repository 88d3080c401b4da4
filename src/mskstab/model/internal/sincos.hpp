#pragma once
// Sine and cosine of two angles at once, for the right-hand side's hot path.
//
// Every right-hand-side evaluation needs sin and cos of theta1 and theta2 twice (the current and
// the delayed configuration). glibc's scalar sincos is accurate but takes about 14 ns per call,
// a third of the whole evaluation. This is FreeBSD msun's (fdlibm's) algorithm, restricted to the
// medium range and written without branches so that the two angles share SIMD lanes:
//   - Cody-Waite reduction x = n pi/2 + (y0 + y1) with pi/2 split into 33 + 33 + 53 bits
//     (__ieee754_rem_pio2, both iterations always done); exact products for |n| < 2^20;
//   - the minimax kernels __kernel_sin and __kernel_cos on [-pi/4, pi/4] with the tail y1;
//   - the quadrant n mod 4 selects and signs the kernels.
// The error is below one ulp, as fdlibm's (tests/model/test_sincos.cpp measures it against
// long double on 1.5 million points). Arguments outside |x| <= 2^19 pi/2, and NaN or infinity, go
// to the C library. No floating-point contraction or reassociation is assumed: the library is
// built without -ffast-math.
#include <bit>
#include <cmath>
#include <cstdint>

namespace mskstab::model {

namespace detail {

inline constexpr double kInvPio2 = 6.36619772367581382433e-01;  // 2/pi
inline constexpr double kPio2_1 = 1.57079632673412561417e+00;   // first 33 bits of pi/2
inline constexpr double kPio2_2 = 6.07710050630396597660e-11;   // second 33 bits
inline constexpr double kPio2_2t = 2.02226624879595063154e-21;  // pi/2 - (kPio2_1 + kPio2_2)
inline constexpr double kRoundMagic = 6755399441055744.0;       // 1.5 * 2^52: adding it rounds to an integer
inline constexpr double kMediumRange = 823549.6653753330;       // 2^19 pi/2

// __kernel_sin(x, y, 1) and __kernel_cos(x, y) of FreeBSD msun, |x + y| <= pi/4.
template <class D>
[[gnu::always_inline]] inline D kernel_sin(D x, D y) {
  constexpr double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03, S3 = -1.98412698298579493134e-04,
                   S4 = 2.75573137070700676789e-06, S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
  const D z = x * x, w = z * z;
  const D r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
  const D v = z * x;
  return x - ((z * (0.5 * y - v * r) - y) - v * S1);
}

template <class D>
[[gnu::always_inline]] inline D kernel_cos(D x, D y) {
  constexpr double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03, C3 = 2.48015872894767294178e-05,
                   C4 = -2.75573143513906633035e-07, C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
  const D z = x * x, w = z * z;
  const D r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
  const D hz = 0.5 * z, v = 1.0 - hz;
  return v + (((1.0 - v) - hz) + (z * r - x * y));
}

// Packed doubles and 64-bit integers (GCC/Clang vector extensions): two lanes in one SSE2 register.
using V2d = double __attribute__((vector_size(16)));
using V2u = std::uint64_t __attribute__((vector_size(16)));

// |x| <= kMediumRange, per lane, without branches. D is double or V2d; U the matching uint64 type.
template <class D, class U>
[[gnu::always_inline]] inline void sincos_medium(D x, D& s, D& c) {
  // n = nearest integer to x 2/pi; the low bits of kd hold n in two's complement (mod 2^51).
  const D kd = x * kInvPio2 + kRoundMagic;
  const D fn = kd - kRoundMagic;
  const U n = std::bit_cast<U>(kd);
  // __ieee754_rem_pio2, medium range, second iteration: y0 + y1 = x - n pi/2 to 119 bits of pi/2.
  const D t = x - fn * kPio2_1;  // exact
  D w = fn * kPio2_2;            // exact
  const D r = t - w;
  w = fn * kPio2_2t - ((t - r) - w);
  const D y0 = r - w;
  const D y1 = (r - y0) - w;
  const D ks = kernel_sin(y0, y1), kc = kernel_cos(y0, y1);
  // Quadrant n mod 4: (sin, cos) = (ks, kc), (kc, -ks), (-ks, -kc), (-kc, ks). Bit selects, no branches.
  const U odd = U{} - (n & 1);
  const U bs = std::bit_cast<U>(ks), bc = std::bit_cast<U>(kc);
  const U sin_sign = (n & 2) << 62;
  const U cos_sign = ((n + 1) & 2) << 62;
  s = std::bit_cast<D>(((bs & ~odd) | (bc & odd)) ^ sin_sign);
  c = std::bit_cast<D>(((bc & ~odd) | (bs & odd)) ^ cos_sign);
}

}  // namespace detail

// s[i] = sin(x[i]), c[i] = cos(x[i]) for i = 0, 1; below one ulp.
inline void sincos2(const double x[2], double s[2], double c[2]) {
  if (std::abs(x[0]) <= detail::kMediumRange && std::abs(x[1]) <= detail::kMediumRange) [[likely]] {
    detail::V2d vs, vc;
    detail::sincos_medium<detail::V2d, detail::V2u>(detail::V2d{x[0], x[1]}, vs, vc);
    s[0] = vs[0], s[1] = vs[1], c[0] = vc[0], c[1] = vc[1];
    return;
  }
  for (int i = 0; i < 2; ++i) {  // huge, infinite or NaN: the C library
    s[i] = std::sin(x[i]);
    c[i] = std::cos(x[i]);
  }
}

// One angle, same algorithm.
inline void sincos1(double x, double& s, double& c) {
  if (std::abs(x) <= detail::kMediumRange) [[likely]] {
    detail::sincos_medium<double, std::uint64_t>(x, s, c);
    return;
  }
  s = std::sin(x);
  c = std::cos(x);
}

}  // namespace mskstab::model
