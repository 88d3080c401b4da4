#include "mskstab/io/config.hpp"

#include <nlohmann/json.hpp>

#include "helpers.hpp"

namespace mskstab::io {
namespace {

const std::filesystem::path kPaperToml = std::filesystem::path(MSKSTAB_SOURCE_DIR) / "configs" / "paper.toml";

TEST(Config, ShippedPaperFileEqualsBuiltInDefault) {
  const Config shipped = load_config(kPaperToml);
  EXPECT_EQ(to_json(shipped), to_json(paper_config()));
  EXPECT_EQ(to_toml_string(shipped), to_toml_string(paper_config()));
}

TEST(Config, RoundTripThroughToml) {
  Config c = paper_config();
  c.controller.fbff.k_e = Vec6::Constant(150);
  c.controller.tension_max = 400;
  c.muscles.arrangement = "custom";
  c.muscles.custom = model::default_attachments(c.arm);
  const Config back = config_from_toml_string(to_toml_string(c));
  EXPECT_EQ(to_json(back), to_json(c));
}

TEST(Config, OverridesApplyInOrder) {
  const Config c = load_config(std::nullopt, {"controller.delay=0.2", "controller.fbff.Kp=[20, 30]",
                                              "controller.type=fb", "controller.fb.Kv=7", "scenario.branch=down",
                                              "controller.delay=0.25"});
  EXPECT_DOUBLE_EQ(c.controller.delay, 0.25);
  EXPECT_EQ(c.controller.fbff.kp, Vec2(20, 30));
  EXPECT_EQ(c.controller.kind, control::ControllerKind::Fb);
  EXPECT_EQ(c.controller.fb.kv, Vec2(7, 7));
  EXPECT_EQ(c.scenario.branch, model::Branch::Down);
}

TEST(Config, ChangedLinkLengthMovesDefaultCentreOfMass) {
  const Config c = load_config(std::nullopt, {"arm.L2=0.3"});
  EXPECT_DOUBLE_EQ(c.arm.lc2, 0.15);
}

TEST(Config, UnknownKeyIsNamed) {
  test::ExpectInputError([] { config_from_toml_string("[arm]\nmass1 = 2\n"); }, {"unknown key arm.mass1"});
  test::ExpectInputError([] { config_from_toml_string("[controler]\n"); }, {"unknown key controler"});
  test::ExpectInputError([] { load_config(std::nullopt, {"controller.fbff.kp=3"}); }, {"unknown key controller.fbff.kp"});
}

TEST(Config, WrongTypeIsNamed) {
  test::ExpectInputError([] { config_from_toml_string("[arm]\nm1 = \"heavy\"\n"); }, {"arm.m1", "\"heavy\"", "number"});
  test::ExpectInputError([] { config_from_toml_string("[controller]\nclamp = 1\n"); }, {"controller.clamp", "true or false"});
  test::ExpectInputError([] { config_from_toml_string("[scenario]\nx0 = [1, 2, 3]\n"); }, {"scenario.x0", "array of 2"});
  test::ExpectInputError([] { config_from_toml_string("arm = 3\n"); }, {"arm", "table"});
}

TEST(Config, BadValuesAreNamedWithTheRule) {
  test::ExpectInputError([] { load_config(std::nullopt, {"arm.m2=-1"}); }, {"arm.m2 = -1", "> 0"});
  test::ExpectInputError([] { load_config(std::nullopt, {"controller.delay=-0.3"}); }, {"controller.delay", ">= 0"});
  test::ExpectInputError([] { load_config(std::nullopt, {"controller.fbff.Kv=[1, -2]"}); }, {"Kv[2]", "positive definite"});
  test::ExpectInputError([] { load_config(std::nullopt, {"scenario.t_final=0"}); }, {"scenario.t_final", "> 0"});
  test::ExpectInputError([] { load_config(std::nullopt, {"solver.step=0.5"}); }, {"solver.step", "delay"});
  test::ExpectInputError([] { load_config(std::nullopt, {"solver.step=-1"}); }, {"solver.step", "> 0"});
  test::ExpectInputError([] { load_config(std::nullopt, {"solver.rel_tol=1"}); }, {"solver.rel_tol", "[1e-15, 1e-2]"});
  test::ExpectInputError([] { load_config(std::nullopt, {"controller.type=pid"}); }, {"controller.type", "\"pid\""});
  test::ExpectInputError([] { load_config(std::nullopt, {"solver.method=euler"}); }, {"solver.method", "rk4"});
  test::ExpectInputError([] { load_config(std::nullopt, {"muscles.arrangement=crossed"}); }, {"muscles.arrangement"});
  test::ExpectInputError([] { load_config(std::nullopt, {"novalue"}); }, {"key=value"});
}

TEST(Config, UnreachableTargetAndStartAreNamed) {
  test::ExpectInputError([] { build_scenario(load_config(std::nullopt, {"scenario.x_d=[0.6, 0.0]"})); }, {"scenario.x_d", "annulus"});
  test::ExpectInputError([] { build_scenario(load_config(std::nullopt, {"scenario.x0=[0.0, 0.0]"})); }, {"scenario.x0", "annulus"});
}

TEST(Config, MissingFileAndSyntaxErrors) {
  test::ExpectInputError([] { load_config(std::filesystem::path("/nonexistent/x.toml")); }, {"cannot be read"});
  test::ExpectInputError([] { config_from_toml_string("[arm\n"); }, {"line 1"});
}

TEST(Config, ScenarioOfThePaper) {
  const simulation::Scenario s = build_scenario(paper_config());
  EXPECT_EQ(s.x0, Vec2(0.2, 0.4));
  EXPECT_EQ(s.controller.x_d, Vec2(-0.2, 0.2));
  EXPECT_GT(s.controller.theta_d[1], 0.0);  // elbow up
  EXPECT_TRUE(test::MatricesNear(model::end_point(s.model.arm, s.theta0), s.x0, 1e-12));
}

}  // namespace
}  // namespace mskstab::io
