#pragma once
// Errors at two levels (after Drake's DRAKE_THROW_UNLESS / DRAKE_DEMAND):
//  - InputError: the caller's mistake (bad configuration, unreachable target, ...). Its message
//    names the field, the value and the rule, and the command line turns it into exit status 2.
//  - MSKSTAB_DEMAND: our own invariants; a failure is a bug in mskstab.
#include <stdexcept>
#include <string>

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

[[noreturn]] void demand_failed(const char* condition, const char* file, int line);

}  // namespace mskstab

#define MSKSTAB_DEMAND(condition)                                               \
  do {                                                                          \
    if (!(condition)) ::mskstab::demand_failed(#condition, __FILE__, __LINE__); \
  } while (0)
