#include <graspxfer/robot/kinematics.hpp>

#include <cstdint>
#include <map>
#include <random>
#include <sstream>

#include "bind_fields.hpp"

namespace graspxfer::bindings {
namespace {

/// A 1-D float64 vector from any array-like, or ValueError naming the argument.
Eigen::VectorXd joint_vector(const py::handle& obj, const char* name) {
  py::array arr;
  try {
    arr = py::array::ensure(obj);
  } catch (const py::error_already_set&) {
  }
  if (!arr) throw std::invalid_argument(std::string(name) + ": expected a 1-D array of joint values");
  if (arr.ndim() != 1) throw std::invalid_argument(std::string(name) + ": expected shape (dof,), got " + shape_of(arr));
  using Vec = py::array_t<double, py::array::c_style | py::array::forcecast>;
  const Vec a = Vec::ensure(arr);
  if (!a) throw std::invalid_argument(std::string(name) + ": could not convert to float64");
  return Eigen::Map<const Eigen::VectorXd>(a.data(), a.shape(0));
}

/// A rigid (4, 4) pose from any array-like, or ValueError naming the argument.
Eigen::Isometry3d pose_arg(const py::handle& obj, const char* name) {
  py::array arr;
  try {
    arr = py::array::ensure(obj);
  } catch (const py::error_already_set&) {
  }
  if (!arr) throw std::invalid_argument(std::string(name) + ": expected a (4, 4) pose");
  if (arr.ndim() != 2 || arr.shape(0) != 4 || arr.shape(1) != 4)
    throw std::invalid_argument(std::string(name) + ": expected shape (4, 4), got " + shape_of(arr));
  using Mat = py::array_t<double, py::array::c_style | py::array::forcecast>;
  const Mat a = Mat::ensure(arr);
  if (!a) throw std::invalid_argument(std::string(name) + ": could not convert to float64");
  const Eigen::Matrix4d M = Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(a.data());
  check_pose(M, name);
  return Eigen::Isometry3d(M);
}

IkMethod parse_method(const py::handle& obj) {
  if (py::isinstance<IkMethod>(obj)) return obj.cast<IkMethod>();
  const std::string expected = "method: expected " + enums::choices<IkMethod>("'", ", ", " or ");
  if (!py::isinstance<py::str>(obj)) throw std::invalid_argument(expected);
  const std::string s = obj.cast<std::string>();
  IkMethod method{};
  if (enums::parse(s, method)) return method;
  throw std::invalid_argument(expected + ", got '" + s + "'");
}

// ik / solve_ik: the IkOptions `options` (default IkOptions()) with any of its fields set by
// keyword; `method` may also be given by name ("dls").
IkOptions ik_options(const py::object& options, const py::kwargs& overrides, const char* call) {
  if (!overrides.contains("method")) return with_overrides<IkOptions>(options, overrides, call);
  py::kwargs named;
  for (const auto& item : overrides) named[item.first] = item.second;
  named["method"] = py::cast(parse_method(overrides["method"]));
  return with_overrides<IkOptions>(options, named, call);
}

std::optional<Eigen::VectorXd> seed_arg(const py::object& seed) {
  if (seed.is_none()) return std::nullopt;
  return joint_vector(seed, "seed");
}

// Robot::ik or Robot::solve_ik on Python arguments, without the GIL while it solves.
template <class Solve>
auto call_ik(Solve solve, const Robot& r, const py::object& T, const py::object& seed, const IkOptions& o) {
  const Eigen::Isometry3d target = pose_arg(T, "T_base_tcp");
  const std::optional<Eigen::VectorXd> s = seed_arg(seed);
  py::gil_scoped_release nogil;
  return (r.*solve)(target, s, o);
}

#define GX_IK_ARGS py::arg("T_base_tcp"), py::arg("seed") = py::none(), py::arg("options") = py::none()

constexpr const char* kIkParams = R"doc(
Parameters
----------
T_base_tcp : (4, 4) array
    Target pose of the tool centre point in the base frame (metres).
seed : (dof,) array, optional
    Preferred configuration: among several solutions the one closest to it is returned. It may lie
    outside the limits. Default: zero, clamped into the limits.
options : IkOptions, optional
    The solver's settings (default IkOptions()); any of its fields may also be given by keyword
    (they override `options`, which is not changed): ik(T, method="dls", timeout=0.01).
method : str or IkMethod
    "auto" (closed form when the chain allows it, else damped least squares), "analytic", "dls"
    (damped least squares with joint-limit projection and random restarts) or "kdl_nr" (plain KDL
    Newton-Raphson with joint limits, one attempt; for comparison).
position_tolerance : float
    Metres, at the TCP.
orientation_tolerance : float
    Radians, angle of R_target R^T.
timeout : float
    Seconds; numeric solvers start no random restart after it (the first attempt always runs).
max_iterations : int
    Iterations per numeric attempt.
random_seed : int
    Seed of the restart configurations ("dls").)doc";

LinkSimplification parse_simplification(const py::handle& obj, const std::string& name) {
  if (py::isinstance<LinkSimplification>(obj)) return obj.cast<LinkSimplification>();
  LinkSimplification s{};
  if (!py::isinstance<py::str>(obj) || !enums::parse(obj.cast<std::string>(), s))
    throw std::invalid_argument(name + ": expected " + enums::choices<LinkSimplification>("'", ", ", " or "));
  return s;
}

LinkGeometryOptions geometry_options(bool load, const py::object& simplification,
                                     const std::map<std::string, std::string>& package_dirs,
                                     const std::string& base_dir, bool skip_missing) {
  LinkGeometryOptions o;
  o.load = load;
  if (py::isinstance<py::dict>(simplification)) {
    for (const auto& kv : simplification.cast<py::dict>()) {
      const std::string link = py::str(kv.first);
      o.link_simplification[link] = parse_simplification(kv.second, "simplification['" + link + "']");
    }
  } else {
    o.simplification = parse_simplification(simplification, "simplification");
  }
  o.package_dirs = package_dirs;
  o.base_dir = base_dir;
  o.skip_missing = skip_missing;
  return o;
}

}  // namespace

