#include "mskstab/stability/roots.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <unsupported/Eigen/KroneckerProduct>

#include "mskstab/error.hpp"

namespace mskstab::stability {

namespace {

// A polished candidate is a root when |det Delta| is below this, relative to the scale of its terms.
constexpr double kResidualTol = 1e-10;
// Two polished roots closer than this (relative to 1 + |s|) are one root; Newton reaches a double
// root to about sqrt(machine epsilon), so this must be well above 1e-8.
constexpr double kClusterTol = 1e-7;
// A root with |Re s| below this (relative to 1 + |s|) lies on the imaginary axis as far as double
// precision can tell: neither stable nor unstable.
constexpr double kMarginalTol = 1e-9;

Complex polish(const CharacteristicFunction& f, Complex s, int iterations) {
  for (int k = 0; k < iterations; ++k) {
    Complex f0, f1, f2;
    f.derivatives(s, f0, f1, f2);
    if (f0 == 0.0) break;
    const Complex den = f1 * f1 - f0 * f2;
    if (den == 0.0) break;
    const Complex step = f0 * f1 / den;
    s -= step;
    if (std::abs(step) <= 1e-15 * (1 + std::abs(s))) break;
  }
  return s;
}

// Trefethen's Chebyshev differentiation matrix on x_j = cos(j pi / N).
Eigen::MatrixXd cheb(int N) {
  Eigen::VectorXd x(N + 1);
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

// The roots themselves for T = 0 (4 x 4), else a Chebyshev collocation on N + 1 nodes.
std::vector<Complex> generator_eigenvalues(const LinearDelaySystem& y, int N) {
  const Mat2 Mi = y.M.inverse();
  Eigen::VectorXcd ev;
  if (y.T == 0) {  // M e'' + (D + Bv) e' + (K + Bp) e = 0 in first-order form
    Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
    A.block<2, 2>(0, 2).setIdentity();
    A.block<2, 2>(2, 0) = -Mi * (y.K + y.Bp);
    A.block<2, 2>(2, 2) = -Mi * (y.D + y.Bv);
    ev = Eigen::EigenSolver<Eigen::Matrix4d>(A, false).eigenvalues();
  } else {
    // The history of e alone (its derivative, e' at theta = -T included, is that of its
    // interpolant) and the velocity v0 = e'(0): unknowns (e_0, ..., e_N, v0), size 2N + 4.
    //   lambda e_0 = v0;  lambda e_i = sum_j D_ij e_j (i >= 1);
    //   lambda v0 = -M^-1 (K e_0 + D v0 + Bp e_N + Bv sum_j D_Nj e_j).
    const Eigen::MatrixXd D = cheb(N) * (2.0 / y.T);  // theta = T (x - 1) / 2 in [-T, 0]
    const int size = 2 * (N + 1) + 2, v = 2 * (N + 1);
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(size, size);
    A.block<2, 2>(0, v).setIdentity();
    for (int i = 1; i <= N; ++i)
      for (int j = 0; j <= N; ++j)
        for (int k = 0; k < 2; ++k) A(2 * i + k, 2 * j + k) = D(i, j);
    A.block<2, 2>(v, 0) = -Mi * y.K;
    A.block<2, 2>(v, v) = -Mi * y.D;
    A.block<2, 2>(v, 2 * N) += -Mi * y.Bp;
    const Mat2 MiBv = -Mi * y.Bv;
    for (int j = 0; j <= N; ++j) A.block<2, 2>(v, 2 * j) += D(N, j) * MiBv;
    ev = Eigen::EigenSolver<Eigen::MatrixXd>(A, false).eigenvalues();
  }
  return std::vector<Complex>(ev.data(), ev.data() + ev.size());
}

bool rightmost_first(Complex a, Complex b) {
  if (a.real() != b.real()) return a.real() > b.real();
  return a.imag() > b.imag();
}

bool is_real(Complex s) { return s.imag() == 0.0; }
bool marginal(Complex s) { return std::abs(s.real()) <= kMarginalTol * (1 + std::abs(s)); }

// The distinct roots in Im s >= 0 that the candidates polish to (a root within kMarginalTol of the
// real axis is taken as real).
std::vector<Complex> distinct_roots(const CharacteristicFunction& f, const std::vector<Complex>& candidates,
                                    int iterations) {
  std::vector<Complex> out;
  for (const Complex& e : candidates) {
    if (e.imag() < -kClusterTol * (1 + std::abs(e))) continue;  // the conjugate is a candidate too
    Complex s = polish(f, e, iterations);
    // Newton wandered off, or a spurious eigenvalue; |f| within its rounding also counts (at a root
    // where every term of f vanishes, such as s = 0 with K = Bp = 0, the relative residual is 0/0).
    if (!(f.relative_residual(s) <= kResidualTol || std::abs(f(s)) <= 64 * f.rounding_bound(s))) continue;
    s = std::abs(s.imag()) <= kClusterTol * (1 + std::abs(s)) ? Complex(s.real(), 0.0) : Complex(s.real(), std::abs(s.imag()));
    const bool known = std::any_of(out.begin(), out.end(), [&](Complex r) { return std::abs(r - s) <= kClusterTol * (1 + std::abs(s)); });
    if (!known) out.push_back(s);
  }
  std::sort(out.begin(), out.end(), rightmost_first);
  return out;
}

// One attempt at a certificate for the distinct roots found.
struct Certificate {
  RootRegion region;
  RootCount count;
  std::vector<int> multiplicity;  // per distinct root; 0 outside the region or when its square failed
  int found = 0;                  // in the region, with multiplicity and conjugates
  bool squares_ok = true;
  std::size_t evaluations = 0;
  bool complete() const { return count.ok && squares_ok && found == count.count; }
};

// sigma a little left of 0 and of the rightmost root: base - delta, moved within
// [base - 1.5 delta, base - 0.5 delta] to the line farthest from the real parts of the roots found
// (a line through a root could not be counted on; one close to a root only costs evaluations).
double region_edge(const std::vector<Complex>& roots) {
  const double base = roots.empty() ? 0.0 : std::min(0.0, roots.front().real());
  const double delta = 0.1 * (1 + std::abs(base));
  auto clearance = [&](double sigma) {
    double d = std::numeric_limits<double>::infinity();
    for (const Complex& r : roots) d = std::min(d, std::abs(r.real() - sigma));
    return d;
  };
  double best = base - delta, best_clearance = clearance(best);
  for (int k = 0; k <= 16 && best_clearance < 0.05 * delta; ++k) {
    const double sigma = base - delta * (0.5 + k / 16.0);
    if (const double c = clearance(sigma); c > best_clearance) { best = sigma; best_clearance = c; }
  }
  return best;
}

Certificate certify(const CharacteristicFunction& f, const std::vector<Complex>& roots, const RootOptions& o) {
  Certificate c;
  double sigma = region_edge(roots);
  for (int attempt = 0; attempt < 3; ++attempt) {  // a root found by no one may sit on the line
    c.region = root_region(f.system(), sigma);
    c.count = count_roots(f, c.region, o.max_contour_evaluations);
    c.evaluations += c.count.evaluations;
    if (c.count.ok) break;
    sigma -= 0.0371 * (1 + std::abs(sigma));
  }
  c.multiplicity.assign(roots.size(), 0);
  for (std::size_t i = 0; i < roots.size(); ++i) {
    const Complex r = roots[i];
    if (r.real() < c.region.sigma) continue;
    // A square around r small enough to hold no other root found (nor the conjugate), to stay in
    // the region and on one side of the imaginary axis.
    double nearest = is_real(r) ? std::numeric_limits<double>::infinity() : 2 * r.imag();
    for (std::size_t j = 0; j < roots.size(); ++j)
      if (j != i) nearest = std::min({nearest, std::abs(roots[j] - r), std::abs(std::conj(roots[j]) - r)});
    double h = std::min({0.3 * nearest, 1e-3 * (1 + std::abs(r)), 0.5 * (r.real() - c.region.sigma)});
    if (!marginal(r)) h = std::min(h, 0.5 * std::abs(r.real()));
    RootCount box;
    for (int attempt = 0; attempt < 3 && !box.ok; ++attempt, h *= 0.61) {
      box = count_roots_in_square(f, r, h, o.max_contour_evaluations);
      c.evaluations += box.evaluations;
    }
    if (!box.ok) { c.squares_ok = false; continue; }
    c.multiplicity[i] = box.count;
    c.found += box.count * (is_real(r) ? 1 : 2);
  }
  return c;
}

Roots summarise(const CharacteristicFunction& f, const std::vector<Complex>& roots, const Certificate& c,
                const RootOptions& o) {
  Roots r;
  r.region = c.region;
  r.count_in_region = c.count.ok ? c.count.count : -1;
  r.found_in_region = c.found;
  r.complete = c.complete();
  r.contour_evaluations = c.evaluations;
  std::vector<Complex> all;
  int unstable = 0;
  bool any_marginal = false, proven_unstable = false;
  for (std::size_t i = 0; i < roots.size(); ++i) {
    const Complex s = roots[i];
    const int m = s.real() >= c.region.sigma ? c.multiplicity[i] : 1;  // outside the region: as found
    for (int k = 0; k < m; ++k) {
      all.push_back(s);
      if (!is_real(s)) all.push_back(std::conj(s));
    }
    if (s.real() < c.region.sigma || c.multiplicity[i] == 0) continue;
    any_marginal = any_marginal || marginal(s);
    if (s.real() > 0 && !marginal(s)) {
      unstable += m * (is_real(s) ? 1 : 2);
      proven_unstable = true;
    }
  }
  std::sort(all.begin(), all.end(), rightmost_first);
  r.spectral_abscissa = all.empty() ? -std::numeric_limits<double>::infinity() : all.front().real();
  if (static_cast<int>(all.size()) > o.count) all.resize(o.count);
  r.roots = all;
  for (const Complex& s : r.roots) r.residuals.push_back(f.relative_residual(s));
  if (r.complete) {
    r.unstable_count = unstable;
    r.verdict = any_marginal ? Verdict::Undecided : unstable > 0 ? Verdict::Unstable : Verdict::Stable;
  } else {
    r.verdict = proven_unstable ? Verdict::Unstable : Verdict::Undecided;
  }
  return r;
}

}  // namespace

void RootOptions::validate() const {
  require(collocation_points >= 4 && collocation_points <= 400,
          "Invalid analysis: analysis.collocation_points = {}; it must lie in [4, 400].", collocation_points);
  require(max_collocation_points >= collocation_points && max_collocation_points <= 400,
          "Invalid analysis: analysis.max_collocation_points = {}; it must lie in [analysis.collocation_points = {}, 400].",
          max_collocation_points, collocation_points);
  require(count >= 1, "Invalid analysis: analysis.root_count = {}; it must be >= 1.", count);
  require(newton_iterations >= 1, "Invalid analysis: newton_iterations = {}; it must be >= 1.", newton_iterations);
  require(max_contour_evaluations >= 100, "Invalid analysis: max_contour_evaluations = {}; it must be >= 100.",
          max_contour_evaluations);
  require(max_crossings >= 1, "Invalid analysis: analysis.max_crossings = {}; it must be >= 1.", max_crossings);
}

Complex characteristic_function(const LinearDelaySystem& y, Complex s) { return CharacteristicFunction(y)(s); }

double relative_residual(const LinearDelaySystem& y, Complex s) { return CharacteristicFunction(y).relative_residual(s); }

Roots characteristic_roots(const LinearDelaySystem& y, const RootOptions& o) {
  o.validate();
  const CharacteristicFunction f(y);
  std::vector<Complex> roots;
  Certificate c;
  int N = o.collocation_points;
  for (;;) {
    roots = distinct_roots(f, generator_eigenvalues(y, N), o.newton_iterations);
    c = certify(f, roots, o);
    if (c.complete() || y.T == 0 || N >= o.max_collocation_points) break;
    N = std::min(2 * N, o.max_collocation_points);
  }
  Roots r = summarise(f, roots, c, o);
  r.collocation_points_used = y.T == 0 ? 0 : N;
  return r;
}

std::optional<int> unstable_root_count(const LinearDelaySystem& y, const RootOptions& o) {
  const CharacteristicFunction f(y);
  const RootCount c = count_roots(f, root_region(y, 0.0), o.max_contour_evaluations);
  if (!c.ok) return std::nullopt;
  return c.count;
}

// ---- delay margins ----------------------------------------------------------------------------

namespace {

using CMat2 = Eigen::Matrix2cd;
using CMat4 = Eigen::Matrix4cd;

// det(P + z Q) = a0 + a1 z + a2 z^2 with P = -w^2 M + i w D + K, Q = i w Bv + Bp.
struct Quadratic {
  Complex a0, a1, a2;
};

Quadratic crossing_quadratic(const LinearDelaySystem& y, double w) {
  const Complex iw(0, w);
  const CMat2 P = (-w * w) * y.M.cast<Complex>() + iw * y.D.cast<Complex>() + y.K.cast<Complex>();
  const CMat2 Q = iw * y.Bv.cast<Complex>() + y.Bp.cast<Complex>();
  return {P.determinant(), P(0, 0) * Q(1, 1) + Q(0, 0) * P(1, 1) - P(0, 1) * Q(1, 0) - Q(0, 1) * P(1, 0), Q.determinant()};
}

// The root z of the quadratic nearest the unit circle (empty when there is no z at all).
std::optional<Complex> unit_root(const Quadratic& q) {
  const double scale = std::abs(q.a0) + std::abs(q.a1) + std::abs(q.a2);
  std::vector<Complex> z;
  if (std::abs(q.a2) > 1e-14 * scale) {
    const Complex d = std::sqrt(q.a1 * q.a1 - 4.0 * q.a2 * q.a0);
    z = {(-q.a1 + d) / (2.0 * q.a2), (-q.a1 - d) / (2.0 * q.a2)};
  } else if (std::abs(q.a1) > 1e-14 * scale) {
    z = {-q.a0 / q.a1};
  }
  if (z.empty()) return std::nullopt;
  return *std::min_element(z.begin(), z.end(), [](Complex a, Complex b) { return std::abs(std::abs(a) - 1) < std::abs(std::abs(b) - 1); });
}

// F(w, T) = det Delta(i w) at delay T, with dF/dw and dF/dT.
void crossing_residual(const LinearDelaySystem& y, double w, double T, Complex& F, Complex& Fw, Complex& FT) {
  LinearDelaySystem yt = y;
  yt.T = T;
  const Complex s(0, w), e = std::exp(-s * T);
  Complex f1, f2;
  CharacteristicFunction(yt).derivatives(s, F, f1, f2);
  Fw = Complex(0, 1) * f1;
  auto delta = [&](int i, int j) { return s * s * y.M(i, j) + s * y.D(i, j) + y.K(i, j) + e * (s * y.Bv(i, j) + y.Bp(i, j)); };
  auto dT = [&](int i, int j) { return -s * e * (s * y.Bv(i, j) + y.Bp(i, j)); };
  FT = dT(0, 0) * delta(1, 1) + delta(0, 0) * dT(1, 1) - dT(0, 1) * delta(1, 0) - delta(0, 1) * dT(1, 0);
}

// Newton's method on F(w, T) = 0 (two real unknowns, one complex equation).
bool polish_crossing(const LinearDelaySystem& y, double& w, double& T) {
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
  LinearDelaySystem yt = y;
  yt.T = T;
  return w > 0 && std::isfinite(T) && CharacteristicFunction(yt).relative_residual(Complex(0, w)) <= kResidualTol;
}

// All w > 0 at which det(P(w) + z Q(w)) = 0 for some |z| = 1: the positive real eigenvalues of the
// companion matrix of Lambda(w) = P (x) conj P - Q (x) conj Q, a 4 x 4 matrix polynomial of degree 4
// in w with leading coefficient M (x) M, in the scaled variable u = w / rho.
std::vector<double> crossing_frequencies(const LinearDelaySystem& y, double rho) {
  if (y.Bv.isZero(0) && y.Bp.isZero(0)) return {};  // no delayed term: nothing crosses
  const Complex i(0, 1);
  const CMat2 P[3] = {y.K.cast<Complex>(), i * rho * y.D.cast<Complex>(), -rho * rho * y.M.cast<Complex>()};
  const CMat2 Q[2] = {y.Bp.cast<Complex>(), i * rho * y.Bv.cast<Complex>()};
  CMat4 L[5];
  for (auto& l : L) l.setZero();
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) L[a + b] += Eigen::kroneckerProduct(P[a], P[b].conjugate()).eval();
  for (int a = 0; a < 2; ++a)
    for (int b = 0; b < 2; ++b) L[a + b] -= Eigen::kroneckerProduct(Q[a], Q[b].conjugate()).eval();
  const CMat4 L4inv = L[4].inverse();
  Eigen::Matrix<Complex, 16, 16> C = Eigen::Matrix<Complex, 16, 16>::Zero();
  for (int k = 0; k < 3; ++k) C.block<4, 4>(4 * k, 4 * (k + 1)).setIdentity();
  for (int k = 0; k < 4; ++k) C.block<4, 4>(12, 4 * k) = -L4inv * L[k];
  const Eigen::Matrix<Complex, 16, 1> u = Eigen::ComplexEigenSolver<Eigen::Matrix<Complex, 16, 16>>(C, false).eigenvalues();
  std::vector<double> out;
  for (int k = 0; k < 16; ++k) {
    // Real up to the accuracy of a (possibly double, tangential) eigenvalue; Newton decides.
    if (!(u[k].real() > 0) || std::abs(u[k].imag()) > 1e-4 * std::max(1.0, std::abs(u[k]))) continue;
    double w = rho * u[k].real();
    const std::optional<Complex> z = unit_root(crossing_quadratic(y, w));
    if (!z || std::abs(std::abs(*z) - 1) > 1e-3) continue;  // Lambda is singular, but for no |z| = 1
    double T = std::fmod(-std::arg(*z), 2 * M_PI);
    if (T < 0) T += 2 * M_PI;
    T /= w;
    if (!polish_crossing(y, w, T)) continue;
    const bool known = std::any_of(out.begin(), out.end(), [&](double v) { return std::abs(v - w) <= 1e-9 * w; });
    if (!known) out.push_back(w);
  }
  std::sort(out.begin(), out.end());
  return out;
}

Verdict verdict_of(const std::optional<int>& unstable) {
  return !unstable ? Verdict::Undecided : *unstable == 0 ? Verdict::Stable : Verdict::Unstable;
}

}  // namespace

DelayMargins delay_margins(const LinearDelaySystem& y0, double t_max, const RootOptions& o) {
  o.validate();
  // The scan's whole budget of det Delta evaluations, in units of one count's.
  constexpr std::size_t kMarginEvaluationFactor = 20;
  std::size_t budget = kMarginEvaluationFactor * o.max_contour_evaluations;
  auto count_unstable = [&](const LinearDelaySystem& y) -> std::optional<int> {
    if (budget == 0) return std::nullopt;
    const RootCount c = count_roots(CharacteristicFunction(y), root_region(y, 0.0), std::min(budget, o.max_contour_evaluations));
    budget -= std::min(budget, c.evaluations);
    if (!c.ok) return std::nullopt;
    return c.count;
  };
  DelayMargins out;
  out.certified_up_to = t_max;
  LinearDelaySystem y = y0;
  y.T = 0;
  out.at_zero = verdict_of(count_unstable(y));
  out.stable_at_zero = out.at_zero == Verdict::Stable;
  out.omega_bound = root_modulus_bound(y, 0.0);  // e^{-0 T} = 1: the same bound for every delay
  out.crossing_frequencies = crossing_frequencies(y, std::max(1.0, out.omega_bound));
  out.delay_independent = out.crossing_frequencies.empty();
  // At w the crossing delays are T0 + 2 pi m / w, T0 = the phase of the unit root z over w.
  std::vector<double> first;
  for (const double w : out.crossing_frequencies) {
    const Complex z = *unit_root(crossing_quadratic(y, w));
    double T0 = std::fmod(-std::arg(z), 2 * M_PI);
    if (T0 < 0) T0 += 2 * M_PI;
    first.push_back(T0 / w);
  }
  auto crossings_below = [&](double t) {  // number of crossing delays in (0, t]
    double n = 0;
    for (std::size_t k = 0; k < first.size(); ++k)
      if (t >= first[k]) n += std::floor((t - first[k]) * out.crossing_frequencies[k] / (2 * M_PI)) + (first[k] > 0 ? 1 : 0);
    return n;
  };
  double t_scan = t_max;
  if (crossings_below(t_max) > o.max_crossings) {  // the delay at which the crossing budget ends
    double lo = 0, hi = t_max;
    for (int it = 0; it < 100; ++it) {
      const double m = 0.5 * (lo + hi);
      (crossings_below(m) > o.max_crossings ? hi : lo) = m;
    }
    t_scan = lo;
    out.limited_by = "analysis.max_crossings";
  }
  for (std::size_t k = 0; k < first.size(); ++k) {
    const double w = out.crossing_frequencies[k];
    for (int m = 0;; ++m) {
      const double T = first[k] + 2 * M_PI * m / w;
      if (T > t_scan) break;
      if (T > 0) out.crossings.push_back({T, w});
    }
  }
  std::sort(out.crossings.begin(), out.crossings.end(), [](const Crossing& a, const Crossing& b) { return a.delay < b.delay; });
  // Stability on each open interval between consecutive crossings, counted at its midpoint.
  std::vector<double> cuts{0.0};
  for (const Crossing& c : out.crossings) cuts.push_back(c.delay);
  cuts.push_back(t_scan);
  for (std::size_t i = 0; i + 1 < cuts.size(); ++i) {
    if (!(cuts[i + 1] - cuts[i] > 1e-12 * std::max(1.0, cuts[i + 1]))) continue;
    LinearDelaySystem yi = y0;
    yi.T = 0.5 * (cuts[i] + cuts[i + 1]);
    const std::optional<int> n = count_unstable(yi);
    if (!n && budget == 0 && out.limited_by.empty()) out.limited_by = "analysis.max_contour_evaluations";
    if (!n && out.certified_up_to == t_max) out.certified_up_to = cuts[i];
    out.intervals.push_back({cuts[i], cuts[i + 1], verdict_of(n), n ? *n : -1});
  }
  if (t_scan < t_max) {
    out.intervals.push_back({t_scan, t_max, Verdict::Undecided, -1});
    out.certified_up_to = std::min(out.certified_up_to, t_scan);
  }
  // Stable intervals, merged across crossings that do not change stability.
  for (const DelayInterval& iv : out.intervals) {
    if (iv.verdict != Verdict::Stable) continue;
    if (!out.stable_intervals.empty() && out.stable_intervals.back().second == iv.from) out.stable_intervals.back().second = iv.to;
    else out.stable_intervals.emplace_back(iv.from, iv.to);
  }
  if (out.at_zero == Verdict::Unstable) {
    out.delay_margin = 0.0;
  } else if (out.at_zero == Verdict::Undecided) {
    out.margin_certified = false;
  } else {
    for (const DelayInterval& iv : out.intervals)
      if (iv.verdict != Verdict::Stable) {
        out.delay_margin = iv.from;  // stable on [0, from); lost there, or not provably kept
        out.margin_certified = iv.verdict == Verdict::Unstable;
        break;
      }
  }
  return out;
}

}  // namespace mskstab::stability
