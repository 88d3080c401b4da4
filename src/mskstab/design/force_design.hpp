#pragma once
// The internal-force design: the k_e of (12) with the least total internal force such that v_d >=
// v_min and the feedforward stiffness K_ff >= kappa I at every target, with Ipopt on exact
// derivatives (v_d and K_ff are linear in k_e; det(K_ff - kappa I) is quadratic), against the
// uniform k_e = gamma [1..1] of (13).
#include <cmath>
#include <vector>

#include "mskstab/design/options.hpp"
#include "mskstab/design/problem.hpp"
#include "mskstab/scenario/setup.hpp"

namespace mskstab::design {

struct ForceDesign {
  Vec6 k_e;
  std::vector<Vec6> v_d;                    // per target
  std::vector<Vec2> stiffness_eigenvalues;  // per target
  double total_force = 0;                   // sum over targets of sum_i v_d,i [N]
  double uniform_gamma = 0;                 // least gamma of k_e = gamma [1..1] meeting the same constraints
  double uniform_total_force = 0;
  SolverSummary summary;
  // The share of total force saved against the uniform k_e; NaN when no uniform k_e meets the constraints.
  double reduction() const {
    return std::isfinite(uniform_total_force) ? 1 - total_force / uniform_total_force : std::nan("");
  }
};

Problem force_problem(const model::ArmModel& model, const std::vector<Vec2>& thetas, const ForceDesignOptions& o);
ForceDesign design_force(const model::ArmModel& model, const std::vector<Vec2>& thetas, const ForceDesignOptions& o);

// The design at the configured targets (force_design.targets, or the scenario's target).
struct ForceDesignResult {
  ForceDesignOptions options;
  std::vector<Vec2> targets, thetas;  // [m], [rad]
  ForceDesign design;
  double wall_time = 0;  // [s]
};
ForceDesignResult force_design_analysis(const scenario::Setup& setup, const ForceDesignOptions& o);
// The joint angles of the design's targets; InputError naming force_design.targets[i] when one is
// unreachable.
std::vector<Vec2> force_design_thetas(const scenario::Setup& setup, const ForceDesignOptions& o);

}  // namespace mskstab::design
