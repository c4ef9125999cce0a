#pragma once
// Options classes and enums bound from the core's one field list per struct (cpp/src/fields.hpp)
// and one name table per enum (cpp/src/enum_names.hpp):
//
//   bind_fields(cls)           an attribute per field and a keyword constructor, S(**fields)
//   bind_enum<E>(m, name, doc) a py::enum_ whose members are the table's names in PascalCase
//   bind_str_enum<E>(m, ...)   an enum.Enum whose members are also str (their snake names)
//
// The per-field docstrings are the C++ header comments (python/graspxfer/_option_docs.py, set at
// import by graspxfer/__init__.py); each class's `_field_keys` maps its attributes to their C++ names (config keys).
#include "common.hpp"
#include "planner/enum_names.hpp"
#include "planner/fields.hpp"

#include <functional>
#include <string>
#include <type_traits>

namespace graspxfer::bindings {

/// Options classes take their fields as keyword arguments; an unknown name raises
/// UnknownOptionError (a ValueError and a TypeError) naming it.
template <class T>
void set_fields(py::object& self, const py::kwargs& kw, const char* type) {
  for (const auto& item : kw) {
    const std::string key = py::str(item.first);
    if (key.empty() || key[0] == '_' || !py::hasattr(self, key.c_str())) {
      PyErr_SetString(unknown_option_error().ptr(), (std::string(type) + ": unknown option '" + key + "'").c_str());
      throw py::error_already_set();
    }
    self.attr(key.c_str()) = item.second;
  }
}

/// A py::init for an options struct whose fields are set by keyword arguments; `check` (if any)
/// validates the result.
template <class T>
auto keyword_init(const char* type, std::function<void(const T&)> check = nullptr) {
  return py::init([type, check](const py::kwargs& kw) {
    py::object self = py::cast(T{});
    set_fields<T>(self, kw, type);
    T out = self.cast<T>();
    if (check) check(out);
    return out;
  });
}

/// `options` (an S, or None for the defaults) with the keyword arguments `overrides` set on a copy:
/// f(x, options=None, **overrides). An unknown name raises UnknownOptionError naming `call`.
template <class T>
T with_overrides(const py::object& options, const py::kwargs& overrides, const char* call) {
  if (!options.is_none() && !py::isinstance<T>(options))
    throw py::type_error(std::string(call) + ": options must be a " + fields::Fields<T>::name + " or None, got " +
                         std::string(py::str(py::repr(options))));
  py::object self = py::cast(options.is_none() ? T{} : options.cast<T>());
  set_fields<T>(self, overrides, call);
  return self.cast<T>();
}

/// Python-side class of a string enum (bind_str_enum), by C++ type.
template <class E>
py::handle& str_enum_class() {
  static py::handle cls;
  return cls;
}

/// `e` as its string-enum member (PlanStatus.Ok == "ok").
template <class E>
py::object str_enum_value(E e) {
  return str_enum_class<E>()(enums::name_of(e));
}

/// A str or a member of the string enum as E; ValueError naming `what` and the choices otherwise.
template <class E>
E parse_str_enum(const py::handle& obj, const char* what) {
  E e{};
  if (py::isinstance<py::str>(obj) && enums::parse(obj.cast<std::string>(), e)) return e;
  const std::string got =
      py::isinstance<py::str>(obj) ? "'" + obj.cast<std::string>() + "'" : std::string(py::str(py::repr(obj)));
  throw std::invalid_argument(std::string(what) + ": expected " + enums::choices<E>("'", ", ", " or ") + ", got " +
                              got);
}

namespace detail_fields {

template <class S, class Cls>
struct FieldBinder {
  Cls& cls;
  py::dict& keys;

