#include "mskstab/io/config.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <numbers>
#include <set>
#include <sstream>
#include <utility>

#include <fmt/ranges.h>
#include <toml++/toml.h>
#include <nlohmann/json.hpp>

#include "mskstab/error.hpp"
#include "mskstab/io/mjcf.hpp"

namespace mskstab::io {

namespace {

// A value as the message shows it: on one line, numbers in their shortest exact form (4.9, 1e-19,
// nan), strings quoted and cut, arrays up to 8 elements.
std::string describe(const toml::node& n) {
  if (const auto* v = n.as_string()) return '"' + printable(v->get()) + '"';
  if (const auto* v = n.as_floating_point()) return fmt::format("{}", v->get());
  if (const auto* v = n.as_integer()) return fmt::format("{}", v->get());
  if (const auto* v = n.as_boolean()) return v->get() ? "true" : "false";
  if (n.is_table()) return "a table";
  if (const auto* a = n.as_array()) {
    if (a->is_array_of_tables())
      return fmt::format("an array of {} table{} ([[...]])", a->size(), a->size() == 1 ? "" : "s");
    std::string out = "[";
    for (std::size_t i = 0; i < a->size() && i < 8; ++i) out += (i ? ", " : "") + describe(*a->get(i));
    return out + (a->size() > 8 ? ", ...]" : "]");
  }
  std::ostringstream os;  // dates and times
  n.visit([&](auto&& v) { os << v; });
  return printable(os.str());
}

std::string unit_note(const Doc& d) { return d.unit.empty() ? std::string() : fmt::format(" ({})", d.unit); }

bool is_number(const toml::node& n) { return n.is_floating_point() || n.is_integer(); }

// ---- reading -----------------------------------------------------------------------------------

// The Levenshtein distance of two keys (insertions, deletions and substitutions).
std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

// What an unknown key's message adds: the key it most likely meant, and where the keys are listed.
std::string did_you_mean(const std::string& key) {
  const std::string s = suggest_key(key);
  return s.empty() ? "the keys are listed in docs/configuration.md and configs/paper.toml."
                   : fmt::format("did you mean {}? The keys are listed in docs/configuration.md.", s);
}

// Reads one TOML table through a description, remembering which keys were used (an unknown key is
// an error) and which were present (for defaults that follow other fields).
class TomlReader {
 public:
  TomlReader(const toml::table& t, std::string prefix, std::set<std::string>& present)
      : t_(t), prefix_(std::move(prefix)), present_(present) {}

  void number(std::string_view k, double& out, const Doc& d) {
    if (const toml::node* n = find(k, d)) out = as_number(*n, key(k), d);
  }
  void optional_number(std::string_view k, std::optional<double>& out, const Doc& d) {
    if (const toml::node* n = find(k, d)) out = as_number(*n, key(k), d);
  }
  template <class Int>
  void integer(std::string_view k, Int& out, const Doc& d) {
    const toml::node* n = find(k, d);
    if (!n) return;
    const std::optional<int64_t> v = n->is_integer() ? n->value<int64_t>() : std::nullopt;
    if (!v)
      throw InputError(fmt::format("Invalid configuration: {} = {}; it must be a whole number {}.", key(k),
                                   describe(*n), d.rule.text()));
    if (!std::in_range<Int>(*v) || !d.rule.holds(static_cast<double>(*v)))
      throw InputError(fmt::format("Invalid {}: {} = {}; it must be a whole number {}.", section_of(key(k)), key(k), *v,
                                   d.rule.text()));
    out = static_cast<Int>(*v);
  }
  void boolean(std::string_view k, bool& out, const Doc& d) {
    if (const toml::node* n = find(k, d)) {
      if (!n->is_boolean())
        throw InputError(
            fmt::format("Invalid configuration: {} = {}; it must be true or false.", key(k), describe(*n)));
      out = *n->value<bool>();
    }
  }
  void text(std::string_view k, std::string& out, const Doc& d) {
    if (const toml::node* n = find(k, d)) out = as_string(*n, key(k));
  }
  template <class E>
  void choice(std::string_view k, E& out, const Doc& d) {
    if (const toml::node* n = find(k, d)) out = parse_enum<E>(as_string(*n, key(k)), key(k));
  }
  template <class V>
  void numbers(std::string_view k, V& out, const Doc& d) {
    if (const toml::node* n = find(k, d)) read_numbers(*n, key(k), out, d);
  }
  template <class V>
  void optional_numbers(std::string_view k, std::optional<V>& out, const Doc& d) {
    if (const toml::node* n = find(k, d)) {
      V v{};
      read_numbers(*n, key(k), v, d);
      out = v;
    }
  }
  void range(std::string_view k, Range& r, const Doc& d) {
    if (const toml::node* n = find(k, d)) {
      std::array<double, 2> v{};
      read_numbers(*n, key(k), v, d);
      r = {v[0], v[1]};
    }
  }
  void pair(std::string_view k, std::array<int, 2>& out, const Doc& d) {
    const toml::node* n = find(k, d);
    if (!n) return;
    const toml::array* arr = n->as_array();
    if (!arr || arr->size() != 2 || !arr->get(0)->is_integer() || !arr->get(1)->is_integer())
      throw InputError(
          fmt::format("Invalid configuration: {} = {}; it must be an array of 2 whole numbers.", key(k), describe(*n)));
    for (int i = 0; i < 2; ++i) {
      const int64_t v = *arr->get(i)->value<int64_t>();
      if (!std::in_range<int>(v) || !d.rule.holds(static_cast<double>(v)))
        throw InputError(fmt::format("Invalid {}: {}[{}] = {}; it must be a whole number {}.", section_of(key(k)),
                                     key(k), i + 1, v, d.rule.text()));
      out[i] = static_cast<int>(v);
    }
  }
  template <class P>
  void points(std::string_view k, std::vector<P>& out, const Doc& d) {
    const toml::node* n = find(k, d);
    if (!n) return;
    const toml::array* arr = n->as_array();
    if (!arr)
      throw InputError(fmt::format("Invalid configuration: {} = {}; it must be an array of [x, y] pairs{}.", key(k),
                                   describe(*n), unit_note(d)));
    out.clear();
    for (std::size_t i = 0; i < arr->size(); ++i) {
      P p{};
      read_numbers(*arr->get(i), fmt::format("{}[{}]", key(k), i + 1), p, d);
      out.push_back(p);
    }
  }
  template <class F>
  void table(std::string_view k, std::string_view, F&& describe_fn) {
    const toml::node* n = find(k, Doc{});
    if (!n) return;
    if (!n->is_table())
      throw InputError(fmt::format("Invalid configuration: {} = {}; it must be a table.", key(k), describe(*n)));
    TomlReader sub(*n->as_table(), key(k), present_);
    describe_fn(sub);
    sub.finish();
  }
  template <class T, class F>
  void tables(std::string_view k, std::vector<T>& list, std::string_view, F&& describe_fn) {
    const toml::node* n = find(k, Doc{});
    if (!n) return;
    const toml::array* arr = n->as_array();
    if (!arr || (!arr->empty() && !arr->is_array_of_tables()))  // [] is an empty list
      throw InputError(
          fmt::format("Invalid configuration: {} = {}; it must be [[{}]] tables.", key(k), describe(*n), key(k)));
    list.clear();
    for (std::size_t i = 0; i < arr->size(); ++i) {
      T element{};
      TomlReader sub(*arr->get(i)->as_table(), fmt::format("{}[{}]", key(k), i + 1), present_);
      describe_fn(sub, element);
      sub.finish();
      list.push_back(element);
    }
  }

