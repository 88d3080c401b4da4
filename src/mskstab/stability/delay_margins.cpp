#include "mskstab/stability/delay_margins.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <functional>
#include <limits>
#include <type_traits>

#include <fmt/format.h>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "mskstab/stability/internal/laplace.hpp"
#include "mskstab/stability/root_count.hpp"

namespace mskstab::stability {

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
// A polished crossing is accepted when |det Delta(i w; T)| is below this, relative to its terms.
constexpr double kResidualTol = 1e-10;
// A root z of det(P + z Q) counts as on the unit circle within this; generous on purpose: a cut at
// a candidate that is no crossing costs one count, a missed crossing would cost a wrong verdict.
constexpr double kUnitTolerance = 1e-3;
// Rounding of the two-joint resultant's coefficients and of their evaluation, in units of the
// majorant with absolute coefficients and of the precision's epsilon (a few hundred operations
// deep; generous). For n joints: schur_cohn_factor.
constexpr double kResultantRounding = 512;
// Evaluations of the resultant before the isolation gives up.
constexpr std::size_t kIsolationBudget = 200'000;
// An interval of frequencies (relative to the largest) that still cannot be resolved at this width
// (a multiple zero of S, or one that rounding hides) becomes one candidate; around the crossing
// delays it gives, a window of this relative width stays undecided (a second crossing hidden in the
// same interval would lie inside it).
constexpr double kClusterWidth = 1e-10;
constexpr double kClusterWindow = 1e-8;
// The scan's whole budget of det Delta evaluations, in units of one count's.
constexpr std::size_t kMarginEvaluationFactor = 20;

// ---- the resultant S(u), u = w / rho -----------------------------------------------------------------
//
// Built and isolated in double precision; where that cannot finish (a resultant whose coefficients
// cancel, such as FB at a nearly singular target, where det Bp = det(J)^2 det Kp nearly vanishes
// and S has a cluster of zeros near w = 0 far below the double-precision rounding of its terms),
// again in quadruple precision (__float128, 113-bit mantissa): the same validated tests with the
// rounding bound in units of that precision's epsilon. The majorant (a bound, not a value) stays in
// double.

__extension__ typedef __float128 Quad;
template <class R>
constexpr double epsilon_of() {
  if constexpr (std::is_same_v<R, double>)
    return kEps;
  else
    return 1.925929944387235853055977942584927319e-34;  // 2^-112
}
inline double abs_of(double x) { return std::abs(x); }
inline Quad abs_of(Quad x) { return x < 0 ? -x : x; }

template <class R>
using Poly = std::vector<std::complex<R>>;  // ascending coefficients

template <class R>
Poly<R> mul(const Poly<R>& a, const Poly<R>& b) {
  Poly<R> c(a.size() + b.size() - 1, R(0));
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t j = 0; j < b.size(); ++j) c[i + j] += a[i] * b[j];
  return c;
}
template <class R>
Poly<R> combine(const Poly<R>& a, const Poly<R>& b, double sign) {
  Poly<R> c(std::max(a.size(), b.size()), R(0));
  for (std::size_t i = 0; i < a.size(); ++i) c[i] += a[i];
  for (std::size_t i = 0; i < b.size(); ++i) c[i] += R(sign) * b[i];
  return c;
}
template <class R>
Poly<R> conj(Poly<R> a) {
  for (auto& c : a) c = std::conj(c);
  return a;
}

// A real polynomial in u whose real zeros include every crossing frequency, with its majorant (the
// same expression with absolute coefficients and every sign +), which bounds every term of the
// computation and so its rounding.
template <class R>
struct Factor {
  std::vector<R> s;
  std::vector<double> sa;
  double rounding = kResultantRounding;  // bound of the rounding, in units of sa and of R's epsilon
};

