#pragma once
// The delay history: every accepted step (t, y, f = y'), interpolated by cubic Hermite polynomials
// (never linearly: a linear interpolant would add an O(h^2) error that no step control sees).
// Before the first point the solution is the constant initial history y0 (the arm at rest). The
// values are doubles, or automatic-differentiation numbers for the sensitivities of a run
// (simulation/sensitivity.hpp), whose history interpolates the delayed sensitivities with the same
// weights.
#include <algorithm>
#include <array>
#include <cstddef>
#include <type_traits>
#include <vector>

namespace mskstab::simulation {

template <std::size_t N, class S = double>
using State = std::array<S, N>;

// The cubic Hermite weights of t in [ta, tb]: y(t) = h00 ya + h10 fa + h01 yb + h11 fb. For any
// number type D: double here, packed doubles in BatchSimulator's lanes; the values V are D, or
// automatic-differentiation numbers over double weights (the sensitivities' history).
template <class D>
struct HermiteWeights {
  D h00, h10, h01, h11;
  [[gnu::always_inline]] HermiteWeights(const D& ta, const D& tb, const D& t) {
    const D h = tb - ta;
    const D s = (t - ta) / h;
    const D s2 = s * s, s3 = s2 * s;
    h00 = 2 * s3 - 3 * s2 + 1, h10 = (s3 - 2 * s2 + s) * h;
    h01 = -2 * s3 + 3 * s2, h11 = (s3 - s2) * h;
  }
  template <class V>
  [[gnu::always_inline]] V operator()(const V& ya, const std::type_identity_t<V>& fa, const std::type_identity_t<V>& yb,
                                      const std::type_identity_t<V>& fb) const {
    return h00 * ya + h10 * fa + h01 * yb + h11 * fb;
  }
};

template <std::size_t N, class S = double>
struct HistoryPoint {
  double t;
  State<N, S> y;
  State<N, S> f;
};

template <std::size_t N, class S = double>
class History {
 public:
  // Starts a new solution: constant y0 for t <= t0. Keeps the buffer's capacity (no allocation on
  // reuse for a run no longer than the longest so far).
  void reset(double t0, const State<N, S>& y0) {
    points_.clear();
    t0_ = t0;
    y0_ = y0;
    cursor_ = 0;
  }
  void reserve(std::size_t n) { points_.reserve(n); }
  void push(double t, const State<N, S>& y, const State<N, S>& f) { points_.push_back({t, y, f}); }

  const std::vector<HistoryPoint<N, S>>& points() const { return points_; }
  std::size_t size() const { return points_.size(); }
  double t0() const { return t0_; }
  const State<N, S>& initial() const { return y0_; }

  // y(t) from the cubic Hermite interpolant of the stored points; y0 for t <= t0; the last point for
  // t beyond it (queries there arise only from rounding of t - T).
  void eval(double t, State<N, S>& y) const {
    const std::size_t n = points_.size();
    if (t <= t0_ || n == 0) {
      y = y0_;
      return;
    }
    if (t >= points_[n - 1].t) {
      y = points_[n - 1].y;
      return;
    }
    std::size_t k = locate(t);
    hermite(points_[k], points_[k + 1], t, y);
  }

  // Index k with points[k].t <= t < points[k+1].t (requires points.front().t <= t < points.back().t).
  // Amortised O(1) for the near-monotone queries of an integration.
  std::size_t locate(double t) const {
    const std::size_t n = points_.size();
    std::size_t k = std::min(cursor_, n - 2);
    if (points_[k].t <= t && t < points_[k + 1].t) return k;
    if (k + 2 < n && points_[k + 1].t <= t && t < points_[k + 2].t) return cursor_ = k + 1;
    auto it = std::upper_bound(points_.begin(), points_.end(), t,
                               [](double v, const HistoryPoint<N, S>& p) { return v < p.t; });
    k = static_cast<std::size_t>(it - points_.begin()) - 1;
    return cursor_ = k;
  }

  static void hermite(const HistoryPoint<N, S>& a, const HistoryPoint<N, S>& b, double t, State<N, S>& y) {
    const HermiteWeights<double> w(a.t, b.t, t);
    for (std::size_t i = 0; i < N; ++i) y[i] = w(a.y[i], a.f[i], b.y[i], b.f[i]);
  }

 private:
  std::vector<HistoryPoint<N, S>> points_;
  double t0_ = 0.0;
  State<N, S> y0_{};
  mutable std::size_t cursor_ = 0;
};

}  // namespace mskstab::simulation
