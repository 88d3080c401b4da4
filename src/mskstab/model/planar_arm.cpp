#include "mskstab/model/planar_arm.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>

#include "mskstab/error.hpp"
#include "mskstab/model/arm_model.hpp"
#include "mskstab/model/muscles.hpp"

namespace mskstab::model {

void PlanarArm::validate() const {
  model::validate(chain, muscles);
  require_field(joints() >= 2, "links",
                " has {} link; an arm that reaches a point of the plane needs at least two (J is 2 x n).", joints());
  require_field(muscle_names.size() == muscles.size(), "muscle_names", " has {} names for {} muscles.",
                muscle_names.size(), muscles.size());
  require_muscle_names(
      muscle_names, [](std::size_t i) { return fmt::format("muscle_names[{}]", i + 1); },
      [](std::size_t j) { return fmt::format("muscle {}", j + 1); });
  require_field(posture.size() == std::size_t(joints()), "posture", " has {} angles for {} joints.", posture.size(),
                joints());
  for (std::size_t i = 0; i < posture.size(); ++i)
    require_field(std::isfinite(posture[i]), fmt::format("posture[{}]", i + 1), " = {}; an angle is finite.",
                  posture[i]);
  require_field(muscle_count() > joints(), "muscles",
                " has {} muscles for {} joints; muscles only pull, so an arm needs more muscles than joints (m > n) "
                "for an internal force (12) to exist.",
                muscle_count(), joints());
}

namespace {

// Straight muscles of the paper's arm, its names, and the paper's elbow-up reference posture.
PlanarArm paper_arm(const ArmModel& model) {
  PlanarArm a;
  a.name = "paper";
  a.chain = chain_of(model.arm);
  a.muscles = muscle_paths_of(model.muscles);
  a.muscle_names = {"shoulder flexor (1)", "shoulder extensor (2)",  "elbow flexor (3)",
                    "elbow extensor (4)",  "biarticular flexor (5)", "biarticular extensor (6)"};
  a.posture = {0.0, std::numbers::pi / 2};
  return a;
}

MusclePath straight(int b0, Vec2 p0, int b1, Vec2 p1) { return {{{b0, p0}, {b1, p1}}, {}}; }

// Winter, Biomechanics and Motor Control of Human Movement (4th ed., 2009), Table 4.1: segment
// length as a fraction of the height H, mass as a fraction of the body mass, centre of mass from
// the proximal joint and radius of gyration about it as fractions of the segment's length.
Link winter_segment(double length_fraction, double mass_fraction, double com_fraction, double gyration_fraction) {
  constexpr double kHeight = 1.75, kBodyMass = 70.0;  // [m], [kg]
  const double L = length_fraction * kHeight, m = mass_fraction * kBodyMass, rg = gyration_fraction * L;
  return {L, m, Vec2(com_fraction * L, 0.0), m * rg * rg, 1.0};  // viscosity: the paper's D1 = D2 = 1 N m s/rad
}

PlanarArm three_link() {
  PlanarArm a;
  a.name = "three-link-10";
  a.chain.links = {winter_segment(0.186, 0.028, 0.436, 0.322),   // upper arm
                   winter_segment(0.146, 0.016, 0.430, 0.303),   // forearm
                   winter_segment(0.108, 0.006, 0.506, 0.297)};  // hand (wrist to the middle finger's knuckle)
  // The attachment table of docs/model.md (Table II), repeated joint by joint: across joint j (body j-1 to
  // body j), the monoarticular pair of muscles 1-2 (3-4) with its insertion at the distal link's
  // middle, t = L_j / 2; across joints j and j+1, the biarticular pair of muscles 5-6.
  const MuscleTable T;
  const auto joint_at = [&](int body) { return body == 0 ? 0.0 : a.chain.links[body - 1].length; };
  const char* joint_names[] = {"shoulder", "elbow", "wrist"};
  for (int j = 1; j <= 3; ++j) {
    const double J = joint_at(j - 1), t = a.chain.links[j - 1].length / 2;
    a.muscles.push_back(straight(j - 1, Vec2(J - T.h[0], T.d[0]), j, Vec2(t, T.s[0])));
    a.muscles.push_back(straight(j - 1, Vec2(J + T.h[1], T.d[1]), j, Vec2(t, -T.s[1])));
    a.muscle_names.push_back(fmt::format("{} flexor", joint_names[j - 1]));
    a.muscle_names.push_back(fmt::format("{} extensor", joint_names[j - 1]));
  }
  for (int j = 1; j <= 2; ++j) {
    const double J = joint_at(j - 1);
    a.muscles.push_back(straight(j - 1, Vec2(J - T.u[0], T.b[0]), j + 1, Vec2(T.u[2], T.b[2])));
    a.muscles.push_back(straight(j - 1, Vec2(J + T.u[1], T.b[1]), j + 1, Vec2(-T.u[3], T.b[3])));
    a.muscle_names.push_back(fmt::format("{}-{} flexor", joint_names[j - 1], joint_names[j]));
    a.muscle_names.push_back(fmt::format("{}-{} extensor", joint_names[j - 1], joint_names[j]));
  }
  a.posture = {0.0, std::numbers::pi / 2, 0.0};
  return a;
}

}  // namespace

PlanarArm planar_arm_of(const ArmModel& model) { return paper_arm(model); }

PlanarArm preset_arm(ArmPreset preset) {
  const ArmModel paper = paper_model();
  PlanarArm a = paper_arm(paper);
  switch (preset) {
    case ArmPreset::Paper:
      break;
    case ArmPreset::TwoLinkFour:
      a.name = "two-link-4";
      a.muscles.resize(4);
      a.muscle_names.resize(4);
      break;
    case ArmPreset::TwoLinkEight: {
      a.name = "two-link-8";
      // Muscles 5 and 6 again (Table II: u = 28 mm, b = 3 mm), each over a via point on link 1
      // 25 mm to its side of the elbow: the elbow's moment arm grows from about 3 mm to about 25 mm.
      const double L1 = paper.arm.L1, u = 0.028, b = 0.003, via = 0.025;
      a.muscles.push_back({{{0, Vec2(-u, b)}, {1, Vec2(L1, via)}, {2, Vec2(u, b)}}, {}});
      a.muscles.push_back({{{0, Vec2(u, b)}, {1, Vec2(L1, -via)}, {2, Vec2(-u, b)}}, {}});
      a.muscle_names.push_back("biarticular flexor over a via point (7)");
      a.muscle_names.push_back("biarticular extensor over a via point (8)");
      break;
    }
    case ArmPreset::ThreeLinkTen:
      a = three_link();
      break;
  }
  a.validate();
  return a;
}

JointMatrix<double> feedforward_stiffness(const PlanarArm& arm, const JointVector<double>& theta,
                                          const MuscleVector<double>& v) {
  const MusclePathsKinematics<double> k = muscle_paths_kinematics(arm.muscles, frames(arm.chain, theta));
  JointMatrix<double> K = JointMatrix<double>::Zero(arm.joints(), arm.joints());
  for (int i = 0; i < arm.muscle_count(); ++i) K += v[i] * k.q_hessian[i];
  return K;
}

Eigen::VectorXd null_space_eigenvalues(const PointJacobian<double>& J, const JointMatrix<double>& K) {
  const int n = static_cast<int>(J.cols());
  if (n <= 2) return {};
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(Eigen::MatrixXd(J), Eigen::ComputeFullV);
  const Eigen::MatrixXd N = svd.matrixV().rightCols(n - 2);
  const Eigen::MatrixXd KN = N.transpose() * Eigen::MatrixXd(K) * N;
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(KN).eigenvalues();
}

double muscle_jacobian_conditioning(const MuscleJacobianMatrix<double>& W) {
  const JointVector<double> sv = Eigen::JacobiSVD<MuscleJacobianMatrix<double>>(W).singularValues();
  return sv[sv.size() - 1] / sv[0];
}

void require_muscle_names(const std::vector<std::string>& names, const std::function<std::string(std::size_t)>& field,
                          const std::function<std::string(std::size_t)>& other) {
  for (std::size_t i = 0; i < names.size(); ++i) {
    const std::string& name = names[i];
    require_field(!name.empty() && name.size() <= 80, field(i),
                  " = \"{}\": a name has 1 to 80 characters (this one {})", printable(name), name.size());
    for (unsigned char c : name)
      require_field(!(c < 0x20 || c == 0x7f), field(i),
                    " = \"{}\": a name has no control characters (line breaks, tabs, escapes)", printable(name));
    for (std::size_t j = 0; j < i; ++j)
      require_field(names[j] != name, field(i), " = \"{}\" names {} too; names are unique.", printable(name), other(j));
  }
}

std::vector<double> default_posture(int joints) {
  std::vector<double> p(std::max(joints, 0), 0.0);
  if (p.size() > 1) p[1] = std::numbers::pi / 2;
  return p;
}

namespace {

// The angle congruent to a mod 2 pi nearest to b.
double nearest_turn(double a, double b) { return a + 2 * M_PI * std::round((b - a) / (2 * M_PI)); }

// Two joints: x fixes theta up to the elbow's branch, in closed form: the paper's inverse kinematics
// (model::inverse_kinematics) of links L1 and L2 = |r|, r the end point on link 2 at the angle phi.
// The branch is the reference's (the sign of sin(theta2 + phi); up when it is 0), each angle the one
// nearest the reference's mod 2 pi. Newton's iteration from the reference could cross to the other
// branch for targets far from it (a review of the LK map on chains found 142 of 2312 grid points).
JointVector<double> two_joint_posture(const PlanarArm& arm, const Vec2& x, const JointVector<double>& reference,
                                      const std::string& field) {
  const BodyPoint e = arm.chain.effector();
  ArmParameters lengths;
  lengths.L1 = arm.chain.links[0].length;
  lengths.L2 = e.point.norm();
  const double phi = std::atan2(e.point[1], e.point[0]), r = x.norm(), inner = std::abs(lengths.L1 - lengths.L2);
  require_field(r > inner, field,
                " = ({}, {}) m lies {:.4g} m from the shoulder, inside the arm's inner reach of {:.4g} m.", x[0], x[1],
                r, inner);
  const Branch branch = std::sin(reference[1] + phi) < 0 ? Branch::Down : Branch::Up;
  const Vec2 q = inverse_kinematics(lengths, x, branch, field);  // q[1]: the elbow as the end point sees it
  require_field(std::abs(std::sin(q[1])) > 1e-7, field,
                " = ({}, {}) m: the arm reaches it only stretched or folded (J singular there); choose another point.",
                x[0], x[1]);
  JointVector<double> theta(2);
  theta << nearest_turn(q[0], reference[0]), nearest_turn(q[1] - phi, reference[1]);
  return theta;
}

}  // namespace

JointVector<double> reaching_posture(const PlanarArm& arm, const Vec2& x, const JointVector<double>& reference,
                                     const std::string& field) {
  // The end point is the last link's tip, or a configured point r on the last link: the reach is
  // L_1 + ... + L_n, or L_1 + ... + L_{n-1} + |r|.
  const BodyPoint e = arm.chain.effector();
  double reach = e.point.norm();
  for (int i = 0; i + 1 < arm.joints(); ++i) reach += arm.chain.links[i].length;
  require_field(std::isfinite(x[0]) && std::isfinite(x[1]) && x.norm() < reach, field,
                " = ({}, {}) m lies {:.4g} m from the shoulder, beyond the arm's reach of {:.4g} m.", x[0], x[1],
                x.norm(), reach);
  if (arm.joints() == 2 && arm.chain.effector().body == 2) return two_joint_posture(arm, x, reference, field);
  JointVector<double> theta = reference;
  double error = 0;
  for (int it = 0; it < 200; ++it) {
    const Frames<double> f = frames(arm.chain, theta);
    const Vec2 r = x - end_point(arm.chain, f);
    const PointJacobian<double> J = jacobian(arm.chain, f);
    const Mat2 JJt = J * J.transpose();
    error = r.norm();
    const double det = JJt.determinant();
    require_field(det > 1e-14 * std::pow(JJt.trace(), 2), field,
                  " = ({}, {}) m: the posture rule met a singular Jacobian J at theta = [{:.6g}]; choose another "
                  "scenario.posture.",
                  x[0], x[1], fmt::join(theta, ", "));
    const JointVector<double> next =
        reference + J.transpose() * JJt.ldlt().solve(r + J * (theta - reference));  // KKT Newton step
    JointVector<double> step = next - theta;
    if (step.norm() > 0.5) step *= 0.5 / step.norm();
    theta += step;
    if (error < 1e-13 && step.norm() < 1e-12) return theta;
  }
  const Frames<double> f = frames(arm.chain, theta);
  error = (x - end_point(arm.chain, f)).norm();
  require_field(error < 1e-12, field,
                " = ({}, {}) m: no posture near scenario.posture reaches it (the posture rule ends {:.3g} m away "
                "after 200 iterations).",
                x[0], x[1], error);
  return theta;
}

}  // namespace mskstab::model
