#pragma once
// The internal-force design: the k_e of (12) with the least total internal force such that v_d >=
// v_min and the feedforward stiffness K_ff >= kappa I at every target, with Ipopt on exact
// derivatives (v_d and K_ff are linear in k_e; det(K_ff - kappa I) is quadratic), against the
// uniform k_e = gamma [1..1] of (13).
#include <cmath>
#include <string>
#include <vector>

#include "mskstab/design/options.hpp"
#include "mskstab/design/problem.hpp"
#include "mskstab/scenario/setup.hpp"

namespace mskstab::design {

// k_e, v_d and the eigenvalues of K_ff of any arm: m and n entries (six and two on the paper's arm).
struct ForceDesign {
  model::MuscleVector<double> k_e;
  std::vector<model::MuscleVector<double>> v_d;                   // per target
  std::vector<model::JointVector<double>> stiffness_eigenvalues;  // per target, ascending
  double total_force = 0;                                         // sum over targets of sum_i v_d,i [N]
  double uniform_gamma = 0;  // least gamma of k_e = gamma [1..1] meeting the same constraints
  double uniform_total_force = 0;
  SolverSummary summary;
  // The share of total force saved against the uniform k_e; NaN when no uniform k_e meets the constraints.
  double reduction() const {
    return std::isfinite(uniform_total_force) ? 1 - total_force / uniform_total_force : std::nan("");
  }
};

// The paper's arm: K_ff - kappa I >= 0 as trace >= 0 and det >= 0, with the exact Hessian.
Problem force_problem(const model::ArmModel& model, const std::vector<Vec2>& thetas, const ForceDesignOptions& o);
ForceDesign design_force(const model::ArmModel& model, const std::vector<Vec2>& thetas, const ForceDesignOptions& o);
// Any arm, k_e of m entries: the same for two joints; for n != 2, K_ff - kappa I >= 0 as every one of
// its 2^n - 1 principal minors >= 0 (exact gradients, Ipopt's limited-memory Hessian).
Problem force_problem(const model::PlanarArm& arm, const std::vector<model::JointVector<double>>& thetas,
                      const ForceDesignOptions& o);
ForceDesign design_force(const model::PlanarArm& arm, const std::vector<model::JointVector<double>>& thetas,
                         const ForceDesignOptions& o);

// The design at the configured targets (force_design.targets, or the scenario's target), on the
// setup's arm.
struct ForceDesignResult {
  ForceDesignOptions options;
  std::vector<Vec2> targets;                       // [m]
  std::vector<model::JointVector<double>> thetas;  // [rad]
  std::string arm = "paper";                       // the arm's name
  std::vector<std::string> muscle_names;           // of another arm (empty: the paper's six)
  ForceDesign design;
  double wall_time = 0;  // [s]
};
ForceDesignResult force_design_analysis(const scenario::Setup& setup, const ForceDesignOptions& o);
// The joint angles of the design's targets (the posture rule on another arm); InputError naming
// force_design.targets[i] when one is unreachable.
std::vector<model::JointVector<double>> force_design_thetas(const scenario::Setup& setup, const ForceDesignOptions& o);

}  // namespace mskstab::design
