#include "mskstab/basin/convergence.hpp"

#include <random>

#include <gtest/gtest.h>

#include "../helpers.hpp"

namespace mskstab::basin {
namespace {

using simulation::Status;

BasinOptions coarse(double grid, double min) {
  BasinOptions o;
  o.grid_spacing = grid;
  o.min_spacing = min;
  return o;
}

// The coarse 80/40 mm map over `points` delays in [lo, hi], margin bisected to `resolution`.
BasinOptions swept(double lo, double hi, int points, double resolution) {
  BasinOptions o = coarse(0.08, 0.04);
  o.delay_range.min = lo;
  o.delay_range.max = hi;
  o.delay_points = points;
  o.margin_resolution = resolution;
  return o;
}

bool settled(const Cell& c) { return c.status == Status::Settled; }

void expect_same_cells(const Map& a, const Map& b) {
  ASSERT_EQ(a.cells.size(), b.cells.size());
  for (std::size_t k = 0; k < a.cells.size(); ++k) {
    const Cell &p = a.cells[k], &q = b.cells[k];
    ASSERT_EQ(p.x, q.x);
    ASSERT_EQ(p.status, q.status) << p.x.transpose();
    ASSERT_EQ(p.convergence, q.convergence) << p.x.transpose();
    ASSERT_EQ(p.why, q.why) << p.x.transpose();
    ASSERT_EQ(p.horizon, q.horizon);
    ASSERT_EQ(p.settling_time, q.settling_time);
    ASSERT_EQ(p.simulated, q.simulated);
    ASSERT_EQ(p.settling_time_1mm, q.settling_time_1mm);
    ASSERT_EQ(p.settling_time_5mm, q.settling_time_5mm);
    ASSERT_EQ(p.peak_tension, q.peak_tension);
    ASSERT_EQ(p.final_error, q.final_error);
  }
}

// Every 7th simulated cell of the map of `setup` is the direct simulation of its scenario, bit for
// bit: its run to t_final gives its status and measures, and its run to `horizon` its verdict.
void expect_cells_are_their_runs(const scenario::Setup& setup, const BasinOptions& o) {
  const Map m = convergence_map(setup, o, {}, {.threads = 2});
  ASSERT_GT(m.simulations, 20u);
  std::size_t checked = 0;
  for (std::size_t k = 0; k < m.cells.size(); k += 7) {
    const Cell& c = m.cells[k];
    if (!c.simulated) continue;
    const simulation::Outcome d = cell_outcome(setup, o, c.x);
    EXPECT_EQ(c.status, d.status) << c.x.transpose();
    EXPECT_EQ(c.settling_time_1mm, d.settling_time_1mm);
    EXPECT_EQ(c.settling_time_5mm, d.settling_time_5mm);
    EXPECT_EQ(c.peak_tension, d.peak_tension);
    EXPECT_EQ(c.final_error, d.final_error);
    const simulation::Outcome v = cell_outcome(setup, o, c.x, c.horizon);
    EXPECT_EQ(c.settling_time, v.settling_time) << c.x.transpose();
    ++checked;
  }
  EXPECT_GT(checked, 5u);
}

TEST(ConvergenceMap, ACellIsTheDirectSimulationOfItsScenario) {
  for (Over over : {Over::Starts, Over::Targets}) {
    BasinOptions o = coarse(0.08, 0.04);
    o.over = over;
    expect_cells_are_their_runs(scenario::paper_setup(), o);
  }
}

scenario::Setup preset(model::ArmPreset p) {
  scenario::Setup s = scenario::paper_setup();
  s.arm_preset = p;
  return s;
}

// On any other arm the map runs the chain (ChainSimulator), each start in the posture the posture
// rule gives it: the same runs as `mskstab simulate` from that start.
TEST(ConvergenceMapOnAnyArm, ACellIsTheDirectRunOfTheChain) {
  for (model::ArmPreset p : {model::ArmPreset::TwoLinkEight, model::ArmPreset::ThreeLinkTen})
    for (Over over : {Over::Starts, Over::Targets}) {
      SCOPED_TRACE(mskstab::to_string(p));
      BasinOptions o = coarse(0.16, 0.08);
      o.over = over;
      expect_cells_are_their_runs(preset(p), o);
    }
}

TEST(ConvergenceMapOnAnyArm, DoesNotDependOnTheNumberOfThreadsAndKeepsLkToTwoJoints) {
  BasinOptions o = coarse(0.16, 0.08);
  const Map three = convergence_map(preset(model::ArmPreset::ThreeLinkTen), o, {}, {.threads = 1});
  expect_same_cells(three, convergence_map(preset(model::ArmPreset::ThreeLinkTen), o, {}, {.threads = 3}));
  EXPECT_FALSE(three.lk_defined);  // (26)-(27) are derived with J invertible
  EXPECT_GT(three.counts.converging(), 0u);
  EXPECT_TRUE(three.local.available);  // no clamp at the target: the certified linearisation
  const Map two = convergence_map(preset(model::ArmPreset::TwoLinkEight), o, {}, {.threads = 2});
  EXPECT_TRUE(two.lk_defined);
  std::size_t lk = 0;
  for (const Cell& c : two.cells) lk += c.lk;
  EXPECT_GT(lk, 0u);
}

// Each run writes its own slot: one thread or several give the same map, bit for bit.
TEST(ConvergenceMap, DoesNotDependOnTheNumberOfThreads) {
  const scenario::Setup setup = scenario::paper_setup();
  const BasinOptions o = coarse(0.04, 0.02);
  expect_same_cells(convergence_map(setup, o, {}, {.threads = 1}), convergence_map(setup, o, {}, {.threads = 3}));
}

// The map's cells against the uniform fine grid (every node simulated): the verdict and whether it
// settled by t_final (where the map states it), of every cell, at the delays of issue 24, for FB+FF
// and FB. Here on a 20 mm grid refined from 80 mm (40 mm from 160 mm under the sanitizers); the
// default, 5 mm refined from 20 mm, is compared by scripts/map_against_grid.py (0 differences; so is
// the 10 mm grid refined from 40 mm, which takes this test 6 minutes).
TEST(ConvergenceMap, TheRefinedMapEqualsTheFullGridCellForCell) {
#if defined(__SANITIZE_ADDRESS__)
  // Under the sanitizers two delays (12 took 750 s): the memory is exercised the same way.
  const double grid = 0.16, fine = 0.04;
  const std::initializer_list<double> kDelays = {0.3, 0.5};
#else
  const double grid = 0.08, fine = 0.02;
  const std::initializer_list<double> kDelays = {0.0, 0.1, 0.3, 0.45, 0.5, 0.7};
#endif
  std::size_t runs_refined = 0, runs_full = 0;
  for (control::ControllerKind kind : {control::ControllerKind::FbFf, control::ControllerKind::Fb})
    for (double T : kDelays) {
      scenario::Setup setup = scenario::paper_setup();
      setup.set_controller(kind).set_delay(T);
      const Map full = convergence_map(setup, coarse(fine, fine), {}, {.threads = 2});
      const Map refined = convergence_map(setup, coarse(grid, fine), {}, {.threads = 2});
      ASSERT_EQ(full.cells.size(), refined.cells.size());
      EXPECT_EQ(full.simulations, full.cells.size());
      std::size_t differ = 0;
      for (std::size_t k = 0; k < full.cells.size(); ++k) {
        const Cell &f = full.cells[k], &r = refined.cells[k];
        ASSERT_EQ(f.x, r.x);
        if (f.convergence != r.convergence || (r.status_known && settled(f) != settled(r))) {
          ++differ;
          ADD_FAILURE() << to_string(kind) << " T = " << T << " at (" << f.x.transpose() << "): grid "
                        << to_string(f.convergence) << "/" << to_string(f.status) << ", map "
                        << to_string(r.convergence) << "/" << to_string(r.status)
                        << (r.simulated ? " (simulated)" : " (inferred)");
        }
      }
      std::printf(
          "%s T = %g: %zu cells, %zu differ; not converging %zu, not settled by t_f %zu; %zu runs against "
          "%zu, %zu inferred, check %zu samples (%zu wrong)\n",
          std::string(to_string(kind)).c_str(), T, full.cells.size(), differ, full.counts.not_converged,
          full.cells.size() - full.settled_by_t_final.settled, refined.runs, full.runs, refined.inferred,
          refined.check.samples, refined.check.disagreements);
      runs_refined += refined.runs;
      runs_full += full.runs;
    }
  EXPECT_LT(runs_refined, runs_full);
}

// The check draws seeded samples of the inferred nodes; where one disagrees the cells around it
// are refined again. With the refinement's extra rules off (late settling, entry directions), the
// plain rule misses some of FB's starts whose settling is near t_final (7 of 4,438 inferred on this
// 10 mm grid refined from 80 mm): a check of every inferred node finds each of them and leaves
// nothing wrong; a partial check ends on a round without a disagreement and never makes the map worse.
TEST(ConvergenceMap, TheInferenceCheckFindsAndRefinesWhatTheRulesMiss) {
#if defined(__SANITIZE_ADDRESS__)
  // About 15,000 runs of up to 40 s: over ten minutes under the sanitizers, and nothing here touches
  // memory that the map tests above do not; the release suite runs it.
  GTEST_SKIP() << "release suite only";
#endif
  scenario::Setup setup = scenario::paper_setup();
  setup.set_controller(control::ControllerKind::Fb).set_delay(0.3);
  const Map full = convergence_map(setup, coarse(0.01, 0.01), {}, {.threads = 2});
  auto wrong = [&](const Map& m) {
    std::size_t n = 0;
    for (std::size_t k = 0; k < m.cells.size(); ++k)
      n += m.cells[k].convergence != full.cells[k].convergence ||
           (m.cells[k].status_known && settled(m.cells[k]) != settled(full.cells[k]));
    return n;
  };
  BasinOptions plain = coarse(0.08, 0.01);
  plain.late_fraction = 0;
  plain.entry_angle = 180;
  plain.check_samples = 0;
  const Map unchecked = convergence_map(setup, plain, {}, {.threads = 2});
  const std::size_t missed = wrong(unchecked);
  ASSERT_GT(missed, 0u);
  EXPECT_EQ(unchecked.check.rounds, 0u);
  EXPECT_EQ(unchecked.check.error_bound, 1.0);
  plain.check_samples = 1000000;
  const Map all = convergence_map(setup, plain, {}, {.threads = 2});
  EXPECT_EQ(all.check.disagreements, missed);
  EXPECT_EQ(wrong(all), 0u);
  EXPECT_EQ(all.inferred, 0u);
  EXPECT_EQ(all.check.error_bound, 0.0);
  plain.check_samples = 2000;
  const Map some = convergence_map(setup, plain, {}, {.threads = 2});
  EXPECT_LE(wrong(some), missed);
  EXPECT_GE(some.check.samples, 2000u);
  EXPECT_DOUBLE_EQ(some.check.error_bound, some.inferred == 0 ? 0.0 : 3.0 / double(some.check.last_samples));
  std::size_t marked = 0;
  for (const Cell& c : some.cells) marked += c.checked;
  EXPECT_EQ(marked, some.check.samples);
  std::printf("plain rule: %zu of %zu inferred wrong; a check of 2000 a round: %zu wrong, %zu rounds, %zu found\n",
              missed, unchecked.inferred, wrong(some), some.check.rounds, some.check.disagreements);
}

// Every branch of the verdict.
TEST(Verdict, EveryBranch) {
  const double T = 0.3, tf = 5, eps = 1e-3;
  auto v = [&](RunFacts r, double horizon, bool last, bool local) {
    return verdict(r, horizon, last, local, T, tf, eps);
  };
  using C = Convergence;
  using E = Evidence;
  using N = NotConverged;
  const RunFacts diverged{Status::Diverged, std::nullopt, 1, 1};
  EXPECT_EQ(v(diverged, 5, false, true), (Verdict{C::NotConverged, E::None, N::Diverged}));
  const RunFacts in_band{Status::Settled, 3.0, 5e-4, 1e-4};
  EXPECT_EQ(v(in_band, 5, false, true), (Verdict{C::Converged, E::LocalDecay, N::None}));
  EXPECT_FALSE(v(in_band, 5, false, false));  // no evidence yet: run longer
  EXPECT_EQ(v(in_band, 40, true, false), (Verdict{C::NotConverged, E::None, N::InBand}));
  const RunFacts just_in{Status::Settled, 4.9, 5e-4, 1e-4};  // in the band for less than a delay
  EXPECT_FALSE(v(just_in, 5, false, true));
  EXPECT_EQ(v(just_in, 10, false, true), (Verdict{C::Converged, E::LocalDecay, N::None}));
  const RunFacts deep{Status::Settled, 7.0, 1e-6, 1e-7};
  EXPECT_EQ(v(deep, 10, false, false), (Verdict{C::Slow, E::DeepInBand, N::None}));
  const RunFacts outside{Status::NotSettled, std::nullopt, 0.1, 0.02};
  EXPECT_FALSE(v(outside, 20, false, true));
  EXPECT_EQ(v(outside, 40, true, true), (Verdict{C::NotConverged, E::None, N::StillMoving}));
  const RunFacts resting{Status::NotSettled, std::nullopt, 0.1, 1e-5};
  EXPECT_EQ(v(resting, 40, true, true), (Verdict{C::NotConverged, E::None, N::AtRestElsewhere}));
}

// The verdicts of single starts, against what is known of them.
TEST(ConvergenceMap, VerdictsOfKnownStarts) {
  const scenario::Setup paper = scenario::paper_setup();
  // The paper's FB+FF: v_d > 0, the linearisation is certified stable, so a start in the band is
  // converged by the local decay.
  BasinOptions o = coarse(0.04, 0.04);
  {
    const Map m = convergence_map(scenario::Setup(paper).set_delay(0.3), o, {}, {.threads = 2});
    EXPECT_TRUE(m.local.available);
    EXPECT_FALSE(m.local.clamp_at_target);
    EXPECT_EQ(m.local.linear, stability::Verdict::Stable);
    EXPECT_EQ(m.counts.converging(), m.counts.total());
    for (const Cell& c : m.cells)
      if (c.simulated && c.convergence == Convergence::Converged) {
        EXPECT_EQ(c.evidence, Evidence::LocalDecay);
        EXPECT_LE(*c.settling_time, 5.0);
      }
  }
  // (0.23, -0.26) at T = 0.3 s: not settled by 5 s (2.1 mm away), but it converges: slow.
  {
    scenario::Setup s = paper;
    s.set_delay(0.3);
    const simulation::Outcome at_tf = simulation::simulate(cell_scenario(s, o, Vec2(0.23, -0.26)));
    EXPECT_EQ(at_tf.status, Status::NotSettled);
    EXPECT_NEAR(at_tf.final_error, 2.1e-3, 0.1e-3);
    const simulation::Outcome longer = simulation::simulate(cell_scenario(s, o, Vec2(0.23, -0.26), 10));
    ASSERT_TRUE(longer.settling_time);
    EXPECT_GT(*longer.settling_time, 5.0);
  }
  // FB: no internal force, every tension zero at the target, so the clamp acts there and the
  // linearisation is the unclamped arm's (unstable at 0.3 s: roots 0.38 +- 5.9i). The clamped arm's
  // own first-order picture (half gains plus a small piecewise-linear term, stability/clamped_target)
  // passes the small-gain test at 0.3 s: its local decay is the evidence.
  {
    scenario::Setup s = paper;
    s.set_controller(control::ControllerKind::Fb).set_delay(0.3);
    const Map m = convergence_map(s, o, {}, {.threads = 2});
    EXPECT_TRUE(m.local.clamp_at_target);
    EXPECT_EQ(m.local.linear, stability::Verdict::Unstable);
    EXPECT_EQ(m.local.mean_gain, stability::Verdict::Stable);
    EXPECT_LT(m.local.small_gain_product, 1);
    EXPECT_TRUE(m.local.available);
    EXPECT_GT(m.counts.converging(), m.counts.total() / 2);
    // Without the clamp the same arm is the unstable linearisation's: nothing converges but the
    // start at the target itself (an equilibrium, if an unstable one).
    s.controller.clamp = false;
    const Map unclamped = convergence_map(s, o, {}, {.threads = 2});
    EXPECT_FALSE(unclamped.local.clamp_at_target);
    EXPECT_EQ(unclamped.local.linear, stability::Verdict::Unstable);
    for (const Cell& c : unclamped.cells)
      if (converges(c.convergence)) { EXPECT_LT((c.x - s.scenario.x_d).norm(), 1e-12) << c.x.transpose(); }
    // At 0.45 s the mean-gain picture is still stable (its margin is 0.472 s) but the small-gain
    // test fails: no local evidence, so converging starts must show it by going deep into the band.
    s.controller.clamp = true;
    s.set_delay(0.45);
    const Map late = convergence_map(s, o, {}, {.threads = 2});
    EXPECT_FALSE(late.local.available);
    EXPECT_EQ(late.local.mean_gain, stability::Verdict::Stable);
    for (const Cell& c : late.cells)
      if (c.simulated && converges(c.convergence)) { EXPECT_EQ(c.evidence, Evidence::DeepInBand); }
  }
  // FF with the paper-printed muscles: P has a saddle at the target and the arm comes to rest at
  // another equilibrium (docs/model.md, "Muscles").
  {
    scenario::Setup s = paper;
    s.set_controller(control::ControllerKind::Ff).set_arrangement(scenario::Arrangement::PaperPrinted);
    const Map m = convergence_map(s, coarse(0.08, 0.08), {}, {.threads = 2});
    EXPECT_GT(m.counts.at_rest_elsewhere, 0u);
  }
  // The reconstructed high gains (Table V): the linearisation is unstable; starts oscillate or diverge.
  {
    scenario::Setup s = paper;
    control::Gains& g = s.gains(control::ControllerKind::FbFf);
    g.kp = Vec2::Constant(100);
    g.kv = Vec2::Constant(10);
    const Map m = convergence_map(s, coarse(0.08, 0.08), {}, {.threads = 2});
    EXPECT_EQ(m.local.linear, stability::Verdict::Unstable);
    EXPECT_GT(m.counts.still_moving + m.counts.diverged, 0u);
  }
}

// The horizons of a start's runs double from t_final up to max_horizon.
TEST(BasinOptions, HorizonsDoubleUpToTheMaximum) {
  BasinOptions o;
  EXPECT_EQ(o.horizons(), (std::vector<double>{5, 10, 20, 40}));
  o.max_horizon = 30;
  EXPECT_EQ(o.horizons(), (std::vector<double>{5, 10, 20, 30}));
  o.max_horizon = 5;
  EXPECT_EQ(o.horizons(), (std::vector<double>{5}));
}

// The map's dopri5 tolerance against a tight run (1e-10) on seeded random starts: the same status,
// and t_s(1 mm) to 1 ms.
TEST(ConvergenceMap, StatusAndSettlingTimeHoldAgainstATightRun) {
  const scenario::Setup setup = scenario::paper_setup();
  BasinOptions map = coarse(0.02, 0.02), tight = map;
  tight.tolerance = 1e-10;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.55, 0.55);
  int runs = 0, same_status = 0;
  double worst_ts = 0;
  while (runs < 200) {
    const Vec2 x(u(rng), u(rng));
    const double r = x.norm();
    if (!(r > 0.09 && r < 0.54)) continue;
    const Vec2 th = model::inverse_kinematics(setup.arm, x, setup.scenario.branch);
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

TEST(DelaySweep, TheRegionalMarginSeparatesAllConvergingFromNot) {
  // FB: every start converges at 0.3 s, none at 0.7 s (the clamped arm's half-gain margin is 0.47 s).
  scenario::Setup setup = scenario::paper_setup();
  setup.set_controller(control::ControllerKind::Fb);
  BasinOptions o = swept(0.1, 0.7, 4, 0.05);
  o.max_horizon = 20;
  const DelaySweep d = delay_sweep(setup, o, {}, {.threads = 2});
  ASSERT_EQ(d.maps.size(), 4u);
  EXPECT_TRUE(d.swept);
  EXPECT_DOUBLE_EQ(d.maps[0].delay, 0.1);
  EXPECT_DOUBLE_EQ(d.maps[3].delay, 0.7);
  ASSERT_TRUE(d.regional_delay_margin);
  ASSERT_FALSE(d.margin_is_lower_bound);
  const double T = *d.regional_delay_margin;
  // Every map of the bisection is kept, and the margin is its largest delay at which all converge.
  ASSERT_FALSE(d.bisection.empty());
  std::size_t sims = 0;
  for (const Map& m : d.bisection) {
    sims += m.simulations;
    if (m.delay <= T) { EXPECT_TRUE(m.all_converge_within(0)) << m.delay; }
    if (m.delay > T) { EXPECT_FALSE(m.all_converge_within(0)) << m.delay; }
  }
  EXPECT_EQ(sims, d.bisection_simulations);
  EXPECT_TRUE(convergence_map(setup.set_delay(T), o, {}, {.threads = 2}).all_converge_within(0));
  // One delay: no margin is looked for.
  BasinOptions one = o;
  one.delay_points = 0;
  const DelaySweep single = delay_sweep(setup, one, {}, {.threads = 2});
  EXPECT_FALSE(single.swept);
  EXPECT_FALSE(single.regional_delay_margin);
}

TEST(GainMap, TallyCountsTheThreeAnswersAndTheirDisagreements) {
  GainMap g;
  auto cell = [](std::size_t converged, std::size_t failed, stability::Verdict v, bool lk, bool exists = true) {
    GainCell c;
    c.counts.converged = converged;
    c.counts.not_converged = failed;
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
  EXPECT_EQ(t.all_converge, 2u);
  EXPECT_EQ(t.linear_stable, 3u);
  EXPECT_EQ(t.lk_target, 1u);
  EXPECT_EQ(t.all_converge_where_lk_fails, 1u);
  EXPECT_EQ(t.stable_where_some_fail, 1u);
}

TEST(BasinOptions, BadInputNamesTheKey) {
  const scenario::Setup setup = scenario::paper_setup();
  test::ExpectInputError([&] { convergence_map(setup, coarse(0.01, 0.02)); },
                         {"min_spacing = 0.02 m", "must not exceed"});
  test::ExpectInputError([&] { convergence_map(setup, coarse(0.03, 0.02)); }, {"power of 2"});
  test::ExpectInputError([&] { convergence_map(setup, coarse(2.0, 2.0)); }, {"grid_spacing = 2 m", "no grid point"});
  BasinOptions o;
  o.delay_range.min = 0.5;
  o.delay_range.max = 0.2;
  test::ExpectInputError([&] { o.validate(); }, {"delay_range = [0.5, 0.2]"});
  o = BasinOptions{};
  o.tolerance = 0;
  test::ExpectInputError([&] { o.validate(); }, {"tolerance = 0"});
  o = BasinOptions{};
  o.max_horizon = 4;
  test::ExpectInputError([&] { o.validate(); }, {"max_horizon = 4 s", "t_final = 5 s"});
  o = BasinOptions{};
  o.entry_angle = 200;
  test::ExpectInputError([&] { o.validate(); }, {"entry_angle = 200"});
}

}  // namespace
}  // namespace mskstab::basin
