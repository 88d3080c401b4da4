#pragma once
// Independent references for the root tests, written apart from the library's algorithms:
// seeded random linearisations of the arm, a plain winding-number count (uniform sampling refined
// by bisection wherever arg f jumps, no derivative bounds), the full first-order Chebyshev
// generator of size 4(N+1) (the library collocates a reduced form of size 2N+4), and the complex
// Lambert W function.
#include <algorithm>
#include <cmath>
#include <complex>
#include <functional>
#include <optional>
#include <random>
#include <vector>

#include <Eigen/Eigenvalues>

#include "mskstab/control/controller.hpp"
#include "mskstab/error.hpp"
#include "mskstab/stability/linearization.hpp"
#include "mskstab/stability/roots.hpp"

namespace mskstab::test {

using stability::Complex;
using stability::LinearDelaySystem;

struct ArmCase {
  LinearDelaySystem sys;
  Vec2 x_d;
  double kp, kv, gamma;
};

// The FB+FF linearisation at a random reachable target with kp, kv, gamma and T drawn uniformly
// from the given ranges; targets where v_d is not positive are redrawn.
inline std::vector<ArmCase> random_arm_cases(int n, unsigned seed, double kp_max = 150, double kv_max = 40,
                                             double gamma_max = 400, double t_max = 1.0) {
  const model::ArmModel m = model::paper_model();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> r(0.08, 0.54), a(-M_PI, M_PI), kp(1, kp_max), kv(0.5, kv_max),
      gamma(1, gamma_max), T(0.02, t_max);
  std::vector<ArmCase> out;
  while (static_cast<int>(out.size()) < n) {
    const double rr = r(rng), aa = a(rng);
    ArmCase c{{}, Vec2(rr * std::cos(aa), rr * std::sin(aa)), kp(rng), kv(rng), gamma(rng)};
    control::ControllerOptions o;
    o.fbff = {Vec2::Constant(c.kp), Vec2::Constant(c.kv), c.gamma, std::nullopt};
    o.delay = T(rng);
    try {
      c.sys = stability::linearize(m, control::make_controller(m, o, c.x_d, model::Branch::Up));
    } catch (const InputError&) {
      continue;  // v_d not positive there, or W rank-deficient
    }
    out.push_back(c);
  }
  return out;
}

inline Complex det_delta(const LinearDelaySystem& y, Complex s) {
  const Eigen::Matrix2cd D = s * s * y.M.cast<Complex>() + s * y.D.cast<Complex>() + y.K.cast<Complex>() +
                             std::exp(-s * y.T) * (s * y.Bv.cast<Complex>() + y.Bp.cast<Complex>());
  return D.determinant();
}

// Winding number of f along the closed polyline, by sampling each side at `n` points and
// bisecting any step where arg f turns by more than 0.25 rad (down to 2^-40 of the side). Empty
// when a step cannot be resolved (a root on the contour).
inline std::optional<int> winding_count_of(const std::function<Complex(Complex)>& f,
                                           const std::vector<Complex>& corners, int n = 256) {
  double total = 0;
  bool ok = true;
  std::function<void(Complex, Complex, Complex, Complex, int)> step = [&](Complex a, Complex b, Complex fa, Complex fb,
                                                                          int depth) {
    const double d = std::arg(fb / fa);
    if (std::abs(d) <= 0.25) {
      total += d;
      return;
    }
    if (depth > 40) {
      ok = false;
      return;
    }
    const Complex m = 0.5 * (a + b), fm = f(m);
    step(a, m, fa, fm, depth + 1);
    step(m, b, fm, fb, depth + 1);
  };
  for (std::size_t e = 0; e < corners.size() && ok; ++e) {
    const Complex a = corners[e], b = corners[(e + 1) % corners.size()];
    Complex prev = a, fprev = f(a);
    for (int k = 1; k <= n && ok; ++k) {
      const Complex s = a + (b - a) * (double(k) / n), fs = f(s);
      step(prev, s, fprev, fs, 0);
      prev = s;
      fprev = fs;
    }
  }
  if (!ok) return std::nullopt;
  const double turns = total / (2 * M_PI);
  if (std::abs(turns - std::round(turns)) > 1e-6) return std::nullopt;
  return static_cast<int>(std::round(turns));
}

// The same for det Delta of a two-joint system.
inline std::optional<int> winding_count(const LinearDelaySystem& y, const std::vector<Complex>& corners, int n = 256) {
  return winding_count_of([&](Complex s) { return det_delta(y, s); }, corners, n);
}

// Roots in [sigma, H] x [-H, H] by the plain winding count, with the sampling quadrupled until two
// successive counts agree (a coarse sampling can step over a pair of roots near the contour).
inline std::optional<int> count_in_rectangle(const LinearDelaySystem& y, double sigma, double H) {
  const std::vector<Complex> corners{{H, -H}, {H, H}, {sigma, H}, {sigma, -H}};
  std::optional<int> prev = winding_count(y, corners, 256);
  for (int n = 1024; n <= (1 << 18); n *= 4) {
    const std::optional<int> next = winding_count(y, corners, n);
    if (next && prev && *next == *prev) return next;
    prev = next;
  }
  return std::nullopt;
}

// Roots from the full first-order generator (size 4(N+1)), each polished by plain Newton on
// det Delta with a numerical derivative; the distinct ones with relative residual <= 1e-9.
inline std::vector<Complex> full_generator_roots(const LinearDelaySystem& y, int N) {
  Eigen::Matrix4d A0 = Eigen::Matrix4d::Zero(), A1 = Eigen::Matrix4d::Zero();
  const Mat2 Mi = y.M.inverse();
  A0.block<2, 2>(0, 2).setIdentity();
  A0.block<2, 2>(2, 0) = -Mi * y.K;
  A0.block<2, 2>(2, 2) = -Mi * y.D;
  A1.block<2, 2>(2, 0) = -Mi * y.Bp;
  A1.block<2, 2>(2, 2) = -Mi * y.Bv;
  Eigen::VectorXd x(N + 1);
  for (int j = 0; j <= N; ++j) x[j] = std::cos(M_PI * j / N);
  Eigen::MatrixXd D(N + 1, N + 1);
  auto c = [N](int j) { return (j == 0 || j == N ? 2.0 : 1.0) * ((j % 2) ? -1.0 : 1.0); };
  for (int i = 0; i <= N; ++i) {
    double sum = 0;
    for (int j = 0; j <= N; ++j)
      if (i != j) sum += D(i, j) = c(i) / c(j) / (x[i] - x[j]);
    D(i, i) = -sum;
  }
  D *= 2.0 / y.T;
  const int size = 4 * (N + 1);
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(size, size);
  A.block<4, 4>(0, 0) = A0;
  A.block<4, 4>(0, 4 * N) += A1;
  for (int i = 1; i <= N; ++i)
    for (int j = 0; j <= N; ++j)
      for (int k = 0; k < 4; ++k) A(4 * i + k, 4 * j + k) = D(i, j);
  const Eigen::VectorXcd ev = Eigen::EigenSolver<Eigen::MatrixXd>(A, false).eigenvalues();
  std::vector<Complex> out;
  for (const Complex& e : ev) {
    Complex s = e;
    for (int it = 0; it < 60; ++it) {
      const double h = 1e-7 * (1 + std::abs(s));
      const Complex f = det_delta(y, s), df = (det_delta(y, s + h) - det_delta(y, s - h)) / (2 * h);
      if (df == 0.0) break;
      const Complex d = f / df;
      s -= d;
      if (std::abs(d) < 1e-14 * (1 + std::abs(s))) break;
    }
    if (!(stability::relative_residual(y, s) <= 1e-9)) continue;
    if (std::none_of(out.begin(), out.end(), [&](Complex r) { return std::abs(r - s) < 1e-6 * (1 + std::abs(s)); }))
      out.push_back(s);
  }
  return out;
}

// Complex Lambert W on branch k: w e^w = z, by Halley's iteration from the asymptotic series.
inline Complex lambert_w(Complex z, int k) {
  const Complex L1 = std::log(z) + Complex(0, 2 * M_PI * k), L2 = std::log(L1);
  Complex w =
      (k == 0 && std::abs(z) < 1) ? Complex(0.5 * std::abs(z)) * std::exp(Complex(0, std::arg(z))) : L1 - L2 + L2 / L1;
  for (int it = 0; it < 100; ++it) {
    const Complex ew = std::exp(w), f = w * ew - z;
    const Complex d = f / (ew * (w + 1.0) - (w + 2.0) * f / (2.0 * w + 2.0));
    w -= d;
    if (std::abs(d) < 1e-15 * (1 + std::abs(w))) break;
  }
  return w;
}

}  // namespace mskstab::test
