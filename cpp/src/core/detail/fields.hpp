#pragma once
// Private: the field-list machinery. Each layer's <layer>/fields.hpp lists the fields of its options
// structs, once, in declaration order, each with its valid range:
//
//   GX_FIELD(friction, positive);          GX_FIELD(min_pad_cover, in(0, 1));
//   GX_FIELD(w, below(0, 1));              GX_FIELD_AS(lambda, "lam", kBoth, positive);
//
// planner_config.cpp reads and writes config files (JSON/YAML) from the lists; the Python bindings
// (bindings/bind_fields.hpp) bind every attribute and the keyword constructor from them; the
// per-field docs are the header comments of the members (scripts/gen_option_docs.py); and
// check_fields() below is the one range check of every options struct, called where the options
// enter the library (a component's entry, PlannerConfig::validate). Rules that tie fields together
// stay with their component, after check_fields().
//
//   Fields<S>::visit(f) calls f(Field, &S::member) for every field of S.
//
// The config key is the C++ member name. A field whose Python attribute must differ (a Python
// keyword) says so with its `python` name; a field that belongs to the call and not to the cell's
// configuration (thread counts, values the planner fills in itself) is kPython: bound, but not in
// config files.
#include <Eigen/Core>

#include <cmath>
#include <cstddef>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace graspxfer::fields {

/// Where a field appears: config files, Python, or both (the default).
enum Use : unsigned { kConfig = 1u, kPython = 2u, kBoth = 3u };

constexpr double kInf = std::numeric_limits<double>::infinity();

/// The valid values of a field: an interval (each end open or closed), finite or not, odd counts.
/// On an Eigen field it holds for every entry; on a std::vector field, for its number of items.
/// `text` is what the error says the value must be, where the interval alone says it badly
/// ("in (0, pi] rad").
struct Range {
  double lo = -kInf;
  double hi = kInf;
  bool lo_open = false;
  bool hi_open = false;
  bool finite = false;
  bool odd = false;
  const char* text = nullptr;

  constexpr bool checks() const { return finite || odd || lo > -kInf || hi < kInf; }
  bool contains(double v) const {
    if (std::isnan(v) || (finite && !std::isfinite(v))) return false;
    if (lo_open ? !(v > lo) : !(v >= lo)) return false;
    if (hi_open ? !(v < hi) : !(v <= hi)) return false;
    return !odd || std::fmod(v, 2.0) != 0.0;
  }
  /// What the value must be, for "<field>: must be <want> (got <value>)"; integers are finite anyway.
  std::string want(bool integral = false) const;
};

/// A number as errors print it: integers without exponent, others to 6 significant digits.
inline std::string format_number(double v) {
  std::ostringstream s;
  if (std::isfinite(v) && v == std::floor(v) && std::abs(v) < 1e15)
    s << static_cast<long long>(v);
  else
    s << v;
  return s.str();
}

inline std::string Range::want(bool integral) const {
  if (text) return text;
  std::string w;
  if (hi == kInf && lo == 0.0 && lo_open)
    w = "positive";
  else if (hi == kInf && lo > -kInf)
    w = (lo_open ? "> " : ">= ") + format_number(lo);
  else if (lo == -kInf && hi < kInf)
    w = (hi_open ? "< " : "<= ") + format_number(hi);
  else if (lo > -kInf)
    w = std::string("in ") + (lo_open ? "(" : "[") + format_number(lo) + ", " + format_number(hi) +
        (hi_open ? ")" : "]");
  if (odd) w = "an odd count " + w;
  if (finite && !integral && (hi == kInf || lo == -kInf)) w += w.empty() ? "finite" : " and finite";
  return w;
}

// The ranges the field lists use.
inline constexpr Range any{};
inline constexpr Range finite{-kInf, kInf, false, false, true, false, nullptr};
inline constexpr Range positive{0.0, kInf, true, false, true, false, nullptr};
inline constexpr Range non_negative{0.0, kInf, false, false, true, false, nullptr};
/// [lo, hi]
constexpr Range in(double lo, double hi, const char* text = nullptr) {
  return {lo, hi, false, false, true, false, text};
}
/// (lo, hi]
constexpr Range above(double lo, double hi, const char* text = nullptr) {
  return {lo, hi, true, false, true, false, text};
}
/// [lo, hi)
constexpr Range below(double lo, double hi, const char* text = nullptr) {
  return {lo, hi, false, true, true, false, text};
}
/// (lo, hi)
constexpr Range between(double lo, double hi, const char* text = nullptr) {
  return {lo, hi, true, true, true, false, text};
}
/// [lo, inf), finite
constexpr Range at_least(double lo, const char* text = nullptr) { return {lo, kInf, false, false, true, false, text}; }
/// An odd count in [lo, hi].
constexpr Range odd_in(double lo, double hi, const char* text = nullptr) {
  return {lo, hi, false, false, true, true, text};
}
/// A list of at most n items.
constexpr Range at_most_items(double n) { return {0.0, n, false, false, true, false, nullptr}; }

