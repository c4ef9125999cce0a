#include <graspxfer/core/grasp.hpp>

#include <cmath>
#include <sstream>

#include "common.hpp"

namespace graspxfer::bindings {
namespace {
std::vector<std::string> tags_from(const py::object& tags) {
  if (tags.is_none()) return {};
  if (py::isinstance<py::str>(tags)) throw std::invalid_argument("tags: expected a list of strings, got a string");
  if (!py::isinstance<py::iterable>(tags))
    throw py::type_error("tags: expected a list of strings, got " +
                         std::string(py::str(py::type::of(tags).attr("__name__"))));
  std::vector<std::string> out;
  for (const py::handle t : tags) {
    if (!py::isinstance<py::str>(t))
      throw py::type_error("tags[" + std::to_string(out.size()) + "]: expected a string, got " +
                           std::string(py::str(py::type::of(t).attr("__name__"))));
    out.push_back(t.cast<std::string>());
  }
  return out;
}
Grasp make_grasp(const std::string& name, const Eigen::Matrix4d& pose, double width, const py::object& tags) {
  Grasp g;
  g.pose = Eigen::Isometry3d(pose);
  g.width = width;
  g.name = name;
  g.tags = tags_from(tags);
  check_grasp(g, "grasp");
  return g;
}
}  // namespace

void bind_grasp(py::module_& m) {
  py::class_<Grasp>(m, "Grasp",
                    "A parallel-jaw grasp: pose T_object_grasp (4x4; y = closing axis, z = approach, origin at the "
                    "midpoint between the pads) and the opening width (m).")
      .def(py::init([](const Eigen::Matrix4d& pose, double width, const std::string& name, const py::object& tags) {
             return make_grasp(name, pose, width, tags);
           }),
           py::arg("pose"), py::arg("width"), py::arg("name") = "", py::arg("tags") = py::none())
      .def(py::init([](const std::string& name, const Eigen::Matrix4d& pose, double width, const py::object& tags) {
             return make_grasp(name, pose, width, tags);
           }),
           py::arg("name"), py::arg("pose"), py::arg("width"), py::arg("tags") = py::none(),
           "Grasp(name, pose, width, tags=[]): the order of the template manifest.")
      .def_property(
          "pose", [](const Grasp& g) { return Eigen::Matrix4d(g.pose.matrix()); },
          [](Grasp& g, const Eigen::Matrix4d& T) {
            check_pose(T, "pose");
            g.pose = Eigen::Isometry3d(T);
          },
          "T_object_grasp, (4, 4).")
      .def_property(
          "width", [](const Grasp& g) { return g.width; },
          [](Grasp& g, double w) {
            if (!(w > 0.0) || !std::isfinite(w))
              throw std::invalid_argument("width: must be positive and finite (got " + std::to_string(w) + ")");
            g.width = w;
          },
          "Opening width between the pads, m.")
      .def_property_readonly(
          "position", [](const Grasp& g) -> Eigen::Vector3d { return g.pose.translation(); }, "Grasp centre (3,).")
      .def_property_readonly(
          "rotation", [](const Grasp& g) -> Eigen::Matrix3d { return g.pose.linear(); }, "Rotation (3, 3).")
      .def_readwrite("name", &Grasp::name)
      .def_readwrite("tags", &Grasp::tags)
      .def(py::pickle(
          [](const Grasp& g) { return py::make_tuple(g.name, Eigen::Matrix4d(g.pose.matrix()), g.width, g.tags); },
          [](const py::tuple& t) {
            if (t.size() != 4) throw std::invalid_argument("Grasp: bad pickled state");
            return make_grasp(t[0].cast<std::string>(), t[1].cast<Eigen::Matrix4d>(), t[2].cast<double>(), t[3]);
          }))
      .def("__repr__", [](const Grasp& g) {
        std::ostringstream s;
        const Eigen::Vector3d t = g.pose.translation();
        s << "Grasp(name='" << g.name << "', width=" << g.width << ", position=(" << t.x() << ", " << t.y() << ", "
          << t.z() << "))";
        return s.str();
      });
}

}  // namespace graspxfer::bindings