  void finish() const {
    for (auto&& [k, v] : t_) {
      const std::string name(k.str());
      if (!used_.count(name))
        throw InputError(fmt::format("Invalid configuration: unknown key {} (= {}); {}", printable(key(name), 80),
                                     describe(v), did_you_mean(key(name))));
    }
  }

 private:
  std::string key(std::string_view k) const { return join_key(prefix_, k); }

  const toml::node* find(std::string_view k, const Doc& d) {
    used_.insert(std::string(k));
    const toml::node* n = t_.get(k);
    if (n)
      present_.insert(key(k));
    else if (d.required) {
      // A required key that is missing is often one given with a slip (lenght for length): say so.
      std::string slip;
      for (auto&& [given, v] : t_)
        if (given.str() != k && edit_distance(given.str(), k) <= 2) slip = std::string(given.str());
      throw InputError(fmt::format(
          "Invalid configuration: {} is missing; it is required ({}){}.", key(k), d.meaning,
          slip.empty() ? std::string()
                       : fmt::format("; the table has {}: did you mean {}?", printable(key(slip), 80), key(k))));
    }
    return n;
  }
  static double as_number(const toml::node& n, const std::string& key, const Doc& d) {
    if (is_number(n)) return *n.value<double>();
    throw InputError(
        fmt::format("Invalid configuration: {} = {}; it must be a number{}.", key, describe(n), unit_note(d)));
  }
  static std::string as_string(const toml::node& n, const std::string& key) {
    if (n.is_string()) return *n.value<std::string>();
    throw InputError(fmt::format("Invalid configuration: {} = {}; it must be a string.", key, describe(n)));
  }
  template <class V>
  static void read_numbers(const toml::node& n, const std::string& key, V& out, const Doc& d) {
    if constexpr (std::is_same_v<V, std::vector<double>>) {  // as many numbers as the array has
      const toml::array* a = n.as_array();
      if (!a)
        throw InputError(fmt::format("Invalid configuration: {} = {}; it must be an array of numbers{}.", key,
                                     describe(n), unit_note(d)));
      out.resize(a->size());
    }
    const std::size_t N = static_cast<std::size_t>(out.size());
    if (d.scalar_sets_all && is_number(n)) {
      for (std::size_t i = 0; i < N; ++i) out[i] = *n.value<double>();
      return;
    }
    const toml::array* a = n.as_array();
    if (!a || a->size() != N)
      throw InputError(fmt::format("Invalid configuration: {} = {}; it must be an array of {} numbers{}{}.", key,
                                   describe(n), N, unit_note(d), d.scalar_sets_all ? " or one number" : ""));
    for (std::size_t i = 0; i < N; ++i) {
      const toml::node& e = *a->get(i);
      if (!is_number(e))
        throw InputError(fmt::format("Invalid configuration: {}[{}] = {}; it must be a number{}.", key, i + 1,
                                     describe(e), unit_note(d)));
      out[i] = *e.value<double>();
    }
  }

