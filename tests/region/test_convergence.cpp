#include "mskstab/region/convergence.hpp"

#include <random>

#include <gtest/gtest.h>

#include "../helpers.hpp"

namespace mskstab::region {
namespace {

using simulation::Status;

RegionOptions coarse(double grid, double min) {
  RegionOptions o;
  o.grid_spacing = grid;
  o.min_spacing = min;
  return o;
}

// The coarse 80/40 mm map over `points` delays in [lo, hi], margin bisected to `resolution`.
RegionOptions swept(double lo, double hi, int points, double resolution) {
  RegionOptions o = coarse(0.08, 0.04);
  o.delay_min = lo;
  o.delay_max = hi;
  o.delay_points = points;
  o.margin_resolution = resolution;
  return o;
}

void expect_same_cells(const Map& a, const Map& b) {
  ASSERT_EQ(a.cells.size(), b.cells.size());
  for (std::size_t k = 0; k < a.cells.size(); ++k) {
    const Cell &p = a.cells[k], &q = b.cells[k];
    ASSERT_EQ(p.x, q.x);
    ASSERT_EQ(p.status, q.status) << p.x.transpose();
    ASSERT_EQ(p.simulated, q.simulated);
    ASSERT_EQ(p.settling_time_1mm, q.settling_time_1mm);
    ASSERT_EQ(p.settling_time_5mm, q.settling_time_5mm);
    ASSERT_EQ(p.peak_tension, q.peak_tension);
    ASSERT_EQ(p.final_error, q.final_error);
  }
}

// A cell of the map is the direct simulation of its scenario, bit for bit.
TEST(ConvergenceMap, ACellIsTheDirectSimulationOfItsScenario) {
  const scenario::Setup setup = scenario::paper_setup();
  for (Over over : {Over::Starts, Over::Targets}) {
    RegionOptions o = coarse(0.08, 0.04);
    o.over = over;
    const Map m = convergence_map(setup, o, {.threads = 2});
    ASSERT_GT(m.simulations, 20u);
    std::size_t checked = 0;
    for (std::size_t k = 0; k < m.cells.size(); k += 7) {
      const Cell& c = m.cells[k];
      if (!c.simulated) continue;
      const simulation::Outcome d = simulation::simulate(cell_scenario(setup, o, c.x));
      EXPECT_EQ(c.status, d.status) << c.x.transpose();
      EXPECT_EQ(c.settling_time_1mm, d.settling_time_1mm);
      EXPECT_EQ(c.settling_time_5mm, d.settling_time_5mm);
      EXPECT_EQ(c.peak_tension, d.peak_tension);
      EXPECT_EQ(c.final_error, d.final_error);
      ++checked;
    }
    EXPECT_GT(checked, 5u);
  }
}

// Each run writes its own slot: one thread or several give the same map, bit for bit.
TEST(ConvergenceMap, DoesNotDependOnTheNumberOfThreads) {
  const scenario::Setup setup = scenario::paper_setup();
  const RegionOptions o = coarse(0.04, 0.02);
  expect_same_cells(convergence_map(setup, o, {.threads = 1}), convergence_map(setup, o, {.threads = 3}));
}

// The refined map agrees with the uniform fine grid wherever it infers a status, with far fewer runs.
TEST(ConvergenceMap, RefinedBoundaryAgreesWithTheUniformFineGrid) {
  scenario::Setup setup = scenario::paper_setup();
  setup.set_delay(0.6);  // a region with both settled and unsettled starts
  const Map fine = convergence_map(setup, coarse(0.02, 0.02), {.threads = 2});
  const Map refined = convergence_map(setup, coarse(0.08, 0.02), {.threads = 2});
  ASSERT_EQ(fine.cells.size(), refined.cells.size());
  ASSERT_GT(fine.counts.settled, 0u);
  ASSERT_GT(fine.counts.total(), fine.counts.settled);
  std::size_t differ = 0;
  for (std::size_t k = 0; k < fine.cells.size(); ++k) {
    ASSERT_EQ(fine.cells[k].x, refined.cells[k].x);
    if (refined.cells[k].simulated) EXPECT_EQ(fine.cells[k].status, refined.cells[k].status);
    if (fine.cells[k].status != refined.cells[k].status) {
      ++differ;
      std::printf("differs at (%g, %g): fine %s, refined %s\n", fine.cells[k].x[0], fine.cells[k].x[1],
                  std::string(to_string(fine.cells[k].status)).c_str(), std::string(to_string(refined.cells[k].status)).c_str());
    }
  }
  std::printf("%zu cells, %zu differ; %zu runs against %zu\n", fine.cells.size(), differ, refined.simulations, fine.simulations);
  EXPECT_EQ(differ, 0u);
  EXPECT_LT(refined.simulations, fine.simulations * 3 / 4);
  EXPECT_EQ(fine.simulations, fine.cells.size());
  EXPECT_GT(refinement_saving(refined), 0.25);
}

// The map's dopri5 tolerance against a tight run (1e-10) on seeded random starts: the same status,
// and t_s(1 mm) to 1 ms.
TEST(ConvergenceMap, StatusAndSettlingTimeHoldAgainstATightRun) {
  const scenario::Setup setup = scenario::paper_setup();
  RegionOptions map = coarse(0.02, 0.02), tight = map;
  tight.tolerance = 1e-10;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.55, 0.55);
  int runs = 0, same_status = 0;
  double worst_ts = 0;
  while (runs < 200) {
    const Vec2 x(u(rng), u(rng));
    const double r = x.norm();
    if (!(r > 0.09 && r < 0.54)) continue;
    const Vec2 th = model::inverse_kinematics(setup.arm, x, setup.task.branch);
    if (std::abs(std::sin(th[1])) < map.singular_band) continue;
    const auto a = simulation::simulate(cell_scenario(setup, map, x));
    const auto b = simulation::simulate(cell_scenario(setup, tight, x));
    ++runs;
    same_status += a.status == b.status;
    if (a.settling_time_1mm && b.settling_time_1mm)
      worst_ts = std::max(worst_ts, std::abs(*a.settling_time_1mm - *b.settling_time_1mm));
  }
  EXPECT_EQ(same_status, runs);
  EXPECT_LT(worst_ts, 1e-3);
  std::printf("tolerance %g against 1e-10 on %d starts: status equal %d, worst |t_s(1 mm) difference| %.2e s\n",
              map.tolerance, runs, same_status, worst_ts);
}

TEST(DelaySweep, TheRegionalMarginSeparatesAllSettledFromNot) {
  scenario::Setup setup = scenario::paper_setup();
  const RegionOptions o = swept(0.1, 1.3, 4, 0.02);
  const DelaySweep d = delay_sweep(setup, o, {.threads = 2});
  ASSERT_EQ(d.maps.size(), 4u);
  EXPECT_DOUBLE_EQ(d.maps[0].delay, 0.1);
  EXPECT_DOUBLE_EQ(d.maps[3].delay, 1.3);
  if (d.regional_delay_margin && !d.margin_is_lower_bound) {
    const double T = *d.regional_delay_margin;
    EXPECT_TRUE(convergence_map(setup.set_delay(T), o, {.threads = 2}).all_settle_within(0));
    EXPECT_FALSE(convergence_map(setup.set_delay(T + o.margin_resolution), o, {.threads = 2}).all_settle_within(0));
  }
}

// The causes count every run that did not settle once, and a longer run of each that did not
// diverge decides "settle later" as a direct simulation for kLongerHorizon t_f does.
TEST(FailureCauses, ClassifyEveryFailedRunAndRerunThemLonger) {
  scenario::Setup setup = scenario::paper_setup();
  const RegionOptions o = swept(0.5, 0.8, 2, 0.1);
  const DelaySweep d = delay_sweep(setup, o, {.threads = 2});
  const Map* ending = d.ending_map();
  ASSERT_NE(ending, nullptr);
  EXPECT_FALSE(ending->all_settle_within(0));
  const FailureCauses f = failure_causes(*ending, setup, o, {.threads = 2});
  std::size_t failed = 0;
  for (const Cell& c : ending->cells) failed += c.simulated && c.status != Status::Settled;
  EXPECT_EQ(f.runs, failed);
  EXPECT_EQ(f.diverged + f.at_rest_elsewhere + f.still_moving, f.runs);
  EXPECT_LE(f.settle_later, f.runs - f.diverged);
  EXPECT_DOUBLE_EQ(f.longer_t_final, kLongerHorizon * o.t_final);
  RegionOptions longer = o;
  longer.t_final = f.longer_t_final;
  std::size_t later = 0;
  for (const Cell& c : ending->cells)
    if (c.simulated && c.status == Status::NotSettled)
      later += simulation::simulate(cell_scenario(setup.set_delay(ending->delay), longer, c.x)).status ==
               Status::Settled;
  EXPECT_EQ(f.settle_later, later);
  // Every map settling everywhere: no ending map.
  DelaySweep all = d;
  all.first_failure_above.reset();
  all.maps = {convergence_map(setup.set_delay(0.3), o, {.threads = 2})};
  ASSERT_TRUE(all.maps[0].all_settle_within(0));
  EXPECT_EQ(all.ending_map(), nullptr);
}

TEST(GainMap, TallyCountsTheThreeAnswersAndTheirDisagreements) {
  GainMap g;
  auto cell = [](std::size_t settled, std::size_t failed, stability::Verdict v, bool lk, bool exists = true) {
    GainCell c;
    c.counts.settled = settled;
    c.counts.not_settled = failed;
    c.linear = v;
    c.lk_target = lk;
    c.controller_exists = exists;
    return c;
  };
  g.cells = {cell(10, 0, stability::Verdict::Stable, true), cell(10, 0, stability::Verdict::Stable, false),
             cell(7, 3, stability::Verdict::Stable, false), cell(0, 10, stability::Verdict::Unstable, false),
             cell(0, 0, stability::Verdict::Undecided, false, false)};
  const GainTally t = tally(g);
  EXPECT_EQ(t.with_controller, 4u);
  EXPECT_EQ(t.all_settle, 2u);
  EXPECT_EQ(t.linear_stable, 3u);
  EXPECT_EQ(t.lk_target, 1u);
  EXPECT_EQ(t.all_settle_where_lk_fails, 1u);
  EXPECT_EQ(t.stable_where_some_fail, 1u);
}

TEST(RegionOptions, BadInputNamesTheKey) {
  const scenario::Setup setup = scenario::paper_setup();
  test::ExpectInputError([&] { convergence_map(setup, coarse(0.01, 0.02)); }, {"basin.min_spacing", "must not exceed"});
  test::ExpectInputError([&] { convergence_map(setup, coarse(0.03, 0.02)); }, {"power of 2"});
  test::ExpectInputError([&] { convergence_map(setup, coarse(2.0, 2.0)); }, {"basin.grid_spacing", "no grid point"});
  RegionOptions o;
  o.delay_min = 0.5;
  o.delay_max = 0.2;
  test::ExpectInputError([&] { o.validate(); }, {"basin.delay_range"});
  o = RegionOptions{};
  o.tolerance = 0;
  test::ExpectInputError([&] { o.validate(); }, {"basin.tolerance"});
}

}  // namespace
}  // namespace mskstab::region
