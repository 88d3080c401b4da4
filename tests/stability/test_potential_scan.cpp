#include "mskstab/stability/potential_scan.hpp"

#include "helpers.hpp"

namespace mskstab::stability {
namespace {

const model::ArmParameters kArm{};
const Vec2 kTarget = model::inverse_kinematics(kArm, Vec2(-0.2, 0.2), model::Branch::Up);

TEST(PotentialScan, DefaultArrangementHasItsUniqueMinimumAtThePaperTarget) {
  const model::ArmModel m = model::paper_model();
  const PotentialScan s = scan_potential(m, kTarget, model::uniform_k_e(200), model::Branch::Up);
  EXPECT_TRUE(s.v_d_positive);
  EXPECT_TRUE(s.hessian_pd_at_target);
  EXPECT_TRUE(s.unique_minimum_at_target);
  int minima = 0;
  for (const auto& p : s.stationary) {
    EXPECT_LT(model::feedforward_potential(m, kTarget, model::uniform_k_e(200)).gradient(p.theta).norm(), 1e-8);
    if (p.type == StationaryType::Minimum) {
      ++minima;
      EXPECT_TRUE(test::MatricesNear(p.theta, kTarget, 1e-8));
      EXPECT_NEAR(p.P, 0.0, 1e-10);
    }
  }
  EXPECT_EQ(minima, 1);
}

TEST(PotentialScan, PaperPrintedArrangementHasASaddleAtTheTarget) {
  model::ArmModel m{kArm, model::paper_printed_arrangement(kArm)};
  const PotentialScan s = scan_potential(m, kTarget, model::uniform_k_e(200), model::Branch::Up);
  EXPECT_FALSE(s.unique_minimum_at_target);
  EXPECT_FALSE(s.hessian_pd_at_target);
  bool saddle_at_target = false;
  for (const auto& p : s.stationary)
    saddle_at_target = saddle_at_target || (p.type == StationaryType::Saddle && (p.theta - kTarget).norm() < 1e-8);
  EXPECT_TRUE(saddle_at_target);
}

TEST(PotentialScan, GammaScalesPWithoutChangingItsShape) {
  const model::ArmModel m = model::paper_model();
  const PotentialScan a = scan_potential(m, kTarget, model::uniform_k_e(100), model::Branch::Up);
  const PotentialScan b = scan_potential(m, kTarget, model::uniform_k_e(300), model::Branch::Up);
  ASSERT_EQ(a.stationary.size(), b.stationary.size());
  for (std::size_t i = 0; i < a.stationary.size(); ++i) {
    EXPECT_TRUE(test::MatricesNear(a.stationary[i].theta, b.stationary[i].theta, 1e-8));
    EXPECT_NEAR(3 * a.stationary[i].P, b.stationary[i].P, 1e-9);
  }
}

}  // namespace
}  // namespace mskstab::stability
