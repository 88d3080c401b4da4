#include "mskstab/stability/linearization.hpp"

#include <Eigen/LU>

#include "helpers.hpp"
#include "mskstab/simulation/internal/closed_loop.hpp"
#include "mskstab/stability/analyses.hpp"
#include "setups.hpp"

namespace mskstab::stability {
namespace {

// The linearisation against the nonlinear closed loop itself: at T = 0 the state Jacobian of the
// right-hand side at the target at rest is [[0, I], [-M^-1 (K + Bp), -M^-1 (D + Bv)]] (central
// differences of the simulator's own ClosedLoop, with the clamp inactive since v_d > 0).
TEST(Linearization, MatchesTheFiniteDifferenceJacobianOfTheClosedLoop) {
  using test::ControllerKind;
  for (ControllerKind kind : {ControllerKind::FbFf, ControllerKind::Ff}) {
    const simulation::Scenario s = test::scenario_of({test::controller(kind), test::delay(0)});
    const LinearDelaySystem lin = linearize(s.model, s.controller);
    simulation::History<4> history;
    simulation::FeedbackHistory feedback;
    const simulation::ClosedLoop loop(s.model, s.controller, history, feedback);
    const simulation::ArmState eq{s.controller.theta_d[0], s.controller.theta_d[1], 0, 0};
    Eigen::Matrix4d A;
    for (int j = 0; j < 4; ++j) {
      const double h = 1e-6;
      simulation::ArmState yp = eq, ym = eq, fp, fm;
      yp[j] += h;
      ym[j] -= h;
      loop(yp, fp, 0.0);
      loop(ym, fm, 0.0);
      for (int i = 0; i < 4; ++i) A(i, j) = (fp[i] - fm[i]) / (2 * h);
    }
    Eigen::Matrix4d expected = Eigen::Matrix4d::Zero();
    const Mat2 Mi = lin.M.inverse();
    expected.block<2, 2>(0, 2).setIdentity();
    expected.block<2, 2>(2, 0) = -Mi * (lin.K + lin.Bp);
    expected.block<2, 2>(2, 2) = -Mi * (lin.D + lin.Bv);
    EXPECT_TRUE(test::MatricesNear(A, expected, 1e-5 * expected.cwiseAbs().maxCoeff())) << to_string(kind);
    simulation::ArmState f0;
    loop(eq, f0, 0.0);  // the target at rest is an equilibrium
    for (double v : f0) EXPECT_NEAR(v, 0.0, 1e-9);
  }
}

TEST(Linearization, GainsEnterLinearly) {
  const LinearDelaySystem base = test::linearization_of();
  const Mat2 J =
      model::jacobian(model::paper_model().arm, scenario::build_scenario(scenario::paper_setup()).controller.theta_d);
  const LinearDelaySystem a = with_gains(base, J, Vec2(10, 20), Vec2(1, 3)),
                          b = with_gains(base, J, Vec2(20, 40), Vec2(2, 6));
  EXPECT_TRUE(test::MatricesNear(b.Bp, 2 * a.Bp, 1e-12));
  EXPECT_TRUE(test::MatricesNear(b.Bv, 2 * a.Bv, 1e-12));
  EXPECT_TRUE(test::MatricesNear(a.Bp, J.transpose() * Vec2(10, 20).asDiagonal() * J, 1e-12));
  EXPECT_EQ(a.K, base.K);
}

}  // namespace
}  // namespace mskstab::stability

namespace mskstab::stability {
namespace {

// The paper's arm as a chain (model/planar_arm.hpp) linearises as the paper's closed forms do, for
// the three controllers; and the roots analysis runs on the two-joint presets and on n = 3.
TEST(Linearization, ThePaperArmAsAChainLinearisesAsThePaperArm) {
  for (control::ControllerKind k :
       {control::ControllerKind::FbFf, control::ControllerKind::Ff, control::ControllerKind::Fb}) {
    const scenario::Setup setup = test::setup_of({test::controller(k)});
    const simulation::Scenario s = scenario::build_scenario(setup);
    const model::PlanarArm arm = model::planar_arm_of(s.model);
    const control::ChainController c =
        control::make_chain_controller(arm, setup.controller, s.controller.x_d, s.controller.theta_d);
    const LinearDelaySystem a = linearize(s.model, s.controller), b = to_fixed(linearize(arm, c));
    EXPECT_TRUE(test::MatricesNear(a.M, b.M, 1e-14));
    EXPECT_TRUE(test::MatricesNear(a.D, b.D, 0));
    EXPECT_TRUE(test::MatricesNear(a.K, b.K, 1e-11 * std::max(1.0, a.K.norm())));
    EXPECT_TRUE(test::MatricesNear(a.Bv, b.Bv, 1e-13));
    EXPECT_TRUE(test::MatricesNear(a.Bp, b.Bp, 1e-13));
    EXPECT_EQ(a.T, b.T);
  }
  scenario::Setup setup = test::setup_of();
  setup.arm_preset = model::ArmPreset::TwoLinkEight;
  const RootsAnalysis r = roots_analysis(setup, AnalysisOptions{});
  EXPECT_EQ(r.roots.verdict, Verdict::Stable);
  setup.arm_preset = model::ArmPreset::ThreeLinkTen;  // n x n (tests/stability/test_roots_n.cpp)
  const RootsAnalysis r3 = roots_analysis(setup, AnalysisOptions{});
  EXPECT_EQ(r3.linearization.joints(), 3);
  EXPECT_EQ(r3.linearization.delayed_rank, 2);
  EXPECT_TRUE(r3.roots.complete);
  EXPECT_EQ(r3.roots.verdict, Verdict::Stable);
}

}  // namespace
}  // namespace mskstab::stability