// The factors of S(u), u = w / rho. In general S itself; when P and Q are real for real w (D = 0 and
// Bv = 0) S = (a2 - a0)^2 ((a2 + a0)^2 - a1^2), whose squared factor would hide its zeros in
// rounding, so the two factors are isolated separately (a complex pair on the circle has
// z1 z2 = a0 / a2 = 1; a real root there is z = +-1). The coefficients are computed in R from the
// system's (double) entries, the majorant in double.
template <class R>
std::vector<Factor<R>> resultant_factors(const LinearDelaySystem& y, double rho) {
  const bool real_pq = y.D.isZero(0) && y.Bv.isZero(0);
  auto build = [&](auto zero, bool majorant) {
    using F = decltype(zero);
    using C = std::complex<F>;
    using P_ = Poly<F>;
    const double sub = majorant ? 1.0 : -1.0;
    const F r = F(rho);
    auto c = [&](C v) { return majorant ? C(std::abs(std::complex<double>(double(v.real()), double(v.imag())))) : v; };
    auto P = [&](int i, int j) {
      return P_{c(C(F(y.K(i, j)))), c(C(0, r * F(y.D(i, j)))), c(C(-r * r * F(y.M(i, j))))};
    };
    auto Q = [&](int i, int j) { return P_{c(C(F(y.Bp(i, j)))), c(C(0, r * F(y.Bv(i, j))))}; };
    const P_ a0 = combine(mul(P(0, 0), P(1, 1)), mul(P(0, 1), P(1, 0)), sub);  // det P
    const P_ a2 = combine(mul(Q(0, 0), Q(1, 1)), mul(Q(0, 1), Q(1, 0)), sub);  // det Q
    const P_ a1 = combine(combine(mul(P(0, 0), Q(1, 1)), mul(Q(0, 0), P(1, 1)), 1.0),
                          combine(mul(P(0, 1), Q(1, 0)), mul(Q(0, 1), P(1, 0)), 1.0), sub);
    std::vector<P_> out;
    if (real_pq) {
      const P_ sum = combine(a2, a0, 1.0);
      out = {combine(a2, a0, sub), combine(mul(sum, sum), mul(a1, a1), sub)};
    } else {
      const P_ u = combine(mul(a2, conj(a2)), mul(a0, conj(a0)), sub);
      const P_ v = combine(mul(a2, conj(a1)), mul(a1, conj(a0)), sub);
      out = {combine(mul(u, u), mul(v, conj(v)), sub)};
    }
    std::vector<std::vector<F>> real(out.size());
    for (std::size_t f = 0; f < out.size(); ++f)
      for (const C& k : out[f]) real[f].push_back(k.real());  // real on the real axis
    return real;
  };
  const auto s = build(R(0), false);
  const auto sa = build(0.0, true);
  std::vector<Factor<R>> factors;
  for (std::size_t f = 0; f < s.size(); ++f) factors.push_back({s[f], sa[f], kResultantRounding});
  return factors;
}

// n joints: det(P + z Q) = sum_k a_k(u) z^k (k <= d, the system's delayed_degree: 2 for an arm,
// whose Bv and Bp are J^T K J; else n) and the Schur-Cohn matrix of that polynomial
// in z, C = A^H A - B^H B, with A and B the lower triangular Toeplitz matrices of (a_0 .. a_d-1) and
// of (conj a_d .. conj a_1): det C is the resultant of the polynomial and its reciprocal, which
// vanishes iff a root z lies on the unit circle or two lie mirrored in it (Schur-Cohn; for n = 2 it
// is the S above, tested). Hermitian, so det C is real on the real axis, a polynomial of degree
// <= 4 n d in u. (Built at the formal degree n with a_k = 0 for k > d, det C would carry the factor
// |a_0|^{2(n - d)}: a cancellation of 1e10 to 1e40 against its majorant for n = 3..6.) Every
// determinant is Laplace's expansion (internal/laplace.hpp) over polynomials, the majorant the same
// expansion without signs over absolute coefficients.
template <class F>
struct Series {  // a polynomial in u, ascending
  Poly<F> c;
  Series& operator+=(const Series& o) {
    c = combine(c, o.c, 1.0);
    return *this;
  }
};
template <class F>
struct BiSeries {  // a polynomial in z whose coefficients are polynomials in u
  std::vector<Poly<F>> c;
  BiSeries& operator+=(const BiSeries& o) {
    c.resize(std::max(c.size(), o.c.size()), Poly<F>{});
    for (std::size_t k = 0; k < o.c.size(); ++k) c[k] = combine(c[k], o.c[k], 1.0);
    return *this;
  }
};

