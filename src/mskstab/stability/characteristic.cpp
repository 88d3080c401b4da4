#include "mskstab/stability/characteristic.hpp"

#include <array>
#include <cmath>
#include <functional>
#include <limits>

#include "mskstab/stability/internal/laplace.hpp"

namespace mskstab::stability {

template <int N>
CharacteristicFunctionOf<N>::CharacteristicFunctionOf(const System& sys) : sys_(sys) {
  aM_ = sys.M.array().abs();
  aD_ = sys.D.array().abs();
  aK_ = sys.K.array().abs();
  aBv_ = sys.Bv.array().abs();
  aBp_ = sys.Bp.array().abs();
}

namespace {

// Delta(s) entry (i, j) and its first two derivatives.
struct Entry {
  Complex d0, d1, d2;
};

template <class Y>
inline Entry entry(const Y& y, int i, int j, Complex s, Complex e) {
  const double m = y.M(i, j), d = y.D(i, j), k = y.K(i, j), bv = y.Bv(i, j), bp = y.Bp(i, j), T = y.T;
  const Complex delayed = s * bv + bp;                       // s Bv + Bp
  return {s * s * m + s * d + k + e * delayed,               // Delta
          2.0 * s * m + d + e * (bv - T * delayed),          // Delta'
          2.0 * m + e * (-2.0 * T * bv + T * T * delayed)};  // Delta''
}

}  // namespace

template <>
Complex CharacteristicFunctionOf<2>::operator()(Complex s) const {
  const LinearDelaySystem& y = sys_;
  const Complex e = std::exp(-s * y.T);
  auto at = [&](int i, int j) {
    return s * s * y.M(i, j) + s * y.D(i, j) + y.K(i, j) + e * (s * y.Bv(i, j) + y.Bp(i, j));
  };
  return at(0, 0) * at(1, 1) - at(0, 1) * at(1, 0);
}

template <>
void CharacteristicFunctionOf<2>::derivatives(Complex s, Complex& f, Complex& f1, Complex& f2) const {
  const Complex e = std::exp(-s * sys_.T);
  const Entry a = entry(sys_, 0, 0, s, e), b = entry(sys_, 0, 1, s, e), c = entry(sys_, 1, 0, s, e),
              d = entry(sys_, 1, 1, s, e);
  f = a.d0 * d.d0 - b.d0 * c.d0;
  f1 = a.d1 * d.d0 + a.d0 * d.d1 - b.d1 * c.d0 - b.d0 * c.d1;
  f2 = a.d2 * d.d0 + 2.0 * a.d1 * d.d1 + a.d0 * d.d2 - b.d2 * c.d0 - 2.0 * b.d1 * c.d1 - b.d0 * c.d2;
}

template <>
void CharacteristicFunctionOf<2>::value_and_slope(Complex s, Complex& f, Complex& f1) const {
  const LinearDelaySystem& y = sys_;
  const Complex e = std::exp(-s * y.T);
  Complex d0[2][2], d1[2][2];
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) {
      const Complex delayed = s * y.Bv(i, j) + y.Bp(i, j);
      d0[i][j] = s * s * y.M(i, j) + s * y.D(i, j) + y.K(i, j) + e * delayed;
      d1[i][j] = 2.0 * s * y.M(i, j) + y.D(i, j) + e * (y.Bv(i, j) - y.T * delayed);
    }
  f = d0[0][0] * d0[1][1] - d0[0][1] * d0[1][0];
  f1 = d1[0][0] * d0[1][1] + d0[0][0] * d1[1][1] - d1[0][1] * d0[1][0] - d0[0][1] * d1[1][0];
}

template <int N>
typename CharacteristicFunctionOf<N>::Bounds CharacteristicFunctionOf<N>::entry_bound(double r, double e) const {
  return r * r * aM_ + r * aD_ + aK_ + e * (r * aBv_ + aBp_);
}

template <int N>
typename CharacteristicFunctionOf<N>::Bounds CharacteristicFunctionOf<N>::slope_bound(double r, double e) const {
  return 2 * r * aM_ + aD_ + e * (aBv_ + sys_.T * (r * aBv_ + aBp_));
}

template <int N>
typename CharacteristicFunctionOf<N>::Bounds CharacteristicFunctionOf<N>::curve_bound(double r, double e) const {
  return 2 * aM_ + e * sys_.T * (2 * aBv_ + sys_.T * (r * aBv_ + aBp_));
}

