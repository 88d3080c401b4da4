#pragma once
// Every option named once (after Drake's Serialize(Archive*) with DRAKE_NVP). Each options struct
// lists its fields in one member template
//   template <class A> void describe(A& a) { a.number("m1", m1, {"kg", positive(), "link 1 mass"}); ... }
// and every use of the options walks that list with an archive: the TOML reader and writer and the
// JSON record (io/config_io), the documented default configuration (configs/paper.toml is its
// output, checked by a test) and the validation below, whose messages name the key, the value,
// the unit and the rule. Rules that tie fields together (lc1 <= L1, step <= delay) stay in each
// struct's validate().
//
// The archive interface (every method takes the key, a reference to the field and its Doc):
//   number(key, double&, doc)                  integer(key, Int&, doc)
//   boolean(key, bool&, doc)                   text(key, std::string&, doc)
//   choice(key, Enum&, doc)                    numbers(key, fixed-size vector&, doc)  (Vec2, Vec6, array)
//   optional_numbers(key, std::optional<V>&, doc)  optional_number(key, std::optional<double>&, doc)
//   range(key, Range&, doc)                    pair(key, std::array<int, 2>&, doc)
//   points(key, std::vector<Vec2>&, doc)
//   table(key, meaning, fn(archive&))          tables(key, std::vector<T>&, meaning, fn(archive&, T&))
#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "mskstab/enum_names.hpp"
#include "mskstab/error.hpp"
#include "mskstab/types.hpp"

namespace mskstab {

// The values a numeric field accepts, as data: [lo, hi] with open or closed ends; NaN never, and
// +-inf only where `infinite` says what it means.
struct Rule {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false, hi_open = false;
  std::string_view infinite;  // e.g. "no upper limit": +inf accepted and means this
  std::string_view note;      // appended to the message, e.g. "Kp positive definite"

  bool holds(double v) const {
    if (std::isnan(v)) return false;
    if (std::isinf(v)) return v > 0 && !infinite.empty();
    return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  }
  std::string text() const {
    std::string t;
    const bool has_lo = std::isfinite(lo), has_hi = std::isfinite(hi);
    if (has_lo && has_hi)
      t = fmt::format("in {}{}, {}{}", lo_open ? '(' : '[', lo, hi, hi_open ? ')' : ']');
    else if (has_lo)
      t = fmt::format("{} {}", lo_open ? ">" : ">=", lo);
    else if (has_hi)
      t = fmt::format("{} {}", hi_open ? "<" : "<=", hi);
    else
      t = "finite";
    if (!infinite.empty()) t += fmt::format(" (inf = {})", infinite);
    if (!note.empty()) t += fmt::format(" ({})", note);
    return t;
  }
  Rule with_note(std::string_view n) const {
    Rule r = *this;
    r.note = n;
    return r;
  }
  Rule or_infinite(std::string_view meaning) const {
    Rule r = *this;
    r.infinite = meaning;
    return r;
  }
};

inline Rule positive() { return {0.0, std::numeric_limits<double>::infinity(), true, false, {}, {}}; }
inline Rule non_negative() { return {0.0, std::numeric_limits<double>::infinity(), false, false, {}, {}}; }
inline Rule at_least(double lo) { return {lo, std::numeric_limits<double>::infinity(), false, false, {}, {}}; }
inline Rule closed(double lo, double hi) { return {lo, hi, false, false, {}, {}}; }
inline Rule open(double lo, double hi) { return {lo, hi, true, true, {}, {}}; }
inline Rule half_open(double lo, double hi) { return {lo, hi, false, true, {}, {}}; }    // [lo, hi)
inline Rule open_closed(double lo, double hi) { return {lo, hi, true, false, {}, {}}; }  // (lo, hi]
inline Rule finite() { return {}; }

// What a person needs to know about a field: its unit ("" for none), rule and meaning; for the
// reader whether one number may stand for every entry of a vector and whether the key is required;
// for the documented configuration an example of an optional field that is absent by default.
struct Doc {
  std::string_view unit;
  Rule rule;
  std::string_view meaning;
  bool scalar_sets_all = false;
  bool required = false;
  std::string_view example;

