#include "mskstab/stability/lk_conditions.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

#include "mskstab/error.hpp"
#include "mskstab/model/internal/muscle_jacobian.hpp"
#include "mskstab/model/internal/trig.hpp"

namespace mskstab::stability {

namespace {

// Extreme eigenvalues of a symmetric 2x2 matrix, closed form.
std::pair<double, double> sym_eig(const Mat2& A) {
  const double m = 0.5 * (A(0, 0) + A(1, 1));
  const double r = std::hypot(0.5 * (A(0, 0) - A(1, 1)), 0.5 * (A(0, 1) + A(1, 0)));
  return {m - r, m + r};
}

// (26)-(28) from the moduli of the B1 eigenvalues.
LkResult evaluate(const LkPoint& p, double abs_B1, double abs_B1Kv, double abs_B1Kp, const LkGains& g, double T) {
  const double kp_min = g.kp.minCoeff(), kp_max = g.kp.maxCoeff();
  const double kvkp_min = (g.kv + g.kp).minCoeff();  // Kv + Kp diagonal
  LkResult r;
  r.lmin_Mx = p.lmin_Mx;
  r.lmax_Mx = p.lmax_Mx;
  r.lmin_Dx = p.lmin_Dx;
  r.lmin_B1 = abs_B1;
  r.lmin_B1Kv = abs_B1Kv;
  r.lmin_B1Kp = abs_B1Kp;
  r.c26 = p.lmin_Dx + p.lmin_Mx / (2 * T) - kp_max + 0.5 * abs_B1 * kvkp_min;  // (26)
  r.c27 = kp_min / T - kp_max;                                                 // (27)
  r.delta = std::min(r.c26, r.c27);                                            // (28)
  r.eta = std::max(p.lmax_Mx / (2 * T) + 0.5 * abs_B1Kv, kp_max / T + 0.5 * abs_B1Kp);
  r.eta_over_delta = r.delta > 0 ? r.eta / r.delta : std::nan("");
  const double r26 = kp_max - p.lmin_Dx - 0.5 * abs_B1 * kvkp_min;
  const double t26 = r26 > 0 ? p.lmin_Mx / (2 * r26) : std::numeric_limits<double>::infinity();
  const double t27 = kp_min / kp_max;
  r.max_delay = std::min(t26, t27);
  return r;
}

}  // namespace

std::complex<double> least_real_eigenvalue(const Mat2& A) {
  const double h = 0.5 * (A(0, 0) + A(1, 1));
  const double disc = h * h - (A(0, 0) * A(1, 1) - A(0, 1) * A(1, 0));
  if (disc >= 0) return {h - std::sqrt(disc), 0.0};
  return {h, -std::sqrt(-disc)};
}

namespace {

// Mx and Dx (19) from J, M and D at theta; B1 = I.
LkPoint lk_point_of(const Mat2& J, const Mat2& M, const Mat2& D) {
  const Mat2 Jinv = J.inverse();
  const Mat2 Mx = Jinv.transpose() * M * Jinv;  // (19)
  const Mat2 Dx = Jinv.transpose() * D * Jinv;
  LkPoint p;
  std::tie(p.lmin_Mx, p.lmax_Mx) = sym_eig(Mx);
  p.lmin_Dx = sym_eig(Dx).first;
  p.B1 = Mat2::Identity();  // J^-T W W+ J^T = I
  return p;
}

// The chain's J, M, D (two joints) and W (2 x m) at theta.
struct ChainAt {
  Mat2 J, M, D;
  model::MuscleJacobianMatrix<double> W;
};
ChainAt chain_at(const model::PlanarArm& arm, const Vec2& theta) {
  MSKSTAB_DEMAND(arm.joints() == 2);
  const model::Frames<double> f = model::frames(arm.chain, model::JointVector<double>(theta));
  return {model::jacobian(arm.chain, f), model::mass_matrix(arm.chain, f), model::damping_matrix(arm.chain),
          model::muscle_paths_kinematics(arm.muscles, f).W};
}

}  // namespace

LkPoint lk_point(const model::ArmModel& m, const Vec2& theta) {
  const model::Trig tr = model::internal::trig(theta);
  return lk_point_of(model::jacobian(m.arm, tr), model::mass_matrix(m.arm, tr), model::damping_matrix(m.arm));
}

LkPoint lk_point(const model::ArmModel& m, const Vec2& theta, const Vec2& theta_delayed) {
  LkPoint p = lk_point(m, theta);
  const model::Trig tr = model::internal::trig(theta);
  const Mat2 Jinv_t = model::jacobian(m.arm, tr).inverse().transpose();
  p.B1 = Jinv_t * model::internal::muscle_jacobian(m.muscles, tr) * model::jhat(m, theta_delayed);  // (21)
  return p;
}

LkPoint lk_point(const model::PlanarArm& arm, const Vec2& theta) {
  const ChainAt c = chain_at(arm, theta);
  return lk_point_of(c.J, c.M, c.D);
}

LkPoint lk_point(const model::PlanarArm& arm, const Vec2& theta, const Vec2& theta_delayed) {
  const ChainAt c = chain_at(arm, theta), d = chain_at(arm, theta_delayed);
  LkPoint p = lk_point_of(c.J, c.M, c.D);
  // Jhat = W+ J^T (10) at the delayed configuration, W+ = W^T (W W^T)^-1 (7).
  const Mat2 A = d.W * d.W.transpose();
  const Eigen::Matrix<double, Eigen::Dynamic, 2, 0, model::kMaxMuscles, 2> Jhat =
      d.W.transpose() * A.ldlt().solve(Mat2(d.J.transpose()));
  p.B1 = c.J.inverse().transpose() * c.W * Jhat;  // (21)
  return p;
}

LkResult lk_conditions(const LkPoint& p, const LkGains& g, double T) {
  return evaluate(p, std::abs(least_real_eigenvalue(p.B1)), std::abs(least_real_eigenvalue(p.B1 * g.kv.asDiagonal())),
                  std::abs(least_real_eigenvalue(p.B1 * g.kp.asDiagonal())), g, T);
}

namespace {

template <class Model>
LkResult worst_case(const Model& m, const Vec2& theta, double radius, const LkGains& g, double T) {
  const LkPoint base = lk_point(m, theta);
  if (radius <= 0) return lk_conditions(base, g, T);
  double a1 = 1.0, av = std::abs(least_real_eigenvalue(Mat2(g.kv.asDiagonal()))),
         ap = std::abs(least_real_eigenvalue(Mat2(g.kp.asDiagonal())));  // theta_delayed = theta
  for (int ring = 1; ring <= 3; ++ring)
    for (int k = 0; k < 16; ++k) {
      const double a = 2 * M_PI * k / 16, rr = radius * ring / 3;
      const LkPoint p = lk_point(m, theta, Vec2(theta + rr * Vec2(std::cos(a), std::sin(a))));
      a1 = std::min(a1, std::abs(least_real_eigenvalue(p.B1)));
      av = std::max(av, std::abs(least_real_eigenvalue(p.B1 * g.kv.asDiagonal())));
      ap = std::max(ap, std::abs(least_real_eigenvalue(p.B1 * g.kp.asDiagonal())));
    }
  return evaluate(base, a1, av, ap, g, T);
}

}  // namespace

LkResult lk_conditions_worst_case(const model::ArmModel& m, const Vec2& theta, double radius, const LkGains& g,
                                  double T) {
  return worst_case(m, theta, radius, g, T);
}
LkResult lk_conditions_worst_case(const model::PlanarArm& arm, const Vec2& theta, double radius, const LkGains& g,
                                  double T) {
  return worst_case(arm, theta, radius, g, T);
}

}  // namespace mskstab::stability
