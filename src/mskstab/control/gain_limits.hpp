#pragma once
namespace mskstab::control {

// Bounds of the gains, as model::kMaxLength bounds lengths: a controller of this arm lies far inside
// them (Table IV: kp <= 100 N/m, kv <= 10 N s/m, gamma <= 350 N), and beyond them a loop is too
// stiff for any simulation or root search budget.
inline constexpr double kMaxKp = 1e5;     // [N/m]
inline constexpr double kMaxKv = 1e4;     // [N s/m]
inline constexpr double kMaxForce = 1e5;  // |gamma|, |k_e,i| and internal-force bounds [N]

}  // namespace mskstab::control
