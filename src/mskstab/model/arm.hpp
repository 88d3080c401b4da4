#pragma once
// The two-link planar arm: parameters (Table I), kinematics (1)-(2) and rigid-body dynamics (17).
#include <string>

#include "mskstab/enum_names.hpp"
#include "mskstab/fields.hpp"
#include "mskstab/model/two_link_formulas.hpp"
#include "mskstab/types.hpp"

namespace mskstab::model {

// Every length of the geometry (links, muscle attachments) is at most this: beyond it the input is
// not an arm, and products of lengths would overflow into a muscle Jacobian of NaN.
inline constexpr double kMaxLength = 10.0;  // [m]
// The other physical parameters have bounds of the same kind: an arm of a person or a robot lies
// far inside them, and beyond them the dynamics are too stiff or too slow for any budget (a link
// mass of 1e308 kg made `roots` search for 96 s and `simulate` end with an infinite error).
inline constexpr double kMinMass = 1e-3, kMaxMass = 1e3;        // link masses [kg]
inline constexpr double kMinInertia = 1e-6, kMaxInertia = 1e3;  // link inertias [kg m^2]
inline constexpr double kMaxViscosity = 1e3;                    // joint viscosities [N m s/rad]

// Physical parameters of the arm. Defaults are the paper's Table I; the centres of mass are at
// mid-link (docs/model.md, departure 2). Inertias are about the centre of mass.
struct ArmParameters {
  double m1 = 1.68;     // link 1 mass [kg], in [kMinMass, kMaxMass]
  double m2 = 0.950;    // link 2 mass [kg], in [kMinMass, kMaxMass]
  double L1 = 0.315;    // link 1 length [m], > 0
  double L2 = 0.234;    // link 2 length [m], > 0
  double I1 = 0.011;    // link 1 inertia about its centre of mass [kg m^2], in [kMinInertia, kMaxInertia]
  double I2 = 0.004;    // link 2 inertia about its centre of mass [kg m^2], in [kMinInertia, kMaxInertia]
  double D1 = 1.00;     // joint 1 viscosity [N m s/rad], in [0, kMaxViscosity]
  double D2 = 1.00;     // joint 2 viscosity [N m s/rad], in [0, kMaxViscosity]
  double lc1 = 0.1575;  // joint 1 to link 1 centre of mass [m], in [0, L1]
  double lc2 = 0.117;   // joint 2 to link 2 centre of mass [m], in [0, L2]

