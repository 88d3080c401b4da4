#pragma once
// Any planar arm as one value (issue 27): the chain of model/chain.hpp, its muscles and their names,
// and the reference posture of the posture rule; the presets; and the rule that turns a target end
// point into joint angles on an arm with any number of joints.
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Cholesky>

#include "mskstab/enum_names.hpp"
#include "mskstab/model/chain.hpp"

namespace mskstab::model {

struct ArmModel;  // model/arm_model.hpp

struct PlanarArm {
  std::string name;
  Chain chain;
  std::vector<MusclePath> muscles;
  std::vector<std::string> muscle_names;  // one per muscle
  // The reference posture of the posture rule (reaching_posture) [rad], one angle per joint.
  std::vector<double> posture;

  int joints() const { return chain.joints(); }
  int muscle_count() const { return static_cast<int>(muscles.size()); }
  // model::validate of chain and muscles, then: a name and a posture angle for each, m > n.
  void validate() const;
};

// The presets (docs/arms.md gives the source of every number).
//   paper          the paper's arm (Table I, docs/model.md's six straight muscles), as a chain
//   two-link-4     the paper's links with its four monoarticular muscles (muscles 1-4)
//   two-link-8     the paper's six muscles and two biarticular ones over a via point on link 1
//   three-link-10  shoulder, elbow, wrist (Winter's anthropometric table, a 70 kg, 1.75 m adult)
//                  with three monoarticular pairs and two biarticular pairs
enum class ArmPreset { Paper, TwoLinkFour, TwoLinkEight, ThreeLinkTen };
PlanarArm preset_arm(ArmPreset preset);
// The paper's arm of a model (its Table I and the attachment points of its arrangement) as a chain.
// Throws InputError for an arrangement without attachment points (paper-printed).
PlanarArm planar_arm_of(const ArmModel& model);

// W+ y = W^T (W W^T)^-1 y (7) for W (n x m) of full row rank: joint space to muscle space.
template <class S, class Dy>
MuscleVector<S> pseudo_inverse_times(const MuscleJacobianMatrix<S>& W, const Eigen::MatrixBase<Dy>& y) {
  const JointMatrix<S> A = W * W.transpose();
  return W.transpose() * A.ldlt().solve(y);
}
// The internal force (I - W+ W) k (8), (12).
template <class S>
MuscleVector<S> internal_force(const MuscleJacobianMatrix<S>& W, const MuscleVector<S>& k) {
  const JointVector<S> Wk = W * k;
  return k - pseudo_inverse_times(W, Wk);
}
// K_ff = sum_i v_i d^2 q_i / dtheta^2 at theta: the Hessian of the feedforward potential P (14) for
// the internal force v, the feedforward stiffness.
JointMatrix<double> feedforward_stiffness(const PlanarArm& arm, const JointVector<double>& theta,
                                          const MuscleVector<double>& v);

// The eigenvalues of K on the null space of J (2 x n), ascending: of N^T K N, N an orthonormal basis
// of the null space (the last n - 2 right singular vectors of J); empty for n = 2. For K = K_ff,
// the stiffness of the motions that leave the end point in place, which a task-space feedback does
// not see.
Eigen::VectorXd null_space_eigenvalues(const PointJacobian<double>& J, const JointMatrix<double>& K);

// The smallest singular value of W over its largest (as muscle_jacobian_conditioning for 2 x 6).
double muscle_jacobian_conditioning(const MuscleJacobianMatrix<double>& W);

// Muscle names that messages, CSV headers and MJCF can carry: 1 to 80 characters, none a control
// character, no two alike. Throws FieldError naming field(i) for the i-th (0-based) that is not;
// other(j) names the muscle whose name it repeats, in the message.
void require_muscle_names(const std::vector<std::string>& names, const std::function<std::string(std::size_t)>& field,
                          const std::function<std::string(std::size_t)>& other);

// The reference posture of an arm that names none (an MJCF model, [[arm.links]]): every joint
// straight but the second, at a right angle (pi / 2), as the two-link presets bend the elbow.
std::vector<double> default_posture(int joints);

// The posture rule: the joint angles theta with x(theta) = x nearest to the reference posture
// theta_r, min |theta - theta_r|^2 subject to x(theta) = x. The Newton iteration on its optimality
// conditions, theta <- theta_r + J^+ (x - x(theta) + J (theta - theta_r)), J^+ = J^T (J J^T)^-1, from
// theta_r (steps at most 0.5 rad long). For n = 2 the constraint alone fixes theta, up to the elbow
// branch, which the reference chooses: then in closed form on the reference's branch (the sign of
// sin of the elbow as the end point sees it), each angle nearest the reference's mod 2 pi. Throws
// InputError naming `field` when no posture reaches x (x beyond the arm's reach, J singular, or no
// convergence in 200 iterations).
JointVector<double> reaching_posture(const PlanarArm& arm, const Vec2& x, const JointVector<double>& reference,
                                     const std::string& field);

}  // namespace mskstab::model

MSKSTAB_ENUM_NAMES(mskstab::model::ArmPreset, {mskstab::model::ArmPreset::Paper, "paper"},
                   {mskstab::model::ArmPreset::TwoLinkFour, "two-link-4"},
                   {mskstab::model::ArmPreset::TwoLinkEight, "two-link-8"},
                   {mskstab::model::ArmPreset::ThreeLinkTen, "three-link-10"});
