#include <graspxfer/grasping/quality.hpp>

#include "bind_fields.hpp"

namespace graspxfer::bindings {
namespace {

ContactPair pair_of(const py::object& obj, const char* name) {
  const CloudArray a = cloud_array(obj, name);
  if (a.shape(0) != 2) throw std::invalid_argument(std::string(name) + ": expected shape (2, 3), got " + shape_of(a));
  return view(a);
}

std::vector<Grasp> grasp_list(const py::iterable& grasps) {
  std::vector<Grasp> out;
  for (const auto& g : grasps) {
    if (!py::isinstance<Grasp>(g))
      throw py::type_error("grasps[" + std::to_string(out.size()) + "]: expected a graspxfer.Grasp, got " +
                           std::string(py::str(py::type::of(g).attr("__name__"))));
    out.push_back(g.cast<Grasp>());
  }
  return out;
}

constexpr const char* kOptionsDoc = R"doc(Parameters of the grasp quality evaluation (lengths in metres).

Parameters
----------
    search_radius : float
        Points this close to the closing axis are contact candidates; at least the cloud's point spacing.
    contact_depth : float
        Points within this of a jaw's first point along the axis form its contact patch; points near
        the axis that all lie within it of each other are one surface (NoContact).
    axis_tolerance : float
        A contact farther than this from the axis makes the grasp OffAxis; the bound grows to the
        cloud's spacing at the contact (nearest-neighbour distance), up to search_radius.
    max_opening : float
        Gripper's maximum opening; contacts farther apart are TooWide.
    friction : float
        Coulomb friction coefficient mu (antipodal test, epsilon).
    torsional_friction : float
        Soft-finger torsion limit per unit normal force, m (epsilon).
    friction_cone_edges : int
        Edges of the polygon replacing each friction cone (epsilon).
    oriented_normals : bool
        True: normals point out of the object and an inward one fails the cone test; False: sign ignored.
    ignore_approach_tilt : bool
        True (default): the cone test and antipodal score use the normals' components across the
        approach axis only (a flat pad rests on a flank that slopes along the approach); False: full 3-D angle.
    characteristic_length : float
        Torque scaling length L; 0 = RMS radius of the cloud about the reference point.
    centre_of_mass : (3,) array or None
        Reference point of the wrenches; None = the cloud centroid.
    num_threads : int
        Batch threads; 0 = OpenMP's default.)doc";

}  // namespace

namespace {

void bind_evaluator(py::module_& m) {
  bind_str_enum<QualityStatus>(m, "QualityStatus", "Why a grasp was rejected (Ok when it was not).");

  py::class_<QualityOptions> qo(m, "QualityOptions", kOptionsDoc);
  bind_fields(qo);

  py::class_<GraspQuality>(m, "GraspQuality", "The evaluation of one grasp; metrics are -1 unless status is Ok.")
      .def_property_readonly(
          "status", [](const GraspQuality& q) { return str_enum_value(q.status); },
          "QualityStatus (a str: 'ok', 'too_wide', ...).")
      .def_readonly("reason", &GraspQuality::reason, "Why the grasp was rejected; empty when Ok.")
      .def_readonly("contacts", &GraspQuality::contacts, "(2, 3): row 0 the -y jaw's contact, row 1 the +y jaw's.")
      .def_readonly("normals", &GraspQuality::normals, "(2, 3) outward unit normals at the contacts.")
      .def_readonly("points_near_axis", &GraspQuality::points_near_axis,
                    "Candidate points on each side of the grasp centre (s <= 0, s > 0).")
      .def_readonly("axis_offsets", &GraspQuality::axis_offsets, "Distance of each contact from the axis, m.")
      .def_readonly("axis_tolerances", &GraspQuality::axis_tolerances,
                    "The OffAxis bound at each contact: axis_tolerance grown to the cloud's spacing there "
                    "(nearest-neighbour distance), at most search_radius, m.")
      .def_readonly("cone_angles", &GraspQuality::cone_angles,
                    "Angle between each jaw's pushing direction (+-y) and the inward normal (its part across the "
                    "approach with ignore_approach_tilt), rad.")
      .def_readonly("width", &GraspQuality::width, "Distance between the contacts, m.")
      .def_readonly("isotropy", &GraspQuality::isotropy, "Eq. 20: s_min(G) / s_max(G).")
      .def_readonly("epsilon", &GraspQuality::epsilon, "Ferrari-Canny L1 epsilon.")
      .def_readonly("antipodal_score", &GraspQuality::antipodal_score, "1 - max(cone_angles) / atan(friction).")
      .def_readonly("seconds", &GraspQuality::seconds)
      .def_property_readonly("ok", &GraspQuality::ok)
      .def("__repr__", [](const GraspQuality& q) {
        return "GraspQuality(status=" + std::string(to_string(q.status)) + ", isotropy=" + std::to_string(q.isotropy) +
               ", epsilon=" + std::to_string(q.epsilon) + ", antipodal_score=" + std::to_string(q.antipodal_score) +
               ", width=" + std::to_string(q.width) + ")";
      });

  py::class_<GraspEvaluator>(m, "GraspEvaluator",
                             "An object cloud with its kd-tree, built once and queried for any number of grasps.")
      .def(py::init([](const py::object& cloud, const py::object& normals, const QualityOptions& options) {
             const CloudArray c = cloud_array(cloud, "cloud"), n = cloud_array(normals, "normals");
             py::gil_scoped_release nogil;
             return GraspEvaluator(view(c), view(n), options);
           }),
           py::arg("cloud"), py::arg("normals"), py::arg("options") = QualityOptions{},
           R"doc(Parameters
----------
    cloud : (N, 3) array
        Object points, metres, in the frame the grasp poses are given in.
    normals : (N, 3) array
        One normal per point (any non-zero length).
    options : QualityOptions)doc")
      .def(
          "evaluate",
          [](const GraspEvaluator& e, const Grasp& grasp) {
            py::gil_scoped_release nogil;
            return e.evaluate(grasp);
          },
          py::arg("grasp"), "Evaluates one grasp -> GraspQuality.")
      .def(
          "evaluate",
          [](const GraspEvaluator& e, const py::iterable& grasps) {
            const std::vector<Grasp> list = grasp_list(grasps);
            py::gil_scoped_release nogil;
            return e.evaluate(list);
          },
          py::arg("grasps"), "Evaluates every grasp of a sequence, in parallel -> list of GraspQuality.")
      .def_property_readonly("reference_point", &GraspEvaluator::reference_point)
      .def_property_readonly("characteristic_length", &GraspEvaluator::characteristic_length)
      .def_property_readonly("options", &GraspEvaluator::options)
      .def("__len__", &GraspEvaluator::size);

  m.def(
      "evaluate_grasp",
      [](const py::object& cloud, const py::object& normals, const Grasp& grasp, const QualityOptions& options) {
        const CloudArray c = cloud_array(cloud, "cloud"), n = cloud_array(normals, "normals");
        py::gil_scoped_release nogil;
        return evaluate_grasp(view(c), view(n), grasp, options);
      },
      py::arg("cloud"), py::arg("normals"), py::arg("grasp"), py::arg("options") = QualityOptions{},
      "Quality of one grasp on a cloud (use GraspEvaluator for many grasps on one object).");
  m.def(
      "evaluate_grasps",
      [](const py::object& cloud, const py::object& normals, const py::iterable& grasps,
         const QualityOptions& options) {
        const CloudArray c = cloud_array(cloud, "cloud"), n = cloud_array(normals, "normals");
        const std::vector<Grasp> list = grasp_list(grasps);
        py::gil_scoped_release nogil;
        return evaluate_grasps(view(c), view(n), list, options);
      },
      py::arg("cloud"), py::arg("normals"), py::arg("grasps"), py::arg("options") = QualityOptions{},
      "Quality of many grasps on one cloud, in parallel with the GIL released -> list of GraspQuality.");
  m.def(
      "grasp_map",
      [](const py::object& contacts, const py::object& normals, const Eigen::Vector3d& reference, double length) {
        return grasp_map(pair_of(contacts, "contacts"), pair_of(normals, "normals"), reference, length);
      },
      py::arg("contacts"), py::arg("normals"), py::arg("reference"), py::arg("characteristic_length"),
      "The (6, 8) soft-finger grasp map of two contacts (rows: force, torque / L).");
}

void bind_quality_measures(py::module_& m) {
  m.def(
      "primitive_wrenches",
      [](const py::object& contacts, const py::object& inward_normals, const Eigen::Vector3d& reference, double length,
         double friction, double torsional_friction, int edges, const Eigen::Vector3d& tangent) {
        return primitive_wrenches(pair_of(contacts, "contacts"), pair_of(inward_normals, "inward_normals"), reference,
                                  length, friction, torsional_friction, edges, tangent);
      },
      py::arg("contacts"), py::arg("inward_normals"), py::arg("reference"), py::arg("characteristic_length"),
      py::arg("friction"), py::arg("torsional_friction"), py::arg("edges"),
      py::arg("tangent") = Eigen::Vector3d::UnitX().eval(),
      "The (4 * edges, 6) primitive wrenches (f, tau / L) of two soft-finger contacts.");
  m.def(
      "ferrari_canny_l1",
      [](const py::object& contacts, const py::object& inward_normals, const Eigen::Vector3d& reference, double length,
         double friction, double torsional_friction, int edges, const Eigen::Vector3d& tangent) {
        return ferrari_canny_l1(pair_of(contacts, "contacts"), pair_of(inward_normals, "inward_normals"), reference,
                                length, friction, torsional_friction, edges, tangent);
      },
      py::arg("contacts"), py::arg("inward_normals"), py::arg("reference"), py::arg("characteristic_length"),
      py::arg("friction"), py::arg("torsional_friction"), py::arg("edges"),
      py::arg("tangent") = Eigen::Vector3d::UnitX().eval(),
      "Ferrari-Canny L1 epsilon of two soft-finger contacts (0 without force closure).");
}

}  // namespace

void bind_quality(py::module_& root) {
  py::module_ m = root.def_submodule(
      "quality",
      "Grasp quality (paper section IV.B): contacts, soft-finger isotropy, Ferrari-Canny epsilon, antipodal score.");
  bind_evaluator(m);
  bind_quality_measures(m);
}

}  // namespace graspxfer::bindings
