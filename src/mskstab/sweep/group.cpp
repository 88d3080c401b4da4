#include "mskstab/sweep/group.hpp"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <optional>
#include <sstream>
#include <utility>

#include <fmt/format.h>

#include "mskstab/error.hpp"
#include "mskstab/sweep/internal/first_difference.hpp"

namespace mskstab::sweep {

namespace {

class Alone final : public Group {
 public:
  std::size_t rank() const override { return 0; }
  std::size_t size() const override { return 1; }
  std::vector<std::byte> all_gather(std::span<const std::byte> mine) const override {
    return {mine.begin(), mine.end()};
  }
};
const Alone kAlone;

}  // namespace

const Group& alone() { return kAlone; }

// ---- agreement -------------------------------------------------------------------------------

namespace {

// FNV-1a, 64 bits, of an identity: processes compare these first and their texts only when they differ.
std::uint64_t identity_hash(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (const char c : s) h = (h ^ static_cast<unsigned char>(c)) * 1099511628211ull;
  return h;
}

// What one process brings to the agreement: its identity's hash, or its failure and message.
struct Stance {
  std::int32_t failed;
  std::uint32_t message_size;
  std::uint64_t hash, text_size;
};

// Takes part in the agreement; returns the message to throw on this process ("" when all agree).
std::string take_part(const Group& g, bool failed, const std::string& text) {
  const std::string message = failed ? text : std::string();
  Stance mine{failed ? 1 : 0, static_cast<std::uint32_t>(message.size()), failed ? 0 : identity_hash(text),
              failed ? 0 : text.size()};
  std::vector<std::byte> bytes(sizeof mine + message.size());
  std::memcpy(bytes.data(), &mine, sizeof mine);
  std::memcpy(bytes.data() + sizeof mine, message.data(), message.size());
  const std::vector<std::byte> all = g.all_gather(bytes);
  std::vector<Stance> stances(g.size());
  std::optional<std::pair<std::size_t, std::string>> first_failure;
  for (std::size_t r = 0, at = 0; r < g.size(); ++r) {
    std::memcpy(&stances[r], all.data() + at, sizeof(Stance));
    const std::string m(reinterpret_cast<const char*>(all.data() + at + sizeof(Stance)), stances[r].message_size);
    at += sizeof(Stance) + stances[r].message_size;
    if (stances[r].failed && !first_failure) first_failure = {r, m};
  }
  if (first_failure) {  // every process sees it: none goes on to a sweep
    if (failed) return {};
    return fmt::format("process {} of {}: {}", first_failure->first, g.size(), first_failure->second);
  }
  std::size_t differing = 0;
  for (std::size_t r = 1; r < g.size() && !differing; ++r)
    if (stances[r].hash != stances[0].hash) differing = r;
  if (!differing) return {};
  // The texts of process 0 and of the first that differs, to name the difference (every process
  // takes part: each knows from the hashes that this exchange follows).
  const bool sends = g.rank() == 0 || g.rank() == differing;
  const std::vector<std::byte> texts =
      g.all_gather(sends ? std::span<const std::byte>(reinterpret_cast<const std::byte*>(text.data()), text.size())
                         : std::span<const std::byte>());
  const std::size_t first = std::min<std::size_t>(stances[0].text_size, texts.size());
  const std::string a(reinterpret_cast<const char*>(texts.data()), first);
  const std::string b(reinterpret_cast<const char*>(texts.data()) + first, texts.size() - first);
  return fmt::format(
      "Invalid run: the {} processes were not given the same command and configuration; process 0 "
      "and process {} differ: {}. Start every process with the same arguments and files.",
      g.size(), differing, internal::first_difference(a, b, "process 0 has", fmt::format("process {}", differing)));
}

}  // namespace

void agree(const Group& g, const std::string& identity) {
  if (g.size() == 1) return;
  if (const std::string refusal = take_part(g, false, identity); !refusal.empty()) throw InputError(refusal);
}

void agree_failed(const Group& g, const std::string& message) {
  if (g.size() > 1) take_part(g, true, message);
}

namespace internal {

std::string first_difference(const std::string& a, const std::string& b, const std::string& a_has,
                             const std::string& b_has) {
  std::istringstream sa(a), sb(b);
  std::string la, lb, table;
  for (;;) {
    const bool ga = static_cast<bool>(std::getline(sa, la)), gb = static_cast<bool>(std::getline(sb, lb));
    if (!ga && !gb) return "none";
    if (!ga) la = "(nothing)";
    if (!gb) lb = "(nothing)";
    if (la != lb || !ga || !gb)
      return fmt::format("{}{} '{}', {} '{}'", table.empty() ? "" : "in " + table + ", ", a_has, printable(la, 120),
                         b_has, printable(lb, 120));
    if (!la.empty() && la.front() == '[') table = la.substr(0, la.find(']') + 1);
  }
}

}  // namespace internal

}  // namespace mskstab::sweep