  const toml::table& t_;
  std::string prefix_;
  std::set<std::string>& present_;
  std::set<std::string> used_;
};

// ---- writing -----------------------------------------------------------------------------------

// +inf where the rule gives it a meaning ("no upper limit") is written by leaving the key out.
bool means_absent(double v, const Doc& d) { return std::isinf(v) && v > 0 && !d.rule.infinite.empty(); }
nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

// Writes every field into a TOML table; an infinite "no limit" is left out (absent means that limit).
class TomlWriter {
 public:
  explicit TomlWriter(toml::table& t) : t_(t) {}
  void number(std::string_view k, const double& v, const Doc& d) {
    if (!means_absent(v, d)) t_.insert(k, v);  // a NaN is written as nan (and refused when read back)
  }
  void optional_number(std::string_view k, const std::optional<double>& v, const Doc& d) {
    if (v) number(k, *v, d);
  }
  template <class Int>
  void integer(std::string_view k, const Int& v, const Doc&) {
    t_.insert(k, static_cast<int64_t>(v));
  }
  void boolean(std::string_view k, const bool& v, const Doc&) { t_.insert(k, v); }
  void text(std::string_view k, const std::string& v, const Doc&) { t_.insert(k, v); }
  template <class E>
  void choice(std::string_view k, const E& v, const Doc&) {
    t_.insert(k, mskstab::to_string(v));
  }
  template <class V>
  void numbers(std::string_view k, const V& v, const Doc&) {
    t_.insert(k, array(v));
  }
  template <class V>
  void optional_numbers(std::string_view k, const std::optional<V>& v, const Doc&) {
    if (v) t_.insert(k, array(*v));
  }
  void range(std::string_view k, const Range& r, const Doc&) { t_.insert(k, toml::array{r.min, r.max}); }
  void pair(std::string_view k, const std::array<int, 2>& v, const Doc&) { t_.insert(k, toml::array{v[0], v[1]}); }
  template <class P>
  void points(std::string_view k, const std::vector<P>& v, const Doc&) {
    if (v.empty()) return;
    toml::array list;
    for (const P& p : v) list.push_back(array(p));
    t_.insert(k, list);
  }
  template <class F>
  void table(std::string_view k, std::string_view, F&& describe_fn) {
    toml::table sub;
    TomlWriter w(sub);
    describe_fn(w);
    t_.insert(k, sub);
  }
  template <class T, class F>
  void tables(std::string_view k, std::vector<T>& list, std::string_view, F&& describe_fn) {
    if (list.empty()) return;
    toml::array out;
    for (T& e : list) {
      toml::table sub;
      TomlWriter w(sub);
      describe_fn(w, e);
      out.push_back(sub);
    }
    t_.insert(k, out);
  }

 private:
  template <class V>
  static toml::array array(const V& v) {
    toml::array a;
    for (int i = 0; i < static_cast<int>(v.size()); ++i) a.push_back(static_cast<double>(v[i]));
    return a;
  }
  toml::table& t_;
};

// The same into JSON, for the record written next to every result.
class JsonWriter {
 public:
  explicit JsonWriter(nlohmann::json& j) : j_(j) { j_ = nlohmann::json::object(); }
  void number(std::string_view k, const double& v, const Doc& d) {
    if (!means_absent(v, d)) j_[std::string(k)] = number_or_null(v);
  }
  void optional_number(std::string_view k, const std::optional<double>& v, const Doc& d) {
    if (v) number(k, *v, d);
  }
  template <class Int>
  void integer(std::string_view k, const Int& v, const Doc&) {
    j_[std::string(k)] = static_cast<int64_t>(v);
  }
  void boolean(std::string_view k, const bool& v, const Doc&) { j_[std::string(k)] = v; }
  void text(std::string_view k, const std::string& v, const Doc&) { j_[std::string(k)] = v; }
  template <class E>
  void choice(std::string_view k, const E& v, const Doc&) {
    j_[std::string(k)] = mskstab::to_string(v);
  }
  template <class V>
  void numbers(std::string_view k, const V& v, const Doc&) {
    j_[std::string(k)] = array(v);
  }
  template <class V>
  void optional_numbers(std::string_view k, const std::optional<V>& v, const Doc&) {
    if (v) j_[std::string(k)] = array(*v);
  }
  void range(std::string_view k, const Range& r, const Doc&) { j_[std::string(k)] = {r.min, r.max}; }
  void pair(std::string_view k, const std::array<int, 2>& v, const Doc&) { j_[std::string(k)] = {v[0], v[1]}; }
  template <class P>
  void points(std::string_view k, const std::vector<P>& v, const Doc&) {
    if (v.empty()) return;
    nlohmann::json list = nlohmann::json::array();
    for (const P& p : v) list.push_back(array(p));
    j_[std::string(k)] = list;
  }
  template <class F>
  void table(std::string_view k, std::string_view, F&& describe_fn) {
    nlohmann::json sub;
    JsonWriter w(sub);
    describe_fn(w);
    j_[std::string(k)] = sub;
  }
  template <class T, class F>
  void tables(std::string_view k, std::vector<T>& list, std::string_view, F&& describe_fn) {
    if (list.empty()) return;
    nlohmann::json out = nlohmann::json::array();
    for (T& e : list) {
      nlohmann::json sub;
      JsonWriter w(sub);
      describe_fn(w, e);
      out.push_back(sub);
    }
    j_[std::string(k)] = out;
  }

 private:
  template <class V>
  static nlohmann::json array(const V& v) {
    nlohmann::json a = nlohmann::json::array();
    for (int i = 0; i < static_cast<int>(v.size()); ++i) a.push_back(static_cast<double>(v[i]));
    return a;
  }
  nlohmann::json& j_;
};

// ---- the documented configuration -----------------------------------------------------------------

// Numbers and strings as a person writes them in TOML: the shortest representation that reads
// back to the same double, always with a decimal point or an exponent for floats.
std::string toml_double(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  std::string t = fmt::format("{}", v);
  if (t.find_first_of(".eEn") == std::string::npos) t += ".0";
  return t;
}
std::string toml_string(const std::string& v) {
  std::string t = "\"";
  for (char c : v) {
    if (c == '"' || c == '\\') t += '\\';
    t += c;
  }
  return t + "\"";
}
template <class V>
std::string toml_numbers(const V& v) {
  std::string t = "[";
  for (int i = 0; i < static_cast<int>(v.size()); ++i) t += (i ? ", " : "") + toml_double(static_cast<double>(v[i]));
  return t + "]";
}

// Lists every section and field of a configuration in order, with its value and description: the
// one walk behind the documented TOML (configs/paper.toml), the Markdown reference
// (docs/configuration.md) and the keys an unknown key is compared with. Fields absent by default
// carry their description's example; the element of an empty array of tables is listed as a
// commented example.
struct DocLine {
  bool header = false;  // a [section] or [[section]] line
  bool array = false;   // header: [[...]]
  std::string key;      // the whole dotted key: "controller.delay", "arm.links"
  std::string value;    // field: as TOML (an absent field: its example)
  std::string unit, rule, meaning;
  bool commented = false;  // inside a commented example
  bool absent = false, required = false;
};

class DocLister {
 public:
  DocLister(std::vector<DocLine>& out, std::string path, bool commented = false)
      : out_(out), path_(std::move(path)), commented_(commented) {}

