// Python bindings of the model: any planar arm (model::PlanarArm) evaluated at any posture, and the
// model at the target (mskstab inspect).
#include <utility>

#include <fmt/ranges.h>

#include "common.hpp"
#include "mskstab/model/planar_arm.hpp"

namespace mskstab::python {

namespace {

// An arm with the configuration it was built from (for its pickle, which rebuilds it).
struct Arm {
  io::Config config;
  model::PlanarArm arm;
};

// theta as the arm's joint vector; a wrong length or a non-finite angle is an InputError naming it.
model::JointVector<double> joint_angles(const Arm& a, const Eigen::VectorXd& theta, const char* name = "theta") {
  require(theta.size() == a.arm.joints() && theta.allFinite(),
          "Invalid option: {} has {} entries ({}); it must be {} finite joint angles [rad] for arm '{}'.", name,
          theta.size(), fmt::join(theta.data(), theta.data() + theta.size(), ", "), a.arm.joints(), a.arm.name);
  return theta;
}
model::Frames<double> frames_at(const Arm& a, const Eigen::VectorXd& theta) {
  return model::frames(a.arm.chain, joint_angles(a, theta));
}
// q (4) and W (5) at theta.
std::pair<model::MuscleVector<double>, model::MuscleJacobianMatrix<double>> muscles_at(const Arm& a,
                                                                                       const Eigen::VectorXd& theta) {
  std::pair<model::MuscleVector<double>, model::MuscleJacobianMatrix<double>> qw;
  model::muscle_lengths(a.arm.muscles, frames_at(a, theta), qw.first, qw.second);
  return qw;
}
Eigen::VectorXd vector(const auto& v) { return Eigen::VectorXd(v); }  // numpy (k,)
Eigen::MatrixXd matrix(const auto& m) { return Eigen::MatrixXd(m); }  // numpy (r, c)

}  // namespace

void bind_model(py::module_& m) {
  // ---- any planar arm
  py::class_<Arm>(m, "PlanarArm", R"(A planar arm (model::PlanarArm): its chain of n links, m muscles over their
paths, their names and the posture rule's reference posture. Evaluates the model's own formulas at
any joint angles theta, shape (n,) [rad]; the paper's arm is its chain of Table I with the six
straight muscles of docs/model.md.)")
      .def_property_readonly(
          "name", [](const Arm& a) { return a.arm.name; },
          "'paper', a preset's name, 'custom' or the imported model's.")
      .def_property_readonly(
          "joints", [](const Arm& a) { return a.arm.joints(); }, "n, the number of joints (and links).")
      .def_property_readonly(
          "muscle_count", [](const Arm& a) { return a.arm.muscle_count(); }, "m, the number of muscles.")
      .def_property_readonly(
          "muscle_names", [](const Arm& a) { return a.arm.muscle_names; }, "The muscles' names, m of them.")
      .def_property_readonly(
          "posture", [](const Arm& a) { return array1(a.arm.posture); },
          "The posture rule's reference posture, shape (n,) [rad].")
      .def_property_readonly(
          "links",
          [](const Arm& a) {
            py::list out;
            for (const model::Link& l : a.arm.chain.links)
              out.append(py::dict("length"_a = l.length, "mass"_a = l.mass, "com"_a = to_python(io::matrix(l.com)),
                                  "inertia"_a = l.inertia, "viscosity"_a = l.viscosity));
            return out;
          },
          "The links, base first: length [m], mass [kg], com (centre of mass in the link frame, (2,) [m]), inertia "
          "(about the centre of mass) [kg m^2], viscosity (of the joint) [N m s/rad].")
      .def_readonly("config", &Arm::config, "The configuration it was built from (mskstab.Config).")
      .def(
          "end_point",
          [](const Arm& a, const Eigen::VectorXd& theta) {
            return vector(model::end_point(a.arm.chain, frames_at(a, theta)));
          },
          py::arg("theta"), "The end point x(theta), shape (2,) [m].")
      .def(
          "jacobian",
          [](const Arm& a, const Eigen::VectorXd& theta) {
            return matrix(model::jacobian(a.arm.chain, frames_at(a, theta)));
          },
          py::arg("theta"), "J = dx/dtheta, shape (2, n) [m].")
      .def(
          "mass_matrix",
          [](const Arm& a, const Eigen::VectorXd& theta) {
            return matrix(model::mass_matrix(a.arm.chain, frames_at(a, theta)));
          },
          py::arg("theta"), "M(theta) (17), shape (n, n) [kg m^2].")
      .def(
          "muscle_lengths",
          [](const Arm& a, const Eigen::VectorXd& theta) { return vector(muscles_at(a, theta).first); },
          py::arg("theta"), "The muscle lengths q(theta) (4), shape (m,) [m].")
      .def(
          "muscle_jacobian",
          [](const Arm& a, const Eigen::VectorXd& theta) { return matrix(muscles_at(a, theta).second); },
          py::arg("theta"), "W(theta) = -(dq/dtheta)^T (5), shape (n, m) [m]: joint torques are W alpha.")
      .def(
          "reaching_posture",
          [](const Arm& a, const Vec2& x, const std::optional<Eigen::VectorXd>& reference) {
            require(x.allFinite(), "Invalid option: x = [{}, {}]; it must be two finite numbers (m).", x[0], x[1]);
            const model::JointVector<double> ref = reference
                                                       ? joint_angles(a, *reference, "reference")
                                                       : model::JointVector<double>(Eigen::Map<const Eigen::VectorXd>(
                                                             a.arm.posture.data(), a.arm.joints()));
            return vector(model::reaching_posture(a.arm, x, ref, "x"));
          },
          py::arg("x"), py::arg("reference") = py::none(),
          "The posture rule: the joint angles reaching end point x (2,) [m] nearest to `reference` (n,) [rad] "
          "(default: the arm's posture), shape (n,) [rad]. An unreachable x raises InputError.")
      .def("__repr__", [](const Arm& a) {
        return fmt::format("mskstab.PlanarArm('{}': {} joints, {} muscles: {})", a.arm.name, a.arm.joints(),
                           a.arm.muscle_count(), fmt::join(a.arm.muscle_names, ", "));
      });
  m.def(
      "planar_arm",
      [](const py::object& config, const std::vector<std::string>& overrides) {
        io::Config c = make_config(config, overrides);
        model::PlanarArm arm = scenario::build_planar_arm(c.setup);
        return Arm{std::move(c), std::move(arm)};
      },
      py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{},
      (std::string(R"(The configured arm as a mskstab.PlanarArm (scenario::build_planar_arm): the imported model
(arm.mjcf), the arm of [[arm.links]], a preset (arm.preset) or the paper's arm as a chain.

    arm = mskstab.planar_arm(overrides=['arm.preset="three-link-10"'])
    theta = arm.reaching_posture([0.3, 0.4]); arm.muscle_jacobian(theta)   # (3, 10) [m]
)") + kConfigArgs)
          .c_str());

  // ---- inspect
  m.def(
      "inspect",
      [](const py::object& config, const std::vector<std::string>& overrides, std::optional<Vec2> theta,
         std::optional<Vec2> x) {
        const io::Config c = make_config(config, overrides);
        if (theta && x) throw InputError("Invalid option: give theta or x, not both.");
        for (const auto& [name, v, unit] : {std::tuple{"theta", theta, "rad"}, std::tuple{"x", x, "m"}})
          require(!v || v->allFinite(), "Invalid option: {} = [{}, {}]; it must be two finite numbers ({}).", name,
                  v ? (*v)[0] : 0.0, v ? (*v)[1] : 0.0, unit);
        if (scenario::uses_planar_arm(c.setup)) {
          require(!theta && !x,
                  "Invalid option: theta and x are for the paper's arm; on another arm ({}) inspect looks at the "
                  "configured target scenario.x_d.",
                  scenario::arm_key(c.setup));
          return to_python(io::inspect_planar_json(c.setup));
        }
        if (x) theta = model::inverse_kinematics(c.setup.arm, *x, c.setup.scenario.branch, "x");
        return to_python(io::inspect_json(c.setup, theta));
      },
      py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{}, py::kw_only(),
      py::arg("theta") = py::none(), py::arg("x") = py::none(),
      (std::string(R"(The model at the configured target (or at joint angles `theta` [rad], or end point `x` [m] on the
configured branch), as `mskstab inspect` prints it. Returns a dict of numpy arrays:
theta_d (2,) [rad], x_d (2,) [m], J (2,2) [m], W (2,6) [m], Jhat (6,2) [1], q_d (6,) [m], k_e (6,) [N],
v_d (6,) [N], M (2,2) [kg m^2], K_ff (2,2) [N m/rad], K_ff_eigenvalues (2,) [N m/rad], and
v_d_positive, W_singular_value_ratio, arrangement, gains, units. FB has no feedforward: k_e = v_d = 0.
On another arm (arm.preset, arm.mjcf, [[arm.links]]) at the configured target only: arm (name, joints,
muscles), theta_d (n,), J (2, n), W (n, m), q_d, k_e, v_d (m,), M, K_ff (n, n), K_ff_eigenvalues, and
for n > 2 K_ff_null_space_eigenvalues.
)") + kConfigArgs)
          .c_str());
}

}  // namespace mskstab::python
