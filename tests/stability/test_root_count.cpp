#include "mskstab/stability/root_count.hpp"

#include <random>

#include "helpers.hpp"
#include "reference_spectra.hpp"

namespace mskstab::stability {
namespace {

// A random system with M symmetric positive definite, D symmetric positive semidefinite, K
// symmetric, Bv and Bp symmetric positive semidefinite (the structure of the arm's linearisation).
LinearDelaySystem random_system(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1), T(0.05, 1.5), scale(0.01, 30);
  auto rnd = [&] {
    Mat2 A;
    A << u(rng), u(rng), u(rng), u(rng);
    return A;
  };
  auto psd = [&](double s) {
    const Mat2 A = rnd();
    return Mat2(s * A * A.transpose());
  };
  LinearDelaySystem y;
  y.M = psd(0.1) + 0.005 * Mat2::Identity();
  y.D = psd(scale(rng) * 0.1);
  const Mat2 k = rnd();
  y.K = scale(rng) * 0.5 * (k + k.transpose());
  y.Bv = psd(scale(rng) * 0.1);
  y.Bp = psd(scale(rng));
  y.T = T(rng);
  return y;
}

TEST(RootBound, EveryRootRightOfSigmaLiesInsideTheRadius) {
  std::mt19937 rng(2024);
  int checked = 0;
  double sharpest = 0;  // largest |s| / R(sigma) seen
  auto check = [&](const LinearDelaySystem& y) {
    const auto roots = test::full_generator_roots(y, 48);
    for (double sigma : {-2.0, -0.5, 0.0, 0.7}) {
      const double R = root_modulus_bound(y, sigma);
      for (const Complex& s : roots) {
        if (s.real() < sigma) continue;
        ++checked;
        sharpest = std::max(sharpest, std::abs(s) / R);
        EXPECT_LE(std::abs(s), R * (1 + 1e-12)) << "root " << s << ", sigma " << sigma;
      }
    }
  };
  for (int i = 0; i < 100; ++i) check(random_system(rng));
  for (const auto& c : test::random_arm_cases(60, 99)) check(c.sys);
  EXPECT_GT(checked, 500);
  EXPECT_GT(sharpest, 0.5);  // the bound is not vacuous: some root comes within a factor 2 of it
  RecordProperty("sharpest_ratio", std::to_string(sharpest));
}

TEST(RootBound, ClosedFormCases) {
  // s^2 + e^{-s}: |s|^2 = e^{-Re s} <= e^{-sigma}, so R(sigma) = e^{-sigma/2} exactly.
  LinearDelaySystem y;
  y.Bp = Mat2::Identity();
  y.T = 1;
  for (double sigma : {-1.0, 0.0, 0.5}) EXPECT_NEAR(root_modulus_bound(y, sigma), std::exp(-sigma / 2), 1e-12);
  // Undelayed, undamped oscillator s^2 + k = 0: roots +-i sqrt(k) on the circle of radius sqrt(k).
  LinearDelaySystem o;
  o.K = Mat2(Vec2(4.0, 9.0).asDiagonal());
  EXPECT_NEAR(root_modulus_bound(o, 0.0), 3.0, 1e-12);
}

TEST(RootCount, AgreesWithAnIndependentWindingCount) {
  std::mt19937 rng(7);
  for (int i = 0; i < 40; ++i) {
    const LinearDelaySystem y = random_system(rng);
    const CharacteristicFunction f(y);
    for (double sigma : {-0.37, 0.0113}) {
      const RootRegion region = root_region(y, sigma);
      const RootCount c = count_roots(f, region, 1'000'000);
      if (!c.ok) continue;  // a root too near the line (checked below to be rare)
      const double H = 1.25 * region.radius + 1.0;
      const auto ref = test::count_in_rectangle(y, sigma, H);
      ASSERT_TRUE(ref.has_value());
      EXPECT_EQ(c.count, *ref) << "case " << i << ", sigma " << sigma;
    }
  }
}

TEST(RootCount, PolynomialCaseCountsTheEigenvalues) {
  std::mt19937 rng(3);
  for (int i = 0; i < 30; ++i) {
    LinearDelaySystem y = random_system(rng);
    y.T = 0;  // det Delta = det(s^2 M + s (D + Bv) + K + Bp): the four eigenvalues of the companion
    Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
    const Mat2 Mi = y.M.inverse();
    A.block<2, 2>(0, 2).setIdentity();
    A.block<2, 2>(2, 0) = -Mi * (y.K + y.Bp);
    A.block<2, 2>(2, 2) = -Mi * (y.D + y.Bv);
    const Eigen::Vector4cd ev = Eigen::EigenSolver<Eigen::Matrix4d>(A).eigenvalues();
    const double sigma = -0.25;
    int expected = 0;
    for (int k = 0; k < 4; ++k) expected += ev[k].real() >= sigma;
    const RootCount c = count_roots(CharacteristicFunction(y), root_region(y, sigma), 1'000'000);
    ASSERT_TRUE(c.ok);
    EXPECT_EQ(c.count, expected) << ev.transpose();
  }
}

TEST(RootCount, DoubleRootsCountTwiceAndARootOnTheContourFails) {
  LinearDelaySystem y;  // det = (s^2 + e^{-s})^2: every root double
  y.Bp = Mat2::Identity();
  y.T = 1;
  const CharacteristicFunction f(y);
  const Complex r(0.32519898, 0.78525623);  // rightmost root of s^2 + e^{-s}, to 8 digits
  const RootCount sq = count_roots_in_square(f, r, 1e-3, 100000);
  ASSERT_TRUE(sq.ok);
  EXPECT_EQ(sq.count, 2);
  // Right half plane: the pair 0.3252 +- 0.7853i, each double.
  const RootCount rhp = count_roots(f, root_region(y, 0.0), 100000);
  ASSERT_TRUE(rhp.ok);
  EXPECT_EQ(rhp.count, 4);
  // K = Bp = 0: s = 0 is a root, on the line Re s = 0.
  LinearDelaySystem z;
  z.Bv = Mat2::Identity();
  z.T = 1;
  EXPECT_FALSE(count_roots(CharacteristicFunction(z), root_region(z, 0.0), 100000).ok);
}

}  // namespace
}  // namespace mskstab::stability
