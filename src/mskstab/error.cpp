#include "mskstab/error.hpp"

#include <cstdio>
#include <cstdlib>

namespace mskstab {

void demand_failed(const char* condition, const char* file, int line) {
  std::fprintf(stderr, "mskstab internal error: %s failed at %s:%d\n", condition, file, line);
  std::abort();
}

}  // namespace mskstab
