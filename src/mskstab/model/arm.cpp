#include "mskstab/model/arm.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "mskstab/error.hpp"
#include "mskstab/model/internal/trig.hpp"

namespace mskstab::model {

void ArmParameters::validate() const {
  validate_fields(*this);
  require_field(lc1 <= L1, "lc1", " = {} m; it must lie in [0, {} = {}].", lc1, sibling("L1"), L1);
  require_field(lc2 <= L2, "lc2", " = {} m; it must lie in [0, {} = {}].", lc2, sibling("L2"), L2);
}

Vec2 inverse_kinematics(const ArmParameters& a, const Vec2& x, Branch branch, const std::string& field) {
  const double r = x.norm();
  const double rmin = std::abs(a.L1 - a.L2), rmax = a.L1 + a.L2;
  require_field(std::isfinite(r) && r > rmin && r < rmax, field,
                " = ({}, {}) m is unreachable: |x| = {:.6g} m; it must lie in the annulus {:.6g} < |x| < {:.6g} m.",
                x[0], x[1], r, rmin, rmax);
  const double c2 = std::clamp((r * r - a.L1 * a.L1 - a.L2 * a.L2) / (2 * a.L1 * a.L2), -1.0, 1.0);
  const double theta2 = (branch == Branch::Up ? 1.0 : -1.0) * std::acos(c2);
  const double theta1 = std::atan2(x[1], x[0]) - std::atan2(a.L2 * std::sin(theta2), a.L1 + a.L2 * std::cos(theta2));
  return {std::remainder(theta1, 2 * M_PI), theta2};
}

Trig::Trig(const Vec2& theta) : Trig(internal::trig(theta)) {}

Mat2 damping_matrix(const ArmParameters& a) { return Vec2(a.D1, a.D2).asDiagonal(); }

double kinetic_energy(const ArmParameters& a, const Vec2& theta, const Vec2& w) {
  return 0.5 * w.dot(mass_matrix(a, Trig(theta)) * w);
}

Mat2 task_mass_matrix(const ArmParameters& a, const Vec2& theta) {
  const Trig t(theta);
  const Mat2 Jinv = jacobian(a, t).inverse();
  return Jinv.transpose() * mass_matrix(a, t) * Jinv;  // (19)
}

Mat2 task_damping_matrix(const ArmParameters& a, const Vec2& theta) {
  const Mat2 Jinv = jacobian(a, Trig(theta)).inverse();
  return Jinv.transpose() * damping_matrix(a) * Jinv;  // (19)
}

}  // namespace mskstab::model
