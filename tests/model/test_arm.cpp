#include "mskstab/model/arm.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <boost/numeric/odeint.hpp>

#include "helpers.hpp"

namespace mskstab::model {
namespace {

using test::MatricesNear;

const ArmParameters kArm{};

TEST(Arm, DefaultsAreTableOne) {
  EXPECT_DOUBLE_EQ(kArm.m1, 1.68);
  EXPECT_DOUBLE_EQ(kArm.m2, 0.950);
  EXPECT_DOUBLE_EQ(kArm.L1, 0.315);
  EXPECT_DOUBLE_EQ(kArm.L2, 0.234);
  EXPECT_DOUBLE_EQ(kArm.I1, 0.011);
  EXPECT_DOUBLE_EQ(kArm.I2, 0.004);
  EXPECT_DOUBLE_EQ(kArm.lc1, kArm.L1 / 2);
  EXPECT_DOUBLE_EQ(kArm.lc2, kArm.L2 / 2);
  EXPECT_NO_THROW(kArm.validate());
}

TEST(Arm, ValidationNamesFieldValueAndRule) {
  ArmParameters a;
  a.m2 = -1;
  test::ExpectInputError([&] { a.validate(); }, {"m2 = -1", "in [0.001, 1000]"});
  a = {};
  a.L1 = 0;
  test::ExpectInputError([&] { a.validate(); }, {"L1 = 0", "(0, 10]"});
  a = {};
  a.lc2 = 1.0;
  test::ExpectInputError([&] { a.validate(); }, {"lc2 = 1 m", "[0, L2"});
  a = {};
  a.D1 = -0.5;
  test::ExpectInputError([&] { a.validate(); }, {"D1 = -0.5", "in [0, 1000]"});
}

TEST(Arm, JacobianMatchesFiniteDifferences) {
  for (const Vec2& th : test::random_configurations(100)) {
    Mat2 fd;
    const double h = 1e-6;
    for (int k = 0; k < 2; ++k) {
      Vec2 p = th, m = th;
      p[k] += h;
      m[k] -= h;
      fd.col(k) = (end_point(kArm, p) - end_point(kArm, m)) / (2 * h);
    }
    EXPECT_LE(test::relative_error(jacobian(kArm, th), fd), 1e-8);
  }
}

TEST(Arm, JacobianRateMatchesFiniteDifferencesAlongTheVelocity) {
  const ArmParameters a;
  const Vec2 th(0.4, 1.3), w(-0.8, 2.1);
  const double h = 1e-6;
  const Mat2 fd = (jacobian(a, Vec2(th + h * w)) - jacobian(a, Vec2(th - h * w))) / (2 * h);
  const Mat2 Jdot = jacobian_rate(a, Trig(th), w);
  EXPECT_TRUE(test::MatricesNear(Jdot, fd, 1e-8));
  EXPECT_TRUE(test::MatricesNear(Jdot * w, jacobian_dot_times_thetadot(a, Trig(th), w), 1e-14));
}

TEST(Arm, InverseKinematicsRoundTripOnBothBranches) {
  for (const Vec2& th : test::random_configurations(200, 7)) {
    const Vec2 x = end_point(kArm, th);
    const Branch branch = th[1] > 0 ? Branch::Up : Branch::Down;
    const Vec2 back = inverse_kinematics(kArm, x, branch);
    EXPECT_TRUE(MatricesNear(end_point(kArm, back), x, 1e-12));
    EXPECT_NEAR(std::remainder(back[0] - th[0], 2 * M_PI), 0.0, 1e-9);
    EXPECT_NEAR(back[1], th[1], 1e-9);
  }
}

TEST(Arm, UnreachableTargetIsAnError) {
  test::ExpectInputError([] { inverse_kinematics(kArm, Vec2(0.6, 0.0), Branch::Up, "scenario.x_d"); },
                         {"scenario.x_d", "annulus"});
  test::ExpectInputError([] { inverse_kinematics(kArm, Vec2(0.05, 0.0), Branch::Up); }, {"annulus"});
}

TEST(Arm, MassMatrixIsSymmetricPositiveDefinite) {
  for (const Vec2& th : test::random_configurations(100)) {
    const Mat2 M = mass_matrix(kArm, th);
    EXPECT_DOUBLE_EQ(M(0, 1), M(1, 0));
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Mat2>(M).eigenvalues().minCoeff(), 0.0);
  }
}

TEST(Arm, MassMatrixDotMinusTwoCIsSkewSymmetric) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> w(-5, 5);
  for (const Vec2& th : test::random_configurations(100)) {
    const Vec2 thd(w(rng), w(rng));
    const double h = 1e-6;
    const Mat2 Mdot = (mass_matrix(kArm, Vec2(th + h * thd)) - mass_matrix(kArm, Vec2(th - h * thd))) / (2 * h);
    const Mat2 N = Mdot - 2 * coriolis_matrix(kArm, Trig(th), thd);
    EXPECT_TRUE(MatricesNear(N + N.transpose(), Mat2::Zero(), 1e-7));
    EXPECT_TRUE(MatricesNear(coriolis_matrix(kArm, Trig(th), thd) * thd, coriolis_term(kArm, Trig(th), thd), 1e-12));
  }
}

TEST(Arm, KineticEnergyOfFreeUndampedArmIsConserved) {
  ArmParameters a;
  a.D1 = a.D2 = 0;
  using S = std::array<double, 4>;
  auto rhs = [&](const S& y, S& dy, double) {
    const Trig t(Vec2(y[0], y[1]));
    const Vec2 w(y[2], y[3]);
    const Vec2 acc = mass_matrix(a, t).inverse() * (-coriolis_term(a, t, w));
    dy = {w[0], w[1], acc[0], acc[1]};
  };
  S y{0.3, 1.2, 2.0, -3.0};
  const double e0 = kinetic_energy(a, Vec2(y[0], y[1]), Vec2(y[2], y[3]));
  namespace odeint = boost::numeric::odeint;
  odeint::integrate_adaptive(odeint::make_controlled(1e-13, 1e-13, odeint::runge_kutta_dopri5<S>()), rhs, y, 0.0, 10.0,
                             1e-3);
  const double e1 = kinetic_energy(a, Vec2(y[0], y[1]), Vec2(y[2], y[3]));
  EXPECT_LE(std::abs(e1 - e0) / e0, 1e-8) << "E0 = " << e0 << ", E(10 s) = " << e1;
}

TEST(Arm, TaskSpaceMatricesMatchDefinition) {
  const Vec2 th(0.4, 1.3);
  const Mat2 J = jacobian(kArm, th);
  EXPECT_TRUE(MatricesNear(J.transpose() * task_mass_matrix(kArm, th) * J, mass_matrix(kArm, th), 1e-12));
  EXPECT_TRUE(MatricesNear(J.transpose() * task_damping_matrix(kArm, th) * J, damping_matrix(kArm), 1e-12));
}

}  // namespace
}  // namespace mskstab::model
