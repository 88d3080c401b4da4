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
  o.pareto_peak_min = 230;
  o.pareto_peak_max = 300;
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

}  // namespace
}  // namespace mskstab::design