template <class R>
Factor<R> schur_cohn_factor(const LinearDelaySystemX& y, double rho) {
  const int n = y.joints(), d = y.delayed_degree();  // det(P + z Q) has degree d in z
  auto build = [&](auto zero, bool majorant) {
    using F = decltype(zero);
    using C = std::complex<F>;
    using P_ = Poly<F>;
    const F r = F(rho);
    auto c = [&](C v) { return majorant ? C(std::abs(std::complex<double>(double(v.real()), double(v.imag())))) : v; };
    const F sign = majorant ? F(1) : F(-1);
    auto neg_poly = [&](P_ a) {
      for (auto& x : a) x *= sign;
      return a;
    };
    // a_k(u): the determinant of the entries P_ij + z Q_ij.
    const BiSeries<F> det_pq = internal::laplace_determinant(
        n, BiSeries<F>{{P_{C(1)}}},
        [&](int i, int j) {
          return BiSeries<F>{{P_{c(C(F(y.K(i, j)))), c(C(0, r * F(y.D(i, j)))), c(C(-r * r * F(y.M(i, j))))},
                              P_{c(C(F(y.Bp(i, j)))), c(C(0, r * F(y.Bv(i, j))))}}};
        },
        [](const BiSeries<F>& a, const BiSeries<F>& b) {
          BiSeries<F> p{std::vector<P_>(a.c.size() + b.c.size() - 1, P_{})};
          for (std::size_t i = 0; i < a.c.size(); ++i)
            for (std::size_t j = 0; j < b.c.size(); ++j) p.c[i + j] = combine(p.c[i + j], mul(a.c[i], b.c[j]), 1.0);
          return p;
        },
        [&](BiSeries<F> a) {
          for (auto& k : a.c) k = neg_poly(k);
          return a;
        },
        !majorant);
    std::vector<P_> a(d + 1, P_{C(0)});  // a_k = 0 for k > d (delayed_rank)
    for (std::size_t k = 0; k < det_pq.c.size() && k <= std::size_t(d); ++k) a[k] = det_pq.c[k];
    auto at = [&](bool conjugate, int k) { return conjugate && !majorant ? conj(a[k]) : a[k]; };
    auto A = [&](int i, int j) { return i >= j ? at(false, i - j) : P_{C(0)}; };
    auto B = [&](int i, int j) { return i >= j ? at(true, d - (i - j)) : P_{C(0)}; };
    auto herm = [&](const P_& p) { return majorant ? p : conj(p); };  // conj(p(u)) for real u
    // C_ij = sum_k conj(A_ki) A_kj - conj(B_ki) B_kj.
    std::vector<P_> Cm(d * d, P_{C(0)});
    for (int i = 0; i < d; ++i)
      for (int j = 0; j < d; ++j)
        for (int k = 0; k < d; ++k)
          Cm[i * d + j] = combine(combine(Cm[i * d + j], mul(herm(A(k, i)), A(k, j)), 1.0), mul(herm(B(k, i)), B(k, j)),
                                  double(sign));
    const Series<F> det = internal::laplace_determinant(
        d, Series<F>{P_{C(1)}}, [&](int i, int j) { return Series<F>{Cm[i * d + j]}; },
        [](const Series<F>& x, const Series<F>& z) { return Series<F>{mul(x.c, z.c)}; },
        [&](Series<F> x) { return Series<F>{neg_poly(x.c)}; }, !majorant);
    std::vector<F> real;
    for (const C& k : det.c) real.push_back(k.real());  // real on the real axis
    return real;
  };
  Factor<R> f{build(R(0), false), build(0.0, true), 0};
  // Rounding, in units of the majorant: each coefficient is a sum of products computed through at
  // most `depth` roundings of complex operations (each at most 2 units deep): a_k through n levels
  // of n sums of polynomial products of up to 2n + 1 terms; C's entries (d x d) through 2d products
  // of up to 2n + 1 terms; det C through d levels of d sums of products of up to 4 n d + 1 terms.
  const double depth = n * (n + 2 * n + 2) + 2 * d * (2 * n + 2) + d * (d + 4 * n * d + 2);
  f.rounding = 4 * depth;
  return f;
}

template <class R>
R horner(const std::vector<R>& c, R x) {
  R v = 0;
  for (std::size_t k = c.size(); k-- > 0;) v = v * x + c[k];
  return v;
}

// The Taylor coefficients S^(j)(x) / j! of the polynomial at x (repeated synthetic division).
template <class R>
std::vector<R> taylor_at(std::vector<R> c, R x) {
  const std::size_t n = c.size();
  for (std::size_t j = 0; j < n; ++j)
    for (std::size_t k = n - 1; k > j; --k) c[k - 1] += x * c[k];
  return c;
}

