#pragma once
// Closed choices are enums with one name table each (after Ceres' types.h / types.cc): names exist
// only at the file and command-line edge, and both directions (to a name, from a name) come from
// the same table. A table is a specialisation next to the enum:
//   template <> struct EnumNames<model::Branch> {
//     static constexpr std::array<std::pair<model::Branch, std::string_view>, 2> table{{...}};
//   };
#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include "mskstab/error.hpp"

namespace mskstab {

template <class E>
struct EnumNames;

template <class E>
concept NamedEnum = requires {
  EnumNames<E>::table;
};

template <NamedEnum E>
std::string to_string(E value) {
  for (const auto& [v, name] : EnumNames<E>::table)
    if (v == value) return std::string(name);
  MSKSTAB_DEMAND(false && "enum value without a name");
  return {};
}

template <NamedEnum E>
std::optional<E> enum_from_name(std::string_view name) {
  for (const auto& [v, n] : EnumNames<E>::table)
    if (n == name) return v;
  return std::nullopt;
}

// "\"a\", \"b\" or \"c\"".
template <NamedEnum E>
std::string enum_choices() {
  std::string out;
  const auto& t = EnumNames<E>::table;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (i) out += i + 1 == t.size() ? " or " : ", ";
    out += '"';
    out += t[i].second;
    out += '"';
  }
  return out;
}

// The value named `name`, or InputError naming `key` and the choices.
template <NamedEnum E>
E parse_enum(std::string_view name, std::string_view key) {
  if (const auto v = enum_from_name<E>(name)) return *v;
  const std::string_view section = key.substr(0, key.find('.'));
  throw InputError(fmt::format("Invalid {}: {} = \"{}\"; it must be {}.",
                               section.starts_with("--") ? "option" : section, key, printable(name),
                               enum_choices<E>()));
}

}  // namespace mskstab

// Declares the name table of an enum, at global scope after the enum's namespace:
//   MSKSTAB_ENUM_NAMES(mskstab::model::Branch, {mskstab::model::Branch::Up, "up"}, ...);
#define MSKSTAB_ENUM_NAMES(Enum, ...)                                                              \
  template <>                                                                                      \
  struct mskstab::EnumNames<Enum> {                                                                \
    static constexpr auto table = std::to_array<std::pair<Enum, std::string_view>>({__VA_ARGS__}); \
  }