namespace {

void bind_kinematics_types(py::module_& m) {
  bind_str_enum<IkStatus>(m, "IkStatus", "Outcome of an IK query.");
  bind_enum<IkMethod>(m, "IkMethod", "IK solver.");
  bind_enum<LinkShape>(m, "LinkShape", "The shape of a link's collision geometry.");
  bind_enum<LinkSimplification>(m, "LinkSimplification", "How a link mesh is simplified for collision checks.");
  py::class_<LinkGeometry>(m, "LinkGeometry",
                           "One collision element of a link (a URDF <collision>), in the link's frame; metres.")
      .def_readonly("link", &LinkGeometry::link, "URDF link name.")
      .def_readonly("frame", &LinkGeometry::frame, "Index into Robot.link_names and Robot.link_frames.")
      .def_readonly("shape", &LinkGeometry::shape)
      .def_property_readonly(
          "T_link_geometry", [](const LinkGeometry& g) { return Eigen::Matrix4d(g.T_link_geometry.matrix()); },
          "The <collision> origin (4, 4) (for a capsule, also its axis along z).")
      .def_readonly("size", &LinkGeometry::size,
                    "box: edge lengths; cylinder, capsule: (radius, length, 0) along z; sphere: (radius, 0, 0).")
      .def_readonly("vertices", &LinkGeometry::vertices, "Mesh vertices (V, 3) in the geometry frame.")
      .def_readonly("triangles", &LinkGeometry::triangles, "Mesh triangles (F, 3).")
      .def_readonly("source", &LinkGeometry::source,
                    "The mesh file as resolved ('embedded:...' for the built-in robot).")
      .def("__repr__", [](const LinkGeometry& g) {
        return "LinkGeometry('" + g.link + "', " + to_string(g.shape) +
               (g.shape == LinkShape::Mesh ? ", " + std::to_string(g.triangles.rows()) + " triangles" : std::string()) +
               ")";
      });
  py::class_<IkOptions> iko(m, "IkOptions",
                            "Options of Robot.ik / Robot.solve_ik (PlannerConfig.ik); keyword arguments set fields.");
  bind_fields(iko);

  py::class_<IkResult>(m, "IkResult", "Result of Robot.solve_ik.")
      .def_property_readonly(
          "status", [](const IkResult& r) { return str_enum_value(r.status); }, "IkStatus (a str: 'solved', ...).")
      .def_readonly("q", &IkResult::q, "The solution when solved, else the closest attempt (or the seed), rad.")
      .def_readonly("method", &IkResult::method, "The solver that produced q.")
      .def_readonly("iterations", &IkResult::iterations, "Newton / DLS iterations over all attempts.")
      .def_readonly("restarts", &IkResult::restarts, "Random restarts (dls).")
      .def_readonly("solutions", &IkResult::solutions, "Analytic: distinct in-limit solutions found.")
      .def_readonly("position_error", &IkResult::position_error, "Metres, at the TCP.")
      .def_readonly("orientation_error", &IkResult::orientation_error, "Radians.")
      .def_readonly("seconds", &IkResult::seconds, "Wall time.")
      .def_property_readonly("ok", &IkResult::ok, "True when status is Solved.")
      .def("__repr__", [](const IkResult& r) {
        std::ostringstream s;
        s << "IkResult(status=" << enums::pascal_case(to_string(r.status))
          << ", method=" << enums::pascal_case(to_string(r.method)) << ", iterations=" << r.iterations
          << ", position_error=" << r.position_error << ", orientation_error=" << r.orientation_error << ")";
        return s.str();
      });
}

// The robot's constructors and its model: links, joints, limits, geometry.
void bind_robot_model(py::class_<Robot>& robot) {
  robot
      .def_static(
          "from_urdf",
          [](const py::object& path, const std::string& base, const std::string& tip, bool link_geometry,
             const py::object& simplification, const std::map<std::string, std::string>& package_dirs,
             bool skip_missing) {
            const std::string p = path_arg(path, "path");
            return Robot::from_urdf(p, base, tip,
                                    geometry_options(link_geometry, simplification, package_dirs, "", skip_missing));
          },
          py::arg("path"), py::arg("base"), py::arg("tip"), py::kw_only(), py::arg("link_geometry") = true,
          py::arg("simplification") = "none", py::arg("package_dirs") = std::map<std::string, std::string>{},
          py::arg("skip_missing") = false,
          R"doc(Loads the chain base -> tip from a URDF file; raises ConfigError naming the file, link or joint.

The chain's links keep their <collision> geometry (link_geometry=False: kinematics only): meshes
(binary or ASCII STL, OBJ, PLY) named by a path relative to the URDF, file:// or
package://<name>/... (folders from `package_dirs` {name: folder}, then ROS_PACKAGE_PATH), boxes,
cylinders and spheres. simplification="capsule" replaces each mesh by the capsule about its
principal axis that contains it ({"link_4": "capsule"}: those links only). A mesh that cannot be read raises ConfigError naming the link and
the path; skip_missing=True leaves the link without it (Robot.geometry_warnings says which).)doc")
      .def_static(
          "from_urdf_string",
          [](const std::string& xml, const std::string& base, const std::string& tip, bool link_geometry,
             const py::object& simplification, const std::map<std::string, std::string>& package_dirs,
             const py::object& base_dir, bool skip_missing) {
            const std::string dir = base_dir.is_none() ? std::string() : path_arg(base_dir, "base_dir");
            return Robot::from_urdf_string(
                xml, base, tip, geometry_options(link_geometry, simplification, package_dirs, dir, skip_missing));
          },
          py::arg("xml"), py::arg("base"), py::arg("tip"), py::kw_only(), py::arg("link_geometry") = true,
          py::arg("simplification") = "none", py::arg("package_dirs") = std::map<std::string, std::string>{},
          py::arg("base_dir") = py::none(), py::arg("skip_missing") = false,
          "Loads the chain base -> tip from URDF text (as from_urdf; relative mesh paths resolve against base_dir, "
          "default the working folder); raises ConfigError naming the link or joint.")
      .def_static("fanuc_lr_mate_200id_7l", &Robot::fanuc_lr_mate_200id_7l,
                  "The built-in FANUC LR Mate 200iD/7L, base_link -> tool0.")
      .def_static("fanuc_lr_mate_200id_7l_urdf", &Robot::fanuc_lr_mate_200id_7l_urdf,
                  "The URDF text of the built-in FANUC LR Mate 200iD/7L.")
      .def_property_readonly("dof", &Robot::dof, "Number of movable joints.")
      .def_property_readonly("name", &Robot::name, "The URDF robot name.")
      .def_property_readonly("base_link", &Robot::base_link)
      .def_property_readonly("tip_link", &Robot::tip_link)
      .def_property_readonly("joint_names", &Robot::joint_names, "Movable joints, base to tip.")
      .def_property_readonly("lower_limits", &Robot::lower_limits, "rad (m for prismatic); -inf for continuous joints.")
      .def_property_readonly("upper_limits", &Robot::upper_limits, "rad (m for prismatic); +inf for continuous joints.")
      .def_property_readonly("has_analytic_ik", &Robot::has_analytic_ik, "True when IK is solved in closed form.")
      .def_property_readonly(
          "link_names", &Robot::link_names,
          "The chain's links, base to tip (fixed-joint children included): the frames of link_frames.")
      .def_property_readonly(
          "link_bodies", &Robot::link_bodies,
          "Per link of link_names, the movable joints between the base and it (equal: one rigid body).")
      .def(
          "link_frames",
          [](const Robot& r, const py::object& q) {
            std::vector<Eigen::Matrix4d> out;
            for (const auto& T : r.link_frames(joint_vector(q, "q"))) out.push_back(T.matrix());
            return out;
          },
          py::arg("q"), "T_base_link (4, 4) of every link of link_names at q (dof,).")
      .def_property_readonly("link_geometry", &Robot::link_geometry,
                             "The collision geometry of the chain's links (LinkGeometry list; empty without any).")
      .def_property_readonly("has_link_geometry", &Robot::has_link_geometry,
                             "True when some link has collision geometry.")
      .def_property_readonly("disabled_collisions", &Robot::disabled_collisions,
                             "Pairs of links the robot description declares may touch (SRDF-style <disable_collisions> "
                             "elements in the URDF).")
      .def_property_readonly("geometry_warnings", &Robot::geometry_warnings,
                             "Meshes left out under skip_missing=True, one line each.")
      .def_property(
          "T_tip_tcp", [](const Robot& r) { return Eigen::Matrix4d(r.T_tip_tcp().matrix()); },
          [](Robot& r, const py::object& T) { r.set_T_tip_tcp(pose_arg(T, "T_tip_tcp")); },
          "The tool centre point in the tip link frame, (4, 4); identity by default.");
}

// Forward and inverse kinematics.
void bind_robot_kinematics(py::class_<Robot>& robot) {
  robot
      .def(
          "fk",
          [](const Robot& r, const py::object& q) { return Eigen::Matrix4d(r.fk(joint_vector(q, "q")).matrix()); },
          py::arg("q"),
          "T_base_tcp (4, 4) at q (dof,). q is not checked against the limits (see within_limits); wrong length "
          "or non-finite values raise ValueError.")
      .def(
          "within_limits",
          [](const Robot& r, const py::object& q, double tol) { return r.within_limits(joint_vector(q, "q"), tol); },
          py::arg("q"), py::arg("tol") = 0.0, "True when every joint value lies within its limits widened by tol.")
      .def(
          "ik",
          [](const Robot& r, const py::object& T, const py::object& seed, const py::object& options,
             const py::kwargs& overrides) {
            return call_ik(&Robot::ik, r, T, seed, ik_options(options, overrides, "ik"));
          },
          GX_IK_ARGS,
          (std::string("A joint configuration (dof,) within the limits reaching T_base_tcp, or None.\n") + kIkParams)
              .c_str())
      .def(
          "solve_ik",
          [](const Robot& r, const py::object& T, const py::object& seed, const py::object& options,
             const py::kwargs& overrides) {
            return call_ik(&Robot::solve_ik, r, T, seed, ik_options(options, overrides, "solve_ik"));
          },
          GX_IK_ARGS,
          (std::string("Like ik, returning an IkResult (status, q, iterations, errors, time).\n") + kIkParams).c_str())
      .def(
          "random_configuration",
          [](const Robot& r, const py::object& seed) {
            if (seed.is_none()) {
              std::random_device device;
              return r.random_configuration((std::uint64_t{device()} << 32) ^ device());
            }
            const std::string got = std::string(py::str(py::repr(seed))).substr(0, 80);
            if (!py::hasattr(seed, "__index__")) throw py::type_error("seed: expected an integer, got " + got);
            const py::object v = seed.attr("__index__")();
            if (v < py::int_(0) || v > py::int_(UINT64_MAX))
              throw std::invalid_argument("seed: expected an integer in [0, 2**64), got " + got);
            return r.random_configuration(v.cast<std::uint64_t>());
          },
          py::arg("seed") = py::none(),
          "A configuration drawn uniformly within the limits (continuous joints in [-pi, pi)); `seed` (int) makes it "
          "reproducible.")
      .def("__repr__", [](const Robot& r) {
        return "Robot('" + r.name() + "', " + r.base_link() + " -> " + r.tip_link() +
               ", dof=" + std::to_string(r.dof()) + ")";
      });
}

void bind_robot(py::module_& m) {
  py::class_<Robot> robot(m, "Robot",
                          R"doc(A serial chain between a base and a tip link, with a tool centre point offset.

Joints are revolute (limited), continuous (limits -inf/+inf) or prismatic; fixed joints fold into
the links. IK is solved in closed form for 6R arms with joints 2 and 3 parallel and a spherical
wrist (the FANUC LR Mate 200iD/7L among them), by damped least squares otherwise. Methods may be
called from several threads at once; do not set T_tip_tcp while other threads use the robot.)doc");
  bind_robot_model(robot);
  bind_robot_kinematics(robot);
}

}  // namespace

void bind_kinematics(py::module_& root) {
  py::module_ m = root.def_submodule("kinematics", "The robot chain from a URDF, forward and inverse kinematics.");
  bind_kinematics_types(m);
  bind_robot(m);
}

}  // namespace graspxfer::bindings