template <>
double CharacteristicFunctionOf<2>::rounding_bound(Complex s) const {
  constexpr double u = std::numeric_limits<double>::epsilon();
  const double r = std::abs(s), E = std::exp(-s.real() * sys_.T);
  const Eigen::Array22d A = entry_bound(r, E);
  // Per entry: 16 u of the sum of its terms, and the phase of e^{-sT}, whose argument -sT is
  // rounded to within u |s| T: a relative error of about 2 u |s| T in the delayed term.
  const Eigen::Array22d err = u * (16 * A + 2 * (1 + r * sys_.T) * E * (r * aBv_ + aBp_));
  return err(0, 0) * A(1, 1) + A(0, 0) * err(1, 1) + err(0, 1) * A(1, 0) + A(0, 1) * err(1, 0) +
         4 * u * (A(0, 0) * A(1, 1) + A(0, 1) * A(1, 0));
}

template <>
double CharacteristicFunctionOf<2>::derivative_bound(double s_max, double re_min) const {
  const double E = std::exp(-re_min * sys_.T);
  const Eigen::Array22d A = entry_bound(s_max, E), A1 = slope_bound(s_max, E);
  return A1(0, 0) * A(1, 1) + A(0, 0) * A1(1, 1) + A1(0, 1) * A(1, 0) + A(0, 1) * A1(1, 0);
}

template <>
double CharacteristicFunctionOf<2>::second_derivative_bound(double s_max, double re_min) const {
  const double E = std::exp(-re_min * sys_.T);
  const Eigen::Array22d A = entry_bound(s_max, E), A1 = slope_bound(s_max, E), A2 = curve_bound(s_max, E);
  auto bilinear = [](const Eigen::Array22d& X, const Eigen::Array22d& Y) {
    return X(0, 0) * Y(1, 1) + Y(0, 0) * X(1, 1) + X(0, 1) * Y(1, 0) + Y(0, 1) * X(1, 0);
  };
  return bilinear(A2, A) + 2 * (A1(0, 0) * A1(1, 1) + A1(0, 1) * A1(1, 0));
}

template <>
double CharacteristicFunctionOf<2>::slope_rounding_bound(Complex s) const {
  constexpr double u = std::numeric_limits<double>::epsilon();
  return u * (32 + 4 * std::abs(s) * sys_.T) * derivative_bound(std::abs(s), s.real());
}

template <>
double CharacteristicFunctionOf<2>::relative_residual(Complex s) const {
  const double n = entry_bound(std::abs(s), std::exp(-s.real() * sys_.T)).matrix().norm();
  return std::abs((*this)(s)) / (n * n);
}

template <>
Complex CharacteristicFunctionOf<2>::delay_derivative(Complex s) const {
  const LinearDelaySystem& y = sys_;
  const Complex e = std::exp(-s * y.T);
  auto delta = [&](int i, int j) {
    return s * s * y.M(i, j) + s * y.D(i, j) + y.K(i, j) + e * (s * y.Bv(i, j) + y.Bp(i, j));
  };
  auto dT = [&](int i, int j) { return -s * e * (s * y.Bv(i, j) + y.Bp(i, j)); };
  return dT(0, 0) * delta(1, 1) + delta(0, 0) * dT(1, 1) - dT(0, 1) * delta(1, 0) - delta(0, 1) * dT(1, 0);
}

// ---- n joints: Laplace's expansion over truncated Taylor series ---------------------------------

namespace {

// f, f' and f''/2 of a product, truncated (the product rule); T is Complex, or double for bounds.
template <class T>
struct Jet {
  T c0{}, c1{}, c2{};
  Jet& operator+=(const Jet& o) {
    c0 += o.c0;
    c1 += o.c1;
    c2 += o.c2;
    return *this;
  }
};
template <class T>
Jet<T> times(const Jet<T>& a, const Jet<T>& b) {
  return {a.c0 * b.c0, a.c0 * b.c1 + a.c1 * b.c0, a.c0 * b.c2 + a.c1 * b.c1 + a.c2 * b.c0};
}
template <class T>
Jet<T> negated(const Jet<T>& a) {
  return {-a.c0, -a.c1, -a.c2};
}

// The determinant (signs) or permanent (no signs) of the jets entry(i, j).
template <class T, class Entry>
Jet<T> jet_determinant(int n, Entry&& entry, bool signs = true) {
  return internal::laplace_determinant(n, Jet<T>{T(1), T(0), T(0)}, entry, times<T>, negated<T>, signs);
}

using Cx = CharacteristicFunctionX;

// Delta and its first two derivatives in s, entry by entry (row-major).
struct Entries {
  std::array<Entry, model::kMaxJoints * model::kMaxJoints> e;
  int n;
  const Entry& operator()(int i, int j) const { return e[i * n + j]; }
};
Entries entries(const LinearDelaySystemX& y, Complex s) {
  const int n = y.joints();
  const Complex e = std::exp(-s * y.T);
  Entries E{{}, n};
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) E.e[i * n + j] = entry(y, i, j, s, e);
  return E;
}

