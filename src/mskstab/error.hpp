#pragma once
// Errors at two levels (after Drake's DRAKE_THROW_UNLESS / DRAKE_DEMAND):
//  - InputError: the caller's mistake (bad configuration, unreachable target, ...). Its message
//    names the field, the value and the rule, and the command line turns it into exit status 2.
//  - MSKSTAB_DEMAND: our own invariants; a failure is a bug in mskstab.
#include <stdexcept>
#include <string>
#include <string_view>

#include <fmt/format.h>

namespace mskstab {

class InputError : public std::invalid_argument {
 public:
  explicit InputError(const std::string& what) : std::invalid_argument(what) {}
};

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
