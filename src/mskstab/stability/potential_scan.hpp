#pragma once
// All stationary points of the feedforward potential P (14) in the joint box, by Newton's method on
// grad P = -W v_d = 0 from every node of a grid, each classified by its Hessian (spec,
// "Feedforward potential"); and the uniqueness of the minimum at the target.
#include <string>
#include <vector>

#include <array>
#include "mskstab/enum_names.hpp"
#include "mskstab/fields.hpp"

#include "mskstab/model/arm_model.hpp"
#include "mskstab/stop.hpp"

namespace mskstab::stability {

struct PotentialScanOptions {
  // Newton starts along theta1 in [-pi, pi) (periodic, >= 4) and along theta2 in the box (>= 2).
  std::array<int, 2> grid{48, 24};
  double edge = 0.05;  // the box is theta2 in [edge, pi - edge] (branch "up"; mirrored for "down") [rad]
  void validate() const;
  // The keys of [analysis.potential].
  template <class A>
  void describe(A& a) {
    a.pair("grid", grid,
           {"", closed(2, 10000).with_note("theta1 needs >= 4"),
            "Newton starts of the potential scan along theta1, theta2"});
    a.number("edge", edge,
             {"rad", open(0, 0.5), "joint box theta2 in [edge, pi - edge] (mirrored for branch \"down\")"});
  }
};

enum class StationaryType { Minimum, Saddle, Maximum, Degenerate };

struct StationaryPoint {
  Vec2 theta;
  Vec2 x;
  StationaryType type;
  double P;
  Vec2 hessian_eigenvalues;
};

struct PotentialScan {
  std::vector<StationaryPoint> stationary;       // interior points, by increasing P
  std::vector<StationaryPoint> boundary_minima;  // minima of P over the box lying on a theta2 edge
  bool v_d_positive = false;
  bool hessian_pd_at_target = false;
  bool unique_minimum_at_target = false;  // exactly one minimum in the box, at theta_d, PD Hessian
};

PotentialScan scan_potential(const model::ArmModel& model, const Vec2& theta_d, const Vec6& k_e, model::Branch branch,
                             const PotentialScanOptions& options = {}, const StopToken& stop = {});

}  // namespace mskstab::stability

MSKSTAB_ENUM_NAMES(mskstab::stability::StationaryType, {mskstab::stability::StationaryType::Minimum, "minimum"},
                   {mskstab::stability::StationaryType::Saddle, "saddle"},
                   {mskstab::stability::StationaryType::Maximum, "maximum"},
                   {mskstab::stability::StationaryType::Degenerate, "degenerate"});