// The permanent of nonnegative bounds: every term of the determinant, unsigned.
double permanent(const Cx::Bounds& A) {
  return internal::laplace_determinant(
      static_cast<int>(A.rows()), 1.0, [&](int i, int j) { return A(i, j); }, std::multiplies<double>(),
      std::negate<double>(), false);
}

}  // namespace

template <>
Complex CharacteristicFunctionOf<Eigen::Dynamic>::operator()(Complex s) const {
  const Complex e = std::exp(-s * sys_.T);
  return internal::laplace_determinant(
      sys_.joints(), Complex(1), [&](int i, int j) { return entry(sys_, i, j, s, e).d0; }, std::multiplies<Complex>(),
      std::negate<Complex>());
}

template <>
void CharacteristicFunctionOf<Eigen::Dynamic>::derivatives(Complex s, Complex& f, Complex& f1, Complex& f2) const {
  const auto E = entries(sys_, s);
  const Jet<Complex> d = jet_determinant<Complex>(sys_.joints(), [&](int i, int j) {
    return Jet<Complex>{E(i, j).d0, E(i, j).d1, 0.5 * E(i, j).d2};
  });
  f = d.c0;
  f1 = d.c1;
  f2 = 2.0 * d.c2;
}

template <>
void CharacteristicFunctionOf<Eigen::Dynamic>::value_and_slope(Complex s, Complex& f, Complex& f1) const {
  Complex f2;
  derivatives(s, f, f1, f2);
}

template <>
Complex CharacteristicFunctionOf<Eigen::Dynamic>::delay_derivative(Complex s) const {
  const LinearDelaySystemX& y = sys_;
  const Complex e = std::exp(-s * y.T);
  // d Delta_ij / dT = -s e^{-sT} (s Bv + Bp)_ij.
  return jet_determinant<Complex>(
             y.joints(),
             [&](int i, int j) {
               return Jet<Complex>{entry(y, i, j, s, e).d0, -s * e * (s * y.Bv(i, j) + y.Bp(i, j)), 0.0};
             })
      .c1;
}

template <>
double CharacteristicFunctionOf<Eigen::Dynamic>::rounding_bound(Complex s) const {
  constexpr double u = std::numeric_limits<double>::epsilon();
  const double r = std::abs(s), E = std::exp(-s.real() * sys_.T);
  const Bounds A = entry_bound(r, E);
  const Bounds err = u * (16 * A + 2 * (1 + r * sys_.T) * E * (r * aBv_ + aBp_));  // as for two joints
  const double with = permanent(A + err), n = sys_.joints();
  return (with - permanent(A)) + 8 * (n + 1) * u * with;
}

template <>
double CharacteristicFunctionOf<Eigen::Dynamic>::derivative_bound(double s_max, double re_min) const {
  const double E = std::exp(-re_min * sys_.T);
  const Bounds A = entry_bound(s_max, E), A1 = slope_bound(s_max, E);
  return jet_determinant<double>(
             sys_.joints(),
             [&](int i, int j) {
               return Jet<double>{A(i, j), A1(i, j), 0};
             },
             false)
      .c1;
}

template <>
double CharacteristicFunctionOf<Eigen::Dynamic>::second_derivative_bound(double s_max, double re_min) const {
  const double E = std::exp(-re_min * sys_.T);
  const Bounds A = entry_bound(s_max, E), A1 = slope_bound(s_max, E), A2 = curve_bound(s_max, E);
  return 2 * jet_determinant<double>(
                 sys_.joints(),
                 [&](int i, int j) {
                   return Jet<double>{A(i, j), A1(i, j), 0.5 * A2(i, j)};
                 },
                 false)
                 .c2;
}

template <>
double CharacteristicFunctionOf<Eigen::Dynamic>::slope_rounding_bound(Complex s) const {
  constexpr double u = std::numeric_limits<double>::epsilon();
  // 16 units per entry as for two joints, n^2 for the expansion's products and sums, and the phase of
  // e^{-sT} in each of a term's n factors.
  const double n = sys_.joints();
  return u * (16 * n + n * n + 2 * n * std::abs(s) * sys_.T) * derivative_bound(std::abs(s), s.real());
}

template <>
double CharacteristicFunctionOf<Eigen::Dynamic>::relative_residual(Complex s) const {
  // The permanent of the entries' moduli: the sum of the moduli of the determinant's terms.
  return std::abs((*this)(s)) / permanent(entry_bound(std::abs(s), std::exp(-s.real() * sys_.T)));
}

template class CharacteristicFunctionOf<2>;
template class CharacteristicFunctionOf<Eigen::Dynamic>;

}  // namespace mskstab::stability
