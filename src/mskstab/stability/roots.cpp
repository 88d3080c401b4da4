#include "mskstab/stability/roots.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

#include "mskstab/error.hpp"

namespace mskstab::stability {

namespace {

using CMat2 = Eigen::Matrix2cd;

CMat2 delta(const LinearDelaySystem& y, Complex s, int derivative) {
  const Complex e = std::exp(-s * y.T);
  switch (derivative) {
    case 0: return s * s * y.M.cast<Complex>() + s * y.D.cast<Complex>() + y.K.cast<Complex>() +
                   e * (s * y.Bv.cast<Complex>() + y.Bp.cast<Complex>());
    case 1: return 2.0 * s * y.M.cast<Complex>() + y.D.cast<Complex>() +
                   e * (y.Bv.cast<Complex>() - y.T * (s * y.Bv.cast<Complex>() + y.Bp.cast<Complex>()));
    default: return 2.0 * y.M.cast<Complex>() +
                    e * (-2.0 * y.T * y.Bv.cast<Complex>() + y.T * y.T * (s * y.Bv.cast<Complex>() + y.Bp.cast<Complex>()));
  }
}

// f = det Delta and its first two derivatives (2x2: f = a d - b c).
void det_derivatives(const LinearDelaySystem& y, Complex s, Complex& f, Complex& f1, Complex& f2) {
  const CMat2 A = delta(y, s, 0), A1 = delta(y, s, 1), A2 = delta(y, s, 2);
  auto det2 = [](const CMat2& X, const CMat2& Y) {  // bilinear form: d/dt det at (X, Y)
    return X(0, 0) * Y(1, 1) + Y(0, 0) * X(1, 1) - X(0, 1) * Y(1, 0) - Y(0, 1) * X(1, 0);
  };
  f = A.determinant();
  f1 = det2(A1, A);
  f2 = det2(A2, A) + 2.0 * (A1(0, 0) * A1(1, 1) - A1(0, 1) * A1(1, 0));
}

Complex polish(const LinearDelaySystem& y, Complex s, int iterations) {
  for (int k = 0; k < iterations; ++k) {
    Complex f, f1, f2;
    det_derivatives(y, s, f, f1, f2);
    if (f == 0.0) break;
    const Complex den = f1 * f1 - f * f2;
    if (den == 0.0) break;
    const Complex step = f * f1 / den;
    s -= step;
    if (std::abs(step) <= 1e-15 * (1 + std::abs(s))) break;
  }
  return s;
}

// Trefethen's Chebyshev differentiation matrix on x_j = cos(j pi / N).
Eigen::MatrixXd cheb(int N, Eigen::VectorXd& x) {
  x.resize(N + 1);
  for (int j = 0; j <= N; ++j) x[j] = std::cos(M_PI * j / N);
  Eigen::MatrixXd D(N + 1, N + 1);
  auto c = [N](int j) { return (j == 0 || j == N ? 2.0 : 1.0) * ((j % 2) ? -1.0 : 1.0); };
  for (int i = 0; i <= N; ++i)
    for (int j = 0; j <= N; ++j)
      if (i != j) D(i, j) = c(i) / c(j) / (x[i] - x[j]);
  for (int i = 0; i <= N; ++i) {
    D(i, i) = 0;
    D(i, i) = -D.row(i).sum();  // rows of a differentiation matrix sum to zero
  }
  return D;
}

// First-order form z' = A0 z + A1 z(t - T), z = (e, e').
void first_order(const LinearDelaySystem& y, Eigen::Matrix4d& A0, Eigen::Matrix4d& A1) {
  const Mat2 Mi = y.M.inverse();
  A0.setZero();
  A1.setZero();
  A0.block<2, 2>(0, 2).setIdentity();
  A0.block<2, 2>(2, 0) = -Mi * y.K;
  A0.block<2, 2>(2, 2) = -Mi * y.D;
  A1.block<2, 2>(2, 0) = -Mi * y.Bp;
  A1.block<2, 2>(2, 2) = -Mi * y.Bv;
}

std::vector<Complex> generator_eigenvalues(const LinearDelaySystem& y, int N) {
  Eigen::Matrix4d A0, A1;
  first_order(y, A0, A1);
  Eigen::VectorXcd ev;
  if (y.T == 0) {
    ev = Eigen::EigenSolver<Eigen::Matrix4d>(A0 + A1, false).eigenvalues();
  } else {
    Eigen::VectorXd x;
    const Eigen::MatrixXd D = cheb(N, x) * (2.0 / y.T);  // theta = T (x - 1) / 2 in [-T, 0]
    const int n = 4, size = n * (N + 1);
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(size, size);
    A.block<4, 4>(0, 0) = A0;                // node 0 is theta = 0: the DDE itself
    A.block<4, 4>(0, n * N) += A1;           // node N is theta = -T
    for (int i = 1; i <= N; ++i)             // other nodes: d/dtheta of the history
      for (int j = 0; j <= N; ++j)
        for (int k = 0; k < n; ++k) A(n * i + k, n * j + k) = D(i, j);
    ev = Eigen::EigenSolver<Eigen::MatrixXd>(A, false).eigenvalues();
  }
  return std::vector<Complex>(ev.data(), ev.data() + ev.size());
}

bool rightmost_first(Complex a, Complex b) {
  if (a.real() != b.real()) return a.real() > b.real();
  return a.imag() > b.imag();
}

}  // namespace

void RootOptions::validate() const {
  require(collocation_points >= 4 && collocation_points <= 200,
          "Invalid analysis: analysis.collocation_points = {}; it must lie in [4, 200].", collocation_points);
  require(count >= 1, "Invalid analysis: analysis.root_count = {}; it must be >= 1.", count);
}

Complex characteristic_function(const LinearDelaySystem& y, Complex s) { return delta(y, s, 0).determinant(); }

double relative_residual(const LinearDelaySystem& y, Complex s) {
  const double as = std::abs(s), ae = std::abs(std::exp(-s * y.T));
  const Mat2 scale = as * as * y.M.cwiseAbs() + as * y.D.cwiseAbs() + y.K.cwiseAbs() + ae * (as * y.Bv.cwiseAbs() + y.Bp.cwiseAbs());
  const double n = scale.norm();
  return std::abs(characteristic_function(y, s)) / (n * n);
}

Roots characteristic_roots(const LinearDelaySystem& y, const RootOptions& o) {
  o.validate();
  std::vector<Complex> ev = generator_eigenvalues(y, o.collocation_points);
  std::sort(ev.begin(), ev.end(), rightmost_first);
  // Polish the upper half-plane representatives of the rightmost ones, then add conjugates.
  Roots r;
  std::vector<Complex> found;
  const double tiny = 1e-9;
  for (const Complex& e : ev) {
    if (static_cast<int>(found.size()) >= o.count) break;
    if (e.imag() < -tiny * (1 + std::abs(e))) continue;
    const Complex s = polish(y, e, o.newton_iterations);
    // Not a root: Newton wandered off, or a spurious eigenvalue of the discretisation (for FF,
    // say, whose characteristic function has no delay term and only four roots).
    if (!(std::abs(s - e) <= 0.1 * (1 + std::abs(e))) || !(relative_residual(y, s) <= 1e-10)) continue;
    if (std::abs(s.imag()) <= tiny * (1 + std::abs(s))) {
      found.emplace_back(s.real(), 0.0);
    } else {
      found.push_back(Complex(s.real(), std::abs(s.imag())));
      found.push_back(std::conj(found.back()));
    }
  }
  std::sort(found.begin(), found.end(), rightmost_first);
  if (static_cast<int>(found.size()) > o.count) found.resize(o.count);
  r.roots = found;
  for (const Complex& s : found) r.residuals.push_back(relative_residual(y, s));
  r.spectral_abscissa = found.empty() ? -std::numeric_limits<double>::infinity() : found.front().real();
  // Unstable roots with multiplicity: every generator eigenvalue in the right half plane, polished.
  for (const Complex& e : ev) {
    if (e.real() <= -0.5) break;
    const Complex s = polish(y, e, o.newton_iterations);
    if (s.real() > 0 && relative_residual(y, s) <= 1e-10) ++r.unstable_count;
  }
  return r;
}

DelayMargins delay_margins(const LinearDelaySystem& y0, double t_max, const RootOptions& o) {
  DelayMargins out;
  LinearDelaySystem y = y0;
  y.T = 0;
  out.stable_at_zero = characteristic_roots(y, o).spectral_abscissa < 0;

  // det(P + z Q) = a0 + a1 z + a2 z^2 with P = -w^2 M + i w D + K, Q = i w Bv + Bp.
  auto moduli = [&](double w, Complex z[2]) -> int {
    const Complex iw(0, w);
    const CMat2 P = (-w * w) * y.M.cast<Complex>() + iw * y.D.cast<Complex>() + y.K.cast<Complex>();
    const CMat2 Q = iw * y.Bv.cast<Complex>() + y.Bp.cast<Complex>();
    const Complex a0 = P.determinant(), a2 = Q.determinant();
    const Complex a1 = P(0, 0) * Q(1, 1) + Q(0, 0) * P(1, 1) - P(0, 1) * Q(1, 0) - Q(0, 1) * P(1, 0);
    const double scale = std::abs(a0) + std::abs(a1) + std::abs(a2);
    if (std::abs(a2) > 1e-14 * scale) {
      const Complex d = std::sqrt(a1 * a1 - 4.0 * a2 * a0);
      z[0] = (-a1 + d) / (2.0 * a2);
      z[1] = (-a1 - d) / (2.0 * a2);
      if (std::abs(z[0]) > std::abs(z[1])) std::swap(z[0], z[1]);
      return 2;
    }
    if (std::abs(a1) > 1e-14 * scale) {
      z[0] = -a0 / a1;
      return 1;
    }
    return 0;  // no delay term: no crossing
  };
  // Beyond w_max, |z| > 1 for both roots: s^2 M dominates.
  const double mmin = Eigen::SelfAdjointEigenSolver<Mat2>(y.M).eigenvalues().minCoeff();
  const double w_max = 4 * (y.Bv.norm() + y.D.norm()) / mmin + 4 * std::sqrt((y.K.norm() + y.Bp.norm()) / mmin) + 1.0;
  const int samples = 20000;
  std::vector<Crossing> crossings;
  for (int branch = 0; branch < 2; ++branch) {
    auto g = [&](double w, Complex* zc) {
      Complex z[2];
      const int n = moduli(w, z);
      if (branch >= n) return std::nan("");
      if (zc) *zc = z[branch];
      return std::abs(z[branch]) - 1.0;
    };
    double w_prev = w_max * 1e-6, g_prev = g(w_prev, nullptr);
    for (int k = 1; k <= samples; ++k) {
      const double w = w_max * (1e-6 + (1 - 1e-6) * k / samples);
      const double gw = g(w, nullptr);
      if (std::isfinite(g_prev) && std::isfinite(gw) && (g_prev < 0) != (gw < 0)) {
        double lo = w_prev, hi = w, glo = g_prev;
        for (int it = 0; it < 100 && hi - lo > 1e-15 * hi; ++it) {
          const double mid = 0.5 * (lo + hi), gm = g(mid, nullptr);
          if ((gm < 0) == (glo < 0)) { lo = mid; glo = gm; } else hi = mid;
        }
        const double wc = 0.5 * (lo + hi);
        Complex zc;
        g(wc, &zc);
        // e^{-i w T} = z  =>  T = (-arg z mod 2 pi + 2 pi k) / w
        double base = std::fmod(-std::arg(zc), 2 * M_PI);
        if (base < 0) base += 2 * M_PI;
        for (int m = 0;; ++m) {
          const double T = (base + 2 * M_PI * m) / wc;
          if (T > t_max) break;
          if (T > 0) crossings.push_back({T, wc});
        }
      }
      w_prev = w;
      g_prev = gw;
    }
  }
  std::sort(crossings.begin(), crossings.end(), [](const Crossing& a, const Crossing& b) { return a.delay < b.delay; });
  out.crossings = crossings;
  // Any crossing at all (for some delay) exists iff some |z| = 1; t_max = inf is not needed for that.
  {
    bool any = !crossings.empty();
    if (!any) {
      // Look again without the delay bound: a crossing frequency alone decides.
      for (int branch = 0; branch < 2 && !any; ++branch) {
        double g_prev = std::nan("");
        for (int k = 0; k <= samples && !any; ++k) {
          const double w = w_max * (1e-6 + (1 - 1e-6) * k / samples);
          Complex z[2];
          const int n = moduli(w, z);
          const double gw = branch < n ? std::abs(z[branch]) - 1.0 : std::nan("");
          if (std::isfinite(g_prev) && std::isfinite(gw) && (g_prev < 0) != (gw < 0)) any = true;
          g_prev = gw;
        }
      }
    }
    out.delay_independent = !any;
  }
  // Stability on each interval between consecutive crossings, from the roots at its midpoint.
  std::vector<double> cuts{0.0};
  for (const Crossing& c : crossings) cuts.push_back(c.delay);
  cuts.push_back(t_max);
  bool stable_prev = out.stable_at_zero;
  double start = 0.0;
  bool open = out.stable_at_zero;
  for (std::size_t i = 0; i + 1 < cuts.size(); ++i) {
    if (cuts[i + 1] - cuts[i] <= 0) continue;
    LinearDelaySystem yi = y0;
    yi.T = 0.5 * (cuts[i] + cuts[i + 1]);
    const bool stable = characteristic_roots(yi, o).spectral_abscissa < 0;
    if (stable && !open) { start = cuts[i]; open = true; }
    if (!stable && open) {
      out.stable_intervals.emplace_back(start, cuts[i]);
      if (!out.delay_margin && stable_prev) out.delay_margin = cuts[i];
      open = false;
    }
    stable_prev = stable;
  }
  if (open) out.stable_intervals.emplace_back(start, t_max);
  if (!out.stable_at_zero) out.delay_margin = 0.0;
  return out;
}

}  // namespace mskstab::stability