// Bounds at the midpoint m of [m - h, m + h] from the exact Taylor expansion of the polynomial (it
// is finite), with the rounding of each computed coefficient bounded by the majorant's:
//   value: |S(m)| - rounding;   change: max over the interval of |S(w) - S(m)|;
//   slope: |S'(m)| - rounding;  slope_change: max of |S'(w) - S'(m)|.
template <class R>
struct LocalBounds {
  R value, change, slope, slope_change;
};

template <class R>
LocalBounds<R> local_bounds(const std::vector<R>& s, const std::vector<double>& sa, double m, double h,
                            double rounding) {
  const std::vector<R> t = taylor_at(s, R(m));
  const std::vector<double> ta = taylor_at(sa, m);
  LocalBounds<R> b{abs_of(t[0]) - R(rounding * ta[0]), R(0), t.size() > 1 ? abs_of(t[1]) - R(rounding * ta[1]) : R(0),
                   R(0)};
  R hj = 1;
  for (std::size_t j = 1; j < t.size(); ++j) {
    hj *= R(h);
    b.change += (abs_of(t[j]) + R(rounding * ta[j])) * hj;
    if (j + 1 < t.size()) b.slope_change += R(j + 1) * (abs_of(t[j + 1]) + R(rounding * ta[j + 1])) * hj;
  }
  return b;
}

// ---- crossings ------------------------------------------------------------------------------------

// det(P + z Q) = a0 + a1 z + a2 z^2 at w.
struct Quadratic {
  Complex a0, a1, a2;
};

Quadratic crossing_quadratic(const LinearDelaySystem& y, double w) {
  using CMat2 = Eigen::Matrix2cd;
  const Complex iw(0, w);
  const CMat2 P = (-w * w) * y.M.cast<Complex>() + iw * y.D.cast<Complex>() + y.K.cast<Complex>();
  const CMat2 Q = iw * y.Bv.cast<Complex>() + y.Bp.cast<Complex>();
  return {P.determinant(), P(0, 0) * Q(1, 1) + Q(0, 0) * P(1, 1) - P(0, 1) * Q(1, 0) - Q(0, 1) * P(1, 0),
          Q.determinant()};
}

// Both roots z (one when a2 vanishes), by the formula without cancellation.
std::vector<Complex> roots_of(const Quadratic& q) {
  const double scale = std::abs(q.a0) + std::abs(q.a1) + std::abs(q.a2);
  if (std::abs(q.a2) > 1e-14 * scale) {
    const Complex d = std::sqrt(q.a1 * q.a1 - 4.0 * q.a2 * q.a0);
    const Complex t = -0.5 * (q.a1 + (std::real(std::conj(q.a1) * d) >= 0 ? d : -d));
    std::vector<Complex> z{t / q.a2};
    if (t != 0.0) z.push_back(q.a0 / t);
    return z;
  }
  if (std::abs(q.a1) > 1e-14 * scale) return {-q.a0 / q.a1};
  return {};
}

// n joints: every root z of p(z) = det(P + z Q), from its coefficients (p at the n + 1 roots of
// unity, inverse DFT; Laplace's expansion at each) through the eigenvalues of its companion matrix.
// Coefficients below 1e-12 of the largest are dropped from the top: a rank-deficient Q (Bv and Bp
// of rank 2 for n > 2) has no roots there; the roots kept are those that can reach the circle.
std::vector<Complex> crossing_roots(const LinearDelaySystemX& y, double w) {
  const int n = y.joints();
  const Complex iw(0, w);
  auto p = [&](Complex z) {
    return internal::laplace_determinant(
        n, Complex(1),
        [&](int i, int j) {
          return (-w * w) * y.M(i, j) + iw * y.D(i, j) + y.K(i, j) + z * (iw * y.Bv(i, j) + y.Bp(i, j));
        },
        std::multiplies<Complex>(), std::negate<Complex>());
  };
  std::vector<Complex> values(n + 1), a(n + 1, Complex(0));
  for (int j = 0; j <= n; ++j) values[j] = p(std::polar(1.0, 2 * M_PI * j / (n + 1)));
  double largest = 0;
  for (int k = 0; k <= n; ++k) {
    for (int j = 0; j <= n; ++j) a[k] += values[j] * std::polar(1.0, -2 * M_PI * j * k / (n + 1));
    a[k] /= double(n + 1);
    largest = std::max(largest, std::abs(a[k]));
  }
  int d = y.delayed_degree();  // a_k = 0 for k > d by construction; tiny leading ones: roots far out
  while (d > 0 && !(std::abs(a[d]) > 1e-12 * largest)) --d;
  if (d == 0) return {};
  Eigen::MatrixXcd companion = Eigen::MatrixXcd::Zero(d, d);
  for (int k = 0; k < d; ++k) companion(k, d - 1) = -a[k] / a[d];
  for (int k = 1; k < d; ++k) companion(k, k - 1) = 1.0;
  const Eigen::VectorXcd z = Eigen::ComplexEigenSolver<Eigen::MatrixXcd>(companion, false).eigenvalues();
  return std::vector<Complex>(z.data(), z.data() + z.size());
}

