#include "mskstab/model/arm_model.hpp"

#include <Eigen/Eigenvalues>

#include "helpers.hpp"

namespace mskstab::model {
namespace {

const ArmModel kModel = paper_model();
const Vec2 kTarget = inverse_kinematics(kModel.arm, Vec2(-0.2, 0.2), Branch::Up);

TEST(ArmModel, PseudoInverseIsARightInverse) {
  for (const Vec2& th : test::random_configurations(100)) {
    const Mat26 W = muscle_jacobian(kModel.muscles, th);
    EXPECT_TRUE(test::MatricesNear(W * pseudo_inverse(W), Mat2::Identity(), 1e-12));
    const Mat2 J = jacobian(kModel.arm, th);
    EXPECT_TRUE(test::MatricesNear(W * jhat(W, J), J.transpose(), 1e-12));  // tau = W Jhat f = J^T f (9)
  }
}

TEST(ArmModel, InternalForceIsInTheNullSpaceAndPositiveAtThePaperTarget) {
  const Mat26 Wd = muscle_jacobian(kModel.muscles, kTarget);
  const Vec6 v = internal_force(Wd, uniform_k_e(200));
  EXPECT_TRUE(test::MatricesNear(Wd * v, Vec2::Zero(), 1e-12));
  EXPECT_GT(v.minCoeff(), 0.0) << v.transpose();
}

class PotentialDerivatives : public ::testing::TestWithParam<bool> {};

TEST_P(PotentialDerivatives, GradientAndHessianMatchFiniteDifferences) {
  ArmModel m = kModel;
  if (GetParam()) m.muscles = paper_printed_arrangement(m.arm);
  const Potential P = feedforward_potential(m, kTarget, uniform_k_e(200));
  const double h = 1e-5;
  for (const Vec2& th : test::random_configurations(120, 11)) {
    Vec2 g_fd;
    Mat2 H_fd;
    for (int k = 0; k < 2; ++k) {
      Vec2 p = th, n = th;
      p[k] += h;
      n[k] -= h;
      g_fd[k] = (P.value(p) - P.value(n)) / (2 * h);
      H_fd.col(k) = (P.gradient(p) - P.gradient(n)) / (2 * h);
    }
    EXPECT_LE(test::relative_error(P.gradient(th), g_fd, 1e-2), 1e-7);
    EXPECT_LE(test::relative_error(P.hessian(th), H_fd, 1e-2), 1e-7);
    EXPECT_TRUE(test::MatricesNear(P.gradient(th), Vec2(-(muscle_jacobian(m.muscles, th) * P.v_d)), 1e-14));
  }
}

INSTANTIATE_TEST_SUITE_P(DefaultAndPrinted, PotentialDerivatives, ::testing::Bool());

TEST(ArmModel, PotentialHasAStrictMinimumAtTheTargetForTheDefaultArrangement) {
  const Potential P = feedforward_potential(kModel, kTarget, uniform_k_e(200));
  EXPECT_NEAR(P.value(kTarget), 0.0, 1e-14);
  EXPECT_LT(P.gradient(kTarget).norm(), 1e-12);
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Mat2>(P.hessian(kTarget)).eigenvalues().minCoeff(), 0.0);
}

TEST(ArmModel, PaperPrintedArrangementHasASaddleAtTheTarget) {
  ArmModel m = kModel;
  m.muscles = paper_printed_arrangement(m.arm);
  const Potential P = feedforward_potential(m, kTarget, uniform_k_e(200));
  const Vec2 ev = Eigen::SelfAdjointEigenSolver<Mat2>(P.hessian(kTarget)).eigenvalues();
  EXPECT_LT(ev[0], 0.0);
  EXPECT_GT(ev[1], 0.0);
}

}  // namespace
}  // namespace mskstab::model
