#include "mskstab/io/inspect.hpp"

#include <Eigen/Eigenvalues>

#include "mskstab/io/output.hpp"

namespace mskstab::io {

nlohmann::json inspect_json(const model::ArmModel& m, const Vec2& theta, const Vec6& k_e) {
  const model::Trig tr(theta);
  const Mat2 J = model::jacobian(m.arm, tr);
  const Mat26 W = model::muscle_jacobian(m.muscles, tr);
  const model::Potential P = model::feedforward_potential(m, theta, k_e);
  const Mat2 K = P.hessian(theta);
  const Eigen::SelfAdjointEigenSolver<Mat2> eig(K);
  nlohmann::json j;
  j["arrangement"] = m.muscles.name;
  j["theta_d"] = matrix(theta);
  j["x_d"] = matrix(model::end_point(m.arm, tr));
  j["J"] = matrix(J);
  j["W"] = matrix(W);
  j["Jhat"] = matrix(model::jhat(W, J));
  j["q_d"] = matrix(P.q_d);
  j["k_e"] = matrix(k_e);
  j["v_d"] = matrix(P.v_d);
  j["v_d_positive"] = (P.v_d.array() > 0).all();
  j["M"] = matrix(model::mass_matrix(m.arm, tr));
  j["K_ff"] = matrix(K);
  j["K_ff_eigenvalues"] = matrix(eig.eigenvalues());
  j["W_singular_value_ratio"] = model::muscle_jacobian_conditioning(W);
  j["units"] = {{"theta_d", "rad"}, {"x_d", "m"}, {"J", "m"},      {"W", "m"},         {"Jhat", "1"},
                {"q_d", "m"},       {"v_d", "N"}, {"M", "kg m^2"}, {"K_ff", "N m/rad"}};
  return j;
}

nlohmann::json inspect_json(const scenario::Setup& c, const std::optional<Vec2>& theta) {
  const model::ArmModel m = scenario::build_model(c);
  const bool ff = control::has_feedforward(c.controller.kind);
  const Vec6 k_e = ff ? c.controller.gains().feedforward_vector() : Vec6::Zero();
  nlohmann::json j =
      theta ? inspect_json(m, *theta, k_e) : inspect_json(m, scenario::build_controller(c, m).theta_d, k_e);
  j["gains"] = {{"controller", mskstab::to_string(c.controller.kind)},
                {"gamma", ff ? c.controller.gains().gamma : 0.0}};
  return j;
}

}  // namespace mskstab::io
