#include "mskstab/design/pareto.hpp"

#include "helpers.hpp"

namespace mskstab::design {
namespace {

TuningOptions small_budget() {
  TuningOptions o;
  o.nlopt.max_evaluations = 150;
  o.nlopt.local_evaluations = 40;
  return o;
}

TEST(Pareto, FrontPointsRespectTheirPeakBound) {
  TuningOptions o = small_budget();
  o.pareto_points = 2;
  o.pareto_peak_range.min = 230;
  o.pareto_peak_range.max = 300;
  const ParetoFront f = pareto_front(scenario::paper_setup(), o, stability::RootOptions{});
  ASSERT_EQ(f.points.size(), 2u);
  EXPECT_DOUBLE_EQ(f.points[0].peak_max, 230);
  EXPECT_DOUBLE_EQ(f.points[1].peak_max, 300);
  for (const ParetoPoint& p : f.points) {
    ASSERT_TRUE(p.feasible);
    EXPECT_LE(p.outcome.peak_tension, p.peak_max * (1 + 1e-3));
  }
  ASSERT_TRUE(f.points[0].outcome.settling_time_1mm && f.points[1].outcome.settling_time_1mm);
  EXPECT_GE(*f.points[0].outcome.settling_time_1mm,
            *f.points[1].outcome.settling_time_1mm - 1e-3);  // a looser bound settles no later
  EXPECT_GT(f.simulations, 0u);
}

// Issue 27: the front of any arm, here two links with eight muscles (a via point among them).
TEST(Pareto, AnotherArmsFrontRespectsItsBoundsAndReportsItsOwnConfiguredGains) {
  scenario::Setup eight = scenario::paper_setup();
  eight.arm_preset = model::ArmPreset::TwoLinkEight;
  TuningOptions o = small_budget();
  o.pareto_points = 2;
  o.pareto_peak_range.min = 180;
  o.pareto_peak_range.max = 280;
  const ParetoFront f = pareto_front(eight, o, stability::RootOptions{});
  ASSERT_EQ(f.points.size(), 2u);
  for (const ParetoPoint& p : f.points) {
    ASSERT_TRUE(p.feasible);
    EXPECT_LE(p.outcome.peak_tension, p.peak_max * (1 + 1e-3));
  }
  // The configured gains re-simulated on this arm, not on the paper's.
  EXPECT_EQ(f.paper_fbff.peak_tension, resimulate(eight, eight.controller.fbff).peak_tension);
  EXPECT_NE(f.paper_fbff.peak_tension, resimulate(scenario::paper_setup(), eight.controller.fbff).peak_tension);
}

// Independent points (no warm start) are a sweep over the points: the front does not depend on the
// threads, and each point is the tuning of its bound from the configured gains, as a chain's first
// point is.
TEST(Pareto, IndependentPointsDoNotDependOnTheThreadsAndStartFromTheConfiguredGains) {
  TuningOptions o = small_budget();
  o.pareto_points = 3;
  o.pareto_peak_range.min = 230;
  o.pareto_peak_range.max = 300;
  const ParetoFront chain = pareto_front(scenario::paper_setup(), o, stability::RootOptions{});
  o.pareto_warm_start = false;
  const ParetoFront one = pareto_front(scenario::paper_setup(), o, stability::RootOptions{}, {}, {.threads = 1});
  const ParetoFront three = pareto_front(scenario::paper_setup(), o, stability::RootOptions{}, {}, {.threads = 3});
  ASSERT_EQ(one.points.size(), 3u);
  ASSERT_EQ(three.points.size(), 3u);
  EXPECT_EQ(one.simulations, three.simulations);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(one.points[i].x, three.points[i].x);
    EXPECT_EQ(one.points[i].termination, three.points[i].termination);
    EXPECT_EQ(one.points[i].outcome.peak_tension, three.points[i].outcome.peak_tension);
    EXPECT_EQ(one.points[i].outcome.settling_time_1mm, three.points[i].outcome.settling_time_1mm);
  }
  EXPECT_EQ(one.points[0].x, chain.points[0].x);  // the chain's first point has no predecessor either
  EXPECT_EQ(one.points[0].outcome.peak_tension, chain.points[0].outcome.peak_tension);
}

}  // namespace
}  // namespace mskstab::design