  void number(std::string_view k, const double& v, const Doc& d) {
    if (std::isfinite(v))
      line(k, toml_double(v), d, false);
    else
      line(k, std::string(d.example), d, true);
  }
  void optional_number(std::string_view k, const std::optional<double>& v, const Doc& d) {
    if (v)
      number(k, *v, d);
    else
      line(k, std::string(d.example), d, true);
  }
  template <class Int>
  void integer(std::string_view k, const Int& v, const Doc& d) {
    line(k, fmt::format("{}", v), d, false);
  }
  void boolean(std::string_view k, const bool& v, const Doc& d) { line(k, v ? "true" : "false", d, false); }
  void text(std::string_view k, const std::string& v, const Doc& d) { line(k, toml_string(v), d, false); }
  template <class E>
  void choice(std::string_view k, const E& v, const Doc& d) {
    line(k, toml_string(mskstab::to_string(v)), d, false);
  }
  template <class V>
  void numbers(std::string_view k, const V& v, const Doc& d) {
    line(k, toml_numbers(v), d, false);
  }
  template <class V>
  void optional_numbers(std::string_view k, const std::optional<V>& v, const Doc& d) {
    if (v)
      numbers(k, *v, d);
    else
      line(k, std::string(d.example), d, true);
  }
  void range(std::string_view k, const Range& r, const Doc& d) {
    line(k, toml_numbers(std::array<double, 2>{r.min, r.max}), d, false);
  }
  void pair(std::string_view k, const std::array<int, 2>& v, const Doc& d) {
    line(k, fmt::format("[{}, {}]", v[0], v[1]), d, false);
  }
  template <class P>
  void points(std::string_view k, const std::vector<P>& v, const Doc& d) {
    if (v.empty()) return line(k, std::string(d.example), d, true);
    std::string list = "[";
    for (std::size_t i = 0; i < v.size(); ++i) list += (i ? ", " : "") + toml_numbers(v[i]);
    line(k, list + "]", d, false);
  }
  template <class F>
  void table(std::string_view k, std::string_view meaning, F&& describe_fn) {
    const std::string path = join_key(path_, k);
    header(path, false, meaning, commented_);
    DocLister sub(out_, path, commented_);
    describe_fn(sub);
  }
  template <class T, class F>
  void tables(std::string_view k, std::vector<T>& list, std::string_view meaning, F&& describe_fn) {
    const std::string path = join_key(path_, k);
    if (list.empty()) {  // the keys of one element, as a commented example
      header(path, true, meaning, true);
      T element{};
      DocLister sub(out_, path, true);
      describe_fn(sub, element);
      return;
    }
    for (T& e : list) {
      header(path, true, meaning, commented_);
      DocLister sub(out_, path, commented_);
      describe_fn(sub, e);
    }
  }

 private:
  void header(const std::string& path, bool array, std::string_view meaning, bool commented) {
    DocLine h;
    h.header = true;
    h.array = array;
    h.key = path;
    h.meaning = meaning;
    h.commented = commented;
    out_.push_back(std::move(h));
  }
  void line(std::string_view k, const std::string& value, const Doc& d, bool absent) {
    MSKSTAB_DEMAND(!absent || !value.empty());  // an optional field's description gives an example
    DocLine l;
    l.key = join_key(path_, k);
    l.value = value;
    l.unit = d.unit;
    const std::string rule = d.rule.text();
    if (rule != "finite" || std::isfinite(d.rule.lo) || std::isfinite(d.rule.hi)) l.rule = rule;
    l.meaning = d.meaning;
    l.commented = commented_;
    l.absent = absent;
    l.required = d.required;
    out_.push_back(std::move(l));
  }
  std::vector<DocLine>& out_;
  std::string path_;
  bool commented_;
};

std::vector<DocLine> doc_lines(const Config& config) {
  std::vector<DocLine> lines;
  DocLister w(lines, "");
  const_cast<Config&>(config).describe(w);
  return lines;
}

// The last part of a dotted key: "kp" of "controller.fbff.kp".
std::string_view last_part(std::string_view key) { return key.substr(key.rfind('.') + 1); }

// ---- nesting ------------------------------------------------------------------------------------

// Finds the first place where TOML text nests a node deeper than kMaxNesting: a node's depth is the
// number of keys and array elements on its path from the root ([a.b] then c = [[1]]: c is at 3,
// its innermost 1 at 5; an element of [[a]] is one deeper than a). Not a parser: it only has to
// find that depth for text the parser would accept (anything else the parser refuses), and it
// ends on any input, moving forward at every step. Its recursion is bounded by kMaxNesting: a
// level is checked before it is entered.
class NestingScan {
 public:
  NestingScan(std::string_view s, int base) : s_(s), base_(base) {}
  // The line of the first node deeper than kMaxNesting; 0 when there is none.
  int run() {
    try {
      int table = base_;  // depth of the current [table]
      while (i_ < s_.size()) {
        skip_blank(true);
        if (i_ >= s_.size()) break;
        if (s_[i_] == '[') {  // [table] or [[array of tables]]
          ++i_;
          const bool array = at(i_, '[');
          if (array) ++i_;
          table = key(base_, ']') + base_;
          if (array) check(++table);  // the element of the array
        } else if (const int parts = key(table, '='); at(i_, '=')) {
          ++i_;
          value(table + parts);
        }
        skip_line();
      }
    } catch (const TooDeep&) { return line_; }
    return 0;
  }

