#include "mskstab/io/stability_output.hpp"

#include "helpers.hpp"
#include "setups.hpp"

namespace mskstab::io {
namespace {

using stability::Verdict;

stability::AnalysisOptions coarse() {
  stability::AnalysisOptions o;
  o.grid_spacing = 0.04;
  o.chart_points = 4;
  o.target_grid_spacing = 0.12;
  o.margin_t_max = 1.0;
  return o;
}

TEST(StabilityOutput, RootsJsonCarriesTheCertificateAndIsConsistent) {
  const stability::RootsAnalysis a =
      stability::roots_analysis(test::setup_of({test::controller(test::ControllerKind::Fb)}), coarse());
  const auto dir = test::fresh_dir("roots_output");
  const nlohmann::json j = write_roots(dir, a);
  EXPECT_EQ(nlohmann::json::parse(test::read_file(dir / "roots.json")), j);
  EXPECT_EQ(j["verdict"], "unstable");
  EXPECT_EQ(j["stable"], false);
  EXPECT_EQ(j["complete"], true);
  EXPECT_EQ(j["unstable_count"], *a.roots.unstable_count);
  EXPECT_EQ(j["count_in_region"], a.roots.count_in_region);
  EXPECT_DOUBLE_EQ(j["region"]["radius"].get<double>(), a.roots.region.radius);
  ASSERT_EQ(j["roots"].size(), a.roots.roots.size());
  EXPECT_DOUBLE_EQ(j["roots"][0][0].get<double>(), a.roots.roots[0].real());
  EXPECT_DOUBLE_EQ(j["delay_margin"].get<double>(), *a.margins.delay_margin);
  EXPECT_EQ(j["delay_intervals"].size(), a.margins.intervals.size());
  EXPECT_TRUE(j["delay_margin_reason"].is_null());
  EXPECT_TRUE(j["delay_margin_at_least"].is_null());
  EXPECT_EQ(j["unstable_count_at_least"], *a.roots.unstable_count);
  ASSERT_EQ(j["roots_status"].size(), a.roots.roots.size());
  EXPECT_EQ(j["roots_status"][0], "certified");
  EXPECT_EQ(j["roots_certified_complete_down_to"].get<double>(), *a.roots.listed_complete_down_to);
  // FB: every tension is zero at the target, so the clamp is active there and the linearisation,
  // its roots and its margin are the unclamped arm's; the message says so.
  EXPECT_EQ(j["clamp_active_at_target"], true);
  EXPECT_EQ(j["clamped_muscles"], nlohmann::json({1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(j["linearisation_describes"].get<std::string>().rfind("unclamped arm (the tension clamp is active", 0), 0u);
  const std::string message = j["message"];
  EXPECT_NE(message.find("exact delay margin of the unclamped linearisation: 0.2635"), std::string::npos) << message;
  EXPECT_NE(message.find("not the clamped arm"), std::string::npos) << message;
  EXPECT_NE(message.find("mean-gain linearisation is stable at T, delay margin 0.472"), std::string::npos) << message;
  EXPECT_NE(message.find("small-gain test"), std::string::npos) << message;
  EXPECT_EQ(j["clamped_target"]["clamped_muscles"], nlohmann::json({1, 2, 3, 4, 5, 6}));
  EXPECT_NEAR(j["clamped_target"]["mean_gain_delay_margin"].get<double>(), 0.47234, 1e-4);
  EXPECT_EQ(j["clamped_target"]["small_gain"], true);
  const nlohmann::json fbff = roots_json(stability::roots_analysis(test::setup_of({}), coarse()));
  EXPECT_EQ(fbff["clamp_active_at_target"], false);
  EXPECT_EQ(fbff["linearisation_describes"], "arm");
  EXPECT_TRUE(fbff["delay_margin"].is_null());
  EXPECT_EQ(fbff["delay_margin_reason"], "none: stable for every delay in [0, 1] s");
  EXPECT_EQ(fbff["message"].get<std::string>().find("unclamped"), std::string::npos);
  EXPECT_FALSE(fbff.contains("clamped_target"));
  const nlohmann::json unclamped =
      roots_json(stability::roots_analysis(test::setup_of({test::clamp(false)}), coarse()));
  EXPECT_EQ(unclamped["clamp_active_at_target"], false);
  // An uncertified margin: null with its reason and what is proven.
  stability::RootsAnalysis c = a;
  c.margins.delay_margin.reset();
  c.margins.margin_certified = false;
  c.margins.stable_below = 0.1;
  c.margins.margin_reason = "not certified: stable on [0, 0.1) s, undecided after (analysis.roots.max_crossings)";
  const nlohmann::json m = roots_json(c);
  EXPECT_TRUE(m["delay_margin"].is_null());
  EXPECT_EQ(m["delay_margin_reason"], c.margins.margin_reason);
  EXPECT_EQ(m["delay_margin_at_least"], 0.1);
  // An incomplete search: no unstable count, not stable, whatever the abscissa says.
  stability::RootsAnalysis b = a;
  b.roots.complete = false;
  b.roots.unstable_count.reset();
  b.roots.verdict = Verdict::Undecided;
  b.roots.spectral_abscissa = -std::numeric_limits<double>::infinity();
  const nlohmann::json k = roots_json(b);
  EXPECT_TRUE(k["unstable_count"].is_null());
  EXPECT_EQ(k["stable"], false);
  EXPECT_TRUE(k["spectral_abscissa"].is_null());
}

TEST(StabilityOutput, ChartSummarySaysWhatTheLinearisationDescribes) {
  const nlohmann::json s = chart_summary(stability::chart_analysis(scenario::paper_setup(), coarse(), {.threads = 2}));
  EXPECT_EQ(s["fbff"]["clamp_active_at_target"], false);
  EXPECT_EQ(s["fbff"]["linearisation_describes"], "arm");
  EXPECT_EQ(s["fb"]["clamp_active_at_target"], true);
  EXPECT_EQ(s["fb"]["linearisation_describes"].get<std::string>().rfind("unclamped arm", 0), 0u);
  EXPECT_EQ(s["message"].get<std::string>().rfind("the FB charts are of the linearisation of the unclamped arm", 0),
            0u);
}

TEST(StabilityOutput, ChartCsvsHoldEveryCellOfTheCharts) {
  const stability::ChartAnalysis a = stability::chart_analysis(scenario::paper_setup(), coarse(), {.threads = 2});
  const auto dir = test::fresh_dir("charts_output");
  const nlohmann::json s = write_chart(dir, a, false);
  const auto g = test::read_csv(dir / "chart_gains_fbff.csv");
  ASSERT_EQ(g.at("kp").size(), 16u);
  for (std::size_t k = 0; k < 16; ++k) {
    EXPECT_NEAR(g.at("spectral_abscissa")[k], a.fbff.gains.spectral_abscissa[k],
                1e-11 * (1 + std::abs(a.fbff.gains.spectral_abscissa[k])));
    EXPECT_EQ(g.at("stable")[k], a.fbff.gains.verdict[k] == Verdict::Stable ? 1.0 : 0.0);
    EXPECT_EQ(g.at("lk_target")[k], double(a.fbff.gains.lk_target[k]));
  }
  EXPECT_EQ(test::read_csv(dir / "chart_delay_fb.csv").at("T").size(), 16u);
  EXPECT_EQ(s["fb"]["gamma"], 0.0);
  EXPECT_EQ(nlohmann::json::parse(test::read_file(dir / "summary.json")), s);
}

TEST(StabilityOutput, LkMapPotentialAndPotentialMapRoundTrip) {
  const auto dir = test::fresh_dir("lk_output");
  const stability::LkMapAnalysis lk = stability::lk_map_analysis(scenario::paper_setup(), coarse(), {.threads = 2});
  const nlohmann::json s = write_lk_map(dir / "lk", lk, false);
  const auto csv = test::read_csv(dir / "lk" / "lk_map.csv");
  ASSERT_EQ(csv.at("c26").size(), lk.points.size());
  EXPECT_NEAR(csv.at("c26")[3], lk.points[3].c26, 1e-11 * std::abs(lk.points[3].c26));
  for (double v : csv.at("eta_over_delta")) EXPECT_TRUE(std::isnan(v) || v > 0);  // empty where delta <= 0
  EXPECT_EQ(s["points"], lk.grid.size());
  EXPECT_EQ(test::read_csv(dir / "lk" / "lk_gains.csv").at("kp").size(), 16u);
  const stability::PotentialAnalysis p = stability::potential_analysis(scenario::paper_setup(), coarse());
  const nlohmann::json pj = write_potential(dir / "p", p, false);
  EXPECT_EQ(pj["stationary_points"].size(), p.scan.stationary.size());
  EXPECT_EQ(test::read_csv(dir / "p" / "potential_grid.csv").at("P").size(), p.P.size());
  const stability::PotentialMapAnalysis m =
      stability::potential_map_analysis(scenario::paper_setup(), coarse(), {.threads = 2});
  const nlohmann::json mj = write_potential_map(dir / "m", m, false);
  EXPECT_EQ(mj["default"]["targets"], m.maps[0].targets.size());
  EXPECT_EQ(test::read_csv(dir / "m" / "potential_map_paper-printed.csv").at("x").size(), m.maps[1].targets.size());
}

}  // namespace
}  // namespace mskstab::io
