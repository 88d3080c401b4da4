#pragma once
// Errors at two levels (after Drake's DRAKE_THROW_UNLESS / DRAKE_DEMAND):
//  - InputError: the caller's mistake (bad configuration, unreachable target, ...). Its message
//    names the field, the value and the rule, and the command line turns it into exit status 2.
//  - MSKSTAB_DEMAND: our own invariants; a failure is a bug in mskstab.
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

#include <fmt/format.h>

namespace mskstab {

class InputError : public std::invalid_argument {
 public:
  explicit InputError(const std::string& what) : std::invalid_argument(what) {}
};

// An InputError about one field of an options struct. The struct that checks it names the field as
// it knows it ("lc1", "kp[2]"); each layer above puts its own name in front with within(), so that
// the configuration layer's message names the key ("Invalid arm: arm.lc1 = 0.5 m; ..."). The
// message is "Invalid <section>: <path><detail>", the section being the path's first part ("value"
// for a bare field name, "option" for a command-line option such as --x). Another field of the same
// struct named in the detail is written sibling("t_final"): it takes the same prefix. A path from
// the configuration's root (a scenario::Setup's fields are its top-level sections: scenario.x_d) is
// `rooted` and no layer prefixes it.
class FieldError : public InputError {
 public:
  FieldError(std::string path, std::string detail, bool rooted = false)
      : InputError(message(path, detail)), path_(std::move(path)), detail_(std::move(detail)), rooted_(rooted) {}
  const std::string& path() const { return path_; }
  const std::string& detail() const { return detail_; }
  // The same error seen from the struct that holds this one as `prefix`.
  FieldError within(std::string_view prefix) const {
    if (rooted_ || prefix.empty()) return *this;
    return {fmt::format("{}.{}", prefix, path_), detail_};
  }
  FieldError as_rooted() const { return {path_, detail_, true}; }

 private:
  static constexpr char kSibling = '\x1f';  // never in a message's other text (printable() escapes it)
  friend std::string sibling(std::string_view field);
  static std::string message(const std::string& path, const std::string& detail) {
    const std::size_t end = path.find_first_of(".[");
    const std::string section = path.starts_with("--")     ? "option"
                                : end == std::string::npos ? "value"
                                                           : path.substr(0, end);
    const std::size_t dot = path.rfind('.');
    const std::string parent = dot == std::string::npos ? "" : path.substr(0, dot + 1);
    std::string text;
    for (std::size_t i = 0; i < detail.size(); ++i)
      if (detail[i] == kSibling) {
        const std::size_t close = detail.find(kSibling, i + 1);
        text += parent + detail.substr(i + 1, close - i - 1);
        i = close;
      } else {
        text += detail[i];
      }
    return fmt::format("Invalid {}: {}{}", section, path, text);
  }
  std::string path_, detail_;
  bool rooted_ = false;
};

inline std::string sibling(std::string_view field) {
  return fmt::format("{}{}{}", FieldError::kSibling, field, FieldError::kSibling);
}

// Runs `f`, putting `prefix` in front of the path of a FieldError it throws.
template <class F>
decltype(auto) within(std::string_view prefix, F&& f) {
  try {
    return std::forward<F>(f)();
  } catch (const FieldError& e) { throw e.within(prefix); }
}

// Runs `f`, whose FieldErrors name fields from the configuration's root (see FieldError).
template <class F>
decltype(auto) from_root(F&& f) {
  try {
    return std::forward<F>(f)();
  } catch (const FieldError& e) { throw e.as_rooted(); }
}

// Throws FieldError(path, formatted detail) unless `condition` holds; the detail follows the path,
// e.g. require_field(lc1 <= L1, "lc1", " = {} m; it must lie in [0, L1 = {}].", lc1, L1).
template <typename... Args>
void require_field(bool condition, std::string_view path, fmt::format_string<Args...> detail, Args&&... args) {
  if (!condition) throw FieldError(std::string(path), fmt::format(detail, std::forward<Args>(args)...));
}

// Throws InputError with a formatted message unless `condition` holds.
template <typename... Args>
void require(bool condition, fmt::format_string<Args...> format, Args&&... args) {
  if (!condition) throw InputError(fmt::format(format, std::forward<Args>(args)...));
}

// Text from the input as a message shows it: on one line (control characters escaped), at most
// `max` characters and then the length.
std::string printable(std::string_view text, std::size_t max = 60);

[[noreturn]] void demand_failed(const char* condition, const char* file, int line);

}  // namespace mskstab

#define MSKSTAB_DEMAND(condition)                                               \
  do {                                                                          \
    if (!(condition)) ::mskstab::demand_failed(#condition, __FILE__, __LINE__); \
  } while (0)