 private:
  struct TooDeep {};
  void check(int depth) const {
    if (depth > kMaxNesting) throw TooDeep{};
  }
  bool at(std::size_t k, char c) const { return k < s_.size() && s_[k] == c; }
  void skip_blank(bool newlines) {
    while (i_ < s_.size()) {
      const char c = s_[i_];
      if (c == ' ' || c == '\t' || c == '\r') {
        ++i_;
      } else if (newlines && c == '\n') {
        ++i_;
        ++line_;
      } else if (newlines && c == '#') {
        while (i_ < s_.size() && s_[i_] != '\n') ++i_;
      } else {
        return;
      }
    }
  }
  void skip_line() {
    while (i_ < s_.size() && s_[i_] != '\n') ++i_;
    if (i_ < s_.size()) {
      ++i_;
      ++line_;
    }
  }
  // At a quote: past the string (basic or literal, on one line or multi-line).
  void skip_string() {
    const char q = s_[i_];
    const std::size_t step = q == '"' ? 2 : 1;  // an escape in a basic string skips the next character
    if (at(i_ + 1, q) && at(i_ + 2, q)) {       // a multi-line string, which may end in up to 5 quotes
      i_ += 3;
      while (i_ < s_.size() && !(s_[i_] == q && at(i_ + 1, q) && at(i_ + 2, q))) {
        if (s_[i_] == '\n') ++line_;
        i_ += s_[i_] == '\\' ? step : 1;
      }
      i_ += 3;
      for (int k = 0; k < 2 && at(i_, q); ++k) ++i_;
    } else {
      ++i_;
      while (i_ < s_.size() && s_[i_] != q && s_[i_] != '\n') i_ += s_[i_] == '\\' ? step : 1;
      if (at(i_, q)) ++i_;
    }
    i_ = std::min(i_, s_.size());
  }
  // A dotted key up to `end` ('=' or ']'), whose parts lie below `depth`; returns their number.
  int key(int depth, char end) {
    int parts = 1;
    check(depth + 1);
    while (i_ < s_.size()) {
      const char c = s_[i_];
      if (c == end || c == '\n' || c == '#' || (end == '=' && (c == ',' || c == '}'))) break;
      if (c == '"' || c == '\'') {
        skip_string();
        continue;
      }
      if (c == '.') check(depth + ++parts);
      ++i_;
    }
    return parts;
  }
  // The value of a node at `depth`.
  void value(int depth) {
    skip_blank(false);
    if (i_ >= s_.size()) return;
    const char c = s_[i_];
    if (c == '"' || c == '\'') return skip_string();
    if (c == '[') {  // its elements are one deeper; an array may span lines and hold comments
      ++i_;
      check(depth + 1);
      while (i_ < s_.size()) {
        skip_blank(true);
        if (at(i_, ']')) return void(++i_);
        const std::size_t before = i_;
        if (at(i_, ','))
          ++i_;
        else
          value(depth + 1);
        if (i_ == before) ++i_;
      }
      return;
    }
    if (c == '{') {  // an inline table: its keys lie below this node
      ++i_;
      while (i_ < s_.size()) {
        skip_blank(false);
        if (at(i_, '}')) return void(++i_);
        if (at(i_, '\n')) return;
        const std::size_t before = i_;
        if (at(i_, ',')) {
          ++i_;
        } else if (const int parts = key(depth, '='); at(i_, '=')) {
          ++i_;
          value(depth + parts);
        }
        if (i_ == before) ++i_;
      }
      return;
    }
    while (i_ < s_.size() && std::string_view(",]}#\n \t\r").find(s_[i_]) == std::string_view::npos) ++i_;
  }

