#include <graspxfer/planner/planner.hpp>

#include "bind_fields.hpp"

namespace graspxfer::bindings {
namespace {

py::list timings_of(const std::vector<std::pair<std::string, double>>& t) {
  py::list out;
  for (const auto& [k, v] : t) out.append(py::make_tuple(k, v));
  return out;
}

}  // namespace

void bind_arm(py::module_& root) {
  py::module_ m =
      root.def_submodule("arm", "The whole arm: link collision against the cell and itself, the pick path.");
  py::class_<LinkPair> lp(m, "LinkPair", "Two links whose contact is not a collision (URDF names, or 'gripper').");
  bind_fields(lp);
  py::class_<ArmOptions> ao(m, "ArmOptions",
                            "The arm check and the pick path (PlannerConfig.arm); keyword arguments set fields.");
  bind_fields(ao, [](const ArmOptions& o) { check_arm_options(o, "ArmOptions"); });
  py::class_<ArmCheck>(m, "ArmCheck", "What an arm query found.")
      .def_readonly("collides", &ArmCheck::collides)
      .def_readonly("link", &ArmCheck::link, "The link in contact ('gripper' for the attached gripper).")
      .def_readonly("obstacle", &ArmCheck::obstacle,
                    "'table', 'keep_out[i]', 'scene' or another link (self-collision).")
      .def("describe", &ArmCheck::describe)
      .def("__bool__", [](const ArmCheck& c) { return c.collides; })
      .def("__repr__", [](const ArmCheck& c) {
        return c.collides ? "ArmCheck(" + c.describe() + ")" : std::string("ArmCheck(free)");
      });
  py::class_<ArmModel>(m, "ArmModel",
                       R"doc(A robot's link collision geometry (FCL), with the gripper's boxes on the tip.

Parameters
----------
robot : Robot
    With link geometry (Robot.has_link_geometry), e.g. the built-in FANUC.
gripper : GripperModel
T_tip_grasp : (4, 4) array
    The grasp centre in the tip frame (PlannerConfig.T_flange_grasp).
options : ArmOptions, optional)doc")
      .def(py::init([](const Robot& r, const GripperModel& g, const Eigen::Matrix4d& T, const ArmOptions& o) {
             check_pose(T, "T_tip_grasp");
             return ArmModel(r, g, Eigen::Isometry3d(T), o);
           }),
           py::arg("robot"), py::arg("gripper") = GripperModel(),
           py::arg("T_tip_grasp") = Eigen::Matrix4d(PlannerConfig().T_flange_grasp.matrix()),
           py::arg("options") = ArmOptions())
      .def_property_readonly("links", &ArmModel::links, "Links with geometry ('gripper' last).")
      .def_property_readonly(
          "allowed_pairs", &ArmModel::allowed_pairs,
          "Pairs never checked: neighbouring bodies, contact at the zero configuration, the allowed list.")
      .def_property_readonly("has_geometry", &ArmModel::has_geometry);
  py::class_<ArmScene>(m, "ArmScene", R"doc(An ArmModel among the cell's obstacles (robot base frame).

Parameters
----------
model : ArmModel
table_plane : (4,) array, optional
    (a, b, c, d), (a, b, c) away from the table.
keep_out : list of KeepOutBox, optional
points : (N, 3) array, optional
    Scene points (other parts) as an octree of options.obstacle_resolution.
options : ArmOptions, optional)doc")
      .def(py::init([](const ArmModel& model, const std::optional<Eigen::Vector4d>& plane,
                       const std::vector<KeepOutBox>& keep_out, const py::object& points, const ArmOptions& o) {
             ArmObstacles obstacles;
             obstacles.table_plane = plane;
             obstacles.keep_out = keep_out;
             if (!points.is_none()) obstacles.points = Cloud(view(cloud_array(points, "points")));
             return ArmScene(model, obstacles, o);
           }),
           py::arg("model"), py::arg("table_plane") = py::none(), py::arg("keep_out") = std::vector<KeepOutBox>{},
           py::arg("points") = py::none(), py::arg("options") = ArmOptions())
      .def(
          "check",
          [](const ArmScene& s, const Eigen::VectorXd& q) {
            if (q.size() != s.model().robot().dof() || !q.allFinite())
              throw std::invalid_argument("q: expected " + std::to_string(s.model().robot().dof()) +
                                          " finite joint values");
            py::gil_scoped_release nogil;
            return s.check(q);
          },
          py::arg("q"), "The first contact of the arm at q, or ArmCheck(free) (falsy).");
  py::class_<ArmTrajectory>(m, "ArmTrajectory", "The joint path of a pick.")
      .def_readonly("joint_names", &ArmTrajectory::joint_names)
      .def_readonly("positions", &ArmTrajectory::positions,
                    "(K, dof) rad: pre-grasp first, then approach, grasp, lift.")
      .def_property_readonly(
          "T_base_tcp", [](const ArmTrajectory& t) { return to_array(t.T_base_tcp); },
          "(K, 4, 4) the TCP pose each row reaches.")
      .def_readonly("grasp_index", &ArmTrajectory::grasp_index, "The row of the grasp.")
      .def("__len__", [](const ArmTrajectory& t) { return static_cast<std::size_t>(t.positions.rows()); })
      .def_property_readonly("empty", &ArmTrajectory::empty);
  py::class_<ArmPathResult>(m, "ArmPathResult", "The outcome of arm_path().")
      .def_readonly("ok", &ArmPathResult::ok)
      .def_readonly("reason", &ArmPathResult::reason)
      .def_readonly("trajectory", &ArmPathResult::trajectory);
  m.def(
      "arm_path",
      [](const Robot& robot, const ArmScene* scene, const Eigen::Matrix4d& T, const Eigen::VectorXd& q,
         const Eigen::Vector3d& approach, double approach_distance, const ArmOptions& o, const IkOptions& ik,
         const ArmScene* held) {
        check_pose(T, "T_base_tcp");
        py::gil_scoped_release nogil;
        return arm_path(robot, scene, Eigen::Isometry3d(T), q, approach, approach_distance, o, ik, held);
      },
      py::arg("robot"), py::arg("scene"), py::arg("T_base_tcp"), py::arg("q_grasp"), py::arg("approach"),
      py::arg("approach_distance") = 0.05, py::arg("options") = ArmOptions(), py::arg("ik") = IkOptions(),
      py::arg("held") = nullptr,
      "The pick path (pre-grasp -> grasp -> lift) for the TCP at T_base_tcp reached by q_grasp; `approach` is the "
      "gripper's approach direction (base frame, unit); scene None: reachability and continuity only. `held`: an "
      "ArmScene of the part being picked (held_part_points), checked at the grasp and on the approach, not the lift.");
  m.def(
      "held_part_points",
      [](const py::object& points, const Eigen::Vector3d& centre, double clearance) {
        const CloudArray c = cloud_array(points, "points");
        return held_part_points(view(c), centre, clearance);
      },
      py::arg("points"), py::arg("grasp_centre"), py::arg("clearance"),
      "The points of the part being picked farther than `clearance` from the grasp centre (the gripper checks the "
      "rest): what the arm's links must not touch.");
}

namespace {

void bind_plan_types(py::module_& m) {
  bind_str_enum<RankBy>(m, "RankBy", "Metric ordering the candidates (PlannerConfig.rank_by).");
  bind_str_enum<PlanStatus>(m, "PlanStatus",
                            "Why plan() produced no executable grasp (Ok when it did); GraspPlan.status.");
  bind_str_enum<UnknownObjects>(m, "UnknownObjects",
                                "What plan() does with an unknown object (PlannerConfig.unknown_objects).");
  bind_str_enum<GraspSource>(m, "GraspSource", "Where a plan's grasps came from (GraspPlan.source).");
  py::class_<PlannerConfig> pc(m, "PlannerConfig", R"doc(Every setting of the planner (metres, radians, seconds).

Sub-configs are the stages' own option types (edit them in place, e.g.
``config.quality.friction = 0.4``). ``load``/``save`` read and write .json, .yaml or .yml with
every field optional and unknown keys rejected.)doc");
  bind_fields(pc);
  pc.def_property(
        "ik_timeout", [](const PlannerConfig& c) { return c.ik.timeout; },
        [](PlannerConfig& c, double t) { c.ik.timeout = t; }, "Numeric IK time budget, s.")
      .def_static(
          "load", [](const py::object& path) { return PlannerConfig::load(path_arg(path)); }, py::arg("path"),
          "Reads .json, .yaml or .yml.")
      .def(
          "save", [](const PlannerConfig& c, const py::object& path) { c.save(path_arg(path)); }, py::arg("path"),
          "Writes .json, .yaml or .yml (atomically).")
      .def("to_json", &PlannerConfig::to_json)
      .def_static("from_json", &PlannerConfig::from_json, py::arg("text"), py::arg("source") = "<json>")
      .def("validate", &PlannerConfig::validate);