  Doc() = default;
  Doc(std::string_view unit_, Rule rule_, std::string_view meaning_) : unit(unit_), rule(rule_), meaning(meaning_) {}
  Doc& one_number_sets_all() {
    scalar_sets_all = true;
    return *this;
  }
  Doc& is_required() {
    required = true;
    return *this;
  }
  Doc& with_example(std::string_view e) {
    example = e;
    return *this;
  }
};

// "arm.m1", "controller.fbff.kp[2]".
inline std::string join_key(std::string_view prefix, std::string_view key) {
  return prefix.empty() ? std::string(key) : fmt::format("{}.{}", prefix, key);
}

// The section of a key, for messages: "Invalid arm: ...".
inline std::string_view section_of(std::string_view key) { return key.substr(0, key.find('.')); }

// Throws InputError naming the key, the value, the unit and the rule.
[[noreturn]] inline void rule_broken(std::string_view key, double value, const Doc& doc) {
  throw FieldError(std::string(key), fmt::format(" = {}{}{}; it must be {}.", value, doc.unit.empty() ? "" : " ",
                                                 doc.unit, doc.rule.text()));
}

// The validation archive: checks every numeric field against its rule. Keys are only put together
// for a message (it runs inside the tuner's loop).
class FieldValidator {
 public:
  explicit FieldValidator(std::string prefix = {}) : prefix_(std::move(prefix)) {}

  void number(std::string_view k, const double& v, const Doc& d) { check(k, -1, v, d); }
  template <class Int>
  void integer(std::string_view k, const Int& v, const Doc& d) {
    check(k, -1, static_cast<double>(v), d);
  }
  void boolean(std::string_view, const bool&, const Doc&) {}
  void text(std::string_view, const std::string&, const Doc&) {}
  template <class E>
  void choice(std::string_view, const E&, const Doc&) {}
  template <class V>
  void numbers(std::string_view k, const V& v, const Doc& d) {
    for (int i = 0; i < static_cast<int>(v.size()); ++i) check(k, i, v[i], d);
  }
  template <class V>
  void optional_numbers(std::string_view k, const std::optional<V>& v, const Doc& d) {
    if (v) numbers(k, *v, d);
  }
  void optional_number(std::string_view k, const std::optional<double>& v, const Doc& d) {
    if (v) number(k, *v, d);
  }
  void range(std::string_view k, const Range& r, const Doc& d) {
    const double lo = r.min, hi = r.max;
    if (d.rule.holds(lo) && d.rule.holds(hi) && lo < hi) return;
    const std::string key = join_key(prefix_, k);
    throw FieldError(key, fmt::format(" = [{}, {}]{}{}; both ends must be {} and min < max.", lo, hi,
                                      d.unit.empty() ? "" : " ", d.unit, d.rule.text()));
  }
  void pair(std::string_view k, const std::array<int, 2>& v, const Doc& d) {
    check(k, 0, v[0], d);
    check(k, 1, v[1], d);
  }
  template <class P>
  void points(std::string_view k, const std::vector<P>& v, const Doc& d) {
    for (std::size_t i = 0; i < v.size(); ++i)
      for (int j = 0; j < 2; ++j)
        if (!d.rule.holds(v[i][j]))
          rule_broken(fmt::format("{}[{}][{}]", join_key(prefix_, k), i + 1, j + 1), v[i][j], d);
  }
  template <class F>
  void table(std::string_view k, std::string_view, F&& describe) {
    FieldValidator sub(join_key(prefix_, k));
    describe(sub);
  }
  template <class T, class F>
  void tables(std::string_view k, std::vector<T>& list, std::string_view, F&& describe) {
    for (std::size_t i = 0; i < list.size(); ++i) {
      FieldValidator sub(fmt::format("{}[{}]", join_key(prefix_, k), i + 1));
      describe(sub, list[i]);
    }
  }

 private:
  // index >= 0: the entry index of a vector (printed 1-based).
  void check(std::string_view k, int index, double v, const Doc& d) const {
    if (d.rule.holds(v)) return;
    const std::string key = join_key(prefix_, k);
    rule_broken(index < 0 ? key : fmt::format("{}[{}]", key, index + 1), v, d);
  }
  std::string prefix_;
};

// Checks every field of `options` (a struct with describe(), which the validator only reads); a
// FieldError names the field as `options` has it (the caller adds its own prefix, see within()).
template <class Options, class... Args>
void validate_fields(const Options& options, Args&&... args) {
  FieldValidator v;
  const_cast<Options&>(options).describe(v, std::forward<Args>(args)...);
}

}  // namespace mskstab
