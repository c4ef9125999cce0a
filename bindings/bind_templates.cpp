#include <graspxfer/core/grasp.hpp>
#include <graspxfer/recognition/templates.hpp>

#include "common.hpp"

namespace graspxfer::bindings {
namespace {

Eigen::Isometry3d pose_from(const Eigen::Matrix4d& T, const char* name) {
  check_pose(T, name);
  Eigen::Isometry3d P;
  P.matrix() = T;
  return P;
}

Cloud cloud_from(const py::object& obj, const char* name) {
  const CloudArray a = cloud_array(obj, name);
  return view(a);
}

}  // namespace

namespace {

void bind_template_classes(py::module_& m) {
  py::class_<Template>(m, "Template", "One example object of a category with the grasps taught on it.")
      .def(py::init([](const std::string& category, const std::string& name, const py::object& cloud,
                       const py::object& normals, const std::vector<Grasp>& grasps) {
             const CloudArray a = cloud_array(cloud, "cloud");
             const Cloud n = optional_cloud(normals, "normals");
             return make_template(category, name, view(a), grasps, n);
           }),
           py::arg("category"), py::arg("name"), py::arg("cloud"), py::arg("normals") = py::none(),
           py::arg("grasps") = std::vector<Grasp>{},
           R"doc(Parameters
----------
category, name : str
cloud : (N, 3) array
    Surface points in the object frame, metres (N >= 20).
normals : (N, 3) array, optional
    Unit outward normals; estimated (pointing away from the centroid) when omitted.
grasps : list of Grasp
    Taught grasps, poses T_object_grasp.)doc")
      .def_readwrite("category", &Template::category)
      .def_readwrite("name", &Template::name)
      .def_property(
          "cloud", [](const Template& t) { return t.cloud; },
          [](Template& t, const py::object& c) { t.cloud = cloud_from(c, "cloud"); }, "(N, 3) points, metres.")
      .def_property(
          "normals", [](const Template& t) { return t.normals; },
          [](Template& t, const py::object& c) { t.normals = cloud_from(c, "normals"); }, "(N, 3) unit normals.")
      .def_readwrite("grasps", &Template::grasps, "Taught grasps (a copy: assign a new list to change them).")
      .def_readwrite("min_rigid_coverage", &Template::min_rigid_coverage,
                     "The fraction of an object this template's rigid fit must cover for it to call the object "
                     "known; negative (the default): RecognitionOptions.min_rigid_coverage applies. Set by "
                     "graspxfer.recognition.calibrate_rigid_coverage from example scans of the category.")
      .def(py::pickle(
          [](const Template& t) {
            return py::make_tuple(t.category, t.name, t.cloud, t.normals, t.grasps, t.min_rigid_coverage);
          },
          [](const py::tuple& s) {
            if (s.size() != 5 && s.size() != 6) throw std::invalid_argument("Template: bad pickled state");
            Template t{s[0].cast<std::string>(), s[1].cast<std::string>(), cloud_from(s[2], "cloud"),
                       cloud_from(s[3], "normals"), s[4].cast<std::vector<Grasp>>()};
            if (s.size() == 6) t.min_rigid_coverage = s[5].cast<double>();
            check_template(t, "unpickled template");
            return t;
          }))
      .def(
          "check", [](const Template& t) { check_template(t, "template"); },
          "Raises ValueError naming the field at fault unless the template is usable.")
      .def("__repr__", [](const Template& t) {
        return "Template('" + t.category + "', '" + t.name + "', " + std::to_string(t.cloud.rows()) + " points, " +
               std::to_string(t.grasps.size()) + " grasps)";
      });

  py::class_<TemplateDatabase>(m, "TemplateDatabase",
                               "Templates with unique names, stored as a folder: templates.json + one cloud per "
                               "template.")
      .def(py::init([](const std::vector<Template>& templates) {
             TemplateDatabase db;
             for (const auto& t : templates) db.add(t);
             return db;
           }),
           py::arg("templates") = std::vector<Template>{})
      .def_static(
          "load",
          [](const py::object& dir_arg) {
            const std::string dir = path_arg(dir_arg, "dir");
            py::gil_scoped_release nogil;
            return TemplateDatabase::load(dir);
          },
          py::arg("dir"),
          "Reads and validates a database folder. Raises graspxfer.FileFormatError (unreadable file) or "
          "graspxfer.ConfigError (invalid value), naming the file and field.")
      .def(
          "save",
          [](const TemplateDatabase& db, const py::object& dir_arg) {
            const std::string dir = path_arg(dir_arg, "dir");
            py::gil_scoped_release nogil;
            db.save(dir);
          },
          py::arg("dir"), "Writes the database atomically: an interrupted save leaves the previous one intact.")
      .def("add", &TemplateDatabase::add, py::arg("template"),
           "Appends a template (ValueError if invalid or its name is taken).")
      .def("remove", &TemplateDatabase::remove, py::arg("name"),
           "Removes a template by name; returns whether it existed.")
      .def("find", &TemplateDatabase::find, py::arg("name"), "Index of the template called `name`, or -1.")
      .def_property_readonly("templates", &TemplateDatabase::templates, "The templates (copies).")
      .def_property_readonly("categories", &TemplateDatabase::categories, "Distinct categories, first-seen order.")
      .def("__len__", &TemplateDatabase::size)
      .def("__getitem__",
           [](const TemplateDatabase& db, py::ssize_t i) {
             const auto n = static_cast<py::ssize_t>(db.size());
             if (i < 0) i += n;
             if (i < 0 || i >= n) throw py::index_error("template index out of range");
             return db.at(static_cast<std::size_t>(i));
           })
      .def("__repr__", [](const TemplateDatabase& db) {
        return "TemplateDatabase(" + std::to_string(db.size()) + " templates, " +
               std::to_string(db.categories().size()) + " categories)";
      });

  m.attr("TEMPLATE_SCHEMA_VERSION") = kTemplateSchemaVersion;
}

void bind_teach(py::module_& m) {
  m.def(
      "teach_template",
      [](const std::string& category, const std::string& name, const py::object& cloud,
         const std::vector<Grasp>& grasps, const py::object& T_base_camera, const py::object& normals) {
        const CloudArray a = cloud_array(cloud, "cloud");
        const Cloud n = optional_cloud(normals, "normals");
        if (T_base_camera.is_none()) {
          py::gil_scoped_release nogil;
          return teach_template(category, name, view(a), grasps, n);
        }
        const Eigen::Isometry3d T = pose_from(T_base_camera.cast<Eigen::Matrix4d>(), "T_base_camera");
        py::gil_scoped_release nogil;
        return teach_template(category, name, view(a), grasps, T, n);
      },
      py::arg("category"), py::arg("name"), py::arg("cloud"), py::arg("grasps"), py::arg("T_base_camera") = py::none(),
      py::arg("normals") = py::none(),
      R"doc(Builds a template from a camera view and taught grasps.

Parameters
----------
category, name : str
cloud : (N, 3) array
    The object in the camera frame, metres.
grasps : list of Grasp
    Poses T_camera_grasp, or T_base_grasp when `T_base_camera` is given (kinesthetic teaching).
T_base_camera : (4, 4) array, optional
    Pose of the camera in the robot base frame.
normals : (N, 3) array, optional
    Normals in the camera frame; estimated (towards the camera) when omitted.

Returns
-------
Template
    Object frame = camera axes at the cloud centroid; grasps as T_object_grasp.)doc");
}

}  // namespace

void bind_templates(py::module_& root) {
  py::module_ m = root.def_submodule(
      "templates", "Category templates (one example object with its taught grasps) and their database.");
  bind_template_classes(m);
  bind_teach(m);
}

}  // namespace graspxfer::bindings
