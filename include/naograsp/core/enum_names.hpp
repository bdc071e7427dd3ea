#pragma once
/// \file One name table per enum. Beside an enum, its names are listed once:
///
///   inline constexpr EnumName<ColorMode> kColorModeNames[] = {
///       {ColorMode::kAuto, "auto"}, {ColorMode::kRange, "range"}, {ColorMode::kNone, "none"}};
///   constexpr const auto& enumNames(ColorMode) { return kColorModeNames; }
///
/// and `EnumNames<E>` finds the table (by argument-dependent lookup), so enumName(e), parseEnum<E>(text, what)
/// and the "(must be auto, range or none)" message all come from it. A value may have further names after
/// its first (aliases such as "center" for "centre"): parsing accepts them, names and messages use the first.

#include <cstddef>
#include <string>


namespace naograsp {

/// One (value, name) row of an enum's name table.
template <class E>
struct EnumName {
  E value;
  const char* name;
};

/// The name table of enum E: the `enumNames(E)` declared beside E.
template <class E>
struct EnumNames {
  static constexpr const auto& table() { return enumNames(E{}); }
};

/// The (first) name of `e`; "?" for a value outside the table.
template <class E>
const char* enumName(E e) {
  for (const auto& row : EnumNames<E>::table())
    if (row.value == e) return row.name;
  return "?";
}

/// The value named `text` (any of its names); false when none is.
template <class E>
bool tryParseEnum(const std::string& text, E& out) {
  for (const auto& row : EnumNames<E>::table())
    if (text == row.name) {
      out = row.value;
      return true;
    }
  return false;
}

/// "a, b or c": the first name of each value, in table order.
template <class E>
std::string enumChoices() {
  const auto& t = EnumNames<E>::table();
  std::string out;
  std::size_t n = 0, shown = 0;
  for (std::size_t k = 0; k < std::size(t); ++k) {
    bool first = true;
    for (std::size_t j = 0; j < k; ++j) first = first && !(t[j].value == t[k].value);
    n += first ? 1 : 0;
  }
  for (std::size_t k = 0; k < std::size(t); ++k) {
    bool first = true;
    for (std::size_t j = 0; j < k; ++j) first = first && !(t[j].value == t[k].value);
    if (!first) continue;
    ++shown;
    out += shown == 1 ? "" : (shown == n ? " or " : ", ");
    out += t[k].name;
  }
  return out;
}

/// Throws ConfigError "<what> = '<text>' (must be <choices>)" with the text shown printable (in validate.cpp,
/// so that this header needs no other: error.hpp names its Status with it).
[[noreturn]] void throwBadName(const std::string& what, const std::string& text, const std::string& choices);

/// The value named `text`. Throws ConfigError "<what> = '<text>' (must be a, b or c)" (text shown printable).
template <class E>
E parseEnum(const std::string& text, const std::string& what) {
  E out{};
  if (!tryParseEnum(text, out)) throwBadName(what, text, enumChoices<E>());
  return out;
}

}  // namespace naograsp
