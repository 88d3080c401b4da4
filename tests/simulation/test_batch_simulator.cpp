#include "mskstab/simulation/batch_simulator.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <chrono>
#include <cstdint>
#include <optional>
#include <thread>

#include "mskstab/basin/convergence.hpp"
#include "mskstab/stability/maps.hpp"
#include "mskstab/stop.hpp"
#include "setups.hpp"

namespace mskstab::simulation {
namespace {

using test::ControllerKind;

// The bits of a number (EXPECT_EQ on doubles would take -0 for 0 and never match a NaN).
std::uint64_t bits(double x) { return std::bit_cast<std::uint64_t>(x); }
std::optional<std::uint64_t> bits(const std::optional<double>& x) {
  return x ? std::optional<std::uint64_t>(bits(*x)) : std::nullopt;
}

// Every field of two outcomes, bitwise (optional settling times included).
void expect_bitwise_equal(const Outcome& a, const Outcome& b, const std::string& where) {
  SCOPED_TRACE(where);
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.reason, b.reason);
  EXPECT_EQ(bits(a.settling_time_1mm), bits(b.settling_time_1mm));
  EXPECT_EQ(bits(a.settling_time_5mm), bits(b.settling_time_5mm));
  EXPECT_EQ(bits(a.settling_time), bits(b.settling_time));
  for (auto field : {&Outcome::peak_tension, &Outcome::min_tension, &Outcome::min_demanded_tension,
                     &Outcome::clamp_active_fraction, &Outcome::final_error, &Outcome::max_error_last_half_second,
                     &Outcome::overshoot, &Outcome::path_length, &Outcome::t_end})
    EXPECT_EQ(bits(a.*field), bits(b.*field));
  EXPECT_EQ(a.stats.stop, b.stats.stop);
  EXPECT_EQ(a.stats.accepted, b.stats.accepted);
  EXPECT_EQ(a.stats.rejected, b.stats.rejected);
  EXPECT_EQ(a.stats.rhs_calls, b.stats.rhs_calls);
}

// The batch against Simulator::run of each scenario alone; returns how many of each status. All but
// `one_by_one` of the runs must have been run by the lanes (a build without them fails here).
std::array<int, 3> expect_batch_equals_one_by_one(const std::vector<Scenario>& scenarios, std::size_t one_by_one = 0) {
  std::vector<Outcome> batch(scenarios.size());
  BatchSimulator b;
  b.run(scenarios, batch);
  EXPECT_EQ(b.lane_runs(), scenarios.size() - one_by_one) << "the lanes did not take the runs they should";
  Simulator one;
  std::array<int, 3> statuses{};
  for (std::size_t i = 0; i < scenarios.size(); ++i) {
    expect_bitwise_equal(batch[i], one.run(scenarios[i]), "run " + std::to_string(i));
    ++statuses[static_cast<int>(batch[i].status)];
  }
  return statuses;
}

// The runs of a start-point map (basin::cell_scenario) at every `stride`-th point of a 5 mm grid.
std::vector<Scenario> map_runs(const scenario::Setup& setup, std::size_t stride) {
  const basin::BasinOptions o;
  std::vector<Scenario> out;
  const auto grid = stability::workspace_grid(setup.arm, 0.005, o.singular_band, setup.scenario.branch);
  for (std::size_t i = 0; i < grid.size(); i += stride) out.push_back(basin::cell_scenario(setup, o, grid[i].x));
  return out;
}

TEST(BatchSimulator, AMapRunInABatchIsBitwiseTheRunAlone) {
  // FB+FF at the paper's gains (T = 0.3 s), and FB at T = 0.3 and 0.7 s, where runs also fail to
  // settle and diverge: every outcome field and solver count equal.
  const auto fbff = expect_batch_equals_one_by_one(map_runs(test::setup_of(), 37));
  EXPECT_GT(fbff[0], 900);
  const auto fb = expect_batch_equals_one_by_one(map_runs(test::setup_of({test::controller(ControllerKind::Fb)}), 53));
  const auto fb_long = expect_batch_equals_one_by_one(
      map_runs(test::setup_of({test::controller(ControllerKind::Fb), test::delay(0.7)}), 53));
  EXPECT_GT(fb[0] + fb_long[0], 0);
  EXPECT_GT(fb[1] + fb[2] + fb_long[1] + fb_long[2], 0) << "no run that fails to settle: the case is not covered";
}

TEST(BatchSimulator, EveryLoopVariantIsBitwiseTheRunAlone) {
  // A camera (held frames, breakpoints of their own), no delay, feedforward alone, an upper clamp,
  // no clamp, and runs the lanes do not take (RK4, the printed muscles, another arm), mixed in one
  // batch with map runs.
  using namespace test;
  std::vector<Scenario> s;
  s.push_back(scenario_of({dopri5(1e-6), camera_rate(30)}));
  s.push_back(scenario_of({dopri5(1e-6), delay(0)}));
  s.push_back(scenario_of({dopri5(1e-6), controller(ControllerKind::Ff)}));
  s.push_back(scenario_of({dopri5(1e-6), clamp(false), controller(ControllerKind::Fb)}));
  s.push_back(scenario_of({dopri5(1e-6), [](scenario::Setup& x) { x.controller.tension_max = 40; }}));
  s.push_back(scenario_of({rk4_step(1e-3)}));
  s.push_back(
      scenario_of({dopri5(1e-6), [](scenario::Setup& x) { x.set_arrangement(scenario::Arrangement::PaperPrinted); }}));
  s.push_back(scenario_of({dopri5(1e-6), [](scenario::Setup& x) { x.arm.m2 = 1.2; }}));
  s.push_back(scenario_of({dopri5(1e-8), start(Vec2(0.1, 0.35)), t_final(3)}));
  // Not validated by BatchSimulator::run, and still run as Simulator::run runs them: a start angle
  // beyond the fast sine's range (both angles of the lane then go to the C library, as in
  // model::Trig), and a negative tolerance (Boost's error norm takes the modulus of each quotient).
  s.push_back(scenario_of({dopri5(1e-8), t_final(0.5)}));
  s.back().theta0[0] += 1e6;
  s.push_back(scenario_of({dopri5(1e-8), t_final(0.5)}));
  s.back().options.abs_tol = -1e-8;
  const std::vector<Scenario> map = map_runs(test::setup_of(), 401);
  s.insert(s.end(), map.begin(), map.end());
  expect_batch_equals_one_by_one(s, 3);  // RK4, the printed muscles and the other arm go one by one
}

TEST(BatchSimulator, BatchesOfAnySizeAndRepeatedCalls) {
  const std::vector<Scenario> all = map_runs(test::setup_of({test::controller(ControllerKind::Fb)}), 301);
  BatchSimulator b;
  Simulator one;
  for (std::size_t n : {std::size_t{0}, std::size_t{1}, std::size_t{3}, std::size_t{9}, all.size()}) {
    const std::vector<Scenario> part(all.begin(), all.begin() + std::ptrdiff_t(n));
    std::vector<Outcome> out(n);
    b.run(part, out);  // the same BatchSimulator, reused
    EXPECT_EQ(b.lane_runs(), n);
    for (std::size_t i = 0; i < n; ++i) expect_bitwise_equal(out[i], one.run(part[i]), std::to_string(n));
  }
}

// A stop asked for while the lanes run ends the call with Cancelled, caught by the caller, and the
// simulator runs again afterwards. It once was thrown inside the lanes' ISA clones, whose unwinding
// ended the process (std::terminate) when a sweep was stopped by SIGTERM or Ctrl-C.
TEST(BatchSimulator, AStopDuringTheLanesIsCancelledNotACrash) {
  std::vector<Scenario> runs = map_runs(test::setup_of({test::controller(ControllerKind::Fb)}), 301);
  for (Scenario& s : runs) s.t_final = 400;  // long enough that the stop comes while the lanes run
  const StopSource source;
  BatchSimulator b;
  std::vector<Outcome> out(runs.size());
  std::thread stopper([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    source.request_stop();
  });
  EXPECT_THROW(b.run(runs, out, source.token()), Cancelled);
  stopper.join();
  std::vector<Scenario> again(runs.begin(), runs.begin() + 3);
  for (Scenario& s : again) s.t_final = 2.5;
  std::vector<Outcome> out2(3);
  b.run(again, out2);
  Simulator one;
  for (std::size_t i = 0; i < again.size(); ++i) expect_bitwise_equal(out2[i], one.run(again[i]), std::to_string(i));
}

}  // namespace
}  // namespace mskstab::simulation