  py::class_<CandidateGrasp>(m, "CandidateGrasp", "A transferred grasp with its evaluation (camera frame).")
      .def_readonly("transferred", &CandidateGrasp::transferred)
      .def_readonly("quality", &CandidateGrasp::quality)
      .def_readonly("rank_score", &CandidateGrasp::rank_score)
      .def_readonly("rejection", &CandidateGrasp::rejection)
      .def_readonly("grasp", &CandidateGrasp::grasp,
                    "The grasp the later stages use: the transferred one after the local pose refinement.")
      .def_readonly("levelled", &CandidateGrasp::levelled,
                    "Rad the closing axis was turned into the table plane (PlannerConfig.level_near_table); 0 = not.")
      .def_readonly("used_transferred_pose", &CandidateGrasp::used_transferred_pose,
                    "No refined pose was executable; this grasp was planned at its transferred pose.")
      .def_readonly("pose_refinement", &CandidateGrasp::pose_refinement,
                    "The local pose search (offsets, robustness, the transferred pose's quality).");

  py::class_<GraspPlan>(m, "GraspPlan", "The outcome of planning one object.")
      .def_property_readonly(
          "status", [](const GraspPlan& p) { return str_enum_value(p.status); },
          "PlanStatus (a str: 'ok', 'no_object', ...).")
      .def_readonly("message", &GraspPlan::message)
      .def_readonly("category", &GraspPlan::category)
      .def_readonly("template_index", &GraspPlan::template_index,
                    "Database index of the template whose grasps were planned (a runner-up when the best gave none).")
      .def_readonly("recognition", &GraspPlan::recognition)
      .def_readonly("candidates", &GraspPlan::candidates)
      .def_readonly("completion", &GraspPlan::completion,
                    "The object model the grasps were evaluated on (observed + predicted points).")
      .def_readonly("orientation_search", &GraspPlan::orientation_search)
      .def_property_readonly(
          "refinement",
          [](py::object self) {
            if (PyErr_WarnEx(PyExc_DeprecationWarning, "GraspPlan.refinement is deprecated: use .orientation_search",
                             1) < 0)
              throw py::error_already_set();
            return self.attr("orientation_search");
          },
          "Deprecated alias of orientation_search.")
      .def_property_readonly(
          "source", [](const GraspPlan& p) { return str_enum_value(p.source); },
          "GraspSource (a str: 'transferred', 'sampled' or 'none').")
      .def_readonly("sampled_model", &GraspPlan::sampled_model,
                    "The model sampled grasps were evaluated on (empty unless source is 'sampled').")
      .def_readonly("chosen", &GraspPlan::chosen, "Index into candidates (-1 when none).")
      .def_readonly("refined_as_fallback", &GraspPlan::refined_as_fallback,
                    "The local pose search refined the candidates because no transferred pose was executable.")
      .def_readonly("grasp", &GraspPlan::grasp, "The chosen grasp after refinement, pose T_camera_grasp.")
      .def_property_readonly("T_camera_grasp",
                             [](const GraspPlan& p) -> Eigen::Matrix4d { return p.T_camera_grasp.matrix(); })
      .def_property_readonly("T_base_grasp",
                             [](const GraspPlan& p) -> Eigen::Matrix4d { return p.T_base_grasp.matrix(); })
      .def_property_readonly("T_base_flange",
                             [](const GraspPlan& p) -> Eigen::Matrix4d { return p.T_base_flange.matrix(); })
      .def_readonly("joints", &GraspPlan::joints)
      .def_readonly("trajectory", &GraspPlan::trajectory,
                    "The pick as a joint path (ArmTrajectory: pre-grasp, approach, grasp, lift); empty when none.")
      .def_readonly("arm_checked", &GraspPlan::arm_checked,
                    "True when the arm's links were checked (the robot has link geometry and config.arm.enabled).")
      .def_readonly("object_points", &GraspPlan::object_points)
      .def_property_readonly(
          "timings", [](const GraspPlan& p) { return timings_of(p.timings); },
          "[(stage, seconds), ...] in pipeline order.")
      .def("seconds", &GraspPlan::seconds, py::arg("stage"))
      .def("ok", &GraspPlan::ok)
      .def("to_json", [](const GraspPlan& p) { return to_json(p); })
      .def("__repr__", [](const GraspPlan& p) {
        return std::string("GraspPlan(status='") + to_string(p.status) + "', category='" + p.category + "', message='" +
               p.message + "')";
      });
}

void bind_planner_class(py::module_& m) {
  py::class_<ScenePlan>(m, "ScenePlan", "The outcome of planning a scene.")
      .def_property_readonly(
          "status", [](const ScenePlan& p) { return str_enum_value(p.status); },
          "PlanStatus (a str: 'ok', 'no_object', ...).")
      .def_readonly("message", &ScenePlan::message)
      .def_readonly("segmentation", &ScenePlan::segmentation)
      .def_readonly("objects", &ScenePlan::objects)
      .def_readonly("chosen_object", &ScenePlan::chosen_object)
      .def_readonly("object_indices", &ScenePlan::object_indices,
                    "The segmentation object of each plan (index into segmentation.objects), planning order.")
      .def_readonly("skipped", &ScenePlan::skipped, "Per plan, why it was not chosen ('' for the chosen one).")
      .def_readonly("choice_scores", &ScenePlan::choice_scores,
                    "Per plan, the score plan_scene chooses by (the highest, first planned on a tie); -inf: "
                    "no executable grasp.")
      .def_readonly("covered", &ScenePlan::covered,
                    "Per segmentation object: the fraction of its points under another object's.")
      .def_readonly("top_height", &ScenePlan::top_height,
                    "Per segmentation object: its highest point's height above the support plane, m.")
      .def_property_readonly("timings", [](const ScenePlan& p) { return timings_of(p.timings); })
      .def("chosen", &ScenePlan::chosen, py::return_value_policy::reference_internal)
      .def("ok", &ScenePlan::ok)
      .def("to_json", [](const ScenePlan& p) { return to_json(p); });

  py::class_<Planner>(m, "Planner",
                      R"doc(The whole pipeline: segmentation, recognition, transfer, quality, orientation search.

Parameters
----------
database : TemplateDatabase
robot : Robot
config : PlannerConfig, optional)doc")
      .def(py::init<TemplateDatabase, Robot, PlannerConfig>(), py::arg("database"), py::arg("robot"),
           py::arg("config") = PlannerConfig())
      .def(
          "plan",
          [](const Planner& p, const py::object& cloud, const py::object& normals, const py::object& obstacles) {
            const CloudArray c = cloud_array(cloud, "object_cloud");
            std::optional<Cloud> n, o;
            if (!normals.is_none()) n = Cloud(view(cloud_array(normals, "normals")));
            if (!obstacles.is_none()) o = Cloud(view(cloud_array(obstacles, "obstacles")));
            py::gil_scoped_release nogil;
            return p.plan(view(c), n ? &*n : nullptr, o ? &*o : nullptr);
          },
          py::arg("object_cloud"), py::arg("normals") = py::none(), py::arg("obstacles") = py::none(),
          "Plans one object cloud (camera frame, metres); normals are estimated when absent. `obstacles` (camera "
          "frame): the rest of the scene, which the arm's links must not touch.")
      .def(
          "plan_scene",
          [](const Planner& p, const py::object& scene, const py::object& background, const py::object& colors) {
            const CloudArray c = cloud_array(scene, "scene_cloud");
            std::optional<Cloud> b;
            if (!background.is_none()) b = Cloud(view(cloud_array(background, "background")));
            const std::optional<Colors> rgb = optional_colors(colors, "colors");
            py::gil_scoped_release nogil;
            return p.plan_scene(view(c), b ? &*b : nullptr, rgb ? &*rgb : nullptr);
          },
          py::arg("scene_cloud"), py::arg("background") = py::none(), py::arg("colors") = py::none(),
          "Segments a scene (camera frame; colors: optional (N, 3) 0..255, one row per scene row, guide the "
          "supervoxels), plans its objects and chooses one grasp.")
      .def_property_readonly("config", &Planner::config)
      .def_property_readonly("database", &Planner::database)
      .def_property_readonly("recognizer", &Planner::recognizer,
                             "The templates prepared for config.recognition (Recognizer).")
      .def_property_readonly("robot", &Planner::robot);
}

}  // namespace

void bind_planner(py::module_& root) {
  bind_arm(root);
  py::module_ m =
      root.def_submodule("planner", "The planner: from an object's cloud (or a scene) to one executable grasp.");
  bind_plan_types(m);
  bind_planner_class(m);
}

}  // namespace graspxfer::bindings
