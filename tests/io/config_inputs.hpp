#pragma once
// Seeded generator of hostile configuration input: TOML documents and `--set` overrides built from
// the documented configuration (every key, with its example value, including the optional keys and
// the arrays of tables), with values mutated into wrong types, non-finite numbers, values at and
// beyond every range, integers that overflow, truncated and corrupted text, deep nesting and
// malformed overrides. The same input comes from the same seed, so that a failure is reproducible
// by its case number.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "mskstab/io/config.hpp"

namespace mskstab::test {

// One documented key: its table ("" for the top), whether that table is an array of tables
// ([[design.scenarios]]), its name and its documented example value as TOML text.
struct ConfigKey {
  std::string table;
  bool array_of_tables = false;
  std::string name;
  std::string example;
  std::string path() const { return table.empty() ? name : table + "." + name; }
};

// The keys of the documented configuration (mskstab config), commented optional ones included.
inline std::vector<ConfigKey> documented_keys() {
  std::vector<ConfigKey> keys;
  std::istringstream in(io::documented_toml(io::paper_config()));
  std::string line, table;
  bool array = false;
  while (std::getline(in, line)) {
    std::size_t p = line.find_first_not_of("# ");
    if (p == std::string::npos) continue;
    const std::string body = line.substr(p);
    if (body.rfind("[[", 0) == 0) {
      table = body.substr(2, body.find("]]") - 2);
      array = true;
      continue;
    }
    if (body[0] == '[') {
      table = body.substr(1, body.find(']') - 1);
      array = false;
      continue;
    }
    const std::size_t eq = body.find(" = ");
    if (eq == std::string::npos || body.find_first_of(" #") < eq) continue;  // prose in a comment
    std::string value = body.substr(eq + 3);
    // The value ends where its comment begins: "  # " after the last closing bracket or quote.
    const std::size_t comment = value.find("  #");
    if (comment != std::string::npos) value = value.substr(0, comment);
    while (!value.empty() && value.back() == ' ') value.pop_back();
    keys.push_back({table, array, body.substr(0, eq), value});
  }
  return keys;
}

// What one generated input is.
struct ConfigInput {
  std::string toml;                       // the file's text
  std::vector<std::string> overrides;     // --set key=value, in order
  std::vector<std::string> mutated_keys;  // the keys whose values were mutated
  std::string kind;                       // which mutation, for the counts
};

class ConfigInputGenerator {
 public:
  explicit ConfigInputGenerator(unsigned seed) : rng_(seed), keys_(documented_keys()) {}
  const std::vector<ConfigKey>& keys() const { return keys_; }

  // A value for `k`: its example, a variation in range, or a hostile value of some kind.
  std::string value(const ConfigKey& k) {
    static const std::vector<std::string> hostile = {"0",
                                                     "-0.0",
                                                     "-1",
                                                     "1",
                                                     "2",
                                                     "1e-300",
                                                     "1e300",
                                                     "nan",
                                                     "inf",
                                                     "-inf",
                                                     "+inf",
                                                     "-nan",
                                                     "4294967298",
                                                     "9223372036854775807",
                                                     "-9223372036854775808",
                                                     "99999999999999999999",
                                                     "4.9",
                                                     "1e10",
                                                     "1e-19",
                                                     "0.5",
                                                     "\"abc\"",
                                                     "\"\"",
                                                     "true",
                                                     "false",
                                                     "[]",
                                                     "[1]",
                                                     "[1, 2, 3]",
                                                     "[\"a\", \"b\"]",
                                                     "{ a = 1 }",
                                                     "1979-05-27T07:32:00Z",
                                                     "07:32:00",
                                                     "[[1, 2], [3, 4]]",
                                                     "[nan, 1]",
                                                     "[inf, inf]",
                                                     "[1e10, 24]",
                                                     "[4.9, 2.9]",
                                                     "[0, 0]",
                                                     "[-1, 1]",
                                                     "[5, 1]",
                                                     "[1, -1]",
                                                     "[0.3, 0.1]",
                                                     "[1e300, 1e300]",
                                                     "\"rk4 \"",
                                                     "\"RK4\"",
                                                     "\"GN_NOPE\"",
                                                     "\"default\"",
                                                     "\"custom\"",
                                                     "\"paper-printed\"",
                                                     "\"\\u00e9\"",
                                                     "0x10",
                                                     "1_000"};
    switch (pick(6)) {
      case 0:
        return k.example;
      case 1:
        return scaled(k.example);
      case 2:
        return element_mutated(k.example);
      default:
        return hostile[pick(hostile.size())];
    }
  }