  std::string_view s_;
  int base_;
  std::size_t i_ = 0;
  int line_ = 1;
};

// The number of parts of a dotted key as --set writes it.
std::size_t key_parts(std::string_view key) {
  return static_cast<std::size_t>(std::count(key.begin(), key.end(), '.')) + 1;
}

// ---- renamed keys ------------------------------------------------------------------------------

// Old key -> new key. A renamed table moves with everything below it.
constexpr RenamedKey kRenamedKeys[] = {
    {"controller.type", "controller.kind"},
    {"controller.fbff.Kp", "controller.fbff.kp"},
    {"controller.fbff.Kv", "controller.fbff.kv"},
    {"controller.fb.Kp", "controller.fb.kp"},
    {"controller.fb.Kv", "controller.fb.kv"},
    {"analysis.collocation_points", "analysis.roots.collocation_points"},
    {"analysis.max_collocation_points", "analysis.roots.max_collocation_points"},
    {"analysis.adaptive_collocation_points", "analysis.roots.adaptive_collocation_points"},
    {"analysis.max_contour_evaluations", "analysis.roots.max_contour_evaluations"},
    {"analysis.max_crossings", "analysis.roots.max_crossings"},
    {"analysis.root_count", "analysis.roots.count"},
    {"analysis.potential_grid", "analysis.potential.grid"},
    {"analysis.potential_edge", "analysis.potential.edge"},
    {"design.kp_bounds", "design.kp_range"},
    {"design.kv_bounds", "design.kv_range"},
    {"design.gamma_bounds", "design.gamma_range"},
    {"design.k_e_bounds", "design.k_e_range"},
    {"design.algorithm", "design.nlopt.algorithm"},
    {"design.local_algorithm", "design.nlopt.local_algorithm"},
    {"design.max_evaluations", "design.nlopt.max_evaluations"},
    {"design.local_evaluations", "design.nlopt.local_evaluations"},
    {"design.seed", "design.nlopt.seed"},
    {"design.ipopt_iterations", "design.ipopt.max_iterations"},
    {"design.scenario", "design.scenarios"},
    {"design.force", "force_design"},
};

std::string deprecation(const RenamedKey& r) {
  return fmt::format("{} is an old name (mskstab 0.1) of {}; it is read as {} until the next release: rename it.",
                     r.old_key, r.new_key, r.new_key);
}

std::vector<std::string> split_key(std::string_view key) {
  std::vector<std::string> parts;
  for (std::size_t start = 0;;) {
    const auto dot = key.find('.', start);
    parts.emplace_back(key.substr(start, dot == std::string_view::npos ? std::string_view::npos : dot - start));
    if (dot == std::string_view::npos) return parts;
    start = dot + 1;
  }
}

// The table holding the last part of `parts` (nullptr when a part on the way is missing or not a
// table; with `create`, missing tables are made).
toml::table* parent_table(toml::table& root, const std::vector<std::string>& parts, bool create) {
  toml::table* t = &root;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    toml::node* next = t->get(parts[i]);
    if (!next && create) next = &t->insert(parts[i], toml::table{}).first->second;
    if (!next || !next->is_table()) return nullptr;
    t = next->as_table();
  }
  return t;
}

// Moves every old key of the file to its new name, with a warning each.
void rename_old_keys(toml::table& root, const ConfigWarning& warn) {
  for (const RenamedKey& r : kRenamedKeys) {
    const std::vector<std::string> from = split_key(r.old_key), to = split_key(r.new_key);
    toml::table* source = parent_table(root, from, false);
    if (!source || !source->contains(from.back())) continue;
    toml::table* target = parent_table(root, to, true);
    require(target != nullptr, "Invalid configuration: {} cannot be moved to {}; a part of {} is not a table.",
            r.old_key, r.new_key, r.new_key);
    require(!target->contains(to.back()),
            "Invalid configuration: both {} and {} are given; {} is the old name of {}: keep one.", r.old_key,
            r.new_key, r.old_key, r.new_key);
    target->insert(to.back(), std::move(*source->get(from.back())));
    source->erase(from.back());
    warn(deprecation(r));
  }
}

// The new name of a --set key, with a warning when it was an old one (or lies below one).
std::string renamed_override_key(const std::string& key, const ConfigWarning& warn) {
  for (const RenamedKey& r : kRenamedKeys) {
    if (key == r.old_key) {
      warn(deprecation(r));
      return std::string(r.new_key);
    }
    if (key.size() > r.old_key.size() && key.starts_with(r.old_key) && key[r.old_key.size()] == '.') {
      warn(deprecation(r));
      return std::string(r.new_key) + key.substr(r.old_key.size());
    }
  }
  return key;
}

// ---- overrides and reading ---------------------------------------------------------------------

// Applies "a.b.c=value" to the table; the value is TOML (a bare word is taken as a string).
void apply_override(toml::table& root, const std::string& assignment, const ConfigWarning& warn) {
  const std::string shown = printable(assignment, 80);  // as the messages show it
  const auto eq = assignment.find('=');
  require(eq != std::string::npos && eq > 0,
          "Invalid override: --set {}; it must have the form key=value (for example controller.delay=0.2).", shown);
  std::string key = assignment.substr(0, eq), text = assignment.substr(eq + 1);
  auto trim = [](std::string& s) {
    s.erase(0, s.find_first_not_of(" \t"));
    s.erase(s.find_last_not_of(" \t") + 1);
  };
  trim(key);
  trim(text);
  key = renamed_override_key(key, warn);
  // Nothing deeper than kMaxNesting reaches the parser or the tables: the key's parts, then the
  // value below them.
  const std::size_t parts = key_parts(key);
  require(parts <= static_cast<std::size_t>(kMaxNesting),
          "Invalid override: --set {}; the key has {} parts, at most {} (nesting limit).", shown, parts, kMaxNesting);
  require(NestingScan("v = " + text, static_cast<int>(parts) - 1).run() == 0,
          "Invalid override: --set {}; the value is nested deeper than {} levels (nesting limit).", shown, kMaxNesting);
  toml::table parsed;
  try {
    parsed = toml::parse("v = " + text);
  } catch (const toml::parse_error&) {
    require(text.find_first_of("\n\r") == std::string::npos,
            "Invalid override: --set {}; the value must be one TOML value (or one word), on one line.", shown);
    parsed = toml::table{{"v", text}};  // e.g. controller.kind=fb
  }
  // One value: "1.68\nm2 = 300" parses as two keys, and the second would be dropped without a word.
  require(parsed.size() == 1,
          "Invalid override: --set {}; the value must be one TOML value, and text follows it (another key, a table).",
          shown);
  toml::table* t = &root;
  std::size_t start = 0;
  for (;;) {
    const auto dot = key.find('.', start);
    const std::string part = key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    require(!part.empty(), "Invalid override: --set {}; the key has an empty part.", shown);
    if (dot == std::string::npos) {
      t->insert_or_assign(part, *parsed.get("v"));
      return;
    }
    toml::node* next = t->get(part);
    if (!next) next = &t->insert(part, toml::table{}).first->second;
    require(next->is_table(), "Invalid override: --set {}; {} is not a table.", shown,
            printable(key.substr(0, dot), 80));
    t = next->as_table();
    start = dot + 1;
  }
}

Config from_table(toml::table& root, const std::vector<std::string>& overrides, const ConfigWarning& warn) {
  std::set<std::string> said;  // each warning once, however many inputs use the old name
  const ConfigWarning once = [&](const std::string& w) {
    if (said.insert(w).second) warn(w);
  };
  rename_old_keys(root, once);
  for (const auto& o : overrides) apply_override(root, o, once);
  rename_old_keys(root, once);  // old keys inside an override's inline table (--set 'controller={type="fb"}')
  Config c;
  std::set<std::string> present;
  TomlReader reader(root, "", present);
  c.describe(reader);
  reader.finish();
  // Centres of mass default to mid-link, also for changed lengths.
  const model::ArmParameters defaults;
  model::ArmParameters& arm = c.setup.arm;
  if (!present.count("arm.lc1") && arm.L1 != defaults.L1) arm.lc1 = arm.L1 / 2;
  if (!present.count("arm.lc2") && arm.L2 != defaults.L2) arm.lc2 = arm.L2 / 2;
  // The keys of the paper's arm do not apply to another (arm.preset, arm.mjcf): say so, once.
  if (scenario::uses_planar_arm(c.setup)) {
    std::vector<std::string> unused;
    const auto of_any_arm = [](const std::string& k) {
      for (const char* p : {"arm.preset", "arm.mjcf", "arm.links", "arm.muscles", "arm.end_point", "arm.posture"})
        if (k.rfind(p, 0) == 0) return true;
      return false;
    };
    for (const std::string& k : present)
      if ((k.rfind("arm.", 0) == 0 && !of_any_arm(k)) || k.rfind("muscles.", 0) == 0) unused.push_back(k);
    if (!unused.empty())
      once(fmt::format("{}: the keys of the paper's arm ({}) do not apply to this arm and are ignored.",
                       scenario::arm_key(c.setup), fmt::join(unused, ", ")));
  }
  c.validate();
  return c;
}

// Reads arm.mjcf (relative to the configuration file's directory) into the setup.
void read_arm_model(Config& c, const std::optional<std::filesystem::path>& file) {
  scenario::Setup& s = c.setup;
  if (s.arm_mjcf.empty()) return;
  require(s.arm_preset == model::ArmPreset::Paper,
          "Invalid arm: arm.mjcf = \"{}\" and arm.preset = \"{}\"; give one of them.", s.arm_mjcf,
          mskstab::to_string(s.arm_preset));
  std::filesystem::path path(s.arm_mjcf);
  if (path.is_relative() && file) path = file->parent_path() / path;
  std::error_code ec;
  require(std::filesystem::is_regular_file(path, ec),
          "Invalid arm: arm.mjcf = \"{}\"; {} cannot be read (not a regular file).", s.arm_mjcf, path.string());
  MjcfArm a = read_mjcf(path);
  model::PlanarArm arm;
  arm.name = path.stem().string();
  arm.chain = std::move(a.chain);
  arm.muscles = std::move(a.muscles);
  arm.muscle_names = std::move(a.muscle_names);
  arm.posture = model::default_posture(arm.chain.joints());
  from_root([&] { within("arm.mjcf", [&] { arm.validate(); }); });
  for (const std::string& note : a.notes) warn_on_stderr(fmt::format("{}: {}", path.string(), note));
  s.imported_arm = std::move(arm);
  c.validate();  // what depends on the arm (the grids it reaches) with the arm read
}

}  // namespace

