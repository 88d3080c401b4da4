#include "mskstab/simulation/history.hpp"

#include <random>

#include <gtest/gtest.h>

namespace mskstab::simulation {
namespace {

TEST(History, HermiteInterpolationIsExactForCubics) {
  History<1> h;
  h.reset(0.0, {1.0});
  auto f = [](double t) { return 1 + t - 2 * t * t + 0.5 * t * t * t; };
  auto df = [](double t) { return 1 - 4 * t + 1.5 * t * t; };
  for (double t : {0.0, 0.3, 0.7, 1.0}) h.push(t, {f(t)}, {df(t)});
  for (double t = 0.0; t <= 1.0; t += 0.01) {
    State<1> y;
    h.eval(t, y);
    EXPECT_NEAR(y[0], f(t), 1e-14);
  }
  State<1> y;
  h.eval(-0.5, y);
  EXPECT_EQ(y[0], 1.0);  // initial history
}

TEST(History, LocateFindsTheIntervalForAnyQueryOrder) {
  History<1> h;
  h.reset(0.0, {0.0});
  std::vector<double> ts;
  for (int k = 0; k <= 100; ++k) ts.push_back(0.01 * k * k);
  for (double t : ts) h.push(t, {t}, {1.0});
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, ts.back());
  for (int i = 0; i < 1000; ++i) {
    const double t = i % 2 ? u(rng) : ts.back() * i / 1000.0;  // random and monotone queries
    const std::size_t k = h.locate(t);
    EXPECT_LE(h.points()[k].t, t);
    EXPECT_LT(t, h.points()[k + 1].t);
  }
  State<1> y;
  h.eval(ts.back() + 1, y);  // beyond the last point: the last point
  EXPECT_EQ(y[0], ts.back());
}

TEST(History, ResetKeepsTheCapacity) {
  History<2> h;
  h.reserve(100);
  for (int k = 0; k < 100; ++k) h.push(k, {0, 0}, {0, 0});
  const auto* data = h.points().data();
  h.reset(0.0, {1, 2});
  EXPECT_EQ(h.size(), 0u);
  for (int k = 0; k < 100; ++k) h.push(k, {0, 0}, {0, 0});
  EXPECT_EQ(h.points().data(), data);
}

}  // namespace
}  // namespace mskstab::simulation
