// The posture rule (model::reaching_posture) on two- and three-joint arms.
#include "mskstab/model/planar_arm.hpp"

#include "mskstab/model/arm_model.hpp"

#include <random>

#include "helpers.hpp"

namespace mskstab::model {
namespace {

// Two joints: the closed form on the reference's branch, over the whole workspace, against the
// paper's inverse kinematics (model/arm.hpp) for the paper's arm as a chain; each posture reaches
// its point, and a point inside the inner reach or beyond the outer one is refused by name.
TEST(PostureRule, TwoJointsKeepTheReferencesBranchOverTheWholeWorkspace) {
  const ArmModel m = paper_model();
  const PlanarArm arm = planar_arm_of(m);
  JointVector<double> up(2), down(2);
  up << 0.0, M_PI / 2;
  down << 0.0, -M_PI / 2;
  std::mt19937 rng(5);
  const double L1 = m.arm.L1, L2 = m.arm.L2;
  std::uniform_real_distribution<double> r(std::abs(L1 - L2) + 1e-3, L1 + L2 - 1e-3), a(-M_PI, M_PI);
  double worst = 0;
  for (int k = 0; k < 2000; ++k) {
    const double rr = r(rng), aa = a(rng);
    const Vec2 x(rr * std::cos(aa), rr * std::sin(aa));
    for (const auto& [reference, branch] : {std::pair{up, Branch::Up}, std::pair{down, Branch::Down}}) {
      const JointVector<double> th = reaching_posture(arm, x, reference, "x");
      const Vec2 ref = inverse_kinematics(m.arm, x, branch);
      EXPECT_NEAR(std::remainder(th[0] - ref[0], 2 * M_PI), 0, 1e-9) << x.transpose();
      EXPECT_NEAR(std::remainder(th[1] - ref[1], 2 * M_PI), 0, 1e-9) << x.transpose();
      EXPECT_LE(std::abs(th[0] - reference[0]), M_PI + 1e-12);  // nearest the reference mod 2 pi
      const Frames<double> f = frames(arm.chain, th);
      worst = std::max(worst, (end_point(arm.chain, f) - x).norm());
    }
  }
  EXPECT_LT(worst, 1e-14);
  test::ExpectInputError([&] { reaching_posture(arm, Vec2(0.01, 0.0), up, "scenario.x_d"); },
                         {"scenario.x_d", "inner reach"});
  test::ExpectInputError([&] { reaching_posture(arm, Vec2(2.0, 0.0), up, "scenario.x_d"); },
                         {"scenario.x_d", "beyond the arm's reach"});
}

// Three joints: the posture nearest the reference reaches its point.
TEST(PostureRule, ThreeJointsReachTheirPoints) {
  const PlanarArm arm = preset_arm(ArmPreset::ThreeLinkTen);
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> r(0.15, 0.5), a(0.2, 2.5);
  for (int k = 0; k < 50; ++k) {
    const Vec2 x(r(rng) * std::cos(a(rng)), r(rng) * std::sin(a(rng)));
    const JointVector<double> reference = Eigen::Map<const Eigen::VectorXd>(arm.posture.data(), 3);
    const JointVector<double> th = reaching_posture(arm, x, reference, "x");
    EXPECT_LT((end_point(arm.chain, frames(arm.chain, th)) - x).norm(), 1e-12);
  }
}

}  // namespace
}  // namespace mskstab::model
