#include "mskstab/stability/root_count.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "mskstab/error.hpp"

namespace mskstab::stability {

namespace {

template <class Derived>
double spectral_norm(const Eigen::MatrixBase<Derived>& a) {
  using Matrix = typename Derived::PlainObject;
  const Matrix A = a;
  return std::sqrt(Eigen::SelfAdjointEigenSolver<Matrix>(A.transpose() * A).eigenvalues().maxCoeff());
}

// The plain bound: |s|^2 <= a1 |s| + a0  =>  |s| <= (a1 + sqrt(a1^2 + 4 a0)) / 2.
double quadratic_bound(double a1, double a0) { return 0.5 * (a1 + std::sqrt(a1 * a1 + 4 * a0)); }

}  // namespace

template <int N>
double root_modulus_bound(const LinearDelaySystemOf<N>& y, double sigma) {
  require_sized(y);
  using Mat = DelayMatrix<N>;
  const Mat I = Mat::Identity(y.M.rows(), y.M.cols());
  require(std::isfinite(sigma) && y.T >= 0 && std::isfinite(y.T), "Invalid root region: sigma = {}, T = {}.", sigma,
          y.T);
  const double e = std::exp(-sigma * y.T);  // >= |e^{-sT}| for Re s >= sigma
  const Eigen::LLT<Mat> llt(y.M);
  const bool spd = llt.info() == Eigen::Success && (y.M - y.M.transpose()).cwiseAbs().maxCoeff() <= 1e-14 * y.M.norm();
  if (!spd) {
    // M invertible but not SPD: s^2 v = -M^-1 (s D + K + e^{-sT} (s Bv + Bp)) v, operator norms.
    const Eigen::FullPivLU<Mat> lu(y.M);
    require(lu.isInvertible(), "Invalid linear system: M is singular.");
    const Mat Mi = lu.solve(I);  // = lu.inverse() (GCC warns falsely in the inlined copy)
    return quadratic_bound(spectral_norm(Mi * y.D) + e * spectral_norm(Mi * y.Bv),
                           spectral_norm(Mi * y.K) + e * spectral_norm(Mi * y.Bp));
  }
  const Mat Li = llt.matrixL().solve(I);
  auto tilde = [&](const Mat& X) { return Mat(Li * X * Li.transpose()); };  // L^-1 X L^-T
  const double nK = spectral_norm(tilde(y.K)), nBv = spectral_norm(tilde(y.Bv)), nBp = spectral_norm(tilde(y.Bp));
  const Mat Dt = tilde(y.D);
  const double a = nK + e * nBp, b = e * nBv;
  const double plain = quadratic_bound(spectral_norm(Dt) + b, a);
  const bool damping_symmetric = (y.D - y.D.transpose()).cwiseAbs().maxCoeff() <= 1e-14 * std::max(1.0, y.D.norm());
  if (!damping_symmetric) return plain;
  const auto dev = Eigen::SelfAdjointEigenSolver<Mat>(Mat(0.5 * (Dt + Dt.transpose()))).eigenvalues();
  const double d_min = dev[0], d_max = dev[dev.size() - 1];  // ascending
  if (d_min < 0) return plain;                               // negative damping: |s + d| >= |s| no longer follows
  // c = min over d in [d_min, d_max] of d (2 sigma + d); the parabola's vertex is at d = -sigma.
  const double d_star = std::clamp(-sigma, d_min, d_max);
  const double c = d_star * (2 * sigma + d_star);
  // F(r) = r^2 (r^2 + c) - (a + b r)^2 has one sign change in its coefficients: one positive root.
  auto F = [&](double r) { return r * r * (r * r + c) - (a + b * r) * (a + b * r); };
  double hi = std::max({1.0, plain, std::sqrt(std::max(0.0, -c))});
  while (F(hi) <= 0) hi *= 2;
  double lo = 0;
  for (int it = 0; it < 200 && hi - lo > 1e-15 * hi; ++it) {
    const double m = 0.5 * (lo + hi);
    (F(m) > 0 ? hi : lo) = m;
  }
  return std::max(hi, std::sqrt(std::max(0.0, -c)));
}

template double root_modulus_bound<2>(const LinearDelaySystem&, double);
template double root_modulus_bound<Eigen::Dynamic>(const LinearDelaySystemX&, double);

namespace {

struct Point {
  Complex s, f;
  double rounding;
};

// Winding of f along the polyline through `vertices` (closed when `closed`), in units of 2 pi, with
// every piece proven free of zeros (see the header).
struct Winding {
  double turns = 0;
  bool ok = true;
  std::size_t evaluations = 0;
};

template <class F>
Winding winding(const F& f, const std::vector<Complex>& vertices, bool closed, std::size_t budget,
                const StopToken& stop) {
  Winding w;
  auto eval = [&](Complex s) {
    ++w.evaluations;
    return Point{s, f(s), f.rounding_bound(s)};
  };
  std::vector<Point> v;
  for (const Complex& s : vertices) v.push_back(eval(s));
  struct Piece {
    Point a, b;
  };
  std::vector<Piece> stack;
  double total = 0;
  const std::size_t edges = closed ? v.size() : v.size() - 1;
  for (std::size_t e = 0; e < edges && w.ok; ++e) {
    stack.push_back({v[e], v[(e + 1) % v.size()]});
    while (!stack.empty()) {
      const Piece p = stack.back();
      stack.pop_back();
      const double half = std::abs(p.b.s - p.a.s) / 2;
      const Complex sm = 0.5 * (p.a.s + p.b.s);
      Complex fm, f1m;
      f.value_and_slope(sm, fm, f1m);
      if ((++w.evaluations & 1023) == 0) stop.throw_if_stopped();
      const Point m{sm, fm, f.rounding_bound(sm)};
      // Taylor at m with the exact slope and a bound on f'' over the piece:
      // |f(s) - f(m)| <= |f'(m)| |s - m| + max|f''| |s - m|^2 / 2, plus the rounding of each term.
      const double L2 =
          f.second_derivative_bound(std::max(std::abs(p.a.s), std::abs(p.b.s)), std::min(p.a.s.real(), p.b.s.real()));
      const double margin = (std::abs(f1m) + f.slope_rounding_bound(sm)) * half + L2 * half * half / 2 + m.rounding +
                            std::max(p.a.rounding, p.b.rounding);
      if (std::abs(m.f) > margin) {
        total += std::arg(p.b.f / p.a.f);
        continue;
      }
      if (w.evaluations >= budget || !(half > 1e-13 * (1 + std::abs(m.s)))) {
        w.ok = false;
        break;
      }
      stack.push_back({m, p.b});
      stack.push_back({p.a, m});
    }
  }
  w.turns = total / (2 * M_PI);
  return w;
}

RootCount to_count(const Winding& w, double turns) {
  RootCount c;
  c.evaluations = w.evaluations;
  const double n = std::round(turns);
  c.ok = w.ok && std::abs(turns - n) < 1e-3 && n >= 0;
  c.count = c.ok ? static_cast<int>(n) : 0;
  return c;
}

}  // namespace

template <int N>
RootCount count_roots(const CharacteristicFunctionOf<N>& f, const RootRegion& region, std::size_t max_evaluations,
                      const StopToken& stop) {
  const double H = 1.25 * region.radius + 1.0;  // the top and right sides lie beyond every root
  if (region.sigma >= H) return {0, true, 0};
  // Upper half of the counter-clockwise boundary, from the real axis on the right to the real axis
  // on the left; the lower half is its mirror image and turns f by the same angle.
  const std::vector<Complex> upper{{H, 0}, {H, H}, {region.sigma, H}, {region.sigma, 0}};
  const Winding w = winding(f, upper, false, max_evaluations, stop);
  return to_count(w, 2 * w.turns);
}

template <int N>
RootCount count_roots_in_square(const CharacteristicFunctionOf<N>& f, Complex c, double h, std::size_t max_evaluations,
                                const StopToken& stop) {
  const std::vector<Complex> square{c + Complex(h, -h), c + Complex(h, h), c + Complex(-h, h), c + Complex(-h, -h)};
  const Winding w = winding(f, square, true, max_evaluations, stop);
  return to_count(w, w.turns);
}

template RootCount count_roots(const CharacteristicFunction&, const RootRegion&, std::size_t, const StopToken&);
template RootCount count_roots(const CharacteristicFunctionX&, const RootRegion&, std::size_t, const StopToken&);
template RootCount count_roots_in_square(const CharacteristicFunction&, Complex, double, std::size_t, const StopToken&);
template RootCount count_roots_in_square(const CharacteristicFunctionX&, Complex, double, std::size_t,
                                         const StopToken&);

}  // namespace mskstab::stability