  // Throws InputError naming the first field that breaks its rule.
  void validate() const;
  template <class A>
  void describe(A& a) {
    a.number("m1", m1, {"kg", closed(kMinMass, kMaxMass), "link 1 mass"});
    a.number("m2", m2, {"kg", closed(kMinMass, kMaxMass), "link 2 mass"});
    a.number("L1", L1, {"m", open_closed(0, kMaxLength), "link 1 length"});
    a.number("L2", L2, {"m", open_closed(0, kMaxLength), "link 2 length"});
    a.number("I1", I1, {"kg m^2", closed(kMinInertia, kMaxInertia), "link 1 inertia about its centre of mass"});
    a.number("I2", I2, {"kg m^2", closed(kMinInertia, kMaxInertia), "link 2 inertia about its centre of mass"});
    a.number("D1", D1, {"N m s/rad", closed(0, kMaxViscosity), "joint 1 viscosity"});
    a.number("D2", D2, {"N m s/rad", closed(0, kMaxViscosity), "joint 2 viscosity"});
    a.number("lc1", lc1,
             {"m", non_negative().with_note("and <= L1"),
              "joint 1 to link 1 centre of mass; default L1/2 (not in the paper)"});
    a.number("lc2", lc2,
             {"m", non_negative().with_note("and <= L2"), "joint 2 to link 2 centre of mass; default L2/2"});
  }
};

// Elbow branch of the inverse kinematics: theta2 in (0, pi) ("up", the default) or (-pi, 0).
enum class Branch { Up, Down };

// Sines and cosines of theta1, theta2 and theta1 + theta2, computed once per configuration.
struct Trig : formulas::AngleTrig<double> {
  // By a fast sine below one ulp (model/internal/sincos.hpp, FreeBSD msun's algorithm).
  explicit Trig(const Vec2& theta);
  Trig(double s1, double c1, double s2, double c2) : AngleTrig(s1, c1, s2, c2) {}
};

// The Eigen faces of model/two_link_formulas.hpp, which holds the formulas.
inline Vec2 end_point(const ArmParameters& a, const Trig& t) {  // (1)
  double x[2];
  formulas::end_point(a.L1, a.L2, t, x);
  return {x[0], x[1]};
}
inline Vec2 end_point(const ArmParameters& arm, const Vec2& theta) { return end_point(arm, Trig(theta)); }
inline Mat2 jacobian(const ArmParameters& a, const Trig& t) {  // (2): xdot = J thetadot
  double J[2][2];
  formulas::jacobian(a.L1, a.L2, t, J);
  return (Mat2() << J[0][0], J[0][1], J[1][0], J[1][1]).finished();
}
inline Mat2 jacobian(const ArmParameters& arm, const Vec2& theta) { return jacobian(arm, Trig(theta)); }
// dJ/dt along thetadot = w.
inline Mat2 jacobian_rate(const ArmParameters& a, const Trig& t, const Vec2& w) {
  double Jd[2][2];
  formulas::jacobian_rate(a.L1, a.L2, t, w[0], w[1], Jd);
  return (Mat2() << Jd[0][0], Jd[0][1], Jd[1][0], Jd[1][1]).finished();
}
// dJ/dt * thetadot (18).
inline Vec2 jacobian_dot_times_thetadot(const ArmParameters& a, const Trig& t, const Vec2& w) {
  const double w12 = w[0] + w[1];
  return {-a.L1 * t.c1 * w[0] * w[0] - a.L2 * t.c12 * w12 * w12, -a.L1 * t.s1 * w[0] * w[0] - a.L2 * t.s12 * w12 * w12};
}

// Joint angles reaching x on the given branch. Throws InputError (naming `field`) when x lies
// outside the open annulus |L1 - L2| < |x| < L1 + L2.
Vec2 inverse_kinematics(const ArmParameters& arm, const Vec2& x, Branch branch, const std::string& field = "x");

// (17): M(theta) thetaddot + C(theta, thetadot) thetadot + D thetadot = tau.
inline Mat2 mass_matrix(const ArmParameters& a, const Trig& t) {
  const double k = a.m2 * a.L1 * a.lc2;
  const double m22 = a.I2 + a.m2 * a.lc2 * a.lc2;
  const double m12 = m22 + k * t.c2;
  const double m11 = a.I1 + a.m1 * a.lc1 * a.lc1 + a.I2 + a.m2 * (a.L1 * a.L1 + a.lc2 * a.lc2) + 2 * k * t.c2;
  Mat2 M;
  M << m11, m12, m12, m22;
  return M;
}
inline Mat2 mass_matrix(const ArmParameters& arm, const Vec2& theta) { return mass_matrix(arm, Trig(theta)); }
// C(theta, thetadot), in Christoffel form, so that dM/dt - 2C is skew-symmetric.
inline Mat2 coriolis_matrix(const ArmParameters& a, const Trig& t, const Vec2& w) {
  const double h = a.m2 * a.L1 * a.lc2 * t.s2;
  Mat2 C;
  // clang-format off
  C << -h * w[1], -h * (w[0] + w[1]),
        h * w[0], 0.0;
  // clang-format on
  return C;
}
inline Vec2 coriolis_term(const ArmParameters& a, const Trig& t, const Vec2& w) {  // C thetadot
  const double h = a.m2 * a.L1 * a.lc2 * t.s2;
  return {-h * (2 * w[0] * w[1] + w[1] * w[1]), h * w[0] * w[0]};
}
Mat2 damping_matrix(const ArmParameters& arm);  // D = diag(D1, D2)
double kinetic_energy(const ArmParameters& arm, const Vec2& theta, const Vec2& thetadot);

// (19): task-space inertia and viscosity, Mx = J^-T M J^-1 and Dx = J^-T D J^-1.
Mat2 task_mass_matrix(const ArmParameters& arm, const Vec2& theta);
Mat2 task_damping_matrix(const ArmParameters& arm, const Vec2& theta);

}  // namespace mskstab::model

MSKSTAB_ENUM_NAMES(mskstab::model::Branch, {mskstab::model::Branch::Up, "up"}, {mskstab::model::Branch::Down, "down"});
