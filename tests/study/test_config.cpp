#include "mskstab/study/config.hpp"

#include <cstdlib>
#include <functional>
#include <set>

#include "helpers.hpp"

namespace mskstab::study {
namespace {

// Walks the descriptions: every key of every section once, each with a meaning.
struct KeyCollector {
  std::string prefix;
  std::vector<std::string>* keys;
  void add(std::string_view k, const Doc& d) {
    keys->push_back(join_key(prefix, k));
    EXPECT_FALSE(d.meaning.empty()) << join_key(prefix, k);
  }
  template <class T>
  void number(std::string_view k, T&, const Doc& d) {
    add(k, d);
  }
  template <class T>
  void optional_number(std::string_view k, T&, const Doc& d) {
    add(k, d);
  }
  template <class T>
  void integer(std::string_view k, T&, const Doc& d) {
    add(k, d);
  }
  template <class T>
  void boolean(std::string_view k, T&, const Doc& d) {
    add(k, d);
  }
  template <class T>
  void text(std::string_view k, T&, const Doc& d) {
    add(k, d);
  }
  template <class T>
  void choice(std::string_view k, T&, const Doc& d) {
    add(k, d);
  }
  template <class T>
  void numbers(std::string_view k, T&, const Doc& d) {
    add(k, d);
  }
  template <class T>
  void optional_numbers(std::string_view k, T&, const Doc& d) {
    add(k, d);
  }
  template <class T>
  void range(std::string_view k, T&, const Doc& d) {
    add(k, d);
  }
  template <class T>
  void pair(std::string_view k, T&, const Doc& d) {
    add(k, d);
  }
  template <class T>
  void points(std::string_view k, T&, const Doc& d) {
    add(k, d);
  }
  template <class F>
  void table(std::string_view k, std::string_view, F&& f) {
    KeyCollector sub{join_key(prefix, k), keys};
    f(sub);
  }
  template <class T, class F>
  void tables(std::string_view k, std::vector<T>&, std::string_view, F&& f) {
    KeyCollector sub{join_key(prefix, k) + "[]", keys};
    T element{};
    f(sub, element);
  }
};

TEST(StudyConfig, EveryKeyIsDescribedOnceWithItsMeaning) {
  Config c = paper_config();
  std::vector<std::string> keys;
  KeyCollector k{"", &keys};
  c.describe(k);
  const std::set<std::string> unique(keys.begin(), keys.end());
  EXPECT_EQ(unique.size(), keys.size());
  EXPECT_GT(keys.size(), 90u);
  for (const char* key :
       {"arm.m1", "controller.fbff.kp", "scenario.settle_eps", "solver.max_steps", "analysis.roots.max_crossings",
        "analysis.potential.grid", "design.nlopt.algorithm", "design.ipopt.max_iterations", "force_design.kappa",
        "design.scenarios[].delay", "muscles.custom[].origin"})
    EXPECT_TRUE(unique.count(key)) << key;
}

TEST(StudyConfig, ValidateChecksEverySection) {
  Config c = paper_config();
  EXPECT_NO_THROW(c.validate());
  c.analysis.chart_points = 1;
  test::ExpectInputError([&] { c.validate(); }, {"analysis.chart_points = 1"});
  Config d = paper_config();
  d.force_design.kappa = 0;
  test::ExpectInputError([&] { d.validate(); }, {"force_design.kappa = 0"});
}

// Issue 25: grids under the cell limit but beyond the memory passed validation and died with
// bad_alloc; the gain map's spacing was refused after the whole delay sweep, naming
// basin.min_spacing. Every grid is checked here, each message naming its own key.
TEST(StudyConfig, GridsAreCheckedForCellsAndMemoryAtValidation) {
  Config a = paper_config();
  a.analysis.grid_spacing = 0.00011;  // 1e8 cells: about 50 GB of LK tables
  test::ExpectInputError([&] { a.validate(); }, {"analysis.grid_spacing = 0.00011 m", "GB", "MSKSTAB_MAX_MEMORY_GB"});
  Config b = paper_config();
  b.basin.grid_spacing = 0.11264;
  b.basin.min_spacing = 0.00011;
  b.basin.delay_points = 0;
  test::ExpectInputError([&] { b.validate(); }, {"Invalid basin: basin.min_spacing = 0.00011 m", "GB"});
  Config g = paper_config();
  g.basin.gain_points = 2;
  g.basin.gain_grid_spacing = 1e-5;
  test::ExpectInputError([&] { g.validate(); }, {"Invalid basin: basin.gain_grid_spacing = 1e-05 m", "cells"});
  g.basin.gain_points = 0;  // no gain map: its spacing is not used
  EXPECT_NO_THROW(g.validate());
  // The limit comes from the environment.
  Config d = paper_config();
  d.analysis.grid_spacing = 0.001;  // 1.2e6 cells, 0.6 GB
  EXPECT_NO_THROW(d.validate());
  ::setenv("MSKSTAB_MAX_MEMORY_GB", "0.1", 1);
  test::ExpectInputError([&] { d.validate(); }, {"at most 0.1 GB"});
  ::setenv("MSKSTAB_MAX_MEMORY_GB", "lots", 1);
  test::ExpectInputError([&] { d.validate(); }, {"MSKSTAB_MAX_MEMORY_GB = \"lots\""});
  ::unsetenv("MSKSTAB_MAX_MEMORY_GB");
}

// Issue 25: arm.m2 = 1e308 ran `roots` for 96 s; physical parameters have bounds as lengths do.
TEST(StudyConfig, PhysicalParametersAndGainsHaveBounds) {
  for (const auto& [set, key] : std::vector<std::pair<std::function<void(Config&)>, std::string>>{
           {[](Config& c) { c.setup.arm.m2 = 1e308; }, "arm.m2 = 1e+308 kg"},
           {[](Config& c) { c.setup.arm.m1 = 1e-9; }, "arm.m1 = 1e-09 kg"},
           {[](Config& c) { c.setup.arm.I1 = 1e4; }, "arm.I1 = 10000 kg m^2"},
           {[](Config& c) { c.setup.arm.D2 = 1e6; }, "arm.D2 = 1000000 N m s/rad"},
           {[](Config& c) { c.setup.controller.fbff.kp = Vec2(1e6, 1); }, "controller.fbff.kp[1] = 1000000 N/m"},
           {[](Config& c) { c.setup.controller.fb.kv = Vec2(1, 1e5); }, "controller.fb.kv[2] = 100000 N s/m"},
           {[](Config& c) { c.setup.controller.fbff.gamma = 1e6; }, "controller.fbff.gamma = 1000000 N"},
           {[](Config& c) { c.design.kp_range.max = 1e6; }, "design.kp_range"},
           {[](Config& c) { c.analysis.kv_range.max = 1e5; }, "analysis.kv_range"},
           {[](Config& c) { c.basin.gamma_range.max = 1e6; }, "basin.gamma_range"}}) {
    Config c = paper_config();
    set(c);
    test::ExpectInputError([&] { c.validate(); }, {key});
  }
}

}  // namespace
}  // namespace mskstab::study
