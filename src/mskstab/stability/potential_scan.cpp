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

// The type of a stationary point from its Hessian's eigenvalues (ascending), degenerate where one
// is zero to 1e-9 of the potential's scale.
template <class V>
StationaryType classify(const V& ev, double scale) {
  const double tol = 1e-9 * std::max(scale, 1e-300);
  for (int i = 0; i < int(ev.size()); ++i)
    if (std::abs(ev[i]) <= tol) return StationaryType::Degenerate;
  if (ev[0] > 0) return StationaryType::Minimum;
  if (ev[ev.size() - 1] < 0) return StationaryType::Maximum;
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

namespace {

using model::JointMatrix;
using model::JointVector;

// P (14), its gradient -W v_d and its Hessian K_ff on a chain.
struct ChainPotential {
  const model::PlanarArm& arm;
  model::MuscleVector<double> v_d, q_d;
  double value(const JointVector<double>& th) const {
    model::MuscleVector<double> q;
    model::MuscleJacobianMatrix<double> W;
    model::muscle_lengths(arm.muscles, model::frames(arm.chain, th), q, W);
    return v_d.dot(q - q_d);
  }
  // The gradient and the Hessian at th.
  void derivatives(const JointVector<double>& th, JointVector<double>& g, JointMatrix<double>& H) const {
    const model::MusclePathsKinematics<double> k =
        model::muscle_paths_kinematics(arm.muscles, model::frames(arm.chain, th));
    g = -(k.W * v_d);
    H = JointMatrix<double>::Zero(arm.joints(), arm.joints());
    for (int i = 0; i < arm.muscle_count(); ++i) H += v_d[i] * k.q_hessian[i];
  }
};

// A face of the box: each joint after the first free (0), at its lower end (-1) or at its upper (+1).
using Face = std::array<int, model::kMaxJoints>;

}  // namespace

ChainPotentialScan scan_potential(const model::PlanarArm& arm, const JointVector<double>& theta_d,
                                  const model::MuscleVector<double>& v_d, const PotentialScanOptions& o,
                                  const StopToken& stop) {
  o.validate();
  const int n = arm.joints();
  model::MuscleVector<double> q_d;
  model::MuscleJacobianMatrix<double> W_d;
  model::muscle_lengths(arm.muscles, model::frames(arm.chain, theta_d), q_d, W_d);
  const ChainPotential P{arm, v_d, q_d};
  const double scale = v_d.cwiseAbs().maxCoeff() * 0.3;  // N * m, as for the paper's arm
  ChainPotentialScan out;
  out.v_d_positive = (v_d.array() > 0).all();
  out.lower = out.upper = JointVector<double>::Zero(n);
  for (int i = 1; i < n; ++i) {  // the target's side of straight
    const double s = theta_d[i] < 0 ? -1.0 : 1.0;
    out.lower[i] = s > 0 ? o.edge : -(M_PI - o.edge);
    out.upper[i] = s > 0 ? M_PI - o.edge : -o.edge;
  }
  auto inside = [&](const JointVector<double>& th) {
    for (int i = 1; i < n; ++i)
      if (th[i] < out.lower[i] - 1e-12 || th[i] > out.upper[i] + 1e-12) return false;
    return true;
  };
  auto same = [&](const JointVector<double>& a, const JointVector<double>& b) {
    if (std::abs(wrap(a[0] - b[0])) >= 1e-6) return false;
    for (int i = 1; i < n; ++i)
      if (std::abs(a[i] - b[i]) >= 1e-6) return false;
    return true;
  };
  auto add = [&](std::vector<ChainStationaryPoint>& list, const JointVector<double>& th) {
    for (const auto& q : list)
      if (same(q.theta, th)) return;
    JointVector<double> g;
    JointMatrix<double> H;
    P.derivatives(th, g, H);
    const Eigen::SelfAdjointEigenSolver<JointMatrix<double>> eig(H);
    list.push_back({th, model::end_point(arm.chain, model::frames(arm.chain, th)), classify(eig.eigenvalues(), scale),
                    P.value(th), eig.eigenvalues()});
  };

  // Every face, the interior (all free) first; the starts each takes, bounded before any work.
  std::vector<Face> faces;
  Face f{};
  const auto count = static_cast<std::size_t>(std::pow(3.0, n - 1));
  double starts = 0;
  for (std::size_t c = 0; c < count; ++c) {
    std::size_t r = c;
    int free_joints = 0;
    for (int i = 1; i < n; ++i, r /= 3) {
      f[i] = int(r % 3) == 2 ? -1 : int(r % 3);
      free_joints += f[i] == 0;
    }
    faces.push_back(f);
    starts += o.grid[0] * std::pow(double(o.grid[1]), free_joints);
  }
  constexpr double kMaxStarts = 1e6;
  within("potential", [&] {
    require_field(starts <= kMaxStarts, "grid",
                  " = [{}, {}] is {:g} Newton starts on the {}-joint arm \"{}\" ({} along joint 1 times {} along each "
                  "later joint, and the faces); at most {:g}.",
                  o.grid[0], o.grid[1], starts, n, arm.name, o.grid[0], o.grid[1], kMaxStarts, kMaxStarts);
  });

  for (const Face& face : faces) {
    std::vector<int> free{0};  // the coordinates Newton moves: joint 1 and the free later joints
    for (int i = 1; i < n; ++i)
      if (face[i] == 0) free.push_back(i);
    const bool interior = int(free.size()) == n;
    const int k = int(free.size());
    JointVector<double> start = theta_d;
    for (int i = 1; i < n; ++i)
      if (face[i] != 0) start[i] = face[i] < 0 ? out.lower[i] : out.upper[i];
    std::size_t nodes = std::size_t(o.grid[0]);
    for (int j = 1; j < k; ++j) nodes *= std::size_t(o.grid[1]);
    for (std::size_t node = 0; node < nodes; ++node) {
      if (node % 256 == 0) stop.throw_if_stopped();
      ++out.starts;
      JointVector<double> th = start;
      std::size_t r = node;
      th[0] = -M_PI + 2 * M_PI * (double(r % o.grid[0]) + 0.5) / o.grid[0];
      r /= o.grid[0];
      for (int j = 1; j < k; ++j, r /= o.grid[1]) {
        const int i = free[j];
        th[i] = out.lower[i] + (out.upper[i] - out.lower[i]) * (double(r % o.grid[1]) + 0.5) / o.grid[1];
      }
      // Newton's method on the free coordinates, trust region 0.3 rad, as for the paper's arm.
      bool converged = false;
      Eigen::VectorXd gf(k);
      Eigen::MatrixXd Hf(k, k);
      JointVector<double> g;
      JointMatrix<double> H;
      for (int it = 0; it < 50; ++it) {
        P.derivatives(th, g, H);
        for (int a = 0; a < k; ++a) {
          gf[a] = g[free[a]];
          for (int b = 0; b < k; ++b) Hf(a, b) = H(free[a], free[b]);
        }
        if (!gf.allFinite()) break;
        if (gf.norm() <= 1e-12 * scale) {
          converged = true;
          break;
        }
        Eigen::VectorXd step = -Hf.fullPivLu().solve(gf);
        if (!step.allFinite()) break;
        const double len = step.norm();
        if (len > 0.3) step *= 0.3 / len;
        for (int a = 0; a < k; ++a) th[free[a]] += step[a];
        th[0] = wrap(th[0]);
        bool far = false;  // well outside the box: abandoned
        for (int a = 1; a < k; ++a) {
          const int i = free[a];
          far = far || th[i] < out.lower[i] - 0.3 || th[i] > out.upper[i] + 0.3;
        }
        if (far) break;
        if (step.norm() <= 1e-14) {
          P.derivatives(th, g, H);
          double norm = 0;
          for (int a = 0; a < k; ++a) norm += g[free[a]] * g[free[a]];
          converged = std::sqrt(norm) <= 1e-9 * scale;
          break;
        }
      }
      if (!converged || !inside(th)) continue;
      if (interior) {
        add(out.stationary, th);
        continue;
      }
      // On a face: a minimum of P restricted to it, with P growing into the box across each fixed joint.
      P.derivatives(th, g, H);
      for (int a = 0; a < k; ++a)
        for (int b = 0; b < k; ++b) Hf(a, b) = H(free[a], free[b]);
      if (Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Hf).eigenvalues()[0] <= 1e-9 * scale) continue;
      bool grows_inward = true;
      for (int i = 1; i < n; ++i)
        if (face[i] != 0) grows_inward = grows_inward && -face[i] * g[i] > 0;
      if (grows_inward) add(out.boundary_minima, th);
    }
  }
  std::sort(out.stationary.begin(), out.stationary.end(), [](const auto& a, const auto& b) { return a.P < b.P; });
  std::sort(out.boundary_minima.begin(), out.boundary_minima.end(),
            [](const auto& a, const auto& b) { return a.P < b.P; });

  JointVector<double> g;
  JointMatrix<double> H;
  P.derivatives(theta_d, g, H);
  out.hessian_pd_at_target = Eigen::SelfAdjointEigenSolver<JointMatrix<double>>(H).eigenvalues()[0] > 0;
  int minima = 0;
  bool at_target = false;
  for (const auto& p : out.stationary)
    if (p.type == StationaryType::Minimum) {
      ++minima;
      at_target = at_target || same(p.theta, theta_d);
    }
  out.unique_minimum_at_target = minima == 1 && at_target && out.hessian_pd_at_target && out.boundary_minima.empty();
  return out;
}

}  // namespace mskstab::stability
