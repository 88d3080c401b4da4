#pragma once
// The model at one configuration, as `mskstab inspect` prints it.
#include <nlohmann/json.hpp>

#include "mskstab/model/arm_model.hpp"

namespace mskstab::io {

// theta_d, x_d, J, W, Jhat, q_d, v_d (for k_e), v_d_positive, M, K_ff and its eigenvalues, with the
// configuration theta taken as the target.
nlohmann::json inspect_json(const model::ArmModel& model, const Vec2& theta, const Vec6& k_e);

}  // namespace mskstab::io
