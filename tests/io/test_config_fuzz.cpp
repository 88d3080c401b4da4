// The configuration boundary under generated hostile input (tests/io/config_inputs.hpp): every input
// either gives a Config that validates, builds its scenario and writes back to the same Config, or
// is refused with an InputError of one line that names a key or the override; nothing else (no
// other exception, no crash, no hang; ASan and UBSan check the rest in the sanitizer build).
#include <algorithm>
#include <cstdlib>
#include <map>
#include <regex>
#include <set>

#include <nlohmann/json.hpp>

#include "config_inputs.hpp"
#include "helpers.hpp"
#include "mskstab/scenario/setup.hpp"

namespace mskstab::io {
namespace {

constexpr int kInputs = 20000;

// Does the message name a documented key or table (list indices such as [1] aside), or the override?
bool names_a_key(std::string message, const std::vector<test::ConfigKey>& keys) {
  message = std::regex_replace(message, std::regex("\\[[0-9]+\\]"), "");
  if (message.find("--set") != std::string::npos || message.find("--config") != std::string::npos) return true;
  for (const auto& k : keys)
    if (message.find(k.path()) != std::string::npos ||
        (!k.table.empty() && message.find(k.table + " ") != std::string::npos))
      return true;
  for (const char* top : {"arm", "muscles", "controller", "scenario", "solver", "analysis", "design"})
    if (message.find(std::string(": ") + top + " = ") != std::string::npos) return true;
  return message.find("unknown key") != std::string::npos || message.find(" line ") != std::string::npos;
}

TEST(ConfigFuzz, EveryInputIsAValidConfigOrOneClearMessage) {
  test::ConfigInputGenerator gen(20261214);
  ASSERT_GT(gen.keys().size(), 90u) << "the documented keys were not found";
  std::map<std::string, std::map<std::string, int>> counts;  // kind -> outcome -> inputs
  int named_mutated_key = 0, refused_with_mutated_key = 0;
  for (int i = 0; i < kInputs; ++i) {
    const test::ConfigInput in = gen.next();
    const std::string where = ::testing::PrintToString(in.toml) + " --set " + ::testing::PrintToString(in.overrides);
    std::string outcome;
    try {
      const Config c = config_from_toml_string(in.toml, in.overrides);
      scenario::build_scenario(c.setup);  // the scenario is the model at the target: rank, annulus
      // An accepted configuration writes back to itself, and its JSON record holds only numbers.
      const Config back = config_from_toml_string(to_toml_string(c));
      EXPECT_EQ(to_json(back), to_json(c)) << "case " << i << ": " << where;
      outcome = "accepted";
    } catch (const InputError& e) {
      const std::string m = e.what();
      EXPECT_EQ(m.find('\n'), std::string::npos) << "case " << i << ": message of several lines: " << m;
      EXPECT_LE(m.size(), 600u) << "case " << i << ": message too long: " << m.substr(0, 600);
      EXPECT_TRUE(names_a_key(m, gen.keys())) << "case " << i << ": message names no key: " << m << "\n" << where;
      if (!in.mutated_keys.empty()) {
        ++refused_with_mutated_key;
        const std::string plain = std::regex_replace(m, std::regex("\\[[0-9]+\\]"), "");
        const bool named = std::any_of(in.mutated_keys.begin(), in.mutated_keys.end(),
                                       [&](const std::string& k) { return plain.find(k) != std::string::npos; });
        named_mutated_key += named;
        if (!named && std::getenv("MSKSTAB_FUZZ_VERBOSE")) std::printf("unnamed: %s | %s\n", m.c_str(), where.c_str());
      }
      outcome = "refused";
    } catch (const std::exception& e) {
      ADD_FAILURE() << "case " << i << ": " << typeid(e).name() << ": " << e.what() << "\n" << where;
      outcome = "other exception";
    }
    ++counts[in.kind][outcome];
  }
  for (const auto& [kind, by] : counts)
    for (const auto& [outcome, n] : by) std::printf("config fuzz: %-20s %-16s %5d\n", kind.c_str(), outcome.c_str(), n);
  std::printf("config fuzz: %d inputs; %d of %d refusals of a mutated key name that key\n", kInputs, named_mutated_key,
              refused_with_mutated_key);
  // Each kind reaches both outcomes where it can, so the generator is not only making syntax errors.
  EXPECT_GT(counts["override"]["accepted"], 100);
  EXPECT_GT(counts["override"]["refused"], 100);
  EXPECT_GT(counts["document"]["accepted"], 100);
}

}  // namespace
}  // namespace mskstab::io
