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
  void range(std::string_view k, T&, T&, const Doc& d) {
    add(k, d);
  }
  template <class T>
  void pair(std::string_view k, T&, T&, const Doc& d) {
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
       {"arm.m1", "controller.fbff.Kp", "scenario.settle_eps", "solver.max_steps", "analysis.max_crossings",
        "design.force.kappa", "design.scenario[].delay", "muscles.custom[].origin"})
    EXPECT_TRUE(unique.count(key)) << key;
}

TEST(StudyConfig, ValidateChecksEverySection) {
  Config c = paper_config();
  EXPECT_NO_THROW(c.validate());
  c.analysis.chart_points = 1;
  test::ExpectInputError([&] { c.validate(); }, {"analysis.chart_points = 1"});
  Config d = paper_config();
  d.force.kappa = 0;
  test::ExpectInputError([&] { d.validate(); }, {"design.force.kappa = 0"});
}

// Issue 25: arm.m2 = 1e308 ran `roots` for 96 s; physical parameters have bounds as lengths do.
TEST(StudyConfig, PhysicalParametersAndGainsHaveBounds) {
  for (const auto& [set, key] : std::vector<std::pair<std::function<void(Config&)>, std::string>>{
           {[](Config& c) { c.setup.arm.m2 = 1e308; }, "arm.m2 = 1e+308 kg"},
           {[](Config& c) { c.setup.arm.m1 = 1e-9; }, "arm.m1 = 1e-09 kg"},
           {[](Config& c) { c.setup.arm.I1 = 1e4; }, "arm.I1 = 10000 kg m^2"},
           {[](Config& c) { c.setup.arm.D2 = 1e6; }, "arm.D2 = 1000000 N m s/rad"},
           {[](Config& c) { c.setup.controller.fbff.kp = Vec2(1e6, 1); }, "controller.fbff.Kp[1] = 1000000 N/m"},
           {[](Config& c) { c.setup.controller.fb.kv = Vec2(1, 1e5); }, "controller.fb.Kv[2] = 100000 N s/m"},
           {[](Config& c) { c.setup.controller.fbff.gamma = 1e6; }, "controller.fbff.gamma = 1000000 N"},
           {[](Config& c) { c.design.kp_max = 1e6; }, "design.kp_bounds"},
           {[](Config& c) { c.analysis.kv_max = 1e5; }, "analysis.kv_range"},
           {[](Config& c) { c.basin.gamma_max = 1e6; }, "basin.gamma_range"}}) {
    Config c = paper_config();
    set(c);
    test::ExpectInputError([&] { c.validate(); }, {key});
  }
}

}  // namespace
}  // namespace mskstab::study