  template <class M>
  void operator()(const fields::Field& field, M S::*member) {
    if (!field.in_python()) return;
    const char* name = field.python_name();
    bind(name, member);
    keys[name] = field.key;
    // the C++ name (where the attribute differs) and the old name of a renamed field: deprecated aliases
    for (const char* alias : {field.python ? field.key : nullptr, field.was}) {
      if (!alias) continue;
      const std::string warn = std::string(fields::Fields<S>::name) + "." + alias + " is deprecated: use ." + name;
      cls.def_property(
          alias,
          [name, warn](py::object self) {
            if (PyErr_WarnEx(PyExc_DeprecationWarning, warn.c_str(), 1) < 0) throw py::error_already_set();
            return self.attr(name);
          },
          [name, warn](py::object self, py::object v) {
            if (PyErr_WarnEx(PyExc_DeprecationWarning, warn.c_str(), 1) < 0) throw py::error_already_set();
            self.attr(name) = v;
          },
          (std::string("Deprecated alias of ") + name + ".").c_str());
    }
  }

  template <class M>
  void bind(const char* name, M S::*member) {
    if constexpr (std::is_same_v<M, Eigen::Isometry3d>) {
      // (4, 4) arrays; a matrix that is no rigid transform raises ValueError naming the field
      cls.def_property(
          name, [member](const S& s) -> Eigen::Matrix4d { return (s.*member).matrix(); },
          [member, name](S& s, const Eigen::Matrix4d& T) {
            check_pose(T, name);
            Eigen::Isometry3d out;
            out.matrix() = T;
            s.*member = out;
          });
    } else if constexpr (std::is_same_v<M, RankBy> || std::is_same_v<M, UnknownObjects> ||
                         std::is_same_v<M, cpd::Stop> || std::is_same_v<M, cpd::EStep> ||
                         std::is_same_v<M, cpd::Precision>) {
      // a string enum: str values (and the enum's members, which are str)
      cls.def_property(
          name, [member](const S& s) { return str_enum_value(s.*member); },
          [member, name](S& s, const py::object& v) { s.*member = parse_str_enum<M>(v, name); });
    } else {
      cls.def_readwrite(name, member);
    }
  }
};

}  // namespace detail_fields

/// Binds every Python field of S (fields.hpp) as an attribute and adds the keyword constructor
/// S(**fields); `check` (if any) validates what the constructor made.
template <class S, class... Options>
py::class_<S, Options...>& bind_fields(py::class_<S, Options...>& cls,
                                       typename std::common_type<std::function<void(const S&)>>::type check = nullptr) {
  py::dict keys;
  fields::Fields<S>::visit(detail_fields::FieldBinder<S, py::class_<S, Options...>>{cls, keys});
  cls.attr("_field_keys") = keys;
  cls.def(keyword_init<S>(fields::Fields<S>::name, std::move(check)));
  return cls;
}

/// A py::enum_ with a member per name of the table (PascalCase: "kdl_nr" -> KdlNr).
template <class E>
py::enum_<E> bind_enum(py::handle scope, const char* name, const char* doc) {
  py::enum_<E> e(scope, name, doc);
  for (const auto& n : enums::Names<E>::values) e.value(enums::pascal_case(n.name).c_str(), n.value, n.doc);
  return e;
}

/// An enum.Enum that is also str: members PascalCase, values the snake names, so that
/// PlanStatus.NoObject == "no_object", f"{member}" and json.dumps give the name, and str keys find it.
template <class E>
py::object bind_str_enum(py::module_& m, const char* name, const char* doc) {
  py::list members;
  for (const auto& n : enums::Names<E>::values) members.append(py::make_tuple(enums::pascal_case(n.name), n.name));
  py::module_ builtins = py::module_::import("builtins");
  py::object str_type = builtins.attr("str");
  py::object cls = py::module_::import("enum").attr("Enum")(name, members, py::arg("module") = m.attr("__name__"),
                                                            py::arg("qualname") = name, py::arg("type") = str_type);
  cls.attr("__str__") = str_type.attr("__str__");
  cls.attr("__format__") = str_type.attr("__format__");
  cls.attr("__hash__") = str_type.attr("__hash__");
  std::string d = std::string(doc) + "\n\nMembers are str, equal to their value:";
  for (const auto& n : enums::Names<E>::values)
    d += std::string("\n  ") + enums::pascal_case(n.name) + " = '" + n.name + "'" +
         (n.doc ? std::string(": ") + n.doc : "");
  cls.attr("__doc__") = d;
  m.attr(name) = cls;
  str_enum_class<E>() = cls.inc_ref();
  return cls;
}

}  // namespace graspxfer::bindings
