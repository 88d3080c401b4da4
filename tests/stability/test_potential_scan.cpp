#include "mskstab/stability/potential_scan.hpp"

#include "helpers.hpp"
#include "mskstab/scenario/setup.hpp"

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

// Issue 27: the scan on any arm, in n dimensions. The paper's arm as a chain gives the paper scan's
// points (its box is the elbow-up box; the faces are searched by Newton's method instead of the
// golden section).
model::JointVector<double> joints(const Vec2& v) {
  model::JointVector<double> j(2);
  j << v[0], v[1];
  return j;
}

TEST(PotentialScan, ThePapersArmAsAChainHasThePaperScansPoints) {
  {
    const model::ArmModel m = model::paper_model();
    const PotentialScan paper = scan_potential(m, kTarget, model::uniform_k_e(200), model::Branch::Up);
    const model::PlanarArm arm = model::planar_arm_of(m);
    const Vec6 v_d = model::internal_force(model::muscle_jacobian(m.muscles, kTarget), model::uniform_k_e(200));
    const ChainPotentialScan chain = scan_potential(arm, joints(kTarget), model::MuscleVector<double>(v_d));
    EXPECT_EQ(chain.unique_minimum_at_target, paper.unique_minimum_at_target);
    EXPECT_EQ(chain.hessian_pd_at_target, paper.hessian_pd_at_target);
    ASSERT_EQ(chain.stationary.size(), paper.stationary.size());
    for (std::size_t i = 0; i < paper.stationary.size(); ++i) {
      EXPECT_EQ(chain.stationary[i].type, paper.stationary[i].type);
      EXPECT_NEAR(std::remainder(chain.stationary[i].theta[0] - paper.stationary[i].theta[0], 2 * M_PI), 0, 1e-8);
      EXPECT_NEAR(chain.stationary[i].theta[1], paper.stationary[i].theta[1], 1e-8);
      EXPECT_NEAR(chain.stationary[i].P, paper.stationary[i].P, 1e-9);
    }
    EXPECT_EQ(chain.boundary_minima.size(), paper.boundary_minima.size());
    EXPECT_EQ(chain.starts, std::size_t(48 * 24 + 2 * 48));  // the interior, and each theta2 edge
  }
}

// The three-link arm at the study's target: every point found is stationary (its gradient from W),
// the target a minimum, and the count of starts covers the interior and every face.
TEST(PotentialScan, AThreeJointScanFindsStationaryPointsOnlyAndCountsItsStarts) {
  scenario::Setup s = scenario::paper_setup();
  s.arm_preset = model::ArmPreset::ThreeLinkTen;
  const simulation::ChainScenario sc = scenario::build_chain_scenario(s);
  const ChainPotentialScan scan = scan_potential(sc.arm, sc.controller.theta_d, sc.controller.v_d);
  const double scale = sc.controller.v_d.cwiseAbs().maxCoeff() * 0.3;
  for (const auto* list : {&scan.stationary, &scan.boundary_minima})
    for (const ChainStationaryPoint& p : *list) {
      model::MuscleVector<double> q;
      model::MuscleJacobianMatrix<double> W;
      model::muscle_lengths(sc.arm.muscles, model::frames(sc.arm.chain, p.theta), q, W);
      const model::JointVector<double> g = -(W * sc.controller.v_d);
      if (list == &scan.stationary)
        EXPECT_LT(g.norm(), 1e-9 * scale);
      else
        EXPECT_LT(std::abs(g[0]), 1e-9 * scale);  // joint 1 is free on every face
    }
  EXPECT_TRUE(scan.hessian_pd_at_target);
  EXPECT_TRUE(scan.unique_minimum_at_target);
  ASSERT_FALSE(scan.stationary.empty());
  EXPECT_EQ(scan.stationary[0].type, StationaryType::Minimum);
  EXPECT_LT((scan.stationary[0].theta - sc.controller.theta_d).norm(), 1e-8);
  // 48 x 24^2 inside, 48 x 24 on each of the 4 faces with one joint at an end, 48 on each of the 4
  // with both.
  EXPECT_EQ(scan.starts, std::size_t(48 * 24 * 24 + 4 * 48 * 24 + 4 * 48));
  PotentialScanOptions big;
  big.grid = {1000, 100};
  test::ExpectInputError([&] { scan_potential(sc.arm, sc.controller.theta_d, sc.controller.v_d, big); },
                         {"potential.grid = [1000, 100]", "3-joint arm", "at most 1e+06"});
}

// Four monoarticular muscles: the internal force alone does not hold the target (a saddle of P
// there, two minima beside it), which biarticular muscles change (the study's "Other arms").
TEST(PotentialScan, FourMonoarticularMusclesLeaveASaddleAtTheTarget) {
  scenario::Setup s = scenario::paper_setup();
  s.arm_preset = model::ArmPreset::TwoLinkFour;
  const simulation::ChainScenario sc = scenario::build_chain_scenario(s);
  const ChainPotentialScan scan = scan_potential(sc.arm, sc.controller.theta_d, sc.controller.v_d);
  EXPECT_FALSE(scan.hessian_pd_at_target);
  EXPECT_FALSE(scan.unique_minimum_at_target);
  int minima = 0;
  bool saddle_at_target = false;
  for (const ChainStationaryPoint& p : scan.stationary) {
    minima += p.type == StationaryType::Minimum;
    saddle_at_target =
        saddle_at_target || (p.type == StationaryType::Saddle && (p.theta - sc.controller.theta_d).norm() < 1e-8);
  }
  EXPECT_EQ(minima, 2);
  EXPECT_TRUE(saddle_at_target);
}

}  // namespace
}  // namespace mskstab::stability
