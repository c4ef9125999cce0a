#pragma once
// Private: the one name table of each enum, {value, "snake_name", doc}. to_string() returns the
// name, config files spell the value by it (planner/planner_config.cpp), and the Python bindings name
// the members by it (bindings/bind_fields.hpp: snake_name in PascalCase, "kdl_nr" -> IkMethod.KdlNr;
// the string enums PlanStatus and RankBy have the snake name as their value). This file holds the
// table type and its look-ups; each layer's <layer>/enum_names.hpp holds the tables of its enums.
#include <cstddef>
#include <string>
#include <string_view>

namespace graspxfer::enums {

template <class E>
struct Name {
  E value;
  const char* name;  ///< snake_case
  const char* doc;   ///< one line, or null
};

/// Specialised for every named enum: `static constexpr Name<E> values[]`.
template <class E>
struct Names;

/// The snake name of `e`, or `fallback` for a value outside the table.
template <class E>
constexpr const char* name_of(E e, const char* fallback = "unknown") {
  for (const auto& n : Names<E>::values)
    if (n.value == e) return n.name;
  return fallback;
}

/// Sets `e` to the value named `s`; false when no value has that name.
template <class E>
bool parse(std::string_view s, E& e) {
  for (const auto& n : Names<E>::values)
    if (s == n.name) {
      e = n.value;
      return true;
    }
  return false;
}

/// The names, each between `quote`s, separated by `sep` and the last two by `last`:
/// choices<IkMethod>("'", ", ", " or ") == "'auto', 'analytic', 'dls' or 'kdl_nr'".
template <class E>
std::string choices(const char* quote = "", const char* sep = ", ", const char* last = ", ") {
  std::string out;
  constexpr std::size_t count = sizeof(Names<E>::values) / sizeof(Names<E>::values[0]);
  for (std::size_t i = 0; i < count; ++i) {
    if (i) out += i + 1 == count ? last : sep;
    out += std::string(quote) + Names<E>::values[i].name + quote;
  }
  return out;
}

/// "kdl_nr" -> "KdlNr": the Python member name.
inline std::string pascal_case(std::string_view snake) {
  std::string out;
  bool up = true;
  for (char c : snake) {
    if (c == '_') {
      up = true;
      continue;
    }
    out += up && c >= 'a' && c <= 'z' ? static_cast<char>(c - 'a' + 'A') : c;
    up = false;
  }
  return out;
}

}  // namespace graspxfer::enums
