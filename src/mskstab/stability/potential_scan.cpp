#include "mskstab/stability/potential_scan.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

#include "mskstab/error.hpp"
#include "mskstab/internal/golden_section.hpp"

namespace mskstab::stability {

void PotentialScanOptions::validate() const {
  validate_fields(*this);
  require_field(grid[0] >= 4, "grid", " = [{}, {}]; theta1 needs >= 4 nodes.", grid[0], grid[1]);
  constexpr double kMaxStarts = 1e6;  // Newton starts of one scan (a potential map runs one per target)
  require_field(static_cast<double>(grid[0]) * grid[1] <= kMaxStarts, "grid",
                " = [{}, {}] is {:g} Newton starts; at most {:g}.", grid[0], grid[1],
                static_cast<double>(grid[0]) * grid[1], kMaxStarts);
}

namespace {

double wrap(double a) { return std::remainder(a, 2 * M_PI); }

StationaryType classify(const Vec2& ev, double scale) {
  const double tol = 1e-9 * std::max(scale, 1e-300);
  if (std::abs(ev[0]) <= tol || std::abs(ev[1]) <= tol) return StationaryType::Degenerate;
  if (ev[0] > 0) return StationaryType::Minimum;
  if (ev[1] < 0) return StationaryType::Maximum;
  return StationaryType::Saddle;
}

}  // namespace

PotentialScan scan_potential(const model::ArmModel& m, const Vec2& theta_d, const Vec6& k_e, model::Branch branch,
                             const PotentialScanOptions& o, const StopToken& stop) {
  o.validate();
  const model::Potential P = model::feedforward_potential(m, theta_d, k_e);
  const double sign = branch == model::Branch::Up ? 1.0 : -1.0;
  const double lo = o.edge, hi = M_PI - o.edge;  // |theta2| range
  auto inside = [&](const Vec2& th) { return sign * th[1] >= lo && sign * th[1] <= hi; };
  const double scale = P.v_d.cwiseAbs().maxCoeff() * 0.3;  // N * m: a force times a lever of the arm's size

  PotentialScan out;
  out.v_d_positive = (P.v_d.array() > 0).all();
  auto add = [](std::vector<StationaryPoint>& list, const StationaryPoint& p) {
    for (const auto& q : list)
      if (std::abs(wrap(q.theta[0] - p.theta[0])) < 1e-6 && std::abs(q.theta[1] - p.theta[1]) < 1e-6) return;
    list.push_back(p);
  };
  auto make_point = [&](const Vec2& th) {
    const Eigen::SelfAdjointEigenSolver<Mat2> eig(P.hessian(th));
    return StationaryPoint{th, model::end_point(m.arm, th), classify(eig.eigenvalues(), scale), P.value(th),
                           eig.eigenvalues()};
  };

  for (int i = 0; i < o.grid[0]; ++i)
    for (int j = 0; j < o.grid[1]; ++j) {
      if (j == 0) stop.throw_if_stopped();
      Vec2 th(-M_PI + 2 * M_PI * (i + 0.5) / o.grid[0], sign * (lo + (hi - lo) * (j + 0.5) / o.grid[1]));
      bool converged = false;
      for (int it = 0; it < 50; ++it) {
        const Vec2 g = P.gradient(th);
        if (g.norm() <= 1e-12 * scale) {
          converged = true;
          break;
        }
        const Mat2 H = P.hessian(th);
        Vec2 step = -H.fullPivLu().solve(g);
        if (!step.allFinite()) break;
        const double len = step.norm();
        if (len > 0.3) step *= 0.3 / len;  // trust region of 0.3 rad
        th += step;
        th[0] = wrap(th[0]);
        if (!inside(th) && std::abs(sign * th[1] - 0.5 * (lo + hi)) > 0.5 * (hi - lo) + 0.3) break;
        if (step.norm() <= 1e-14) {
          converged = P.gradient(th).norm() <= 1e-9 * scale;
          break;
        }
      }
      if (converged && inside(th)) add(out.stationary, make_point(th));
    }
  std::sort(out.stationary.begin(), out.stationary.end(), [](const auto& a, const auto& b) { return a.P < b.P; });

  // Minima on the theta2 edges: local minima of P along an edge where P grows into the box.
  const int n = 4 * o.grid[0];
  for (double edge2 : {sign * lo, sign * hi}) {
    const double inward = (edge2 == sign * lo) == (sign > 0) ? 1.0 : -1.0;  // d theta2 pointing into the box
    auto f = [&](double t1) { return P.value(Vec2(t1, edge2)); };
    for (int k = 0; k < n; ++k) {
      const double t = -M_PI + 2 * M_PI * k / n, h = 2 * M_PI / n;
      if (!(f(t) < f(t - h) && f(t) <= f(t + h))) continue;
      const Vec2 th(wrap(golden_section_minimize(f, t - h, t + h, 1e-13).x), edge2);
      if (inward * P.gradient(th)[1] > 0) add(out.boundary_minima, make_point(th));
    }
  }

  const Eigen::SelfAdjointEigenSolver<Mat2> eig_d(P.hessian(theta_d));
  out.hessian_pd_at_target = eig_d.eigenvalues().minCoeff() > 0;
  int minima = 0;
  bool at_target = false;
  for (const auto& p : out.stationary)
    if (p.type == StationaryType::Minimum) {
      ++minima;
      at_target =
          at_target || (std::abs(wrap(p.theta[0] - theta_d[0])) < 1e-6 && std::abs(p.theta[1] - theta_d[1]) < 1e-6);
    }
  out.unique_minimum_at_target = minima == 1 && at_target && out.hessian_pd_at_target && out.boundary_minima.empty();
  return out;
}

}  // namespace mskstab::stability
