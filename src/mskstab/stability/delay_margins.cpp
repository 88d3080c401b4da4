#include "mskstab/stability/delay_margins.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <type_traits>

#include <fmt/format.h>
#include <Eigen/LU>

#include "mskstab/stability/root_count.hpp"

namespace mskstab::stability {

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
// A polished crossing is accepted when |det Delta(i w; T)| is below this, relative to its terms.
constexpr double kResidualTol = 1e-10;
// A root z of det(P + z Q) counts as on the unit circle within this; generous on purpose: a cut at
// a candidate that is no crossing costs one count, a missed crossing would cost a wrong verdict.
constexpr double kUnitTolerance = 1e-3;
// Rounding of the resultant's coefficients and of their evaluation, in units of the majorant with
// absolute coefficients (a few hundred operations deep; generous).
constexpr double kResultantRounding = 512 * kEps;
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
  for (std::size_t f = 0; f < s.size(); ++f) factors.push_back({s[f], sa[f]});
  return factors;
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

// F(w, T) = det Delta(i w) at delay T, with dF/dw and dF/dT.
void crossing_residual(const LinearDelaySystem& y, double w, double T, Complex& F, Complex& Fw, Complex& FT) {
  LinearDelaySystem yt = y;
  yt.T = T;
  const Complex s(0, w), e = std::exp(-s * T);
  Complex f1, f2;
  CharacteristicFunction(yt).derivatives(s, F, f1, f2);
  Fw = Complex(0, 1) * f1;
  auto delta = [&](int i, int j) {
    return s * s * y.M(i, j) + s * y.D(i, j) + y.K(i, j) + e * (s * y.Bv(i, j) + y.Bp(i, j));
  };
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

// A crossing frequency with the first of its crossing delays, T0 + 2 pi m / w (m >= 0).
struct CrossingPhase {
  double omega, first_delay;
  bool isolated;  // from a simple zero of S; else a window around each delay stays undecided
};

// Every (w, T0) at the candidate frequency: one per root z on the unit circle.
std::vector<CrossingPhase> crossing_phases(const LinearDelaySystem& y, double w, bool isolated) {
  std::vector<CrossingPhase> out;
  for (const Complex& z : roots_of(crossing_quadratic(y, w))) {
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
  constexpr double kRounding = kResultantRounding / kEps * epsilon_of<R>();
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
template <class R>
bool isolate_resultant(const LinearDelaySystem& y, double rho, double u_max, std::vector<CandidateFrequency>& zeros) {
  std::size_t evaluations = 0;
  zeros.clear();
  for (const Factor<R>& f : resultant_factors<R>(y, rho))
    if (!isolate_zeros(f, u_max, evaluations, zeros)) return false;
  return true;
}

}  // namespace

std::optional<std::vector<CandidateFrequency>> crossing_frequencies(const LinearDelaySystem& y, double omega_max) {
  if (y.Bv.isZero(0) && y.Bp.isZero(0)) return std::vector<CandidateFrequency>{};  // no delayed term: nothing crosses
  const double rho = std::max(1.0, omega_max);
  const double u_max = omega_max / rho * (1 + 1e-9);
  std::vector<CandidateFrequency> zeros;  // in u
  if (!isolate_resultant<double>(y, rho, u_max, zeros) && !isolate_resultant<Quad>(y, rho, u_max, zeros))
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

DelayMargins delay_margins(const LinearDelaySystem& y0, double t_max, const RootOptions& o) {
  o.validate();
  std::size_t budget = kMarginEvaluationFactor * o.max_contour_evaluations;
  bool out_of_evaluations = false;  // the last count failed for want of evaluations
  auto count_unstable = [&](const LinearDelaySystem& y) -> std::optional<int> {
    o.stop.throw_if_stopped();
    out_of_evaluations = budget == 0;
    if (budget == 0) return std::nullopt;
    const std::size_t allowed = std::min(budget, o.max_contour_evaluations);
    const RootCount c = count_roots(CharacteristicFunction(y), root_region(y, 0.0), allowed, o.stop);
    budget -= std::min(budget, c.evaluations);
    out_of_evaluations = !c.ok && c.evaluations >= allowed;
    if (!c.ok) return std::nullopt;
    return c.count;
  };
  DelayMargins out;
  out.certified_up_to = t_max;
  LinearDelaySystem y = y0;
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
      LinearDelaySystem yi = y0;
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

}  // namespace mskstab::stability
