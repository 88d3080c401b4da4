#include "mskstab/io/inspect.hpp"

#include <Eigen/Eigenvalues>

#include "mskstab/error.hpp"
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

nlohmann::json inspect_planar_json(const scenario::Setup& c) {
  const model::PlanarArm arm = scenario::build_planar_arm(c);
  const int n = arm.joints();
  const model::JointVector<double> theta = scenario::planar_posture(c, arm, c.scenario.x_d, "scenario.x_d");
  const model::Frames<double> f = model::frames(arm.chain, theta);
  model::MuscleVector<double> q_d;
  model::MuscleJacobianMatrix<double> W;
  model::muscle_lengths(arm.muscles, f, q_d, W);  // the Hessians come with feedforward_stiffness
  const model::PointJacobian<double> J = model::jacobian(arm.chain, f);
  const bool ff = control::has_feedforward(c.controller.kind);
  const control::Gains& g = c.controller.gains();
  from_root([&] { within("controller", [&] { control::require_full_rank(arm, W, theta); }); });
  const model::MuscleVector<double> k_e = from_root([&] {
    return within("controller", [&] { return control::chain_feedforward_vector(arm, c.controller.kind, g); });
  });
  const model::MuscleVector<double> v_d = model::internal_force(W, k_e);
  const model::JointMatrix<double> K = model::feedforward_stiffness(arm, theta, v_d);
  nlohmann::json j;
  j["arm"] = {{"name", arm.name}, {"joints", n}, {"muscles", arm.muscle_names}};
  j["theta_d"] = matrix(theta);
  j["x_d"] = matrix(model::end_point(arm.chain, f));
  j["J"] = matrix(J);
  j["W"] = matrix(W);
  j["q_d"] = matrix(q_d);
  j["k_e"] = matrix(k_e);
  j["v_d"] = matrix(v_d);
  j["v_d_positive"] = (v_d.array() > 0).all();
  j["M"] = matrix(model::mass_matrix(arm.chain, f));
  j["K_ff"] = matrix(K);
  j["K_ff_eigenvalues"] = matrix(Eigen::SelfAdjointEigenSolver<model::JointMatrix<double>>(K).eigenvalues());
  if (n > 2) j["K_ff_null_space_eigenvalues"] = matrix(model::null_space_eigenvalues(J, K));
  j["W_singular_value_ratio"] = model::muscle_jacobian_conditioning(W);
  j["gains"] = {{"controller", mskstab::to_string(c.controller.kind)}, {"gamma", ff ? g.gamma : 0.0}};
  j["units"] = {{"theta_d", "rad"}, {"x_d", "m"},
                {"J", "m"},         {"W", "m"},
                {"q_d", "m"},       {"v_d", "N"},
                {"M", "kg m^2"},    {"K_ff", "N m/rad"},
                {"k_e", "N"},       {"K_ff_null_space_eigenvalues", "N m/rad"}};
  return j;
}

}  // namespace mskstab::io