// F(w, T) = det Delta(i w) at delay T, with dF/dw and dF/dT.
template <int N>
void crossing_residual(const LinearDelaySystemOf<N>& y, double w, double T, Complex& F, Complex& Fw, Complex& FT) {
  LinearDelaySystemOf<N> yt = y;
  yt.T = T;
  const Complex s(0, w);
  Complex f1, f2;
  const CharacteristicFunctionOf<N> f(yt);
  f.derivatives(s, F, f1, f2);
  Fw = Complex(0, 1) * f1;
  FT = f.delay_derivative(s);
}

// Newton's method on F(w, T) = 0 (two real unknowns, one complex equation).
template <int N>
bool polish_crossing(const LinearDelaySystemOf<N>& y, double& w, double& T) {
  for (int it = 0; it < 50; ++it) {
    Complex F, Fw, FT;
    crossing_residual(y, w, T, F, Fw, FT);
    Mat2 J;
    J << Fw.real(), FT.real(), Fw.imag(), FT.imag();
    const Vec2 step = J.fullPivLu().solve(Vec2(F.real(), F.imag()));
    if (!step.allFinite()) return false;
    w -= step[0];
    T -= step[1];
    if (std::abs(step[0]) <= 1e-15 * std::abs(w) && std::abs(step[1]) <= 1e-15 * std::max(1.0, std::abs(T))) break;
  }
  LinearDelaySystemOf<N> yt = y;
  yt.T = T;
  return w > 0 && std::isfinite(T) && CharacteristicFunctionOf<N>(yt).relative_residual(Complex(0, w)) <= kResidualTol;
}

// A crossing frequency with the first of its crossing delays, T0 + 2 pi m / w (m >= 0).
struct CrossingPhase {
  double omega, first_delay;
  bool isolated;  // from a simple zero of S; else a window around each delay stays undecided
};

// Every (w, T0) at the candidate frequency: one per root z on the unit circle.
template <int N>
std::vector<CrossingPhase> crossing_phases(const LinearDelaySystemOf<N>& y, double w, bool isolated) {
  std::vector<CrossingPhase> out;
  std::vector<Complex> roots;
  if constexpr (N == 2)
    roots = roots_of(crossing_quadratic(y, w));
  else
    roots = crossing_roots(y, w);
  for (const Complex& z : roots) {
    if (!(std::abs(std::abs(z) - 1) <= kUnitTolerance)) continue;
    double T0 = std::fmod(-std::arg(z), 2 * M_PI);
    if (T0 < 0) T0 += 2 * M_PI;
    double wp = w, Tp = T0 / w;
    if (polish_crossing(y, wp, Tp)) {  // keep the polished delay, reduced to its first period
      const double period = 2 * M_PI / wp;
      Tp = std::fmod(Tp, period);
      if (Tp < 0) Tp += period;
      out.push_back({wp, Tp, isolated});
    } else {
      out.push_back({w, T0 / w, isolated});  // not provably a crossing: a cut that costs one count
    }
  }
  return out;
}

Verdict verdict_of(const std::optional<int>& unstable) {
  return !unstable ? Verdict::Undecided : *unstable == 0 ? Verdict::Stable : Verdict::Unstable;
}

}  // namespace

