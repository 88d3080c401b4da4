#include "mskstab/design/force_design.hpp"

#include <chrono>
#include <memory>

#include <fmt/format.h>
#include <Eigen/Eigenvalues>

#include "mskstab/error.hpp"

namespace mskstab::design {

namespace {

struct ForceTarget {
  Mat6 N;                 // I - W+ W at the target
  std::array<Mat2, 6> G;  // K_ff = sum_j k_j G_j (K_ff is linear in k_e)
};

double det2(const Mat2& a, const Mat2& b) {  // bilinear: det(a + b) - det(a) - det(b)
  return a(0, 0) * b(1, 1) + b(0, 0) * a(1, 1) - a(0, 1) * b(1, 0) - b(0, 1) * a(1, 0);
}

std::vector<ForceTarget> force_targets(const model::ArmModel& m, const std::vector<Vec2>& thetas) {
  std::vector<ForceTarget> out;
  for (const Vec2& th : thetas) {
    ForceTarget t;
    const model::MuscleKinematics k = model::muscle_kinematics(m.muscles, th);
    t.N = Mat6::Identity() - model::pseudo_inverse(k.W) * k.W;  // (8)
    for (int j = 0; j < 6; ++j) {
      t.G[j].setZero();
      for (int i = 0; i < 6; ++i) t.G[j] += t.N(i, j) * k.q_hessian[i];  // Hessian of P = sum_i v_i d2q_i
    }
    out.push_back(t);
  }
  return out;
}

Mat2 stiffness(const ForceTarget& t, const Vec6& k) {
  Mat2 K = Mat2::Zero();
  for (int j = 0; j < 6; ++j) K += k[j] * t.G[j];
  return K;
}

Vec6 to_vec6(const Vector& x) {
  Vec6 v;
  for (int i = 0; i < 6; ++i) v[i] = x[i];
  return v;
}

}  // namespace

Problem force_problem(const model::ArmModel& m, const std::vector<Vec2>& thetas, const ForceDesignOptions& o) {
  o.validate();
  const auto T = std::make_shared<std::vector<ForceTarget>>(force_targets(m, thetas));
  Problem p;
  p.names = {"k_e1", "k_e2", "k_e3", "k_e4", "k_e5", "k_e6"};
  p.lower.assign(6, -o.k_bound);
  p.upper.assign(6, o.k_bound);
  // Start: the least uniform k_e meeting the constraints, times 1.2 (feasible when it exists).
  p.start.assign(6, 1.0);
  Vec6 c = Vec6::Zero();  // objective sum_t 1^T N_t k
  for (const auto& t : *T) c += t.N.transpose() * Vec6::Ones();
  p.objective = [c](const Vector& x) { return c.dot(to_vec6(x)); };
  p.objective_gradient = [c](const Vector&, Vector& g) { g.assign(c.data(), c.data() + 6); };
  for (std::size_t t = 0; t < T->size(); ++t) {
    for (int i = 0; i < 6; ++i) p.constraint_names.push_back(fmt::format("target {}: v_d[{}] >= v_min", t + 1, i + 1));
    p.constraint_names.push_back(fmt::format("target {}: trace(K_ff) >= 2 kappa", t + 1));
    p.constraint_names.push_back(fmt::format("target {}: det(K_ff - kappa I) >= 0", t + 1));
  }
  const double vmin = o.v_min, kappa = o.kappa;
  p.constraints = [T, vmin, kappa](const Vector& x, Vector& g) {
    const Vec6 k = to_vec6(x);
    g.clear();
    for (const auto& t : *T) {
      const Vec6 v = t.N * k;
      for (int i = 0; i < 6; ++i) g.push_back(vmin - v[i]);
      const Mat2 A = stiffness(t, k) - kappa * Mat2::Identity();
      g.push_back(-A.trace());
      g.push_back(-A.determinant());
    }
  };
  p.constraint_jacobian = [T, kappa](const Vector& x, std::vector<Vector>& J) {
    const Vec6 k = to_vec6(x);
    J.clear();
    for (const auto& t : *T) {
      for (int i = 0; i < 6; ++i) {
        Vector row(6);
        for (int j = 0; j < 6; ++j) row[j] = -t.N(i, j);
        J.push_back(row);
      }
      const Mat2 A = stiffness(t, k) - kappa * Mat2::Identity();
      Vector tr(6), det(6);
      for (int j = 0; j < 6; ++j) {
        tr[j] = -t.G[j].trace();
        det[j] = -det2(A, t.G[j]);  // d det(A) = det2(A, dA)
      }
      J.push_back(tr);
      J.push_back(det);
    }
  };
  p.lagrangian_hessian = [T](const Vector&, double, const Vector& lambda, Vector& H) {
    H.assign(36, 0.0);  // objective and v, trace constraints are linear; -det is quadratic
    for (std::size_t t = 0; t < T->size(); ++t) {
      const double l = lambda[t * 8 + 7];
      for (int a = 0; a < 6; ++a)
        for (int b = 0; b < 6; ++b) H[a * 6 + b] += -l * det2((*T)[t].G[a], (*T)[t].G[b]);
    }
  };
  // Least uniform gamma: v = gamma N 1 >= v_min and gamma lmin(K(1)) >= kappa.
  double gamma = 0;
  for (const auto& t : *T) {
    const Vec6 v1 = t.N * Vec6::Ones();
    const double lmin = Eigen::SelfAdjointEigenSolver<Mat2>(stiffness(t, Vec6::Ones())).eigenvalues()[0];
    gamma = std::max({gamma, v1.minCoeff() > 0 ? vmin / v1.minCoeff() : 1e300, lmin > 0 ? kappa / lmin : 1e300});
  }
  if (gamma < 1e300) p.start.assign(6, 1.2 * gamma);
  return p;
}

ForceDesign design_force(const model::ArmModel& m, const std::vector<Vec2>& thetas, const ForceDesignOptions& o) {
  const Problem p = force_problem(m, thetas, o);
  ForceDesign d;
  if (o.solver == Solver::Ipopt) {
    IpoptOptions io;
    io.exact_hessian = true;
    io.tol = 1e-10;
    d.summary = solve_ipopt(p, io);
  } else {
    NloptOptions no;
    no.algorithm = "";
    no.local_algorithm = "LD_SLSQP";  // exact gradients of the force problem
    no.local_evaluations = 2000;
    no.xtol_rel = 1e-12;
    no.constraint_tol = 1e-9;
    d.summary = solve_nlopt(p, no);
  }
  d.k_e = to_vec6(d.summary.x);
  const auto T = force_targets(m, thetas);
  double gamma = 0, uniform_sum = 0;
  for (const auto& t : T) {
    const Vec6 v = t.N * d.k_e;
    d.v_d.push_back(v);
    d.total_force += v.sum();
    d.stiffness_eigenvalues.push_back(Eigen::SelfAdjointEigenSolver<Mat2>(stiffness(t, d.k_e)).eigenvalues());
    const Vec6 v1 = t.N * Vec6::Ones();
    const double lmin = Eigen::SelfAdjointEigenSolver<Mat2>(stiffness(t, Vec6::Ones())).eigenvalues()[0];
    gamma =
        std::max({gamma, v1.minCoeff() > 0 ? o.v_min / v1.minCoeff() : INFINITY, lmin > 0 ? o.kappa / lmin : INFINITY});
    uniform_sum += v1.sum();
  }
  d.uniform_gamma = gamma;
  d.uniform_total_force = gamma * uniform_sum;
  return d;
}

std::vector<Vec2> force_design_thetas(const scenario::Setup& setup, const ForceDesignOptions& o) {
  if (o.targets.empty()) return {scenario::target_angles(setup)};
  std::vector<Vec2> thetas;
  for (std::size_t i = 0; i < o.targets.size(); ++i)
    thetas.push_back(
        model::inverse_kinematics(setup.arm, o.targets[i], setup.scenario.branch, fmt::format("targets[{}]", i + 1)));
  return thetas;
}

ForceDesignResult force_design_analysis(const scenario::Setup& setup, const ForceDesignOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  setup.validate();
  o.validate();
  const model::ArmModel m = scenario::build_model(setup);
  ForceDesignResult r;
  r.options = o;
  r.targets = o.targets.empty() ? std::vector<Vec2>{setup.scenario.x_d} : o.targets;
  r.thetas = force_design_thetas(setup, o);
  r.design = design_force(m, r.thetas, o);
  r.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace mskstab::design
