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

}  // namespace mskstab::io
