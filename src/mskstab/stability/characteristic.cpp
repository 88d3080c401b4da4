#include "mskstab/stability/characteristic.hpp"

#include <cmath>
#include <limits>

namespace mskstab::stability {

CharacteristicFunction::CharacteristicFunction(const LinearDelaySystem& sys) : sys_(sys) {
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

inline Entry entry(const LinearDelaySystem& y, int i, int j, Complex s, Complex e) {
  const double m = y.M(i, j), d = y.D(i, j), k = y.K(i, j), bv = y.Bv(i, j), bp = y.Bp(i, j), T = y.T;
  const Complex delayed = s * bv + bp;                       // s Bv + Bp
  return {s * s * m + s * d + k + e * delayed,               // Delta
          2.0 * s * m + d + e * (bv - T * delayed),          // Delta'
          2.0 * m + e * (-2.0 * T * bv + T * T * delayed)};  // Delta''
}

}  // namespace

Complex CharacteristicFunction::operator()(Complex s) const {
  const LinearDelaySystem& y = sys_;
  const Complex e = std::exp(-s * y.T);
  auto at = [&](int i, int j) {
    return s * s * y.M(i, j) + s * y.D(i, j) + y.K(i, j) + e * (s * y.Bv(i, j) + y.Bp(i, j));
  };
  return at(0, 0) * at(1, 1) - at(0, 1) * at(1, 0);
}

void CharacteristicFunction::derivatives(Complex s, Complex& f, Complex& f1, Complex& f2) const {
  const Complex e = std::exp(-s * sys_.T);
  const Entry a = entry(sys_, 0, 0, s, e), b = entry(sys_, 0, 1, s, e), c = entry(sys_, 1, 0, s, e),
              d = entry(sys_, 1, 1, s, e);
  f = a.d0 * d.d0 - b.d0 * c.d0;
  f1 = a.d1 * d.d0 + a.d0 * d.d1 - b.d1 * c.d0 - b.d0 * c.d1;
  f2 = a.d2 * d.d0 + 2.0 * a.d1 * d.d1 + a.d0 * d.d2 - b.d2 * c.d0 - 2.0 * b.d1 * c.d1 - b.d0 * c.d2;
}

void CharacteristicFunction::value_and_slope(Complex s, Complex& f, Complex& f1) const {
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

Eigen::Array22d CharacteristicFunction::entry_bound(double r, double e) const {
  return r * r * aM_ + r * aD_ + aK_ + e * (r * aBv_ + aBp_);
}

Eigen::Array22d CharacteristicFunction::slope_bound(double r, double e) const {
  return 2 * r * aM_ + aD_ + e * (aBv_ + sys_.T * (r * aBv_ + aBp_));
}

Eigen::Array22d CharacteristicFunction::curve_bound(double r, double e) const {
  return 2 * aM_ + e * sys_.T * (2 * aBv_ + sys_.T * (r * aBv_ + aBp_));
}

double CharacteristicFunction::rounding_bound(Complex s) const {
  constexpr double u = std::numeric_limits<double>::epsilon();
  const double r = std::abs(s), E = std::exp(-s.real() * sys_.T);
  const Eigen::Array22d A = entry_bound(r, E);
  // Per entry: 16 u of the sum of its terms, and the phase of e^{-sT}, whose argument -sT is
  // rounded to within u |s| T: a relative error of about 2 u |s| T in the delayed term.
  const Eigen::Array22d err = u * (16 * A + 2 * (1 + r * sys_.T) * E * (r * aBv_ + aBp_));
  return err(0, 0) * A(1, 1) + A(0, 0) * err(1, 1) + err(0, 1) * A(1, 0) + A(0, 1) * err(1, 0) +
         4 * u * (A(0, 0) * A(1, 1) + A(0, 1) * A(1, 0));
}

double CharacteristicFunction::derivative_bound(double s_max, double re_min) const {
  const double E = std::exp(-re_min * sys_.T);
  const Eigen::Array22d A = entry_bound(s_max, E), A1 = slope_bound(s_max, E);
  return A1(0, 0) * A(1, 1) + A(0, 0) * A1(1, 1) + A1(0, 1) * A(1, 0) + A(0, 1) * A1(1, 0);
}

double CharacteristicFunction::second_derivative_bound(double s_max, double re_min) const {
  const double E = std::exp(-re_min * sys_.T);
  const Eigen::Array22d A = entry_bound(s_max, E), A1 = slope_bound(s_max, E), A2 = curve_bound(s_max, E);
  auto bilinear = [](const Eigen::Array22d& X, const Eigen::Array22d& Y) {
    return X(0, 0) * Y(1, 1) + Y(0, 0) * X(1, 1) + X(0, 1) * Y(1, 0) + Y(0, 1) * X(1, 0);
  };
  return bilinear(A2, A) + 2 * (A1(0, 0) * A1(1, 1) + A1(0, 1) * A1(1, 0));
}

double CharacteristicFunction::slope_rounding_bound(Complex s) const {
  constexpr double u = std::numeric_limits<double>::epsilon();
  return u * (32 + 4 * std::abs(s) * sys_.T) * derivative_bound(std::abs(s), s.real());
}

double CharacteristicFunction::relative_residual(Complex s) const {
  const double n = entry_bound(std::abs(s), std::exp(-s.real() * sys_.T)).matrix().norm();
  return std::abs((*this)(s)) / (n * n);
}

}  // namespace mskstab::stability