struct Field {
  const char* key;     ///< config key; the C++ member name
  const char* python;  ///< Python attribute name where it differs from `key`, else null
  Use use;
  Range range{};              ///< the valid values (check_fields)
  const char* was = nullptr;  ///< the field's old name: still read from config files and a deprecated attribute

  constexpr explicit Field(const char* k, const char* p = nullptr, Use u = kBoth) : key(k), python(p), use(u) {}

  constexpr Field with(Range r) const {
    Field f = *this;
    f.range = r;
    return f;
  }
  constexpr Field renamed_from(const char* old) const {
    Field f = *this;
    f.was = old;
    return f;
  }
  const char* python_name() const { return python ? python : key; }
  bool in_config() const { return (use & kConfig) != 0u; }
  bool in_python() const { return (use & kPython) != 0u; }
};

/// Specialised in each layer's fields.hpp for every struct with a field list: `name` (its Python
/// class name) and `template <class F> static void visit(F&& f)`.
template <class S>
struct Fields;

template <class S, class = void>
struct has_fields : std::false_type {};
template <class S>
struct has_fields<S, std::void_t<decltype(Fields<S>::name)>> : std::true_type {};
template <class S>
constexpr bool has_fields_v = has_fields<S>::value;

// Inside a visit() whose struct is `S`: GX_FIELD(member[, range]), GX_FIELD_AS(member, python
// name, use[, range]), or GX_FIELD_WAS(member, old name). The member pointer is always one of S, also for a member S
// inherits (cpd::RigidOptions::w).
#define GX_MEMBER(member) static_cast<decltype(std::declval<S&>().member) S::*>(&S::member)
#define GX_FIELD_IMPL(member, range, ...) f(::graspxfer::fields::Field{#member}.with(range), GX_MEMBER(member))
#define GX_FIELD(...) GX_FIELD_IMPL(__VA_ARGS__, ::graspxfer::fields::any, 0)
#define GX_FIELD_AS_IMPL(member, python, use, range, ...) \
  f(::graspxfer::fields::Field{#member, python, use}.with(range), GX_MEMBER(member))
#define GX_FIELD_AS(...) GX_FIELD_AS_IMPL(__VA_ARGS__, ::graspxfer::fields::any, 0)
// A renamed field: GX_FIELD_WAS(member, "old name") (config files may still use the old key).
#define GX_FIELD_WAS(member, old) f(::graspxfer::fields::Field{#member}.renamed_from(old), GX_MEMBER(member))

namespace detail {

[[noreturn]] inline void out_of_range(const std::string& name, const Range& r, double v, bool integral = false) {
  throw std::invalid_argument(name + ": must be " + r.want(integral) + " (got " + format_number(v) + ")");
}

template <class T>
struct is_vector : std::false_type {};
template <class T, class A>
struct is_vector<std::vector<T, A>> : std::true_type {};
template <class T>
struct is_optional : std::false_type {};
template <class T>
struct is_optional<std::optional<T>> : std::true_type {};

template <class S>
void check_struct(const S& s, const std::string& prefix, Use use);

template <class T>
void check_value(const T& v, const std::string& name, const Range& r, Use use) {
  if constexpr (has_fields_v<T>) {
    check_struct(v, name + ".", use);
  } else if constexpr (is_optional<T>::value) {
    if (v) check_value(*v, name, r, use);
  } else if constexpr (is_vector<T>::value) {
    if (r.checks() && !r.contains(static_cast<double>(v.size())))
      throw std::invalid_argument(name + ": must hold at most " + format_number(r.hi) + " items (got " +
                                  format_number(static_cast<double>(v.size())) + ")");
    if constexpr (has_fields_v<typename T::value_type>)
      for (std::size_t i = 0; i < v.size(); ++i) check_struct(v[i], name + "[" + std::to_string(i) + "].", use);
  } else if constexpr (std::is_base_of_v<Eigen::DenseBase<T>, T>) {
    if (!r.checks()) return;
    for (Eigen::Index i = 0; i < v.size(); ++i)
      if (!r.contains(static_cast<double>(v.data()[i]))) out_of_range(name, r, static_cast<double>(v.data()[i]));
  } else if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
    if (r.checks() && !r.contains(static_cast<double>(v)))
      out_of_range(name, r, static_cast<double>(v), std::is_integral_v<T>);
  }
  // bool, enums, strings, poses: nothing to check here (enums are checked by their readers, poses by
  // check_pose where they enter).
}

template <class S>
void check_struct(const S& s, const std::string& prefix, Use use) {
  Fields<S>::visit([&](const Field& field, auto member) {
    if ((field.use & use) == 0u) return;
    check_value(s.*member, prefix + field.key, field.range, use);
  });
}

}  // namespace detail

/// Checks every field of s (and of the structs it holds) against its range; std::invalid_argument
/// "<prefix><dotted field>: must be <range> (got <value>)" for the first one outside. `use`
/// restricts the check to the fields of config files (kConfig) or of Python (kPython).
template <class S>
void check_fields(const S& s, const std::string& prefix, Use use = kBoth) {
  detail::check_struct(s, prefix, use);
}

}  // namespace graspxfer::fields