void check_nesting(std::string_view text, const std::string& source, int base) {
  const int line = NestingScan(text, base).run();
  require(line == 0,
          "Invalid configuration: {} line {}: a key or value is nested deeper than {} levels (table headers, dotted "
          "keys, inline tables and arrays all count; nesting limit).",
          source, line, kMaxNesting);
}

std::span<const RenamedKey> renamed_keys() { return kRenamedKeys; }

void warn_on_stderr(const std::string& text) { fmt::print(stderr, "warning: {}\n", text); }

Config config_from_toml_string(const std::string& text, const std::vector<std::string>& overrides,
                               const std::string& source, const ConfigWarning& warn) {
  require(text.size() <= kMaxConfigBytes, "Invalid configuration: {} has {} bytes; at most {} (size limit).", source,
          text.size(), kMaxConfigBytes);
  check_nesting(text, source);
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw InputError(fmt::format("Invalid configuration: {} line {}: {}", source, e.source().begin.line,
                                 printable(e.description(), 200)));
  }
  return from_table(root, overrides, warn);
}

Config load_config(const std::optional<std::filesystem::path>& file, const std::vector<std::string>& overrides,
                   const ConfigWarning& warn) {
  if (!file) {
    toml::table root;
    Config c = from_table(root, overrides, warn);
    read_arm_model(c, file);
    return c;
  }
  std::error_code ec;
  require(std::filesystem::is_regular_file(*file, ec),
          "Invalid configuration: --config {}; the file cannot be read (not a regular file).", file->string());
  const std::uintmax_t bytes = std::filesystem::file_size(*file, ec);
  require(ec || bytes <= kMaxConfigBytes, "Invalid configuration: --config {} has {} bytes; at most {} (size limit).",
          file->string(), bytes, kMaxConfigBytes);
  std::ifstream in(*file);
  require(in.good(), "Invalid configuration: --config {}; the file cannot be read.", file->string());
  std::stringstream ss;
  ss << in.rdbuf();
  Config c = config_from_toml_string(ss.str(), overrides, file->string(), warn);
  read_arm_model(c, file);
  return c;
}

std::string to_toml_string(const Config& config) {
  toml::table root;
  TomlWriter w(root);
  const_cast<Config&>(config).describe(w);
  std::ostringstream os;
  os << root;
  return os.str();
}

nlohmann::json to_json(const Config& config) {
  nlohmann::json j;
  JsonWriter w(j);
  const_cast<Config&>(config).describe(w);
  return j;
}

