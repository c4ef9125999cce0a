// The one PYBIND11_MODULE: each core module registers itself through its bind_<module>.cpp.
#include "common.hpp"

namespace graspxfer::bindings {
void bind_types(py::module_& m);
void bind_registration(py::module_& m);
void bind_kinematics(py::module_& m);
void bind_io(py::module_& m);
void bind_perception(py::module_& m);
void bind_grasp(py::module_& m);
void bind_quality(py::module_& m);
void bind_collision(py::module_& m);
void bind_orientation_search(py::module_& m);
void bind_completion(py::module_& m);
void bind_templates(py::module_& m);
void bind_recognition(py::module_& m);
void bind_transfer(py::module_& m);
void bind_planner(py::module_& m);

namespace {
// Sets __all__ of `m` and of every submodule below it to their public names (not modules, no
// leading underscore), sorted: each Python module re-exports its binding module's names from
// there, so a name is listed once, where it is bound.
void set_all(py::module_ m) {
  py::list names;
  std::vector<py::module_> subs;
  for (const auto& item : py::reinterpret_borrow<py::dict>(m.attr("__dict__"))) {
    const std::string key = py::str(item.first);
    if (key.empty() || key[0] == '_') continue;
    if (PyModule_Check(item.second.ptr()))
      subs.push_back(py::reinterpret_borrow<py::module_>(item.second));
    else
      names.append(key);
  }
  names.attr("sort")();
  m.attr("__all__") = names;
  for (const auto& s : subs) set_all(s);
}
}  // namespace
}  // namespace graspxfer::bindings

PYBIND11_MODULE(_core, m) {
  m.doc() = "graspxfer C++ core";
  m.attr("__version__") = GRASPXFER_VERSION_STRING;
  graspxfer::bindings::bind_types(m);
  graspxfer::bindings::bind_registration(m);
  graspxfer::bindings::bind_kinematics(m);
  graspxfer::bindings::bind_io(m);
  graspxfer::bindings::bind_perception(m);
  graspxfer::bindings::bind_grasp(m);
  graspxfer::bindings::bind_quality(m);
  graspxfer::bindings::bind_collision(m);
  graspxfer::bindings::bind_orientation_search(m);
  graspxfer::bindings::bind_completion(m);
  graspxfer::bindings::bind_templates(m);
  graspxfer::bindings::bind_recognition(m);
  graspxfer::bindings::bind_transfer(m);
  graspxfer::bindings::bind_planner(m);
  graspxfer::bindings::set_all(m);
}
