#include "mskstab/scenario/setup.hpp"

#include "helpers.hpp"

namespace mskstab::scenario {
namespace {

using control::ControllerKind;

TEST(Setup, PaperSetupIsTablesOneToFour) {
  const scenario::Setup s = paper_setup();
  EXPECT_EQ(s.arm.m1, 1.68);
  EXPECT_EQ(s.scenario.x0, Vec2(0.2, 0.4));
  EXPECT_EQ(s.scenario.x_d, Vec2(-0.2, 0.2));
  EXPECT_EQ(s.controller.delay, 0.3);
  EXPECT_EQ(s.controller.fbff.kp, Vec2(12, 12));
  EXPECT_EQ(s.muscles.arrangement, Arrangement::Default);
  EXPECT_NO_THROW(s.validate());
}

TEST(Setup, SettersChangeWhatTheySayAndChain) {
  scenario::Setup s = paper_setup();
  s.set_controller(ControllerKind::Fb).set_delay(0.2).set_target(Vec2(-0.1, 0.3)).set_start(Vec2(0.1, 0.4));
  s.set_gains(ControllerKind::Fb, {Vec2(30, 40), Vec2(5, 6), 0, std::nullopt})
      .set_arrangement(Arrangement::PaperPrinted);
  EXPECT_EQ(s.controller.kind, ControllerKind::Fb);
  EXPECT_EQ(s.controller.delay, 0.2);
  EXPECT_EQ(s.scenario.x_d, Vec2(-0.1, 0.3));
  EXPECT_EQ(s.scenario.x0, Vec2(0.1, 0.4));
  EXPECT_EQ(s.controller.fb.kp, Vec2(30, 40));
  EXPECT_EQ(s.muscles.arrangement, Arrangement::PaperPrinted);
  const simulation::Scenario sc = build_scenario(s);
  EXPECT_EQ(sc.controller.kind, ControllerKind::Fb);
  EXPECT_EQ(sc.controller.kp, Vec2(30, 40));
  EXPECT_EQ(sc.controller.v_d, Vec6::Zero());  // FB: no feedforward
  EXPECT_EQ(sc.model.muscles.name, "paper-printed");
  EXPECT_TRUE(test::MatricesNear(model::end_point(sc.model.arm, sc.controller.theta_d), Vec2(-0.1, 0.3), 1e-12));
}

TEST(Setup, ABuiltModelCanBeReusedForVariants) {
  const scenario::Setup s = paper_setup();
  const model::ArmModel m = build_model(s);
  scenario::Setup v = s;
  v.set_delay(0.4).set_gains(ControllerKind::FbFf, {Vec2(20, 20), Vec2(3, 3), 150, std::nullopt});
  const simulation::Scenario a = build_scenario(v, m), b = build_scenario(v);
  EXPECT_EQ(a.controller.v_d, b.controller.v_d);
  EXPECT_EQ(a.controller.delay, 0.4);
  EXPECT_EQ(a.theta0, b.theta0);
}

TEST(Setup, BadInputIsNamedByItsConfigurationKey) {
  test::ExpectInputError(
      [] {
        scenario::Setup s = paper_setup();
        s.arm.m1 = -2;
        s.validate();
      },
      {"arm.m1 = -2 kg", "in [0.001, 1000]"});
  test::ExpectInputError([] { build_scenario(scenario::Setup(paper_setup()).set_target(Vec2(0.9, 0.1))); },
                         {"scenario.x_d", "annulus"});
  test::ExpectInputError([] { build_scenario(scenario::Setup(paper_setup()).set_delay(-1)); },
                         {"controller.delay", ">= 0"});
  test::ExpectInputError(
      [] {
        scenario::Setup s = paper_setup();
        s.solver.step = 0.5;
        s.validate();
      },
      {"solver.step", "delay"});
  test::ExpectInputError([] { build_model(scenario::Setup(paper_setup()).set_arrangement(Arrangement::Custom)); },
                         {"muscles.custom", "six"});
  test::ExpectInputError(
      [] {
        scenario::Setup s = paper_setup();
        s.controller.fbff.k_e = std::vector<double>{200, 0, 0, 0, 0, 0};
        build_scenario(s);
      },
      {"v_d["});
}

// Issue 27: k_e has one entry per muscle of the setup's arm: ten on the three-link arm, where it gives
// v_d = (I - W+ W) k_e (8), (12); six on the paper's.
TEST(Setup, KeHasOneEntryPerMuscleOfTheArm) {
  scenario::Setup s = paper_setup();
  s.arm_preset = model::ArmPreset::ThreeLinkTen;
  std::vector<double> k(10);
  for (int i = 0; i < 10; ++i) k[i] = 150 + 10 * i;
  s.controller.fbff.k_e = k;
  const simulation::ChainScenario sc = build_chain_scenario(s);
  model::MuscleVector<double> q;
  model::MuscleJacobianMatrix<double> W;
  model::muscle_lengths(sc.arm.muscles, model::frames(sc.arm.chain, sc.controller.theta_d), q, W);
  const model::MuscleVector<double> v =
      model::internal_force(W, model::MuscleVector<double>(Eigen::Map<const Eigen::VectorXd>(k.data(), 10)));
  EXPECT_TRUE(test::MatricesNear(sc.controller.v_d, v, 1e-12));
  s.controller.fbff.k_e = std::vector<double>(6, 200.0);
  test::ExpectInputError([&] { build_chain_scenario(s); },
                         {"controller.fbff.k_e has 6 entries", "\"three-link-10\" has 10 muscles"});
  scenario::Setup paper = paper_setup();
  paper.controller.ff.k_e = std::vector<double>(10, 200.0);
  test::ExpectInputError([&] { paper.validate(); }, {"controller.ff.k_e has 10 entries", "six muscles"});
}

TEST(Setup, CustomArrangementFromTheDefaultAttachmentsIsTheDefault) {
  scenario::Setup s = paper_setup();
  const auto att = model::default_attachments(s.arm);
  s.muscles.custom.assign(att.begin(), att.end());
  s.set_arrangement(Arrangement::Custom);
  const model::ArmModel custom = build_model(s), def = build_model(paper_setup());
  const Vec2 th(0.4, 1.3);
  EXPECT_TRUE(
      test::MatricesNear(model::muscle_jacobian(custom.muscles, th), model::muscle_jacobian(def.muscles, th), 1e-14));
}

}  // namespace
}  // namespace mskstab::scenario
