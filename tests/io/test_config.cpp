#include "mskstab/io/config.hpp"

#include <array>
#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "helpers.hpp"

namespace mskstab::io {
namespace {

const std::filesystem::path kPaperToml = std::filesystem::path(MSKSTAB_SOURCE_DIR) / "configs" / "paper.toml";

std::string read(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The shipped file is the documented default, generated from the option descriptions: every key
// with its value, meaning, unit and rule (regenerate with `mskstab config > configs/paper.toml`).
TEST(Config, ShippedPaperFileIsTheDocumentedDefault) {
  EXPECT_EQ(read(kPaperToml), documented_toml(paper_config()));
  const Config shipped = load_config(kPaperToml);
  EXPECT_EQ(to_json(shipped), to_json(paper_config()));
  EXPECT_EQ(to_toml_string(shipped), to_toml_string(paper_config()));
}

// docs/configuration.md is the reference generated from the same descriptions (regenerate with
// `mskstab config --format markdown > docs/configuration.md`); every key of the TOML is in it.
TEST(Config, DocsConfigurationIsTheGeneratedReference) {
  const std::string reference = configuration_reference(paper_config());
  EXPECT_EQ(read(std::filesystem::path(MSKSTAB_SOURCE_DIR) / "docs" / "configuration.md"), reference);
  for (const char* key : {"| `delay` | `0.3` | s |", "## `[controller.fbff]`", "## `[[arm.links]]`", "| `kp` |"})
    EXPECT_NE(reference.find(key), std::string::npos) << key;
}

// An unknown key's message names the key it most likely meant: the same key up to case, a small
// typo, or the keys with the same last part.
TEST(Config, UnknownKeysSuggestTheKeyMeant) {
  EXPECT_EQ(suggest_key("controller.fbff.Kp"), "controller.fbff.kp");
  EXPECT_EQ(suggest_key("controler"), "controller");
  EXPECT_EQ(suggest_key("solver.metod"), "solver.method");
  EXPECT_EQ(suggest_key("controller.Kp"), "controller.fbff.kp or controller.fb.kp or controller.schedule.kp");
  EXPECT_EQ(suggest_key("zzz.qqqqqq"), "");
  test::ExpectInputError([] { config_from_toml_string("[controller]\nKp = 3\n"); },
                         {"unknown key controller.Kp (= 3); did you mean controller.fbff.kp or controller.fb.kp or "
                          "controller.schedule.kp?"});
  test::ExpectInputError([] { load_config(std::nullopt, {"scenario.t_fnal=3"}); },
                         {"unknown key scenario.t_fnal (= 3); did you mean scenario.t_final?"});
  // A required key given with a slip, in an element of an array of tables.
  test::ExpectInputError(
      [] { config_from_toml_string("[[arm.links]]\nlenght = 0.3\nmass = 1.0\ncom = [0.15, 0.0]\ninertia = 0.01\n"); },
      {"length is missing", "the table has", "lenght: did you mean", "length?"});
}

// Issue 26: keys renamed since 0.1 (one name per concept) still read, each with a warning naming the
// new key: mskstab 0.1's own paper.toml (every old key) is the paper's configuration.
TEST(Config, OldKeysReadAsTheirNewNamesWithAWarningEach) {
  std::vector<std::string> warnings;
  const auto collect = [&](const std::string& w) { warnings.push_back(w); };
  const Config old =
      load_config(std::filesystem::path(MSKSTAB_SOURCE_DIR) / "tests/io/data/paper-0.1.toml", {}, collect);
  EXPECT_EQ(to_toml_string(old), to_toml_string(paper_config()));
  std::set<std::string> named;
  for (const RenamedKey& r : renamed_keys())
    if (r.old_key != "design.scenario")
      named.insert(fmt::format("{} is an old name (mskstab 0.1) of {};", r.old_key, r.new_key));
  ASSERT_EQ(warnings.size(), named.size());
  for (const std::string& w : warnings) {
    EXPECT_TRUE(named.count(w.substr(0, w.find(';') + 1))) << w;
    EXPECT_NE(w.find("until the next release"), std::string::npos) << w;
  }

  // --set with an old key, or a key below an old table.
  warnings.clear();
  const Config set = load_config(std::nullopt,
                                 {"controller.type=fb", "controller.fb.Kp=[50, 60]", "design.force.kappa=2",
                                  "analysis.root_count=5", "design.seed=7", "analysis.potential_grid=[8, 4]"},
                                 collect);
  EXPECT_EQ(warnings.size(), 6u);
  EXPECT_EQ(set.setup.controller.kind, control::ControllerKind::Fb);
  EXPECT_EQ(set.setup.controller.fb.kp, Vec2(50, 60));
  EXPECT_EQ(set.force_design.kappa, 2);
  EXPECT_EQ(set.analysis.roots.count, 5);
  EXPECT_EQ(set.design.nlopt.seed, 7u);
  EXPECT_EQ(set.analysis.potential.grid, (std::array<int, 2>{8, 4}));

  // An old key inside an override's inline table; one warning however many inputs use one old name.
  warnings.clear();
  const Config inline_set =
      load_config(std::nullopt, {"controller={type=\"fb\"}", "design.force.kappa=3", "design.force.v_min=2"}, collect);
  EXPECT_EQ(inline_set.setup.controller.kind, control::ControllerKind::Fb);
  EXPECT_EQ(inline_set.force_design.v_min, 2);
  EXPECT_EQ(warnings.size(), 2u);

  // An array of tables and a whole table move.
  warnings.clear();
  const Config tables = config_from_toml_string("[[design.scenario]]\nx0 = [0.1, 0.4]\n[design.force]\nv_min = 5.0\n",
                                                {}, "<string>", collect);
  ASSERT_EQ(tables.design.scenarios.size(), 1u);
  EXPECT_EQ(*tables.design.scenarios[0].x0, Vec2(0.1, 0.4));
  EXPECT_EQ(tables.force_design.v_min, 5.0);
  EXPECT_EQ(warnings.size(), 2u);

  // Both names of one key: refused, naming both; no warning without an old key.
  test::ExpectInputError(
      [&] { config_from_toml_string("[controller]\ntype = \"fb\"\nkind = \"ff\"\n", {}, "<string>", collect); },
      {"controller.type", "controller.kind", "both"});
  warnings.clear();
  load_config(kPaperToml, {"controller.kind=fb"}, collect);
  EXPECT_TRUE(warnings.empty());
}

// Core code names the field as its struct has it; each layer above adds its own name.
TEST(Config, CoreErrorsNameTheFieldAndTheConfigurationAddsThePath) {
  model::ArmParameters arm;
  arm.lc1 = 1;
  try {
    arm.validate();
    ADD_FAILURE();
  } catch (const FieldError& e) {
    EXPECT_EQ(e.path(), "lc1");
    EXPECT_EQ(std::string(e.what()).rfind("Invalid value: lc1 = 1 m", 0), 0u) << e.what();
  }
  test::ExpectInputError([] { load_config(std::nullopt, {"arm.lc1=1"}); },
                         {"Invalid arm: arm.lc1 = 1 m; it must lie in [0, arm.L1 = 0.315]"});
  test::ExpectInputError([] { load_config(std::nullopt, {"basin.max_horizon=1"}); },
                         {"basin.max_horizon = 1 s", "less than basin.t_final = 5 s"});
  // A command-line option names itself as an option.
  test::ExpectInputError(
      [] { model::inverse_kinematics(model::ArmParameters{}, Vec2(0.9, 0.1), model::Branch::Up, "--x"); },
      {"Invalid option: --x = (0.9, 0.1) m is unreachable"});
  test::ExpectInputError([] { load_config(std::nullopt, {"design.nlopt.algorithm=XX"}); },
                         {"Invalid design: design.nlopt.algorithm = \"XX\""});
  test::ExpectInputError([] { load_config(std::nullopt, {"analysis.roots.max_collocation_points=8"}); },
                         {"analysis.roots.max_collocation_points = 8", ">= analysis.roots.collocation_points = 12"});
  // A setup's fields are the configuration's sections: an option struct around it adds nothing.
  test::ExpectInputError(
      [] { within("basin", [] { scenario::target_angles(scenario::Setup().set_target(Vec2(9, 9))); }); },
      {"Invalid scenario: scenario.x_d = (9, 9) m is unreachable"});
}

TEST(Config, DocumentedTomlReadsBackToTheSameConfiguration) {
  Config c = paper_config();
  c.setup.controller.fbff.k_e = std::vector<double>(6, 150.0);
  c.setup.controller.tension_max = 400;
  c.setup.muscles.arrangement = scenario::Arrangement::Custom;
  const auto att = model::default_attachments(c.setup.arm);
  c.setup.muscles.custom.assign(att.begin(), att.end());
  c.design.scenarios = {{Vec2(0.1, 0.4), std::nullopt, 0.25}};
  c.force_design.targets = {Vec2(-0.2, 0.2), Vec2(-0.1, 0.3)};
  EXPECT_EQ(to_json(config_from_toml_string(documented_toml(c))), to_json(c));
  EXPECT_EQ(to_json(config_from_toml_string(to_toml_string(c))), to_json(c));
}

TEST(Config, OverridesApplyInOrder) {
  const Config c =
      load_config(std::nullopt, {"controller.delay=0.2", "controller.fbff.kp=[20, 30]", "controller.kind=fb",
                                 "controller.fb.kv=7", "scenario.branch=down", "controller.delay=0.25"});
  EXPECT_DOUBLE_EQ(c.setup.controller.delay, 0.25);
  EXPECT_EQ(c.setup.controller.fbff.kp, Vec2(20, 30));
  EXPECT_EQ(c.setup.controller.kind, control::ControllerKind::Fb);
  EXPECT_EQ(c.setup.controller.fb.kv, Vec2(7, 7));
  EXPECT_EQ(c.setup.scenario.branch, model::Branch::Down);
}

TEST(Config, ChangedLinkLengthMovesDefaultCentreOfMass) {
  EXPECT_DOUBLE_EQ(load_config(std::nullopt, {"arm.L2=0.3"}).setup.arm.lc2, 0.15);
  EXPECT_DOUBLE_EQ(load_config(std::nullopt, {"arm.L2=0.3", "arm.lc2=0.1"}).setup.arm.lc2, 0.1);
}

TEST(Config, UnknownKeyIsNamed) {
  test::ExpectInputError([] { config_from_toml_string("[arm]\nmass1 = 2\n"); }, {"unknown key arm.mass1"});
  test::ExpectInputError([] { config_from_toml_string("[controler]\n"); }, {"unknown key controler"});
  test::ExpectInputError([] { load_config(std::nullopt, {"controller.fbff.Kd=3"}); },
                         {"unknown key controller.fbff.Kd"});
  test::ExpectInputError([] { load_config(std::nullopt, {"controller.fb.gamma=3"}); },
                         {"unknown key controller.fb.gamma"});
}

TEST(Config, WrongTypeIsNamed) {
  test::ExpectInputError([] { config_from_toml_string("[arm]\nm1 = \"heavy\"\n"); }, {"arm.m1", "\"heavy\"", "number"});
  test::ExpectInputError([] { config_from_toml_string("[controller]\nclamp = 1\n"); },
                         {"controller.clamp", "true or false"});
  test::ExpectInputError([] { config_from_toml_string("[scenario]\nx0 = [1, 2, 3]\n"); },
                         {"scenario.x0", "array of 2"});
  test::ExpectInputError([] { config_from_toml_string("arm = 3\n"); }, {"arm", "table"});
  test::ExpectInputError([] { load_config(std::nullopt, {"analysis.chart_points=10.5"}); },
                         {"analysis.chart_points", "whole number"});
  test::ExpectInputError([] { load_config(std::nullopt, {"analysis.potential.grid=[4.9, 2.9]"}); },
                         {"analysis.potential.grid", "whole numbers"});
}

TEST(Config, BadValuesAreNamedWithTheRule) {
  test::ExpectInputError([] { load_config(std::nullopt, {"arm.m2=-1"}); }, {"arm.m2 = -1 kg", "in [0.001, 1000]"});
  test::ExpectInputError([] { load_config(std::nullopt, {"controller.delay=-0.3"}); }, {"controller.delay", ">= 0"});
  test::ExpectInputError([] { load_config(std::nullopt, {"controller.fbff.kv=[1, -2]"}); },
                         {"controller.fbff.kv[2]", "positive definite"});
  test::ExpectInputError([] { load_config(std::nullopt, {"scenario.t_final=0"}); }, {"scenario.t_final", "> 0"});
  test::ExpectInputError([] { load_config(std::nullopt, {"solver.step=0.5"}); }, {"solver.step", "delay"});
  test::ExpectInputError([] { load_config(std::nullopt, {"solver.step=-1"}); }, {"solver.step", "> 0"});
  test::ExpectInputError([] { load_config(std::nullopt, {"solver.rel_tol=1"}); }, {"solver.rel_tol", "[1e-15, 0.01]"});
  test::ExpectInputError([] { load_config(std::nullopt, {"controller.kind=pid"}); }, {"controller.kind", "\"pid\""});
  test::ExpectInputError([] { load_config(std::nullopt, {"solver.method=euler"}); }, {"solver.method", "rk4"});
  test::ExpectInputError([] { load_config(std::nullopt, {"muscles.arrangement=crossed"}); }, {"muscles.arrangement"});
  test::ExpectInputError([] { load_config(std::nullopt, {"muscles.arrangement=custom"}); }, {"muscles.custom", "six"});
  test::ExpectInputError([] { load_config(std::nullopt, {"novalue"}); }, {"key=value"});
  test::ExpectInputError([] { load_config(std::nullopt, {"design.clamp_margin=nan"}); },
                         {"design.clamp_margin", "nan"});
  test::ExpectInputError([] { load_config(std::nullopt, {"analysis.kp_range=[1, inf]"}); }, {"analysis.kp_range"});
  test::ExpectInputError([] { load_config(std::nullopt, {"design.solver=cplex"}); }, {"design.solver", "cplex"});
  test::ExpectInputError([] { load_config(std::nullopt, {"design.kp_range=[5, 1]"}); }, {"design.kp_range"});
  test::ExpectInputError([] { load_config(std::nullopt, {"design.criterion=fast"}); }, {"design.criterion"});
  test::ExpectInputError([] { load_config(std::nullopt, {"design.scenarios=[{delay=-1}]"}); },
                         {"design.scenarios[1].delay"});
}

// The reader, the validation and the descriptions agree on every integer range.
TEST(Config, IntegersAreCheckedAgainstTheirRangeBeforeNarrowing) {
  test::ExpectInputError([] { load_config(std::nullopt, {"analysis.chart_points=4294967298"}); },
                         {"analysis.chart_points = 4294967298"});
  test::ExpectInputError([] { load_config(std::nullopt, {"design.ipopt.max_iterations=9223372036854775807"}); },
                         {"design.ipopt.max_iterations"});
  test::ExpectInputError([] { load_config(std::nullopt, {"design.nlopt.max_evaluations=0"}); },
                         {"design.nlopt.max_evaluations = 0"});
  EXPECT_EQ(load_config(std::nullopt, {"design.nlopt.local_evaluations=0"}).design.nlopt.local_evaluations, 0);
}

TEST(Config, InfinityMeansNoLimitWhereTheRuleSaysSo) {
  EXPECT_TRUE(std::isinf(load_config(std::nullopt, {"controller.tension_max=inf"}).setup.controller.tension_max));
  EXPECT_FALSE(to_json(paper_config())["controller"].contains("tension_max"));  // absent: no limit
  test::ExpectInputError([] { load_config(std::nullopt, {"controller.delay=inf"}); }, {"controller.delay"});
}

TEST(Config, UnreachableTargetAndStartAreNamed) {
  test::ExpectInputError([] { scenario::build_scenario(load_config(std::nullopt, {"scenario.x_d=[0.6, 0.0]"}).setup); },
                         {"scenario.x_d", "annulus"});
  test::ExpectInputError([] { scenario::build_scenario(load_config(std::nullopt, {"scenario.x0=[0.0, 0.0]"}).setup); },
                         {"scenario.x0", "annulus"});
}

TEST(Config, MissingFileDirectoryAndSyntaxErrors) {
  test::ExpectInputError([] { load_config(std::filesystem::path("/nonexistent/x.toml")); }, {"cannot be read"});
  test::ExpectInputError([] { load_config(std::filesystem::temp_directory_path()); }, {"not a regular file"});
  test::ExpectInputError([] { config_from_toml_string("[arm\n"); }, {"line 1"});
}

std::string repeat(const std::string& s, std::size_t n) {
  std::string out;
  out.reserve(s.size() * n);
  for (std::size_t i = 0; i < n; ++i) out += s;
  return out;
}

// Issue 25: a dotted key 60,000 parts deep segfaulted (toml++'s tables recurse when they are
// printed or destroyed). Every form of nesting is refused by its depth, before the parser sees it.
TEST(Config, DeepNestingIsRefusedWhateverTheDepth) {
  const std::string limit = fmt::format("nested deeper than {} levels", kMaxNesting);
  for (const std::size_t n : {33u, 1000u, 60000u, 1000000u}) {
    SCOPED_TRACE(n);
    test::ExpectInputError([&] { config_from_toml_string(repeat("a.", n) + "b = 1\n"); }, {"<string> line 1", limit});
    test::ExpectInputError([&] { config_from_toml_string("\n\n[" + repeat("a.", n) + "b]\n"); }, {"line 3", limit});
    test::ExpectInputError([&] { config_from_toml_string("[[" + repeat("a.", n) + "b]]\n"); }, {limit});
    test::ExpectInputError([&] { config_from_toml_string("x = {" + repeat("a.", n) + "b = 1}\n"); }, {limit});
    test::ExpectInputError([&] { config_from_toml_string("x = " + repeat("{a = ", n) + "1" + repeat("}", n)); },
                           {limit});
    test::ExpectInputError([&] { config_from_toml_string("x = " + repeat("[", n) + repeat("]", n)); }, {limit});
    test::ExpectInputError([&] { config_from_toml_string("x = [\n# c\n" + repeat("[1, ", n)); }, {limit});
    test::ExpectInputError([&] { load_config(std::nullopt, {repeat("a.", n) + "b=1"}); },
                           {"Invalid override", "parts", "nesting limit"});
    test::ExpectInputError([&] { load_config(std::nullopt, {"x=" + repeat("[", n) + repeat("]", n)}); },
                           {"Invalid override", "nested deeper than"});
    test::ExpectInputError([&] { load_config(std::nullopt, {"x={" + repeat("a.", n) + "b=1}"}); },
                           {"Invalid override", "nested deeper than"});
  }
  // At the limit the text is read: a 32-level key is an unknown key, not a deep one.
  test::ExpectInputError([] { config_from_toml_string(repeat("a.", 31) + "b = 1\n"); }, {"unknown key a "});
  test::ExpectInputError([] { config_from_toml_string("[" + repeat("a.", 30) + "b]\nc = 1\n"); }, {"unknown key a "});
  test::ExpectInputError([] { config_from_toml_string("[" + repeat("a.", 30) + "b]\nc.d = 1\n"); }, {"line 2", limit});
  test::ExpectInputError([] { load_config(std::nullopt, {"x=" + repeat("[", 31) + repeat("]", 31)}); },
                         {"unknown key x"});
  // Dots and brackets in strings and comments are not nesting.
  test::ExpectInputError([] { config_from_toml_string("x = \"" + repeat("a.[{", 100) + "\" # " + repeat("[", 99)); },
                         {"unknown key x"});
  test::ExpectInputError(
      [] { config_from_toml_string("\"" + repeat("a.", 100) + "\" = '''\n" + repeat("[.", 99) + "'''\n"); },
      {"unknown key"});
}

// Issue 25: --set $'arm.m1=1.68\nm2 = 300' set m1 and dropped the rest without a word.
TEST(Config, AnOverrideIsOneValue) {
  for (const char* bad :
       {"arm.m1=1.68\nm2 = 300", "arm.m1=1.68\n[arm]\nm2 = 300", "controller.kind=fb\nx", "arm.m1=1.68\r\nm2=3"})
    test::ExpectInputError([&] { load_config(std::nullopt, {bad}); }, {"Invalid override", "one TOML value"});
  EXPECT_DOUBLE_EQ(load_config(std::nullopt, {"arm.m1=1.68 # a comment"}).setup.arm.m1, 1.68);
  EXPECT_EQ(load_config(std::nullopt, {"controller.kind=fb"}).setup.controller.kind, control::ControllerKind::Fb);
}

TEST(Config, OversizedConfigurationIsRefused) {
  test::ExpectInputError([] { config_from_toml_string(std::string(kMaxConfigBytes + 1, '#')); }, {"size limit"});
}

TEST(Config, ScenarioOfThePaper) {
  const simulation::Scenario s = scenario::build_scenario(paper_config().setup);
  EXPECT_EQ(s.x0, Vec2(0.2, 0.4));
  EXPECT_EQ(s.controller.x_d, Vec2(-0.2, 0.2));
  EXPECT_GT(s.controller.theta_d[1], 0.0);  // elbow up
  EXPECT_TRUE(test::MatricesNear(model::end_point(s.model.arm, s.theta0), s.x0, 1e-12));
}

// An arm of your own in TOML ([[arm.links]], [[arm.muscles]] with their points): the preset
// two-link-8 (two biarticular muscles over via points) written as such a configuration reads back as
// the preset, link for link and point for point, and runs as it does, bitwise.
TEST(Config, AnArmOfYourOwnReadsBackAsThePresetItWrites) {
  const model::PlanarArm preset = model::preset_arm(model::ArmPreset::TwoLinkEight);
  Config c = paper_config();
  c.setup.arm_links = preset.chain.links;
  for (std::size_t k = 0; k < preset.muscles.size(); ++k)
    c.setup.arm_muscles.push_back({preset.muscle_names[k], preset.muscles[k]});
  const std::string text = to_toml_string(c);
  EXPECT_NE(text.find("[[arm.muscles.points]]"), std::string::npos) << text;
  const Config back = config_from_toml_string(text);
  const model::PlanarArm own = scenario::build_planar_arm(back.setup);
  ASSERT_EQ(own.chain.links.size(), preset.chain.links.size());
  for (std::size_t i = 0; i < own.chain.links.size(); ++i) {
    const model::Link &a = own.chain.links[i], &b = preset.chain.links[i];
    EXPECT_EQ(a.length, b.length);
    EXPECT_EQ(a.mass, b.mass);
    EXPECT_EQ(a.com, b.com);
    EXPECT_EQ(a.inertia, b.inertia);
    EXPECT_EQ(a.viscosity, b.viscosity);
  }
  ASSERT_EQ(own.muscles.size(), preset.muscles.size());
  for (std::size_t k = 0; k < own.muscles.size(); ++k) {
    EXPECT_EQ(own.muscle_names[k], preset.muscle_names[k]);
    ASSERT_EQ(own.muscles[k].points.size(), preset.muscles[k].points.size());
    for (std::size_t j = 0; j < own.muscles[k].points.size(); ++j) {
      EXPECT_EQ(own.muscles[k].points[j].body, preset.muscles[k].points[j].body);
      EXPECT_EQ(own.muscles[k].points[j].point, preset.muscles[k].points[j].point);
    }
  }
  EXPECT_EQ(own.posture, model::default_posture(2));
  EXPECT_EQ(own.chain.end_point.body, -1);  // the tip
  // A configured end point and reference posture.
  Config placed = back;
  placed.setup.arm_end_point = Vec2(0.2, 0.01);
  placed.setup.arm_posture = std::vector<double>{0.3, 1.2};
  const model::PlanarArm p = scenario::build_planar_arm(config_from_toml_string(to_toml_string(placed)).setup);
  EXPECT_EQ(p.chain.end_point.body, 2);
  EXPECT_EQ(p.chain.end_point.point, Vec2(0.2, 0.01));
  EXPECT_EQ(p.posture, (std::vector<double>{0.3, 1.2}));
  EXPECT_EQ(scenario::arm_key(back.setup), "[[arm.links]] (2 links)");
  // The same run: the preset's posture is the default one.
  Config as_preset = paper_config();
  as_preset.setup.arm_preset = model::ArmPreset::TwoLinkEight;
  const simulation::Outcome a = simulation::simulate_chain(scenario::build_chain_scenario(back.setup)).outcome;
  const simulation::Outcome b = simulation::simulate_chain(scenario::build_chain_scenario(as_preset.setup)).outcome;
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.settling_time_1mm, b.settling_time_1mm);
  EXPECT_EQ(a.peak_tension, b.peak_tension);
  EXPECT_EQ(a.path_length, b.path_length);
  // And the documented configuration shows the keys as a commented example.
  const std::string doc = documented_toml(paper_config());
  for (const char* k : {"# [[arm.links]]", "# [[arm.muscles]]", "# [[arm.muscles.points]]", "# [[arm.muscles.wraps]]"})
    EXPECT_NE(doc.find(k), std::string::npos) << k;
}

// Bad arms of your own: each refused naming its key and the rule it broke.
TEST(Config, ABadArmOfYourOwnIsNamed) {
  const std::string link = "[[arm.links]]\nlength = 0.3\nmass = 1.5\ncom = [0.15, 0.0]\ninertia = 0.02\n";
  auto muscle = [](const std::vector<std::pair<int, std::string>>& points, const std::string& name = "") {
    std::string m = "[[arm.muscles]]\n" + name;
    for (const auto& [body, at] : points) m += fmt::format("[[arm.muscles.points]]\nbody = {}\npoint = {}\n", body, at);
    return m;
  };
  const std::string flexors =
      muscle({{0, "[0.05, 0.02]"}, {1, "[0.1, 0.01]"}}) + muscle({{0, "[-0.05, 0.02]"}, {1, "[0.1, -0.01]"}}) +
      muscle({{1, "[0.2, 0.02]"}, {2, "[0.05, 0.01]"}}) + muscle({{1, "[0.2, -0.02]"}, {2, "[0.05, -0.01]"}});
  const struct {
    std::string toml, expect;
  } cases[] = {
      {link + link + flexors + muscle({{1, "[0.1, 0.0]"}, {1, "[0.2, 0.0]"}}),
       "arm.muscles[5].points: origin and insertion lie on body 1; a muscle must span at least one joint"},
      {link + link + muscle({{0, "[0.05, 0.02]"}, {2, "[0.1, 0.01]"}}) +
           muscle({{0, "[-0.05, 0.02]"}, {2, "[0.1, 0.0]"}}),
       "arm.muscles has 2 muscles"},
      {link + link + flexors + muscle({{1, "[0.1, 0.02]"}, {0, "[0.1, 0.0]"}, {2, "[0.1, 0.0]"}}),
       "arm.muscles[5].points[2].body = 0 lies before the body 1"},
      {link + link + flexors + muscle({{0, "[0.1, 0.02]"}, {0, "[0.1, 0.02]"}, {2, "[0.1, 0.0]"}}),
       "arm.muscles[5].points[2].point comes within 0 m of the point before it"},
      {link + link + link + link + link + link + link + flexors, "arm.links has 7 links; a chain has 1 to 6"},
      {"[[arm.links]]\nlength = 0.3\ncom = [0.15, 0.0]\ninertia = 0.02\n" + link + flexors,
       "arm.links[1].mass is missing"},
      {link + link + flexors + muscle({{0, "[0.05, 0.02]"}, {9, "[0.1, 0.0]"}}),
       "arm.muscles[5].points[2].body = 9; it must be"},
      {link + link + flexors + "[[arm.muscles.wraps]]\nsegment = 1\nbody = 0\ncentre = [0.0, 0.0]\nradius = 0.01\n",
       "arm.muscles[4].wraps[1].body = 0; the circle lies on a body of its segment's span, 1 to 2"},
      {"arm.preset = \"two-link-4\"\n" + link + link + flexors,
       "and arm.preset = \"two-link-4\" describe two arms; give one of them"},
      {flexors, "[[arm.muscles]] without [[arm.links]]"},
      {"arm.end_point = [0.2, 0.0]\n", "arm.end_point without [[arm.links]]"},
      {"arm.posture = [0.0]\n" + link + link + flexors, "arm.posture has 1 angles for 2 joints"},
      {"arm.end_point = [0.2, nan]\n" + link + link + flexors, "arm.end_point[2] = nan"},
      {link + link + flexors + muscle({{0, "[0.0, 0.03]"}, {2, "[0.1, 0.0]"}}, "name = \"evil\\nerror: a fake\"\n"),
       "arm.muscles[5].name = \"evil\\nerror: a fake\": a name has no control characters"},
      {link + link + flexors + muscle({{0, "[0.0, 0.03]"}, {2, "[0.1, 0.0]"}}, "name = \"twin\"\n") +
           muscle({{0, "[0.0, -0.03]"}, {2, "[0.1, 0.0]"}}, "name = \"twin\"\n"),
       "arm.muscles[6].name = \"twin\" names arm.muscles[5] too"},
      // A segment across two joints of zero length at the start posture (validate() sees theta = 0 only).
      {read(std::filesystem::path(MSKSTAB_SOURCE_DIR) / "configs" / "own_arm.toml") +
           muscle({{0, "[0.24897838824432245, 0.22263845545048835]"}, {2, "[0.05, 0.0]"}}),
       "arm.muscles[7].points[2] comes within"},  // a rounding's distance (7.9e-17 m) at the posture reaching x0
  };
  for (const auto& c : cases) {
    try {
      const Config cfg = config_from_toml_string(c.toml);
      (void)scenario::build_chain_scenario(cfg.setup);
      ADD_FAILURE() << "accepted:\n" << c.toml;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(c.expect), std::string::npos) << e.what() << "\nexpected: " << c.expect;
    }
  }
  // W rank-deficient at the target: every muscle spans the first joint only.
  const std::string shoulder_only = muscle({{0, "[0.05, 0.02]"}, {1, "[0.1, 0.01]"}}) +
                                    muscle({{0, "[-0.05, 0.02]"}, {1, "[0.1, -0.01]"}}) +
                                    muscle({{0, "[0.0, 0.03]"}, {1, "[0.15, 0.02]"}});
  try {
    (void)scenario::build_chain_scenario(config_from_toml_string(link + link + shoulder_only).setup);
    ADD_FAILURE() << "a rank-deficient W was accepted";
  } catch (const InputError& e) { EXPECT_NE(std::string(e.what()).find("rank"), std::string::npos) << e.what(); }
}

}  // namespace
}  // namespace mskstab::io
