#include "mskstab/model/arm_model.hpp"

#include <Eigen/LU>
#include <Eigen/SVD>

#include "mskstab/model/internal/muscle_jacobian.hpp"
#include "mskstab/model/internal/trig.hpp"

namespace mskstab::model {

ArmModel paper_model() {
  ArmModel m;
  m.muscles = default_arrangement(m.arm);
  return m;
}

Mat62 pseudo_inverse(const Mat26& W) {
  const Mat2 WWt = W * W.transpose();
  return W.transpose() * WWt.inverse();  // (7)
}

Mat62 jhat(const Mat26& W, const Mat2& J) { return pseudo_inverse(W) * J.transpose(); }  // (10)

Mat62 jhat(const ArmModel& model, const Vec2& theta) {
  const Trig t = internal::trig(theta);  // on the LK map's path (lk_conditions.cpp)
  return jhat(internal::muscle_jacobian(model.muscles, t), jacobian(model.arm, t));
}

Vec6 internal_force(const Mat26& Wd, const Vec6& k_e) {
  return k_e - pseudo_inverse(Wd) * (Wd * k_e);  // (8), (12)
}

double muscle_jacobian_conditioning(const Mat26& W) {
  Eigen::JacobiSVD<Mat26> svd(W);
  const auto& s = svd.singularValues();
  return s[0] > 0 ? s[1] / s[0] : 0.0;
}

double Potential::value(const Vec2& theta) const {
  return v_d.dot(muscle_lengths(*muscles, theta) - q_d);  // (14)
}

Vec2 Potential::gradient(const Vec2& theta) const {
  return -(muscle_jacobian(*muscles, theta) * v_d);  // grad P = (dq/dtheta)^T v_d = -W v_d
}

Mat2 Potential::hessian(const Vec2& theta) const {
  const MuscleKinematics k = muscle_kinematics(*muscles, theta);
  Mat2 H = Mat2::Zero();
  for (int i = 0; i < 6; ++i) H += v_d[i] * k.q_hessian[i];
  return H;
}

Potential feedforward_potential(const ArmModel& model, const Vec2& theta_d, const Vec6& k_e) {
  const Trig t(theta_d);
  const Mat26 Wd = muscle_jacobian(model.muscles, t);
  return Potential{&model.muscles, internal_force(Wd, k_e), muscle_lengths(model.muscles, t)};
}

}  // namespace mskstab::model
