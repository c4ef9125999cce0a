#include <graspxfer/grasping/completion.hpp>
#include <graspxfer/perception/perception.hpp>
#include <graspxfer/grasping/pose_refinement.hpp>
#include <graspxfer/core/visibility.hpp>

#include "common.hpp"

#include <optional>

namespace graspxfer::bindings {

void bind_completion(py::module_& m) {
  py::class_<VisibilityOptions>(m, "VisibilityOptions", "Options of visible_points(); keyword arguments set fields.")
      .def(keyword_init<VisibilityOptions>("VisibilityOptions"))
      .def_readwrite("viewpoint", &VisibilityOptions::viewpoint, "The camera in the cloud's frame, (3,), m.")
      .def_readwrite("angle", &VisibilityOptions::angle,
                     "Half-angle of a ray, rad; 0 = 2.5 point spacings over the median range.")
      .def_readwrite("depth_tolerance", &VisibilityOptions::depth_tolerance,
                     "A point nearer by more than this on the same ray hides another, m; 0 = 2 point spacings.")
      .def_readwrite("backface_cosine", &VisibilityOptions::backface_cosine,
                     "With normals: n . v < -backface_cosine (v towards the camera) is a hidden back face.");
  m.def(
      "visible_points",
      [](const py::object& points, const py::object& normals, const VisibilityOptions& o) {
        const CloudArray p = cloud_array(points, "points");
        std::optional<Cloud> n;
        if (!normals.is_none()) n = Cloud(view(cloud_array(normals, "normals")));
        py::gil_scoped_release nogil;
        return visible_points(view(p), n ? &*n : nullptr, o);
      },
      py::arg("points"), py::arg("normals") = py::none(), py::arg("options") = VisibilityOptions{},
      "(N,) bool: the points a camera at options.viewpoint sees (facing it, not hidden along its rays).");
  m.def(
      "is_single_view",
      [](const py::object& points, const Eigen::Vector3d& viewpoint, double min_visible) {
        const CloudArray p = cloud_array(points, "points");
        return is_single_view(view(p), viewpoint, min_visible);
      },
      py::arg("points"), py::arg("viewpoint") = Eigen::Vector3d::Zero(), py::arg("min_visible") = 0.85,
      "Whether the cloud looks like one camera view from viewpoint (outside it, >= min_visible of it visible).");

  py::class_<CompletionOptions>(m, "CompletionOptions",
                                "Shape completion by the warped template; keyword arguments set fields.")
      .def(keyword_init<CompletionOptions>("CompletionOptions"))
      .def_readwrite("enabled", &CompletionOptions::enabled,
                     "Planner: evaluate grasps on the completed model (False: the observed cloud alone, as the paper).")
      .def_readwrite("viewpoint", &CompletionOptions::viewpoint, "The camera in the cloud's frame, (3,), m.")
      .def_readwrite("sensor_noise", &CompletionOptions::sensor_noise,
                     "Carving margin along a ray (depth noise plus the warp's residual), m.")
      .def_readwrite("duplicate_radius", &CompletionOptions::duplicate_radius,
                     "Predicted points this close to an observed point are dropped, m; 0 = 1.5 observed spacings.")
      .def_readwrite("normal_radius", &CompletionOptions::normal_radius,
                     "Observed points take template normals from this far, m; 0 = 2 x the larger point spacing.")
      .def_readwrite("max_distortion", &CompletionOptions::max_distortion,
                     "Predictions where the warp stretches more than this (s_max / s_min) are dropped.");

  py::class_<CompletedObject>(m, "CompletedObject", "The observed cloud plus the template's prediction of the rest.")
      .def_readonly("points", &CompletedObject::points, "(N, 3): observed rows first, then predicted ones, m.")
      .def_readonly("normals", &CompletedObject::normals, "(N, 3) unit outward normals.")
      .def_readonly("observed", &CompletedObject::observed, "(N,) bool: the row came from the observation.")
      .def_readonly("template_point", &CompletedObject::template_point,
                    "(N,) the template point each row corresponds to (-1 when none).")
      .def_readonly("observed_count", &CompletedObject::observed_count)
      .def_readonly("predicted_count", &CompletedObject::predicted_count)
      .def_readonly("carved", &CompletedObject::carved, "Predicted points removed by free-space carving.")
      .def_readonly("duplicates", &CompletedObject::duplicates, "Predicted points dropped next to an observed point.")
      .def_readonly("untrusted", &CompletedObject::untrusted, "Predicted points dropped where the warp is not trusted.")
      .def_readonly("template_normals", &CompletedObject::template_normals,
                    "Observed points that took a template normal.")
      .def_readonly("seconds", &CompletedObject::seconds)
      .def("__len__", [](const CompletedObject& c) { return c.points.rows(); });
  m.def(
      "complete_object",
      [](const py::object& observed, const Template& tmpl, const std::shared_ptr<Warp>& warp, const py::object& normals,
         const CompletionOptions& o) {
        if (!warp) throw std::invalid_argument("warp: must not be None");
        const CloudArray a = cloud_array(observed, "observed");
        std::optional<Cloud> n;
        if (!normals.is_none()) n = Cloud(view(cloud_array(normals, "normals")));
        py::gil_scoped_release nogil;
        if (!n) {
          check_cloud(view(a), "observed");
          n = perception::estimate_normals(view(a), 0.015, o.viewpoint);
        }
        return complete_object(view(a), *n, tmpl, *warp, o);
      },
      py::arg("observed"), py::arg("template"), py::arg("warp"), py::arg("normals") = py::none(),
      py::arg("options") = CompletionOptions{},
      R"doc(Completes one view of an object with its recognised template carried by the warp.

Parameters
----------
observed : (N, 3) array
    The object as seen, metres, camera frame (the camera at options.viewpoint).
template : Template
warp : Warp
    Template frame -> observed frame (e.g. ``recognize(...).warp``).
normals : (N, 3) array, optional
    Estimated normals of the observation (estimated within 15 mm towards the camera when absent).
options : CompletionOptions, optional)doc");

  py::class_<PoseRefinementOptions>(m, "PoseRefinementOptions",
                                    "Bounds of the local search about a transferred grasp; keyword arguments set fields.")
      .def(keyword_init<PoseRefinementOptions>("PoseRefinementOptions"))
      .def_readwrite("enabled", &PoseRefinementOptions::enabled, "Planner: refine every transferred grasp (default False: in physics it lowered grasp success).")
      .def_readwrite("max_closing_shift", &PoseRefinementOptions::max_closing_shift, "+- shift along the closing axis, m.")
      .def_readwrite("max_approach_shift", &PoseRefinementOptions::max_approach_shift, "+- shift along the approach axis, m.")
      .def_readwrite("max_rotation", &PoseRefinementOptions::max_rotation, "+- rotation about the approach axis, rad.")
      .def_readwrite("max_tilt", &PoseRefinementOptions::max_tilt,
                     "+- tilt of the closing axis towards the approach, rad.")
      .def_readwrite("closing_steps", &PoseRefinementOptions::closing_steps, "Grid values along the closing axis (odd).")
      .def_readwrite("approach_steps", &PoseRefinementOptions::approach_steps, "Grid values along the approach (odd).")
      .def_readwrite("rotation_steps", &PoseRefinementOptions::rotation_steps, "Grid values of the rotation (odd).")
      .def_readwrite("tilt_steps", &PoseRefinementOptions::tilt_steps, "Grid values of the tilt (odd).")
      .def_readwrite("robust_steps", &PoseRefinementOptions::robust_steps,
                     "Margin in grid steps at which a pose counts as fully robust along an axis.")
      .def_readwrite("antipodal_weight", &PoseRefinementOptions::antipodal_weight,
                     "Weight of the antipodal score in the pose score.")
      .def_readwrite("displacement_weight", &PoseRefinementOptions::displacement_weight,
                     "Weight of the normalised distance from the transferred pose.")
      .def_readwrite("part_radius", &PoseRefinementOptions::part_radius,
                     "Planner: refined contacts stay within this of the taught contacts on the template, m; 0 = off.");

  py::class_<PoseRefinement>(m, "PoseRefinement", "The refined pose of one grasp.")
      .def_readonly("grasp", &PoseRefinement::grasp, "The refined grasp (the given one when nothing valid was found).")
      .def_readonly("quality", &PoseRefinement::quality)
      .def_readonly("transferred_quality", &PoseRefinement::transferred_quality, "Quality of the given pose.")
      .def_readonly("valid", &PoseRefinement::valid)
      .def_readonly("moved", &PoseRefinement::moved)
      .def_readonly("score", &PoseRefinement::score)
      .def_readonly("robustness", &PoseRefinement::robustness, "Mean capped margin of the refined pose, [0, 1].")
      .def_readonly("transferred_robustness", &PoseRefinement::transferred_robustness)
      .def_readonly("closing_shift", &PoseRefinement::closing_shift, "m")
      .def_readonly("approach_shift", &PoseRefinement::approach_shift, "m")
      .def_readonly("rotation", &PoseRefinement::rotation, "rad")
      .def_readonly("tilt", &PoseRefinement::tilt, "rad")
      .def_readonly("evaluations", &PoseRefinement::evaluations);
  m.def(
      "refine_grasp_pose",
      [](const GraspEvaluator& evaluator, const Grasp& grasp, const PoseRefinementOptions& o) {
        py::gil_scoped_release nogil;
        return refine_grasp_pose(evaluator, grasp, o);
      },
      py::arg("evaluator"), py::arg("grasp"), py::arg("options") = PoseRefinementOptions{},
      "Searches the grid about the grasp's pose for the most robust valid grasp on the evaluator's model.");
}

}  // namespace graspxfer::bindings
