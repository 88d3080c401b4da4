#include "mskstab/stability/roots.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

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

template <class F>
Complex polish(const F& f, Complex s, int iterations) {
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

// The roots themselves for T = 0 (2n x 2n), else a Chebyshev collocation on N + 1 nodes.
template <int Size>
std::vector<Complex> generator_eigenvalues(const LinearDelaySystemOf<Size>& y, int N) {
  using Mat = DelayMatrix<Size>;
  using Generator = std::conditional_t<
      Size == 2, Eigen::Matrix4d,
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 2 * model::kMaxJoints, 2 * model::kMaxJoints>>;
  const int n = y.joints();
  const Mat Mi = y.M.inverse();
  Eigen::VectorXcd ev;
  if (y.T == 0) {  // M e'' + (D + Bv) e' + (K + Bp) e = 0 in first-order form
    Generator A = Generator::Zero(2 * n, 2 * n);
    A.block(0, n, n, n).setIdentity();
    A.block(n, 0, n, n) = -Mi * (y.K + y.Bp);
    A.block(n, n, n, n) = -Mi * (y.D + y.Bv);
    ev = Eigen::EigenSolver<Generator>(A, false).eigenvalues();
  } else {
    // The history of e alone (its derivative, e' at theta = -T included, is that of its
    // interpolant) and the velocity v0 = e'(0): unknowns (e_0, ..., e_N, v0), size n (N + 2).
    //   lambda e_0 = v0;  lambda e_i = sum_j D_ij e_j (i >= 1);
    //   lambda v0 = -M^-1 (K e_0 + D v0 + Bp e_N + Bv sum_j D_Nj e_j).
    const Eigen::MatrixXd D = cheb(N) * (2.0 / y.T);  // theta = T (x - 1) / 2 in [-T, 0]
    const int size = n * (N + 1) + n, v = n * (N + 1);
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(size, size);
    A.block(0, v, n, n).setIdentity();
    for (int i = 1; i <= N; ++i)
      for (int j = 0; j <= N; ++j)
        for (int k = 0; k < n; ++k) A(n * i + k, n * j + k) = D(i, j);
    A.block(v, 0, n, n) = -Mi * y.K;
    A.block(v, v, n, n) = -Mi * y.D;
    A.block(v, n * N, n, n) += -Mi * y.Bp;
    const Mat MiBv = -Mi * y.Bv;
    for (int j = 0; j <= N; ++j) A.block(v, n * j, n, n) += D(N, j) * MiBv;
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
template <class F>
std::vector<Complex> distinct_roots(const F& f, const std::vector<Complex>& candidates, int iterations) {
  std::vector<Complex> out;
  for (const Complex& e : candidates) {
    if (e.imag() < -kClusterTol * (1 + std::abs(e))) continue;  // the conjugate is a candidate too
    Complex s = polish(f, e, iterations);
    // Newton wandered off, or a spurious eigenvalue; |f| within its rounding also counts (at a root
    // where every term of f vanishes, such as s = 0 with K = Bp = 0, the relative residual is 0/0).
    if (!(f.relative_residual(s) <= kResidualTol || std::abs(f(s)) <= 64 * f.rounding_bound(s))) continue;
    s = std::abs(s.imag()) <= kClusterTol * (1 + std::abs(s)) ? Complex(s.real(), 0.0)
                                                              : Complex(s.real(), std::abs(s.imag()));
    const bool known = std::any_of(out.begin(), out.end(),
                                   [&](Complex r) { return std::abs(r - s) <= kClusterTol * (1 + std::abs(s)); });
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
double edge_below(double base, const std::vector<Complex>& roots) {
  const double delta = 0.1 * (1 + std::abs(base));
  auto clearance = [&](double sigma) {
    double d = std::numeric_limits<double>::infinity();
    for (const Complex& r : roots) d = std::min(d, std::abs(r.real() - sigma));
    return d;
  };
  double best = base - delta, best_clearance = clearance(best);
  for (int k = 0; k <= 16 && best_clearance < 0.05 * delta; ++k) {
    const double sigma = base - delta * (0.5 + k / 16.0);
    if (const double c = clearance(sigma); c > best_clearance) {
      best = sigma;
      best_clearance = c;
    }
  }
  return best;
}
double region_edge(const std::vector<Complex>& roots) {
  return edge_below(roots.empty() ? 0.0 : std::min(0.0, roots.front().real()), roots);
}

// The certificate of the region {Re s >= sigma} (moved left when its edge cannot be counted on).
template <class F>
Certificate certify_at(const F& f, const std::vector<Complex>& roots, double sigma, const RootOptions& o) {
  Certificate c;
  for (int attempt = 0; attempt < 3; ++attempt) {  // a root found by no one may sit on the line
    c.region = root_region(f.system(), sigma);
    c.count = count_roots(f, c.region, o.max_contour_evaluations, o.stop);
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
      box = count_roots_in_square(f, r, h, o.max_contour_evaluations, o.stop);
      c.evaluations += box.evaluations;
    }
    if (!box.ok) {
      c.squares_ok = false;
      continue;
    }
    c.multiplicity[i] = box.count;
    c.found += box.count * (is_real(r) ? 1 : 2);
  }
  return c;
}

template <class F>
Certificate certify(const F& f, const std::vector<Complex>& roots, const RootOptions& o) {
  return certify_at(f, roots, region_edge(roots), o);
}

template <class F>
Roots summarise(const F& f, const std::vector<Complex>& roots, const Certificate& c, const RootOptions& o) {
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
  // A root proven right of the axis proves instability, whatever else is or is not found; a root
  // too close to the axis to place leaves the count (and, without the former, the verdict) unknown.
  r.unstable_count_at_least = unstable;
  if (r.complete && !any_marginal) {
    r.unstable_count = unstable;
    r.verdict = unstable > 0 ? Verdict::Unstable : Verdict::Stable;
  } else {
    r.verdict = proven_unstable ? Verdict::Unstable : Verdict::Undecided;
  }
  return r;
}

}  // namespace

void RootOptions::validate() const {
  validate_fields(*this);
  require_field(max_collocation_points >= collocation_points, "max_collocation_points", " = {}; it must be >= {} = {}.",
                max_collocation_points, sibling("collocation_points"), collocation_points);
  MSKSTAB_DEMAND(newton_iterations >= 1);
}

Complex characteristic_function(const LinearDelaySystem& y, Complex s) { return CharacteristicFunction(y)(s); }

double relative_residual(const LinearDelaySystem& y, Complex s) {
  return CharacteristicFunction(y).relative_residual(s);
}

template <int Size>
Roots characteristic_roots(const LinearDelaySystemOf<Size>& y, const RootOptions& o) {
  o.validate();
  require_sized(y);
  const CharacteristicFunctionOf<Size> f(y);
  const int adaptive_limit = std::max(o.max_collocation_points, o.adaptive_collocation_points);
  // The roots of the collocation on N + 1 nodes and the certificate of their region. N doubles up to
  // max_collocation_points; beyond it, it grows by half up to adaptive_collocation_points while each
  // step finds more roots in the region (the best attempt is kept).
  std::vector<Complex> roots;
  Certificate c;
  int N = o.collocation_points;
  auto search = [&] {
    int previous_found = -1;
    std::vector<Complex> best_roots;
    Certificate best;
    int best_N = N;
    for (;;) {
      o.stop.throw_if_stopped();
      roots = distinct_roots(f, generator_eigenvalues(y, N), o.newton_iterations);
      c = certify(f, roots, o);
      if (c.complete() || y.T == 0) return;
      if (N < o.max_collocation_points) {
        previous_found = c.count.ok ? c.found : -1;
        N = std::min(2 * N, o.max_collocation_points);
        continue;
      }
      const bool progress = c.count.ok && c.found > previous_found;
      if (best_roots.empty() || (c.count.ok && (!best.count.ok || c.found > best.found))) {
        best_roots = roots;
        best = c;
        best_N = N;
      }
      if (!progress || N >= adaptive_limit) break;
      previous_found = c.found;
      N = std::min(N + N / 2, adaptive_limit);
    }
    roots = best_roots;
    c = best;
    N = best_N;
  };
  search();
  Roots r = summarise(f, roots, c, o);
  // Which of the listed roots are the true rightmost ones: those right of a region whose every root
  // was found. With certify_listed, a region left of the last one listed is counted too, with N
  // raised (as above, up to the adaptive limit) until its roots are all found; else the listed roots
  // left of the certified region are labelled as found only.
  std::size_t list_evaluations = 0;
  for (;;) {
    if (!r.complete) break;
    r.listed_complete_down_to = r.region.sigma;
    if (!o.certify_listed || r.roots.empty() || r.roots.back().real() >= r.region.sigma) break;
    const Certificate list = certify_at(f, roots, edge_below(r.roots.back().real(), roots), o);
    list_evaluations += list.evaluations;
    if (list.complete()) {
      const Roots listed = summarise(f, roots, list, o);  // its multiplicities left of the region too
      r.roots = listed.roots;
      r.residuals = listed.residuals;
      r.listed_complete_down_to = list.region.sigma;
      break;
    }
    if (y.T == 0 || N >= adaptive_limit) break;
    N = N < o.max_collocation_points ? std::min(2 * N, o.max_collocation_points) : std::min(N + N / 2, adaptive_limit);
    o.stop.throw_if_stopped();
    roots = distinct_roots(f, generator_eigenvalues(y, N), o.newton_iterations);
    c = certify(f, roots, o);
    r = summarise(f, roots, c, o);
  }
  r.list_contour_evaluations = list_evaluations;
  r.listed_certified = 0;
  if (r.listed_complete_down_to)
    for (const Complex& s : r.roots) r.listed_certified += s.real() >= *r.listed_complete_down_to;
  r.collocation_points_used = y.T == 0 ? 0 : N;
  return r;
}

std::optional<int> unstable_root_count(const LinearDelaySystem& y, const RootOptions& o) {
  const CharacteristicFunction f(y);
  const RootCount c = count_roots(f, root_region(y, 0.0), o.max_contour_evaluations, o.stop);
  if (!c.ok) return std::nullopt;
  return c.count;
}

template Roots characteristic_roots(const LinearDelaySystem&, const RootOptions&);
template Roots characteristic_roots(const LinearDelaySystemX&, const RootOptions&);

Roots arm_roots(const LinearDelaySystemX& sys, const RootOptions& options) {
  return sys.joints() == 2 ? characteristic_roots(to_fixed(sys), options) : characteristic_roots(sys, options);
}

}  // namespace mskstab::stability
