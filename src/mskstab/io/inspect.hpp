#pragma once
// The model at one configuration, as `mskstab inspect` prints it.
#include <optional>

#include <nlohmann/json.hpp>

#include "mskstab/model/arm_model.hpp"
#include "mskstab/scenario/setup.hpp"

namespace mskstab::io {

// theta_d, x_d, J, W, Jhat, q_d, v_d (for k_e), v_d_positive, M, K_ff and its eigenvalues, with the
// configuration theta taken as the target.
nlohmann::json inspect_json(const model::ArmModel& model, const Vec2& theta, const Vec6& k_e);
// The same for a setup, at its target (or at `theta` [rad]), with the configured controller's k_e
// (FB has no feedforward: v_d = 0 and K_ff = 0, as in its linearisation) and its gains.
nlohmann::json inspect_json(const scenario::Setup& setup, const std::optional<Vec2>& theta = std::nullopt);

// For an arm other than the paper's (scenario::uses_planar_arm), at the configured target's posture:
// the arm's name, links and muscles, theta_d, x_d, J, W, q_d, k_e, v_d = (I - W+ W) k_e (12),
// v_d_positive, M, K_ff = sum_i v_d,i d^2 q_i / dtheta^2 (the Hessian of P, (14)) with its
// eigenvalues, and, for n > 2, the eigenvalues of K_ff on the null space of J: the stiffness of
// the motions that the task-space feedback does not see.
nlohmann::json inspect_planar_json(const scenario::Setup& setup);

}  // namespace mskstab::io
