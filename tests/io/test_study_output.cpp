#include "mskstab/io/study_output.hpp"

#include <nlohmann/json.hpp>

#include "mskstab/io/config.hpp"

#include "helpers.hpp"
#include "setups.hpp"

namespace mskstab::io {
namespace {

using stability::Verdict;

// A small typed study, filled by hand (no study run): what the report must render from it.
study::PaperStudy small_study() {
  study::PaperStudy st;
  st.config = paper_config();
  const char* names[5] = {"fbff", "ff", "fb", "fbff_high", "fb_high"};
  const char* labels[5] = {"FB+FF", "FF", "FB", "FB+FF high gain", "FB high gain"};
  for (int i = 0; i < 5; ++i) {
    study::StudyRun r;
    r.name = names[i];
    r.label = labels[i];
    r.config = st.config;
    r.scenario = scenario::build_scenario(st.config.setup);
    r.result.outcome.status = i < 2 ? simulation::Status::Settled : simulation::Status::NotSettled;
    if (i < 2) r.result.outcome.settling_time_1mm = r.result.outcome.settling_time_5mm = 1.2345 + i;
    r.result.outcome.peak_tension = 200 + 100 * i;
    st.runs.push_back(r);
  }
  for (int k = 0; k < 3; ++k) {
    stability::RootsAnalysis& a = st.roots[k];
    a.kind = k == 0   ? control::ControllerKind::FbFf
             : k == 1 ? control::ControllerKind::Ff
                      : control::ControllerKind::Fb;
    a.roots.roots = {{-1.5, 2.0}, {-1.5, -2.0}};
    a.roots.spectral_abscissa = -1.5;
    a.roots.region = {-1.65, 30.0};
    a.roots.count_in_region = 2;
    a.roots.collocation_points_used = 12;
    a.roots.complete = k != 2;
    a.roots.verdict = k != 2 ? Verdict::Stable : Verdict::Undecided;
    if (k != 2) a.roots.unstable_count = 0;
  }
  st.roots[2].margins.delay_margin = 0.25;
  st.lk_fbff.gains = st.lk_fb.gains = {Vec2(12, 12), Vec2(2.5, 2.5)};
  st.lk_fbff.at_target.c26 = 6.97;
  st.lk_fbff.at_target.eta_over_delta = std::nan("");
  st.charts.fbff.lk_not_stable = 17;
  st.charts.fb.kind = control::ControllerKind::Fb;
  st.potential_default.scan.unique_minimum_at_target = true;
  st.potential_map.maps.resize(2);  // default, paper-printed
  st.potential_map.maps[0].name = "default";
  st.potential_map.maps[1].name = "paper-printed";
  st.potential_map.maps[0].fraction_positive_and_unique = 0.5;
  st.tune_nlopt.paper_gains = st.tune_ipopt.paper_gains = st.config.setup.controller.fbff;
  st.tune_nlopt.best.gains = {Vec2(15, 15), Vec2(3, 3), 180, std::nullopt};
  st.tune_nlopt.beats_paper_on_both = true;
  st.tune_ipopt.options.solver = design::Solver::Ipopt;
  st.force_design.design.v_d = {Vec6::Constant(50)};
  st.force_design.design.total_force = 300;
  st.force_design.design.uniform_gamma = st.force_design.design.uniform_total_force =
      std::numeric_limits<double>::infinity();
  for (basin::BasinAnalysis* b : {&st.basin_fbff, &st.basin_fb}) {
    b->options = st.config.basin;
    b->settle_eps = 1e-3;
    b->t_final = 5;
    b->gains = {Vec2(12, 12), Vec2(2.5, 2.5), 200, std::nullopt};
    b->gamma = 200;
    for (double T : {0.3, 0.6}) {
      basin::Map m;
      m.delay = T;
      m.cells.resize(4);
      m.counts.converged = T < 0.5 ? 4 : 3;
      m.counts.not_converged = m.counts.at_rest_elsewhere = 4 - m.counts.converged;
      m.settled_by_t_final.settled = m.counts.converged;
      m.settled_by_t_final.not_settled = 4 - m.counts.converged;
      if (T > 0.5) {
        m.all_converge_radius = m.all_settled_radius = 0.05;
        m.cells[3].x = Vec2(0.05, 0.2);
        m.cells[3].convergence = basin::Convergence::NotConverged;
        m.cells[3].why = basin::NotConverged::AtRestElsewhere;
        m.cells[3].simulated = true;
        m.clamp_active_not_converging = 1;
      }
      b->sweep.maps.push_back(m);
    }
    b->sweep.swept = true;
    b->sweep.regional_delay_margin = 0.45;
    b->sweep.first_failure_above = 1;
    b->simulations = 7;
  }
  return st;
}

TEST(StudyOutput, ReportIsRenderedFromTheTypedResults) {
  const std::string md = study_report(small_study(), false);
  EXPECT_NE(md.find("| FB+FF | Kp = 12 I, Kv = 2.5 I, gamma = 200 | settled | 1.234 | 1.234 | 200.0 |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| FB | undecided | -1.5000 |"), std::string::npos);
  EXPECT_NE(md.find("n/a (incomplete)"), std::string::npos);  // no unstable count without completeness
  EXPECT_NE(md.find("| 0.2500 |"), std::string::npos);        // FB's delay margin
  EXPECT_NE(md.find("none: stable for every delay"), std::string::npos);
  EXPECT_NE(md.find("17 FB+FF gain pairs"), std::string::npos);
  EXPECT_NE(md.find("beat the paper's on both criteria at once: yes"), std::string::npos);
  EXPECT_NE(md.find("(gamma = n/a), n/a % less"), std::string::npos);  // no uniform k_e meets the constraints
  EXPECT_NE(md.find("## Nonlinear convergence regions"), std::string::npos);
  EXPECT_NE(md.find("| none: stable for every delay | 0.45 s | 100 % | 100 % | 7 (0) |"), std::string::npos) << md;
  EXPECT_NE(md.find("| 0.6 | 75.00 % | 50 | 75.00 % | 75.00 % | 50 | 75.00 % |"), std::string::npos) << md;
  EXPECT_NE(
      md.find("1 do not, of which the simulated: 1 at rest away from the target; 1 of these had the tension clamp act"),
      std::string::npos)
      << md;
  EXPECT_EQ(md.find("nan"), std::string::npos);
  EXPECT_EQ(md.find("= inf"), std::string::npos);
  EXPECT_EQ(md.find("!["), std::string::npos);            // no figures linked when none were drawn
  EXPECT_EQ(md.find("Across gains"), std::string::npos);  // no gain map in this study
  study::PaperStudy with_gains = small_study();
  basin::GainMap g;
  g.delay = 0.3;
  g.grid_spacing = 0.04;
  g.kps = {2, 50};
  g.seconds = {0.5, 10};
  g.cells.resize(4);
  for (basin::GainCell& c : g.cells) c.counts.converged = 5;
  g.cells[3].counts.not_converged = 1;
  g.cells[3].linear = stability::Verdict::Stable;
  g.simulations = 21;
  with_gains.basin_fbff.gains_map = g;
  EXPECT_NE(
      study_report(with_gains, false)
          .find("on a 2 x 2 grid, kp in [2, 50] N/m, kv in [0.5, 10] N s/m; each point a start-point map on a "
                "40 mm grid, 21 starts simulated; `regions/fbff/gains.csv`): every start converges at 3 of 4 gain "
                "pairs. The linearisation is certified stable at 1, and at 1 of those some start does not "
                "converge"),
      std::string::npos)
      << study_report(with_gains, false);
  EXPECT_NE(study_report(small_study(), true).find("![End-point position](fig3_position.png)"), std::string::npos);
}

// A sweep whose largest delay settles everywhere while a smaller one does not: the report names the
// failing delay instead of claiming every delay settles.
TEST(StudyOutput, ANonMonotoneSweepIsReportedAtItsFailingDelay) {
  study::PaperStudy st = small_study();
  basin::DelaySweep& d = st.basin_fb.sweep;
  std::swap(d.maps[0], d.maps[1]);  // fails at the first delay, settles at the last
  std::swap(d.maps[0].delay, d.maps[1].delay);
  d.first_failure_above.reset();
  d.margin_is_lower_bound = d.non_monotone = true;
  d.regional_delay_margin = d.maps.back().delay;
  const std::string md = study_report(st, false);
  EXPECT_EQ(md.find("every start converges at every delay swept"), std::string::npos) << md;
  EXPECT_NE(md.find(">= 0.6 s (non-monotone: some start does not converge at a smaller delay). At T = 0.3 s, 75.00 %"),
            std::string::npos)
      << md;
}

// Another arm's row: its regional delay margin with what ended it, and the share converging at the
// configured T, found to rounding (linspace gives 0.7999999999999999 for 0.8).
TEST(StudyOutput, AnOtherArmsRegionIsReportedWithWhatEndedIt) {
  study::PaperStudy st = small_study();
  st.config.setup.controller.delay = 0.8;
  study::OtherArm a;
  a.preset = model::ArmPreset::ThreeLinkTen;
  a.joints = 3;
  a.muscles = 10;
  a.region = st.basin_fbff;
  a.region->sweep.maps[0].delay = 0.7999999999999999;
  a.region->arm = "three-link-10";
  a.region->chain = true;
  st.other_arms.push_back(a);
  study::OtherArm b = a;
  b.preset = model::ArmPreset::TwoLinkFour;
  b.region.reset();
  b.region_not_run = "Invalid basin: the reason";
  st.other_arms.push_back(b);
  const std::string md = study_report(st, false);
  EXPECT_NE(md.find("| 0.45 s (at T = 0.6 s: 1 at rest away from the target) | 100 % of 4 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| not run: Invalid basin: the reason | - |"), std::string::npos) << md;
  const auto dir = test::fresh_dir("study_output_other_arms");
  write_paper_study(dir, st, false);
  const auto csv = test::read_csv(dir / "other_arms" / "other_arms.csv");
  EXPECT_EQ(csv.at("regional_delay_margin")[0], 0.45);
  EXPECT_EQ(csv.at("converging_share_at_T")[0], 1.0);
  EXPECT_EQ(csv.at("starts")[0], 4.0);
  EXPECT_TRUE(std::isnan(csv.at("regional_delay_margin")[1]));
  const nlohmann::json s = nlohmann::json::parse(test::read_file(dir / "summary.json"));
  EXPECT_EQ(s["other_arms"][0]["region"]["arm"], "three-link-10");
  EXPECT_EQ(s["other_arms"][0]["region"]["arm_model"], "chain");
  EXPECT_EQ(s["other_arms"][1]["region"]["not_run"], "Invalid basin: the reason");
  EXPECT_TRUE(std::filesystem::exists(dir / "other_arms" / "regions" / "three-link-10" / "delays.csv"));
}

TEST(StudyOutput, WritesEveryFileOfTheStudy) {
  const auto dir = test::fresh_dir("study_output");
  write_paper_study(dir, small_study(), false);
  for (const char* f : {"report.md", "summary.json", "outcomes.csv", "fbff/trajectory.csv", "fb_high/summary.json",
                        "stability/roots_fb/roots.json", "stability/charts/summary.json",
                        "design/force/design_force.json", "design/tune/best.json", "design/pareto/pareto.json",
                        "regions/fbff/basin.csv", "regions/fb/delays.csv", "regions/fb/summary.json"})
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
  const auto outcomes = test::read_csv(dir / "outcomes.csv");
  EXPECT_EQ(outcomes.at("peak_tension").size(), 5u);
  EXPECT_TRUE(std::isnan(outcomes.at("settling_time_1mm")[2]));
  const nlohmann::json s = nlohmann::json::parse(test::read_file(dir / "summary.json"));
  EXPECT_EQ(s["runs"]["fb"]["status"], "not_settled");
  EXPECT_FALSE(s["design"]["tune"].contains("config"));
  EXPECT_EQ(test::read_file(dir / "report.md"), study_report(small_study(), false));
}

}  // namespace
}  // namespace mskstab::io