namespace {

// The real zeros of one factor on [0, u_max], by the validated bisection; false when out of budget.
template <class R>
bool isolate_zeros(const Factor<R>& r, double u_max, std::size_t& evaluations, std::vector<CandidateFrequency>& zeros) {
  const double kRounding = r.rounding * epsilon_of<R>();
  auto rounding = [&](double u) { return kRounding * horner(r.sa, u); };
  struct Interval {
    double a, b;
  };
  std::vector<Interval> stack{{0.0, u_max}};
  while (!stack.empty()) {
    const Interval iv = stack.back();
    stack.pop_back();
    if (++evaluations > kIsolationBudget) return false;
    const double m = 0.5 * (iv.a + iv.b), h = 0.5 * (iv.b - iv.a);
    const LocalBounds<R> lb = local_bounds(r.s, r.sa, m, h, kRounding);
    if (lb.value > lb.change) continue;  // no zero on [a, b]
    if (lb.slope > lb.slope_change) {    // the slope keeps its sign: at most one zero
      const R Sa = horner(r.s, R(iv.a)), Sb = horner(r.s, R(iv.b));
      if (abs_of(Sa) > R(rounding(iv.a)) && abs_of(Sb) > R(rounding(iv.b))) {
        if ((Sa > 0) == (Sb > 0)) continue;  // monotone without a sign change: none
        double lo = iv.a, hi = iv.b;         // exactly one: bisect it down
        const bool rising = Sb > 0;
        for (int it = 0; it < 200 && hi - lo > 4 * kEps * hi; ++it) {
          const double c = 0.5 * (lo + hi);
          ((horner(r.s, R(c)) > 0) == rising ? hi : lo) = c;
        }
        zeros.push_back({0.5 * (lo + hi), true});
        continue;
      }
    }
    if (h <= kClusterWidth * u_max) {  // unresolved (a multiple zero, or rounding): a candidate
      zeros.push_back({m, false});
      continue;
    }
    stack.push_back({m, iv.b});
    stack.push_back({iv.a, m});
  }
  return true;
}

// The zeros of every factor of S in precision R; false when the isolation ran out of its budget.
template <class R, int N>
bool isolate_resultant(const LinearDelaySystemOf<N>& y, double rho, double u_max,
                       std::vector<CandidateFrequency>& zeros) {
  std::size_t evaluations = 0;
  zeros.clear();
  std::vector<Factor<R>> factors;
  if constexpr (N == 2)
    factors = resultant_factors<R>(y, rho);
  else
    factors = {schur_cohn_factor<R>(y, rho)};
  for (const Factor<R>& f : factors)
    if (!isolate_zeros(f, u_max, evaluations, zeros)) return false;
  return true;
}

}  // namespace

template <int N>
std::optional<std::vector<CandidateFrequency>> crossing_frequencies(const LinearDelaySystemOf<N>& y, double omega_max) {
  if (y.Bv.isZero(0) && y.Bp.isZero(0)) return std::vector<CandidateFrequency>{};  // no delayed term: nothing crosses
  const double rho = std::max(1.0, omega_max);
  const double u_max = omega_max / rho * (1 + 1e-9);
  std::vector<CandidateFrequency> zeros;  // in u
  if (!isolate_resultant<double, N>(y, rho, u_max, zeros) && !isolate_resultant<Quad, N>(y, rho, u_max, zeros))
    return std::nullopt;
  std::sort(zeros.begin(), zeros.end(),
            [](const CandidateFrequency& a, const CandidateFrequency& b) { return a.omega < b.omega; });
  std::vector<CandidateFrequency> out;
  for (const CandidateFrequency& z : zeros) {
    const double w = rho * z.omega;
    if (!(w > 1e-14 * rho)) continue;  // w = 0: a root at s = 0 whatever T is, no crossing
    if (out.empty() || w - out.back().omega > 1e-12 * w)
      out.push_back({w, z.isolated});
    else
      out.back().isolated = out.back().isolated && z.isolated;
  }
  return out;
}

namespace {

// Appends an interval; neighbouring undecided intervals are one (nothing is known that would tell them
// apart), proven ones are kept apart even with equal counts (a crossing lies between them).
void push_interval(std::vector<DelayInterval>& intervals, const DelayInterval& iv) {
  if (iv.verdict == Verdict::Undecided && !intervals.empty() && intervals.back().verdict == Verdict::Undecided &&
      intervals.back().to == iv.from) {
    intervals.back().to = iv.to;
    return;
  }
  intervals.push_back(iv);
}

}  // namespace

