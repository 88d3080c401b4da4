#pragma once
// All stationary points of the feedforward potential P (14) in the joint box, by Newton's method on
// grad P = -W v_d = 0 from every node of a grid, each classified by its Hessian (docs/model.md,
// "Feedforward potential"); and the uniqueness of the minimum at the target.
#include <string>
#include <vector>

#include <array>
#include "mskstab/enum_names.hpp"
#include "mskstab/fields.hpp"

#include "mskstab/model/arm_model.hpp"
#include "mskstab/model/planar_arm.hpp"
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

// The same on any planar arm (model/planar_arm.hpp), in n dimensions: P (14) for the internal force
// v_d and q_d = q(theta_d), over the box of joint 1 periodic in [-pi, pi) and each later joint i on
// the target's side of straight, [edge, pi - edge] (or mirrored when theta_d,i < 0): for n = 2 the
// paper's elbow-branch box. Interior stationary points by Newton's method from options.grid[0] nodes
// along joint 1 times options.grid[1] along each later joint; minima on every face of the box (one or
// more later joints at an end) by Newton's method on P restricted to the face from the face's nodes,
// kept where P grows into the box. Throws InputError naming grid when the starts exceed 1e6.
struct ChainStationaryPoint {
  model::JointVector<double> theta;
  Vec2 x;
  StationaryType type;
  double P;
  model::JointVector<double> hessian_eigenvalues;  // ascending
};
struct ChainPotentialScan {
  std::vector<ChainStationaryPoint> stationary;       // interior points, by increasing P
  std::vector<ChainStationaryPoint> boundary_minima;  // minima of P over the box on a face
  model::JointVector<double> lower, upper;            // the box of joints 2..n (entry 0 unused: periodic) [rad]
  std::size_t starts = 0;                             // Newton starts, interior and faces
  bool v_d_positive = false;
  bool hessian_pd_at_target = false;
  bool unique_minimum_at_target = false;  // exactly one minimum in the box, at theta_d, PD Hessian
};
ChainPotentialScan scan_potential(const model::PlanarArm& arm, const model::JointVector<double>& theta_d,
                                  const model::MuscleVector<double>& v_d, const PotentialScanOptions& options = {},
                                  const StopToken& stop = {});

}  // namespace mskstab::stability

MSKSTAB_ENUM_NAMES(mskstab::stability::StationaryType, {mskstab::stability::StationaryType::Minimum, "minimum"},
                   {mskstab::stability::StationaryType::Saddle, "saddle"},
                   {mskstab::stability::StationaryType::Maximum, "maximum"},
                   {mskstab::stability::StationaryType::Degenerate, "degenerate"});
