#include "mskstab/error.hpp"

#include <cstdio>
#include <cstdlib>

namespace mskstab {

std::string printable(std::string_view text, std::size_t max) {
  std::string out;
  for (std::size_t i = 0; i < text.size() && i < max; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c == '\n')
      out += "\\n";
    else if (c < 0x20 || c == 0x7f)
      out += fmt::format("\\x{:02x}", c);
    else
      out += static_cast<char>(c);
  }
  if (text.size() > max) out += fmt::format("... ({} characters)", text.size());
  return out;
}

void demand_failed(const char* condition, const char* file, int line) {
  std::fprintf(stderr, "mskstab internal error: %s failed at %s:%d\n", condition, file, line);
  std::abort();
}

}  // namespace mskstab