template <int N>
DelayMargins delay_margins(const LinearDelaySystemOf<N>& y0, double t_max, const RootOptions& o) {
  o.validate();
  require_sized(y0);
  std::size_t budget = kMarginEvaluationFactor * o.max_contour_evaluations;
  bool out_of_evaluations = false;  // the last count failed for want of evaluations
  auto count_unstable = [&](const LinearDelaySystemOf<N>& y) -> std::optional<int> {
    o.stop.throw_if_stopped();
    out_of_evaluations = budget == 0;
    if (budget == 0) return std::nullopt;
    const std::size_t allowed = std::min(budget, o.max_contour_evaluations);
    const RootCount c = count_roots(CharacteristicFunctionOf<N>(y), root_region(y, 0.0), allowed, o.stop);
    budget -= std::min(budget, c.evaluations);
    out_of_evaluations = !c.ok && c.evaluations >= allowed;
    if (!c.ok) return std::nullopt;
    return c.count;
  };
  DelayMargins out;
  out.certified_up_to = t_max;
  LinearDelaySystemOf<N> y = y0;
  y.T = 0;
  const std::optional<int> unstable_at_zero = count_unstable(y);
  const bool zero_out_of_evaluations = out_of_evaluations;
  out.at_zero = verdict_of(unstable_at_zero);
  out.stable_at_zero = out.at_zero == Verdict::Stable;
  out.omega_bound = root_modulus_bound(y, 0.0);  // e^{-0 T} = 1: the same bound for every delay

  // 1. Crossing frequencies and phases.
  std::vector<CrossingPhase> phases;
  if (const auto w = crossing_frequencies(y, out.omega_bound)) {
    for (const CandidateFrequency& wk : *w) {
      for (const CrossingPhase& p : crossing_phases(y, wk.omega, wk.isolated)) {
        const double period = 2 * M_PI / p.omega;
        const bool known = std::any_of(phases.begin(), phases.end(), [&](const CrossingPhase& q) {
          return std::abs(q.omega - p.omega) <= 1e-9 * p.omega &&
                 std::abs(q.first_delay - p.first_delay) <= 1e-9 * period;
        });
        if (!known) phases.push_back(p);
      }
    }
    for (const CrossingPhase& p : phases) out.crossing_frequencies.push_back(p.omega);
    std::sort(out.crossing_frequencies.begin(), out.crossing_frequencies.end());
    out.crossing_frequencies.erase(std::unique(out.crossing_frequencies.begin(), out.crossing_frequencies.end()),
                                   out.crossing_frequencies.end());
  } else {
    out.frequencies_complete = false;
    out.limited_by = ScanLimit::IllConditioned;
  }
  out.delay_independent = out.frequencies_complete && phases.empty();

  // 2. Crossing delays up to t_max, or up to where the crossing budget ends.
  auto crossings_below = [&](double t) {  // crossing delays in (0, t]
    double n = 0;
    for (const CrossingPhase& p : phases)
      if (t >= p.first_delay) n += std::floor((t - p.first_delay) * p.omega / (2 * M_PI)) + (p.first_delay > 0 ? 1 : 0);
    return n;
  };
  double t_scan = out.frequencies_complete ? t_max : 0.0;
  if (crossings_below(t_scan) > o.max_crossings) {
    double lo = 0, hi = t_scan;
    for (int it = 0; it < 100; ++it) {
      const double m = 0.5 * (lo + hi);
      (crossings_below(m) > o.max_crossings ? hi : lo) = m;
    }
    t_scan = lo;
    out.limited_by = ScanLimit::MaxCrossings;
  }
  std::vector<std::pair<double, double>> windows;  // undecided around crossings of unresolved candidates
  for (const CrossingPhase& p : phases)
    for (int m = 0;; ++m) {
      const double T = p.first_delay + 2 * M_PI * m / p.omega;
      if (T > t_scan) break;
      if (T > 0) out.crossings.push_back({T, p.omega});
      if (T > 0 && !p.isolated) windows.emplace_back(T - kClusterWindow * (1 + T), T + kClusterWindow * (1 + T));
    }
  std::sort(out.crossings.begin(), out.crossings.end(),
            [](const Crossing& a, const Crossing& b) { return a.delay < b.delay; });

  // 3. Stability on each open interval between consecutive cuts, counted at its midpoint.
  std::vector<double> cuts{0.0, t_scan};
  for (const Crossing& c : out.crossings) cuts.push_back(c.delay);
  for (const auto& [a, b] : windows) {
    if (a > 0 && a < t_scan) cuts.push_back(a);
    if (b > 0 && b < t_scan) cuts.push_back(b);
  }
  std::sort(cuts.begin(), cuts.end());
  auto in_window = [&](double T) {
    return std::any_of(windows.begin(), windows.end(), [&](const auto& w) { return w.first < T && T < w.second; });
  };
  // With no crossing for any delay, no root reaches the imaginary axis as T grows from 0: every
  // delay has the count at T = 0 (a count at the midpoint of a huge range would only run out of
  // evaluations).
  const bool counted_at_zero = out.delay_independent && unstable_at_zero;
  if (counted_at_zero) push_interval(out.intervals, {0.0, t_max, out.at_zero, *unstable_at_zero});
  for (std::size_t i = 0; i + 1 < cuts.size() && !counted_at_zero; ++i) {
    const double length = cuts[i + 1] - cuts[i];
    if (!(length > 0)) continue;  // two cuts at the same delay
    const double mid = 0.5 * (cuts[i] + cuts[i + 1]);
    std::optional<int> n;
    out_of_evaluations = false;
    if (length > 1e-12 * std::max(1.0, cuts[i + 1]) &&
        !in_window(mid)) {  // a shorter sliver is not resolved: undecided
      LinearDelaySystemOf<N> yi = y0;
      yi.T = mid;
      n = count_unstable(yi);
    }
    if (!n && out.certified_up_to == t_max) {  // the scan is certified up to here; say what stopped it
      out.certified_up_to = cuts[i];
      if (out_of_evaluations) out.limited_by = ScanLimit::MaxContourEvaluations;
    }
    push_interval(out.intervals, {cuts[i], cuts[i + 1], verdict_of(n), n ? *n : -1});
  }
  if (t_scan < t_max) {
    push_interval(out.intervals, {t_scan, t_max, Verdict::Undecided, -1});
    out.certified_up_to = std::min(out.certified_up_to, t_scan);
  }
  for (const DelayInterval& iv : out.intervals)
    if (iv.verdict == Verdict::Stable) out.stable_intervals.emplace_back(iv.from, iv.to);

  // 4. The margin: the first delay at which stability is lost, only where that is proven; else the
  // reason, and what is proven (stable on [0, stable_below)).
  if (out.at_zero == Verdict::Unstable) {
    out.delay_margin = 0.0;
  } else if (out.at_zero == Verdict::Undecided) {
    out.margin_certified = false;
    out.margin_reason = fmt::format(
        "not certified: the count at T = 0 failed ({})",
        zero_out_of_evaluations ? "max_contour_evaluations reached" : "a root on or too near the imaginary axis");
  } else {
    out.margin_reason = fmt::format("none: stable for every delay in [0, {:g}] s", t_max);
    for (auto it = out.intervals.begin(); it != out.intervals.end(); ++it)
      if (const DelayInterval& iv = *it; iv.verdict != Verdict::Stable) {
        out.margin_reason.clear();
        if (iv.verdict == Verdict::Unstable) {
          out.delay_margin = iv.from;  // stable on [0, from), unstable after
          break;
        }
        out.margin_certified = false;
        out.stable_below = iv.from;
        const auto unstable = std::find_if(it, out.intervals.end(),
                                           [](const DelayInterval& v) { return v.verdict == Verdict::Unstable; });
        if (unstable != out.intervals.end()) out.unstable_from = unstable->from;
        const std::string why = out.limited_by != ScanLimit::None
                                    ? mskstab::to_string(out.limited_by)
                                    : std::string("a crossing that could not be resolved, or a count that failed");
        const std::string stable =
            iv.from > 0 ? fmt::format("stable on [0, {:.10g}) s", iv.from) : std::string("stable at T = 0");
        out.margin_reason = out.unstable_from
                                ? fmt::format("not certified: {}, unstable from {:.10g} s, undecided between ({})",
                                              stable, *out.unstable_from, why)
                                : fmt::format("not certified: {}, undecided after ({})", stable, why);
        break;
      }
  }
  return out;
}

template std::optional<std::vector<CandidateFrequency>> crossing_frequencies(const LinearDelaySystem&, double);
template std::optional<std::vector<CandidateFrequency>> crossing_frequencies(const LinearDelaySystemX&, double);
template DelayMargins delay_margins(const LinearDelaySystem&, double, const RootOptions&);
template DelayMargins delay_margins(const LinearDelaySystemX&, double, const RootOptions&);

}  // namespace mskstab::stability
