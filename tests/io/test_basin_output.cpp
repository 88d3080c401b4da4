#include "mskstab/io/basin_output.hpp"

#include <cmath>

#include <nlohmann/json.hpp>

#include "helpers.hpp"

namespace mskstab::io {
namespace {

// A small delay sweep written out: one row per cell and delay, one per delay, and a summary whose
// numbers are finite or null.
TEST(BasinOutput, WritesTheSweepAsTablesAndASummary) {
  basin::BasinOptions o;
  o.grid_spacing = 0.1;
  o.min_spacing = 0.05;
  o.delay_range.min = 0.2;
  o.delay_range.max = 0.9;
  o.delay_points = 2;
  o.margin_resolution = 0.1;
  const basin::BasinAnalysis a = basin::basin_analysis(scenario::paper_setup(), o, {}, {.threads = 2});
  const auto dir = test::fresh_dir("region_output");
  const nlohmann::json s = write_basin(dir, a, false);
  const auto cells = test::read_csv(dir / "basin.csv");
  ASSERT_EQ(cells.at("x").size(), a.sweep.maps[0].cells.size() + a.sweep.maps[1].cells.size());
  EXPECT_EQ(cells.at("delay")[0], 0.2);
  const auto delays = test::read_csv(dir / "delays.csv");
  ASSERT_EQ(delays.at("delay").size(), 2u);
  EXPECT_EQ(delays.at("points")[1], double(a.sweep.maps[1].counts.total()));
  const nlohmann::json back = nlohmann::json::parse(test::read_file(dir / "summary.json"));
  EXPECT_EQ(back["maps"].size(), 2u);
  EXPECT_EQ(back["over"], "starts");
  EXPECT_EQ(back["simulations"], a.simulations);
  EXPECT_EQ(back["regional_delay_margin"]["swept"], true);
  EXPECT_EQ(test::read_file(dir / "summary.json").find("NaN"), std::string::npos);
  EXPECT_EQ(s["maps"][0]["points"], a.sweep.maps[0].counts.total());
}

}  // namespace
}  // namespace mskstab::io
