// Python bindings of the model at a posture (mskstab inspect).
#include "common.hpp"

namespace mskstab::python {

void bind_model(py::module_& m) {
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
