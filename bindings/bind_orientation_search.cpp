#include <graspxfer/grasping/orientation_search.hpp>

#include "bind_fields.hpp"

namespace graspxfer::bindings {
namespace {

Eigen::Matrix4d mat(const Eigen::Isometry3d& T) { return T.matrix(); }

// A Python callable T_base_tcp (4, 4) -> joints or None, as an IkFunction (takes the GIL per call).
IkFunction ik_of(const py::object& ik) {
  if (!PyCallable_Check(ik.ptr())) throw std::invalid_argument("ik: expected a callable T_base_tcp -> joints or None");
  return [ik](const Eigen::Isometry3d& T) -> std::optional<Eigen::VectorXd> {
    py::gil_scoped_acquire gil;
    py::object r = ik(Eigen::Matrix4d(T.matrix()));
    if (r.is_none()) return std::nullopt;
    try {
      return r.cast<Eigen::VectorXd>();
    } catch (const py::cast_error&) {
      throw std::invalid_argument("ik: must return a 1-D array of joint values or None, got " +
                                  std::string(py::str(py::type::handle_of(r))));
    }
  };
}

}  // namespace

namespace {

void bind_orientation_types(py::module_& m) {
  bind_str_enum<OrientationSearchStatus>(m, "OrientationSearchStatus", "Outcome of the orientation search.");

  py::class_<OrientationSearchOptions> rfo(m, "OrientationSearchOptions",
                                           R"doc(Parameters of the orientation search (eq. 21).

Parameters
----------
    num_rotations : int
        Samples over 360 deg about the grasp axis (the original included).
    include_flipped : bool
        Also try the gripper turned by pi about its approach axis (fingers swapped).
    infeasible_cost : float
        C of eq. 21, added for an IK failure and for a collision; must exceed 1.
    skip_negative_quality : bool
        Skip candidates whose quality is negative.
    max_candidates : int
        Search at most this many candidates (0 = all).
    exhaustive : bool
        Evaluate every sample of each searched candidate instead of stopping at the first feasible one.
    backoff_step : float
        m; a colliding gripper is drawn back along its approach axis in these steps until free (0 = never).
    min_tip_reach : float
        m; the fingertips must still reach this far past the grasp centre, which bounds the backoff
        at gripper.finger_tip - min_tip_reach.
    prefer_full_depth : bool
        Search every orientation of a candidate at its own depth before any backed-off one (a
        gripper drawn back holds the part with the ends of its pads); on by default.
    min_pad_cover : float
        In [0, 1]; backing off keeps at least this fraction of the object's extent along the
        approach between the pads (CollisionScene.pad_span) covered by the pads; 0 = no such bound.
    approach_distance : float
        m; the straight approach starts this far behind the grasp along -z, and the gripper swept
        over it must be free (0 = only the grasp pose is checked).
    T_grasp_tcp : (4, 4) array
        The robot's TCP frame in the gripper frame; IK gets T_base_object @ T_object_grasp @ T_grasp_tcp.)doc");
  bind_fields(rfo);

  py::class_<OrientationSample>(m, "OrientationSample", "One sampled orientation of a candidate.")
      .def_readonly("angle", &OrientationSample::angle, "Rotation about the grasp axis, rad, in (-pi, pi].")
      .def_readonly("flipped", &OrientationSample::flipped)
      .def_property_readonly("T_object_grasp", [](const OrientationSample& s) { return mat(s.T_object_grasp); })
      .def_readonly("backoff", &OrientationSample::backoff, "m drawn back along the approach axis when evaluated.")
      .def_readonly("deviation", &OrientationSample::deviation, "1 - |q(R0) . q(Ri)|.")
      .def_readonly("evaluated", &OrientationSample::evaluated)
      .def_readonly("collides", &OrientationSample::collides, "In collision at the grasp or on its approach.")
      .def_readonly("approach_blocked", &OrientationSample::approach_blocked,
                    "Free at the grasp (after any backoff) but not on the straight approach to it.")
      .def_readonly("outside_limits", &OrientationSample::outside_limits,
                    "Its approach is outside approach_cone_axis / angle or below min_approach_elevation.")
      .def_readonly("ik_tried", &OrientationSample::ik_tried)
      .def_readonly("ik_ok", &OrientationSample::ik_ok)
      .def_readonly("arm_blocked", &OrientationSample::arm_blocked, "Reachable, but the arm check refused it.")
      .def_readonly("cost", &OrientationSample::cost, "Eq. 21; inf when not evaluated.");
  py::class_<CandidateReport>(m, "CandidateReport", "What the search did with one candidate.")
      .def_readonly("index", &CandidateReport::index, "Position in the input list.")
      .def_readonly("quality", &CandidateReport::quality)
      .def_readonly("skipped", &CandidateReport::skipped)
      .def_readonly("feasible", &CandidateReport::feasible)
      .def_readonly("samples_evaluated", &CandidateReport::samples_evaluated)
      .def_readonly("collisions", &CandidateReport::collisions, "Evaluated samples in collision at every backoff.")
      .def_readonly("approach_collisions", &CandidateReport::approach_collisions,
                    "Of the collisions, samples free at the grasp but not on the approach.")
      .def_readonly("outside_limits", &CandidateReport::outside_limits,
                    "Evaluated samples whose approach is outside the approach limits.")
      .def_readonly("backed_off", &CandidateReport::backed_off, "Evaluated samples freed by backing off.")
      .def_readonly("ik_failures", &CandidateReport::ik_failures)
      .def_readonly("arm_collisions", &CandidateReport::arm_collisions, "Reachable samples the arm check refused.")
      .def_readonly("arm_reason", &CandidateReport::arm_reason, "The arm check's reason for the first of them.")
      .def_readonly("best_sample", &CandidateReport::best_sample)
      .def_readonly("reason", &CandidateReport::reason)
      .def_readonly("samples", &CandidateReport::samples);
  py::class_<OrientationSearchResult>(m, "OrientationSearchResult", "The outcome of the orientation search.")
      .def_property_readonly(
          "status", [](const OrientationSearchResult& r) { return str_enum_value(r.status); },
          "OrientationSearchStatus (a str: 'ok', 'no_candidates', ...).")
      .def_readonly("message", &OrientationSearchResult::message)
      .def_readonly("candidate", &OrientationSearchResult::candidate, "Input index of the chosen candidate (-1: none).")
      .def_readonly("grasp", &OrientationSearchResult::grasp, "The chosen candidate with its refined pose.")
      .def_property_readonly("T_base_grasp", [](const OrientationSearchResult& r) { return mat(r.T_base_grasp); })
      .def_property_readonly("T_base_tcp", [](const OrientationSearchResult& r) { return mat(r.T_base_tcp); })
      .def_readonly("joints", &OrientationSearchResult::joints)
      .def_readonly("angle", &OrientationSearchResult::angle)
      .def_readonly("flipped", &OrientationSearchResult::flipped)
      .def_readonly("backoff", &OrientationSearchResult::backoff,
                    "m, the chosen gripper's draw-back along its approach axis.")
      .def_readonly("deviation", &OrientationSearchResult::deviation)
      .def_readonly("cost", &OrientationSearchResult::cost)
      .def_readonly("ik_calls", &OrientationSearchResult::ik_calls)
      .def_readonly("candidates", &OrientationSearchResult::candidates)
      .def_readonly("seconds", &OrientationSearchResult::seconds)
      .def_property_readonly("ok", &OrientationSearchResult::ok)
      .def("__repr__", [](const OrientationSearchResult& r) {
        return "OrientationSearchResult(status=" + std::string(to_string(r.status)) + ", message='" + r.message + "')";
      });

  m.def(
      "orientation_samples",
      [](const Grasp& grasp, const OrientationSearchOptions& options) { return orientation_samples(grasp, options); },
      py::arg("grasp"), py::arg("options") = OrientationSearchOptions{},
      "The sampled orientations of one grasp, in increasing deviation (not evaluated).");
}

void bind_refine_orientation(py::module_& m) {
  m.def(
      "search_orientations",
      [](const std::vector<Grasp>& candidates, const py::iterable& qualities, const Eigen::Matrix4d& T_base_object,
         const py::object& ik, const CollisionScene* scene, const OrientationSearchOptions& options) {
        check_pose(T_base_object, "T_base_object");
        const Eigen::Isometry3d T(T_base_object);
        std::vector<GraspQuality> gq;
        std::vector<double> dq;
        bool structured = true;
        for (const auto& q : qualities) {
          if (!py::isinstance<GraspQuality>(q) && !py::isinstance<py::float_>(q) && !py::isinstance<py::int_>(q) &&
              !py::hasattr(q, "__float__"))
            throw py::type_error("qualities[" + std::to_string(gq.size() + dq.size()) +
                                 "]: expected a GraspQuality or a number, got " +
                                 std::string(py::str(py::type::of(q).attr("__name__"))));
          if (structured && py::isinstance<GraspQuality>(q)) {
            gq.push_back(q.cast<GraspQuality>());
          } else {
            if (structured) {
              for (const GraspQuality& g : gq) dq.push_back(g.isotropy);
              structured = false;
            }
            dq.push_back(py::isinstance<GraspQuality>(q) ? q.cast<GraspQuality>().isotropy : q.cast<double>());
          }
        }
        const IkFunction f = ik_of(ik);
        py::gil_scoped_release nogil;
        return structured ? search_orientations(candidates, gq, T, f, scene, options)
                          : search_orientations(candidates, dq, T, f, scene, options);
      },
      py::arg("candidates"), py::arg("qualities"), py::arg("T_base_object"), py::arg("ik"),
      py::arg("scene") = py::none(), py::arg("options") = OrientationSearchOptions{},
      R"doc(Eq. 21: the least-deviation orientation about the grasp axis that IK reaches without collision.

Parameters
----------
    candidates : list of Grasp
        Grasps in the object frame (T_object_grasp).
    qualities : sequence of float or of GraspQuality
        One per candidate; candidates are tried best first, negative ones skipped (a GraspQuality
        counts by its isotropy and gives its rejection reason).
    T_base_object : (4, 4) array
        The object (cloud) frame in the robot base frame.
    ik : callable
        ik(T_base_tcp: (4, 4) array) -> joint array, or None when unreachable (e.g. robot.ik).
    scene : CollisionScene or None
        Object (+ table) collision, in the object frame; None skips the collision test.
    options : OrientationSearchOptions)doc");
}

}  // namespace

void bind_orientation_search(py::module_& root) {
  py::module_ m = root.def_submodule(
      "orientation_search", "Orientation search about a grasp for reachability (IK) and a collision-free gripper.");
  bind_orientation_types(m);
  bind_refine_orientation(m);
}

}  // namespace graspxfer::bindings