  ConfigInput next() {
    ConfigInput in;
    const int kind = static_cast<int>(pick(10));
    if (kind <= 3) {  // 1-3 overrides on the default file
      in.kind = "override";
      const int n = 1 + static_cast<int>(pick(3));
      for (int i = 0; i < n; ++i) {
        const ConfigKey& k = key();
        if (k.array_of_tables) continue;  // arrays of tables have no --set form
        const std::string v = value(k);
        in.overrides.push_back(k.path() + "=" + v);
        if (v != k.example) in.mutated_keys.push_back(k.path());
      }
    } else if (kind <= 6) {  // a document of a few keys, some mutated
      in.kind = "document";
      in.toml = document(&in.mutated_keys);
    } else if (kind == 7) {  // a corrupted document: truncated, or bytes replaced
      in.kind = "corrupted";
      in.toml = document(nullptr);
      if (!in.toml.empty()) {
        if (pick(2))
          in.toml.resize(pick(in.toml.size()));
        else
          for (int i = 0; i < 4; ++i) in.toml[pick(in.toml.size())] = static_cast<char>(pick(256));
      }
    } else if (kind == 8) {  // structure: deep nesting, long strings, unknown and misspelt keys
      in.kind = "structure";
      static const std::vector<std::string> shapes = {"a = " + std::string(5000, '[') + std::string(5000, ']') + "\n",
                                                      "[" + std::string(3000, 'a') + "]\n",
                                                      "[scenario]\nbranch = \"" + std::string(20000, 'x') + "\"\n",
                                                      "[arm]\nm1 = 1.0\nm1 = 2.0\n",
                                                      "[arm]\n[arm]\n",
                                                      "arm = 1\n",
                                                      "[arm.m1]\nx = 1\n",
                                                      "[controller]\nfbff = 3\n",
                                                      "[[arm]]\nm1 = 1\n",
                                                      "[[design.scenarios]]\n",
                                                      "[[design.scenarios]]\nx0 = [0.2, 0.4]\nfoo = 1\n",
                                                      "[[muscles.custom]]\norigin = [0, 0]\n",
                                                      "[design]\nscenario = 5\n",
                                                      "[force_design]\ntargets = [[0.9, 0.1]]\n",
                                                      "[force_design]\ntargets = []\n",
                                                      "[force_design]\ntargets = [[-0.2, 0.2], [nan, 0.2]]\n",
                                                      "[muscles]\narrangement = \"custom\"\n",
                                                      "\xef\xbb\xbf[arm]\nm1 = 1.68\n",
                                                      std::string("[arm]\nm1 = 1.68\0\n", 16),
                                                      "[arm]\r\nm1 = 1.68\r\n",
                                                      "[scenario]\nbranch = \"up\\ndown\"\n",
                                                      "[arnm]\nm1 = 1\n",
                                                      "[arm]\nM1 = 1\n"};
      in.toml = shapes[pick(shapes.size())];
    } else {  // malformed overrides
      in.kind = "malformed override";
      static const std::vector<std::string> bad = {"x",          "=1",          "arm.m1",         "arm.m1=",
                                                   "arm..m1=1",  "arm.m1=1=2",  "arm=1",          "arm.m1.x=1",
                                                   "[arm]=1",    ".m1=1",       "arm.=1",         " arm.m1 = 2 ",
                                                   "arm.m1=[1,", "arm.m1=\"",   "arm.m1=1 2",     "design.scenarios=1",
                                                   "=",          "a.b.c.d.e=1", "muscles.h=1e400"};
      in.overrides.push_back(bad[pick(bad.size())]);
    }
    return in;
  }

 private:
  std::size_t pick(std::size_t n) { return std::uniform_int_distribution<std::size_t>(0, n - 1)(rng_); }
  const ConfigKey& key() { return keys_[pick(keys_.size())]; }

  // The example times 10^k (k in -8..8), or negated, when it is one number; else the example.
  std::string scaled(const std::string& example) {
    char* end = nullptr;
    const double v = std::strtod(example.c_str(), &end);
    if (end == example.c_str() || *end) return example;
    const double f = std::pow(10.0, static_cast<double>(pick(17)) - 8) * (pick(4) == 0 ? -1 : 1);
    std::ostringstream os;
    os.precision(17);
    os << v * f;
    std::string s = os.str();
    if (s.find_first_of(".e") == std::string::npos && s.find("inf") == std::string::npos) s += ".0";
    return s;
  }

  // An array example with one element replaced or removed, or one added.
  std::string element_mutated(const std::string& example) {
    if (example.size() < 2 || example.front() != '[' || example[1] == '[') return scaled(example);
    std::vector<std::string> items;
    std::string body = example.substr(1, example.size() - 2), item;
    std::istringstream in(body);
    while (std::getline(in, item, ',')) items.push_back(item);
    static const std::vector<std::string> element = {"nan", "inf", "-1", "0", "1e300", "\"x\"", "true", "[]"};
    switch (pick(3)) {
      case 0:
        items[pick(items.size())] = element[pick(element.size())];
        break;
      case 1:
        items.pop_back();
        break;
      default:
        items.push_back(items.back());
        break;
    }
    std::string out = "[";
    for (std::size_t i = 0; i < items.size(); ++i) out += (i ? "," : "") + items[i];
    return out + "]";
  }

  // A document of 1-6 keys, grouped by table (one header each).
  std::string document(std::vector<std::string>* mutated) {
    std::map<std::pair<std::string, bool>, std::string> tables;
    const int n = 1 + static_cast<int>(pick(6));
    std::set<std::string> used;
    for (int i = 0; i < n; ++i) {
      const ConfigKey& k = key();
      if (!used.insert(k.path()).second) continue;  // a key twice is a syntax error, made elsewhere
      const std::string v = value(k);
      if (mutated && v != k.example) mutated->push_back(k.path());
      tables[{k.table, k.array_of_tables}] += k.name + " = " + v + "\n";
    }
    std::string text;
    for (const auto& [t, body] : tables)
      text += (t.second ? "[[" + t.first + "]]\n" : t.first.empty() ? "" : "[" + t.first + "]\n") + body;
    return text;
  }

  std::mt19937 rng_;
  std::vector<ConfigKey> keys_;
};

}  // namespace mskstab::test