std::string documented_toml(const Config& config) {
  std::string out =
      "# mskstab configuration: the paper's scenario (Matsutani et al., Tables I-IV), with the\n"
      "# corrections of the model specification. Every key is optional; a missing key keeps the value\n"
      "# shown here. SI units throughout (Table II is printed in mm in the paper; here it is in m).\n"
      "# Override any key from the shell with --set section.key=value, e.g. --set controller.delay=0.2.\n"
      "# This file is the output of `mskstab config` (generated from the option descriptions in the\n"
      "# sources); a test checks that it equals the built-in default. Keys renamed since mskstab 0.1\n"
      "# (docs/glossary.md) are still read, with a warning naming the new key, until the next release.\n";
  for (const DocLine& l : doc_lines(config)) {
    if (l.header) {
      const std::string name = l.array ? fmt::format("[[{}]]", l.key) : fmt::format("[{}]", l.key);
      out += fmt::format("\n{}{:<26}  # {}\n", l.commented ? "# " : "", name, l.meaning);
      continue;
    }
    std::string comment = l.meaning;
    if (!l.unit.empty()) comment += fmt::format(" [{}]", l.unit);
    if (!l.rule.empty()) comment += ", " + l.rule;
    if (l.absent) comment += "; absent by default";
    if (l.required) comment += "; required";
    out += fmt::format("{}{:<26}  # {}\n", l.commented || l.absent ? "# " : "",
                       fmt::format("{} = {}", last_part(l.key), l.value), comment);
  }
  return out;
}

void apply_command_options(Config& c, const CommandOptions& o, const std::string& prefix) {
  if (o.controller) c.setup.controller.kind = parse_enum<control::ControllerKind>(*o.controller, prefix + "controller");
  if (o.over) c.basin.over = parse_enum<basin::Over>(*o.over, prefix + "over");
  if (o.solver) c.design.solver = parse_enum<design::Solver>(*o.solver, prefix + "solver");
  if (o.algorithm) c.design.nlopt.algorithm = *o.algorithm;
  if (o.sample) c.setup.solver.sample = *o.sample;  // validated as solver.sample
  c.validate();
}

std::string configuration_reference(const Config& config) {
  const auto cell = [](std::string_view text) {  // a Markdown table cell: | escaped
    std::string out;
    for (const char ch : text) out += ch == '|' ? std::string("\\|") : std::string(1, ch);
    return out;
  };
  std::string out =
      "# Configuration reference\n\n"
      "Every key of a configuration file (TOML) and of `--set key=value`, section by section, with its\n"
      "default (the paper's scenario), unit, rule and meaning. Every key is optional; a missing key keeps\n"
      "its default. This page is generated from the option descriptions in the sources\n"
      "(`mskstab config --format markdown > docs/configuration.md`); a test checks that it is current.\n"
      "The same descriptions give the documented TOML file `configs/paper.toml` (`mskstab config`).\n"
      "SI units throughout.\n";
  bool open_table = false;
  std::string section;  // the key of the last header
  for (const DocLine& l : doc_lines(config)) {
    if (!l.header) {  // a field after a nested section's fields belongs to an outer one: say which
      const std::string parent = l.key.substr(0, std::min(l.key.size(), l.key.rfind('.')));
      if (parent != section) {
        out += fmt::format("\n## `[{}]` (continued)\n", parent);
        section = parent;
        open_table = false;
      }
    }
    if (l.header) {
      section = l.key;
      std::string meaning = l.meaning;
      if (!meaning.empty()) meaning[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(meaning[0])));
      if (!meaning.ends_with('.')) meaning += '.';
      if (l.array)
        meaning += l.commented
                       ? " An array of tables, empty by default: one block per element; the values below are an "
                         "example of one."
                       : " An array of tables: one block per element.";
      out += fmt::format("\n## `{}`\n\n{}\n", l.array ? fmt::format("[[{}]]", l.key) : fmt::format("[{}]", l.key),
                         meaning);
      open_table = false;
      continue;
    }
    if (!open_table) {
      out += "\n| key | default | unit | rule | meaning |\n|---|---|---|---|---|\n";
      open_table = true;
    }
    std::string meaning = l.meaning;
    if (l.absent) meaning += "; absent by default (example shown)";
    if (l.required) meaning += "; required";
    out += fmt::format("| `{}` | `{}` | {} | {} | {} |\n", last_part(l.key), cell(l.value), cell(l.unit), cell(l.rule),
                       cell(meaning));
  }
  return out;
}

std::vector<ConfigKey> configuration_keys() {
  std::vector<ConfigKey> keys;
  for (const DocLine& l : doc_lines(paper_config()))
    if (std::none_of(keys.begin(), keys.end(), [&](const ConfigKey& k) { return k.key == l.key; }))
      keys.push_back({l.key, !l.header ? ConfigKey::Field : l.array ? ConfigKey::ArrayOfTables : ConfigKey::Section});
  return keys;
}

std::string suggest_key(std::string_view unknown) {
  // Candidates: every key and section of the configuration (elements of arrays of tables as their
  // [[...]] path). The unknown key matches one whose last part is the same up to case, or one within
  // a small edit distance (at most a fifth of its length, and 2 at least), case ignored.
  std::vector<std::string> keys;
  for (const ConfigKey& k : configuration_keys()) keys.push_back(k.key);
  const auto lower = [](std::string_view t) {
    std::string out(t);
    for (char& ch : out) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    return out;
  };
  const std::string u = lower(unknown), tail(lower(last_part(u)));
  std::vector<std::string> same_tail;
  std::string best;
  std::size_t best_distance = std::max<std::size_t>(2, u.size() / 5) + 1;
  for (const std::string& k : keys) {
    const std::string lk = lower(k);
    if (lk == u) return k;
    if (lower(last_part(lk)) == tail) same_tail.push_back(k);
    if (const std::size_t d = edit_distance(u, lk); d < best_distance) {
      best_distance = d;
      best = k;
    }
  }
  // A one-letter slip first, then the keys with the same last part, then a larger slip.
  if (!best.empty() && best_distance <= 1) return best;
  if (same_tail.size() > 3) same_tail.resize(3);
  if (!same_tail.empty()) return fmt::format("{}", fmt::join(same_tail, " or "));
  return best;
}

}  // namespace mskstab::io
