#include <graspxfer/core/visibility.hpp>
#include <graspxfer/grasping/completion.hpp>
#include <graspxfer/grasping/pose_refinement.hpp>
#include <graspxfer/grasping/sampling.hpp>
#include <graspxfer/perception/perception.hpp>

#include "bind_fields.hpp"

#include <optional>

namespace graspxfer::bindings {

namespace {

void bind_completion_and_options(py::module_& m) {
  py::class_<VisibilityOptions> vo(m, "VisibilityOptions",
                                   "Options of visible_points(); keyword arguments set fields.");
  bind_fields(vo);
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

  py::class_<CompletionOptions> co(m, "CompletionOptions",
                                   "Shape completion by the warped template; keyword arguments set fields.");
  bind_fields(co);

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

  py::class_<PoseRefinementOptions> po(
      m, "PoseRefinementOptions",
      "Bounds of the local search about a transferred grasp; keyword arguments set fields.");
  bind_fields(po);

  py::class_<SamplingOptions> so(
      m, "SamplingOptions",
      "Model-free grasp sampling (sample_grasps, support_completion); keyword arguments set fields.");
  bind_fields(so, [](const SamplingOptions& o) { check_sampling_options(o, "SamplingOptions"); });
  py::class_<SupportModel>(m, "SupportModel",
                           "An object model without a template: the observation plus the swept footprint outline.")
      .def_readonly("points", &SupportModel::points)
      .def_readonly("normals", &SupportModel::normals)
      .def_readonly("observed_count", &SupportModel::observed_count)
      .def_readonly("completed_count", &SupportModel::completed_count);
  py::class_<SampledGrasps>(m, "SampledGrasps", "Sampled grasps on a model, best first.")
      .def_readonly("grasps", &SampledGrasps::grasps)
      .def_readonly("qualities", &SampledGrasps::qualities)
      .def_readonly("scores", &SampledGrasps::scores)
      .def_readonly("seeds", &SampledGrasps::seeds)
      .def_readonly("candidates", &SampledGrasps::candidates)
      .def_readonly("valid", &SampledGrasps::valid)
      .def_readonly("seconds", &SampledGrasps::seconds);
}

void bind_sampling_functions(py::module_& m) {
  m.def(
      "support_completion",
      [](const py::object& cloud, const py::object& normals, const std::optional<Eigen::Vector4d>& table_plane,
         const SamplingOptions& o, const std::optional<Eigen::Vector3d>& viewpoint) {
        const CloudArray c = cloud_array(cloud, "cloud");
        const CloudArray n = cloud_array(normals, "normals");
        py::gil_scoped_release nogil;
        return support_completion(view(c), view(n), table_plane, o, viewpoint);
      },
      py::arg("cloud"), py::arg("normals"), py::arg("table_plane") = py::none(), py::arg("options") = SamplingOptions{},
      py::arg("viewpoint") = py::none(),
      "The observed cloud completed down to the table plane (a, b, c, d): the footprint's outline swept up to the seen "
      "height; with the camera's position (viewpoint), a limb's wall is swept down where a round part's far side would "
      "be.");
  m.def(
      "sample_grasps",
      [](const SupportModel& model, const GraspEvaluator& evaluator, const std::optional<Eigen::Vector4d>& table_plane,
         const Eigen::Vector3d& viewpoint, const SamplingOptions& o) {
        py::gil_scoped_release nogil;
        return sample_grasps(model, evaluator, table_plane, viewpoint, o);
      },
      py::arg("model"), py::arg("evaluator"), py::arg("table_plane") = py::none(),
      py::arg("viewpoint") = Eigen::Vector3d::Zero().eval(), py::arg("options") = SamplingOptions{},
      "Antipodal grasps sampled on a model (support_completion()'s) without a template, best first.");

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

}  // namespace

void bind_completion(py::module_& root) {
  py::module_ m = root.def_submodule(
      "completion", "Shape completion by the warped template, visibility, and local grasp-pose refinement.");
  bind_completion_and_options(m);
  bind_sampling_functions(m);
}

}  // namespace graspxfer::bindings
