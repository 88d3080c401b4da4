#include "mskstab/design/force_design.hpp"

#include <chrono>
#include <memory>

#include <fmt/format.h>
#include <Eigen/Eigenvalues>

#include "mskstab/error.hpp"

namespace mskstab::design {

namespace {

// One target of the design on an arm of m muscles and n joints: M and N fixed (6, 2) for the paper's
// arm, Eigen::Dynamic for any other (on the heap: the design is no hot path).
template <int M, int N>
struct ForceTarget {
  using MuscleVec = Eigen::Matrix<double, M, 1>;
  using JointMat = Eigen::Matrix<double, N, N>;
  Eigen::Matrix<double, M, M> N_;  // I - W+ W at the target (8)
  std::vector<JointMat> G;         // K_ff = sum_j k_j G_j (K_ff is linear in k_e)
};
using PaperTarget = ForceTarget<6, 2>;
using ChainTarget = ForceTarget<Eigen::Dynamic, Eigen::Dynamic>;

double det2(const Mat2& a, const Mat2& b) {  // bilinear: det(a + b) - det(a) - det(b)
  return a(0, 0) * b(1, 1) + b(0, 0) * a(1, 1) - a(0, 1) * b(1, 0) - b(0, 1) * a(1, 0);
}
template <class A>
double det2(const A& a, const A& b) {  // the same on a dynamic 2 x 2
  return det2(Mat2(a), Mat2(b));
}

// G_j = sum_i N_ij d2q_i: the Hessian of P = sum_i v_i (q_i - q_i,d) with v = N k.
template <class T, class H>
void fill_stiffness_basis(T& t, const H& q_hessian, int m, int n) {
  t.G.resize(std::size_t(m));
  for (int j = 0; j < m; ++j) {
    t.G[j] = T::JointMat::Zero(n, n);
    for (int i = 0; i < m; ++i) t.G[j] += t.N_(i, j) * q_hessian[i];
  }
}

std::vector<PaperTarget> force_targets(const model::ArmModel& m, const std::vector<Vec2>& thetas) {
  std::vector<PaperTarget> out;
  for (const Vec2& th : thetas) {
    PaperTarget t;
    const model::MuscleKinematics k = model::muscle_kinematics(m.muscles, th);
    t.N_ = Mat6::Identity() - model::pseudo_inverse(k.W) * k.W;  // (8)
    fill_stiffness_basis(t, k.q_hessian, 6, 2);
    out.push_back(t);
  }
  return out;
}

std::vector<ChainTarget> force_targets(const model::PlanarArm& arm,
                                       const std::vector<model::JointVector<double>>& thetas) {
  std::vector<ChainTarget> out;
  const int m = arm.muscle_count(), n = arm.joints();
  for (const model::JointVector<double>& th : thetas) {
    ChainTarget t;
    const model::MusclePathsKinematics<double> k =
        model::muscle_paths_kinematics(arm.muscles, model::frames(arm.chain, th));
    control::require_full_rank(arm, k.W, th);  // W+ needs W of full row rank (7)
    const Eigen::MatrixXd W = k.W;
    t.N_ = Eigen::MatrixXd::Identity(m, m) - W.transpose() * (W * W.transpose()).ldlt().solve(W);  // I - W+ W (7), (8)
    fill_stiffness_basis(t, k.q_hessian, m, n);
    out.push_back(t);
  }
  return out;
}

template <class T>
typename T::JointMat stiffness(const T& t, const typename T::MuscleVec& k) {
  const int n = int(t.G.front().rows());
  typename T::JointMat K = T::JointMat::Zero(n, n);
  for (int j = 0; j < int(k.size()); ++j) K += k[j] * t.G[j];
  return K;
}

template <class T>
typename T::MuscleVec to_vector(const Vector& x) {
  typename T::MuscleVec v(int(x.size()));
  for (int i = 0; i < int(x.size()); ++i) v[i] = x[i];
  return v;
}

// The principal minors of A (n != 2: K_ff - kappa I is positive semidefinite exactly when every one
// is >= 0), and their gradients along each G_j (d det A_S = sum_ab cof(A_S)_ab dA_ab).
struct Minors {
  std::vector<unsigned> subsets;  // bit masks of the 2^n - 1 nonempty index sets
  explicit Minors(int n) {
    for (unsigned s = 1; s < (1u << n); ++s) subsets.push_back(s);
  }
  static std::vector<int> indices(unsigned s) {
    std::vector<int> out;
    for (int i = 0; s >> i; ++i)
      if (s >> i & 1u) out.push_back(i);
    return out;
  }
  static Eigen::MatrixXd sub(const Eigen::MatrixXd& A, const std::vector<int>& r, const std::vector<int>& c) {
    Eigen::MatrixXd B(r.size(), c.size());
    for (std::size_t a = 0; a < r.size(); ++a)
      for (std::size_t b = 0; b < c.size(); ++b) B(a, b) = A(r[a], c[b]);
    return B;
  }
  static double det(const Eigen::MatrixXd& A) { return A.size() == 0 ? 1.0 : A.determinant(); }
  // det A_S and its cofactor matrix.
  static std::pair<double, Eigen::MatrixXd> value_and_cofactors(const Eigen::MatrixXd& A, unsigned s) {
    const std::vector<int> S = indices(s);
    const int k = int(S.size());
    Eigen::MatrixXd cof(k, k);
    for (int a = 0; a < k; ++a)
      for (int b = 0; b < k; ++b) {
        std::vector<int> r, c;
        for (int i = 0; i < k; ++i) {
          if (i != a) r.push_back(S[i]);
          if (i != b) c.push_back(S[i]);
        }
        cof(a, b) = ((a + b) % 2 ? -1.0 : 1.0) * det(sub(A, r, c));
      }
    return {det(sub(A, S, S)), cof};
  }
};

// The least gamma of the uniform k_e = gamma [1..1] (13) meeting the design's bounds at every target:
// v = gamma N 1 >= v_min and gamma lmin(K(1)) >= kappa; infinity where no gamma does.
template <class T>
double least_uniform_gamma(const std::vector<T>& targets, int m, const ForceDesignOptions& o) {
  using MuscleVec = typename T::MuscleVec;
  double gamma = 0;
  for (const auto& t : targets) {
    const MuscleVec v1 = t.N_ * MuscleVec::Ones(m);
    const double lmin =
        Eigen::SelfAdjointEigenSolver<typename T::JointMat>(stiffness(t, MuscleVec::Ones(m))).eigenvalues()[0];
    gamma =
        std::max({gamma, v1.minCoeff() > 0 ? o.v_min / v1.minCoeff() : INFINITY, lmin > 0 ? o.kappa / lmin : INFINITY});
  }
  return gamma;
}

// The force problem over any targets: minimise sum_t 1^T N_t k subject to N_t k >= v_min and K_ff,t -
// kappa I >= 0, the latter as trace >= 0 and det >= 0 for two joints (with the exact Hessian), and
// as every principal minor >= 0 otherwise (exact gradients; Ipopt's limited-memory Hessian).
template <class T>
Problem force_problem_over(std::vector<T> targets, int m, int n, const ForceDesignOptions& o) {
  using MuscleVec = typename T::MuscleVec;
  using JointMat = typename T::JointMat;
  const auto T_ = std::make_shared<std::vector<T>>(std::move(targets));
  const bool two = n == 2;
  const auto minors = std::make_shared<Minors>(two ? 0 : n);
  Problem p;
  for (int i = 0; i < m; ++i) p.names.push_back(fmt::format("k_e{}", i + 1));
  p.lower.assign(std::size_t(m), -o.k_bound);
  p.upper.assign(std::size_t(m), o.k_bound);
  // Start: the least uniform k_e meeting the constraints, times 1.2 (feasible when it exists).
  p.start.assign(std::size_t(m), 1.0);
  MuscleVec c = MuscleVec::Zero(m);  // objective sum_t 1^T N_t k
  for (const auto& t : *T_) c += t.N_.transpose() * MuscleVec::Ones(m);
  p.objective = [c](const Vector& x) { return c.dot(to_vector<T>(x)); };
  p.objective_gradient = [c](const Vector&, Vector& g) { g.assign(c.data(), c.data() + c.size()); };
  for (std::size_t t = 0; t < T_->size(); ++t) {
    for (int i = 0; i < m; ++i) p.constraint_names.push_back(fmt::format("target {}: v_d[{}] >= v_min", t + 1, i + 1));
    if (two) {
      p.constraint_names.push_back(fmt::format("target {}: trace(K_ff) >= 2 kappa", t + 1));
      p.constraint_names.push_back(fmt::format("target {}: det(K_ff - kappa I) >= 0", t + 1));
    } else {
      for (unsigned s : minors->subsets) {
        std::string joints;
        for (int i : Minors::indices(s)) joints += fmt::format("{}{}", joints.empty() ? "" : ",", i + 1);
        p.constraint_names.push_back(fmt::format("target {}: minor {{{}}} of K_ff - kappa I >= 0", t + 1, joints));
      }
    }
  }
  const double vmin = o.v_min, kappa = o.kappa;
  p.constraints = [T_, minors, two, m, n, vmin, kappa](const Vector& x, Vector& g) {
    const MuscleVec k = to_vector<T>(x);
    g.clear();
    for (const auto& t : *T_) {
      const MuscleVec v = t.N_ * k;
      for (int i = 0; i < m; ++i) g.push_back(vmin - v[i]);
      const JointMat A = stiffness(t, k) - kappa * JointMat::Identity(n, n);
      if (two) {
        g.push_back(-A.trace());
        g.push_back(-A.determinant());
      } else {
        for (unsigned s : minors->subsets) g.push_back(-Minors::value_and_cofactors(A, s).first);
      }
    }
  };
  p.constraint_jacobian = [T_, minors, two, m, n, kappa](const Vector& x, std::vector<Vector>& J) {
    const MuscleVec k = to_vector<T>(x);
    J.clear();
    for (const auto& t : *T_) {
      for (int i = 0; i < m; ++i) {
        Vector row(static_cast<std::size_t>(m));
        for (int j = 0; j < m; ++j) row[j] = -t.N_(i, j);
        J.push_back(row);
      }
      const JointMat A = stiffness(t, k) - kappa * JointMat::Identity(n, n);
      if (two) {
        Vector tr(static_cast<std::size_t>(m)), det(static_cast<std::size_t>(m));
        for (int j = 0; j < m; ++j) {
          tr[j] = -t.G[j].trace();
          det[j] = -det2(A, t.G[j]);  // d det(A) = det2(A, dA)
        }
        J.push_back(tr);
        J.push_back(det);
      } else {
        for (unsigned s : minors->subsets) {
          const Eigen::MatrixXd cof = Minors::value_and_cofactors(A, s).second;
          const std::vector<int> S = Minors::indices(s);
          Vector row(static_cast<std::size_t>(m));
          for (int j = 0; j < m; ++j) row[j] = -(cof.array() * Minors::sub(t.G[j], S, S).array()).sum();
          J.push_back(row);
        }
      }
    }
  };
  if (two)
    p.lagrangian_hessian = [T_, m](const Vector&, double, const Vector& lambda, Vector& H) {
      H.assign(static_cast<std::size_t>(m) * static_cast<std::size_t>(m),
               0.0);  // objective and v, trace constraints are linear; -det is quadratic
      for (std::size_t t = 0; t < T_->size(); ++t) {
        const double l = lambda[t * std::size_t(m + 2) + std::size_t(m) + 1];
        for (int a = 0; a < m; ++a)
          for (int b = 0; b < m; ++b) H[a * m + b] += -l * det2((*T_)[t].G[a], (*T_)[t].G[b]);
      }
    };
  const double gamma = least_uniform_gamma(*T_, m, o);
  if (gamma < 1e300) p.start.assign(std::size_t(m), 1.2 * gamma);
  return p;
}

template <class T>
ForceDesign design_force_over(const std::vector<T>& targets, int m, int n, const ForceDesignOptions& o) {
  using MuscleVec = typename T::MuscleVec;
  using JointMat = typename T::JointMat;
  const Problem p = force_problem_over(targets, m, n, o);
  ForceDesign d;
  if (o.solver == Solver::Ipopt) {
    IpoptOptions io;
    io.exact_hessian = true;  // where the problem has one (two joints); limited-memory otherwise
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
  const MuscleVec k_e = to_vector<T>(d.summary.x);
  d.k_e = k_e;
  double uniform_sum = 0;
  for (const auto& t : targets) {
    const MuscleVec v = t.N_ * k_e;
    d.v_d.push_back(v);
    d.total_force += v.sum();
    d.stiffness_eigenvalues.push_back(Eigen::SelfAdjointEigenSolver<JointMat>(stiffness(t, k_e)).eigenvalues());
    const MuscleVec v1 = t.N_ * MuscleVec::Ones(m);
    uniform_sum += v1.sum();
  }
  d.uniform_gamma = least_uniform_gamma(targets, m, o);
  d.uniform_total_force = d.uniform_gamma * uniform_sum;
  return d;
}

}  // namespace

Problem force_problem(const model::ArmModel& m, const std::vector<Vec2>& thetas, const ForceDesignOptions& o) {
  o.validate();
  return force_problem_over(force_targets(m, thetas), 6, 2, o);
}

ForceDesign design_force(const model::ArmModel& m, const std::vector<Vec2>& thetas, const ForceDesignOptions& o) {
  o.validate();
  return design_force_over(force_targets(m, thetas), 6, 2, o);
}

Problem force_problem(const model::PlanarArm& arm, const std::vector<model::JointVector<double>>& thetas,
                      const ForceDesignOptions& o) {
  o.validate();
  return force_problem_over(force_targets(arm, thetas), arm.muscle_count(), arm.joints(), o);
}

ForceDesign design_force(const model::PlanarArm& arm, const std::vector<model::JointVector<double>>& thetas,
                         const ForceDesignOptions& o) {
  o.validate();
  return design_force_over(force_targets(arm, thetas), arm.muscle_count(), arm.joints(), o);
}

std::vector<model::JointVector<double>> force_design_thetas(const scenario::Setup& setup, const ForceDesignOptions& o) {
  std::vector<model::JointVector<double>> thetas;
  if (scenario::uses_planar_arm(setup)) {  // another arm: its postures by the posture rule
    const model::PlanarArm arm = scenario::build_planar_arm(setup);
    if (o.targets.empty()) return {scenario::planar_posture(setup, arm, setup.scenario.x_d, "scenario.x_d")};
    for (std::size_t i = 0; i < o.targets.size(); ++i)
      thetas.push_back(scenario::planar_posture(setup, arm, o.targets[i], fmt::format("targets[{}]", i + 1)));
    return thetas;
  }
  auto joints = [](const Vec2& v) { return model::JointVector<double>(Eigen::Vector2d(v)); };
  if (o.targets.empty()) return {joints(scenario::target_angles(setup))};
  for (std::size_t i = 0; i < o.targets.size(); ++i)
    thetas.push_back(joints(
        model::inverse_kinematics(setup.arm, o.targets[i], setup.scenario.branch, fmt::format("targets[{}]", i + 1))));
  return thetas;
}

ForceDesignResult force_design_analysis(const scenario::Setup& setup, const ForceDesignOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  setup.validate();
  o.validate();
  ForceDesignResult r;
  r.options = o;
  r.targets = o.targets.empty() ? std::vector<Vec2>{setup.scenario.x_d} : o.targets;
  r.thetas = force_design_thetas(setup, o);
  if (scenario::uses_planar_arm(setup)) {
    const model::PlanarArm arm = scenario::build_planar_arm(setup);
    r.arm = arm.name;
    r.muscle_names = arm.muscle_names;
    r.design = design_force(arm, r.thetas, o);
  } else {
    const model::ArmModel m = scenario::build_model(setup);
    std::vector<Vec2> thetas;
    for (const model::JointVector<double>& th : r.thetas) thetas.emplace_back(th[0], th[1]);
    r.design = design_force(m, thetas, o);
  }
  r.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace mskstab::design
