#pragma once
// The paper's Lyapunov-Krasovskii conditions (26)-(27) and the ultimate-bound ratio eta/delta of
// (28)-(29), evaluated literally (docs/model.md, "Lyapunov-Krasovskii conditions").
#include <complex>
#include <limits>
#include <vector>

#include "mskstab/model/arm_model.hpp"
#include "mskstab/model/planar_arm.hpp"

namespace mskstab::stability {

// The gain-free ingredients at one configuration theta (and a delayed configuration for B1).
struct LkPoint {
  double lmin_Mx, lmax_Mx;  // extreme eigenvalues of Mx = J^-T M J^-1 (19)
  double lmin_Dx;           // least eigenvalue of Dx = J^-T D J^-1 (19)
  Mat2 B1;                  // J^-T W(theta) Jhat(theta_delayed) (21); I when theta_delayed = theta
};

// B1 = I exactly when theta_delayed = theta (W W+ = I).
LkPoint lk_point(const model::ArmModel& model, const Vec2& theta);
LkPoint lk_point(const model::ArmModel& model, const Vec2& theta, const Vec2& theta_delayed);
// The same on any two-joint arm of model/planar_arm.hpp (m muscles): J of its end point, M and D of
// the chain, B1 = J^-T W(theta) Jhat(theta_delayed), Jhat = W+ J^T of the chain's W (2 x m). The
// conditions are derived in task space with J invertible: two joints only (lk_map_analysis refuses
// another n with exit 2).
LkPoint lk_point(const model::PlanarArm& arm, const Vec2& theta);
LkPoint lk_point(const model::PlanarArm& arm, const Vec2& theta, const Vec2& theta_delayed);

struct LkGains {
  Vec2 kp, kv;  // diagonals of Kp, Kv
};

struct LkResult {
  double c26 = 0, c27 = 0, delta = 0, eta = 0, eta_over_delta = 0;  // eta/delta is NaN where delta <= 0
  double max_delay = 0;  // largest T with c26 > 0 and c27 > 0 [s]; inf if none binds
  // The eigenvalues used: of Mx and Dx, and for B1 and its products the modulus of the one of
  // least real part.
  double lmin_Mx = 0, lmax_Mx = 0, lmin_Dx = 0;
  double lmin_B1 = 0, lmin_B1Kv = 0, lmin_B1Kp = 0;
};

// (26), (27), delta and eta of (28), and the closed-form admissible delay: both conditions are
// affine in 1/T, so c26 > 0 <=> T < lmin[Mx] / (2 r26) with r26 = lmax[Kp] - lmin[Dx] -
// |lmin B1| lmin[Kv + Kp] / 2 (all T when r26 <= 0), and c27 > 0 <=> T < lmin[Kp] / lmax[Kp].
LkResult lk_conditions(const LkPoint& p, const LkGains& g, double T);

// Worst case over delayed configurations within `radius` (rad, joint space) of theta, sampled on
// three rings of 16 points: the smallest |lmin B1| in (26) and the largest |lmin B1 Kv|,
// |lmin B1 Kp| in eta. radius = 0 is lk_conditions(lk_point(model, theta), ...).
LkResult lk_conditions_worst_case(const model::ArmModel& model, const Vec2& theta, double radius, const LkGains& g,
                                  double T);
LkResult lk_conditions_worst_case(const model::PlanarArm& arm, const Vec2& theta, double radius, const LkGains& g,
                                  double T);

// Least-real-part eigenvalue of a 2x2 real matrix, as a complex number.
std::complex<double> least_real_eigenvalue(const Mat2& A);

}  // namespace mskstab::stability
