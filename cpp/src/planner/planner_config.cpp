// PlannerConfig <-> JSON / YAML. The field list of each struct (fields.hpp) writes and reads
// (strictly: unknown keys are errors) the file format; enum values are their names (enum_names.hpp).
#include <graspxfer/core/io.hpp>
#include <graspxfer/planner/planner.hpp>
#include <nlohmann/json.hpp>

#include "core/config_tree.hpp"
#include "planner/enum_names.hpp"
#include "planner/fields.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

namespace graspxfer {
namespace {

using nlohmann::json;

[[noreturn]] void config_error(const std::string& where, const std::string& what) {
  throw ConfigError(where + ": " + what);
}

// A value for an error message: at most 80 characters, invalid UTF-8 replaced.
std::string brief(const json& j) {
  std::string s = j.dump(-1, ' ', false, json::error_handler_t::replace);
  if (s.size() > 80) s = s.substr(0, 77) + "...";
  return s;
}

// ------------------------------------------------------------------ values
json to_j(bool v) { return v; }
json to_j(int v) { return v; }
json to_j(double v) { return v; }
json to_j(std::uint64_t v) { return v; }
json to_j(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }
json to_j(const Eigen::Vector4d& v) { return json::array({v[0], v[1], v[2], v[3]}); }
json to_j(const Eigen::VectorXd& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}
json to_j(const Eigen::Matrix3d& m) {
  json a = json::array();
  for (int r = 0; r < 3; ++r) a.push_back(json::array({m(r, 0), m(r, 1), m(r, 2)}));
  return a;
}
json to_j(const Eigen::Isometry3d& T) {
  json a = json::array();
  for (int r = 0; r < 4; ++r) a.push_back(json::array({T(r, 0), T(r, 1), T(r, 2), T(r, 3)}));
  return a;
}
json to_j(const std::string& v) { return json(v); }
template <class T>
json to_j(const std::optional<T>& v) {
  return v ? to_j(*v) : json(nullptr);
}
template <class E, class = std::enable_if_t<std::is_enum_v<E>>>
json to_j(E e) {
  const char* n = enums::name_of(e, nullptr);
  return n ? json(n) : json(nullptr);
}

double number(const json& j, const std::string& where) {
  if (!j.is_number()) config_error(where, "expected a number, got " + brief(j));
  const double v = j.get<double>();
  if (!std::isfinite(v)) config_error(where, "must be finite");
  return v;
}

void from_j(const json& j, bool& v, const std::string& where) {
  if (!j.is_boolean()) config_error(where, "expected true or false, got " + brief(j));
  v = j.get<bool>();
}
void from_j(const json& j, int& v, const std::string& where) {
  if (!j.is_number_integer()) config_error(where, "expected an integer, got " + brief(j));
  const bool fits = j.is_number_unsigned() ? j.get<std::uint64_t>() <= static_cast<std::uint64_t>(INT_MAX)
                                           : j.get<std::int64_t>() >= INT_MIN && j.get<std::int64_t>() <= INT_MAX;
  if (!fits) config_error(where, "integer " + brief(j) + " is out of range (at most " + std::to_string(INT_MAX) + ")");
  v = j.get<int>();
}
void from_j(const json& j, std::uint64_t& v, const std::string& where) {
  if (!j.is_number_unsigned() && !(j.is_number_integer() && j.get<std::int64_t>() >= 0))
    config_error(where, "expected a non-negative integer, got " + brief(j));
  v = j.get<std::uint64_t>();
}
void from_j(const json& j, double& v, const std::string& where) { v = number(j, where); }
void from_j(const json& j, std::string& v, const std::string& where) {
  if (!j.is_string() || j.get<std::string>().size() > 256)
    config_error(where, "expected a string of at most 256 characters, got " + brief(j));
  v = j.get<std::string>();
}
template <int N>
void fixed_vector(const json& j, Eigen::Matrix<double, N, 1>& v, const std::string& where) {
  if (!j.is_array() || static_cast<int>(j.size()) != N)
    config_error(where, "expected a list of " + std::to_string(N) + " numbers, got " + brief(j));
  for (int i = 0; i < N; ++i) v[i] = number(j[static_cast<std::size_t>(i)], where + "[" + std::to_string(i) + "]");
}
void from_j(const json& j, Eigen::Vector3d& v, const std::string& where) { fixed_vector<3>(j, v, where); }
void from_j(const json& j, Eigen::Vector4d& v, const std::string& where) { fixed_vector<4>(j, v, where); }
void from_j(const json& j, Eigen::VectorXd& v, const std::string& where) {
  if (!j.is_array()) config_error(where, "expected a list of numbers, got " + brief(j));
  v.resize(static_cast<Eigen::Index>(j.size()));
  for (std::size_t i = 0; i < j.size(); ++i)
    v[static_cast<Eigen::Index>(i)] = number(j[i], where + "[" + std::to_string(i) + "]");
}
template <int R, int C>
Eigen::Matrix<double, R, C> matrix_from(const json& j, const std::string& where) {
  Eigen::Matrix<double, R, C> m;
  if (!j.is_array() || static_cast<int>(j.size()) != R)
    config_error(where, "expected " + std::to_string(R) + " rows of " + std::to_string(C) + " numbers");
  for (int r = 0; r < R; ++r) {
    const json& row = j[static_cast<std::size_t>(r)];
    if (!row.is_array() || static_cast<int>(row.size()) != C)
      config_error(where, "row " + std::to_string(r) + " must have " + std::to_string(C) + " numbers");
    for (int c = 0; c < C; ++c)
      m(r, c) =
          number(row[static_cast<std::size_t>(c)], where + "[" + std::to_string(r) + "][" + std::to_string(c) + "]");
  }
  return m;
}
void from_j(const json& j, Eigen::Matrix3d& m, const std::string& where) {
  m = matrix_from<3, 3>(j, where);
  try {
    check_rotation(m, where.c_str());
  } catch (const std::invalid_argument& e) {
    throw ConfigError(e.what());
  }
}
void from_j(const json& j, Eigen::Isometry3d& T, const std::string& where) {
  const Eigen::Matrix4d m = matrix_from<4, 4>(j, where);
  try {
    check_pose(m, where.c_str());
  } catch (const std::invalid_argument& e) {
    throw ConfigError(e.what());
  }
  T = Eigen::Isometry3d(m);
}
template <class T>
void from_j(const json& j, std::optional<T>& v, const std::string& where) {
  if (j.is_null()) {
    v.reset();
    return;
  }
  T x;
  from_j(j, x, where);
  v = x;
}
template <class E, class = std::enable_if_t<std::is_enum_v<E>>>
void from_j(const json& j, E& e, const std::string& where) {
  if (j.is_string() && enums::parse(j.get<std::string>(), e)) return;
  config_error(where, "expected one of " + enums::choices<E>() + ", got " + brief(j));
}

// ------------------------------------------------------------------ structs
// Every struct with a field list (fields.hpp) is a mapping of its config fields; kPython fields
// (thread counts, values the planner fills in) are not in the file.
using fields::Field;
using fields::has_fields_v;

template <class S>
json write_struct(const S& s);

template <class T>
struct is_struct_list : std::false_type {};
template <class E>
struct is_struct_list<std::vector<E>> : std::bool_constant<has_fields_v<E>> {};
constexpr std::size_t kMaxListEntries = 1000;

template <class S>
struct Writer {
  const S& in;
  json& out;
  template <class T>
  void operator()(const Field& field, T S::*member) {
    if (!field.in_config()) return;
    const T& v = in.*member;
    if constexpr (has_fields_v<T>) {
      out[field.key] = write_struct(v);
    } else if constexpr (is_struct_list<T>::value) {
      json a = json::array();
      for (const auto& e : v) a.push_back(write_struct(e));
      out[field.key] = std::move(a);
    } else {
      out[field.key] = to_j(v);
    }
  }
};

template <class S>
json write_struct(const S& s) {
  json j = json::object();
  fields::Fields<S>::visit(Writer<S>{s, j});
  return j;
}

template <class S>
void read_struct(const json& j, S& s, const std::string& where);

template <class S>
struct Reader {
  const json& in;
  S& out;
  const std::string& where;
  std::set<std::string>& known;
  template <class T>
  void operator()(const Field& field, T S::*member) {
    if (!field.in_config()) return;
    known.insert(field.key);
    if (!in.contains(field.key)) return;
    const std::string here = where + "." + field.key;
    if constexpr (has_fields_v<T>) {
      read_struct(in[field.key], out.*member, here);
    } else if constexpr (is_struct_list<T>::value) {
      const json& a = in[field.key];
      if (!a.is_array()) config_error(here, "expected a list, got " + brief(a));
      if (a.size() > kMaxListEntries) config_error(here, "more than " + std::to_string(kMaxListEntries) + " entries");
      T list(a.size());
      for (std::size_t i = 0; i < a.size(); ++i) read_struct(a[i], list[i], here + "[" + std::to_string(i) + "]");
      out.*member = std::move(list);
    } else {
      from_j(in[field.key], out.*member, here);
    }
  }
};

template <class S>
void read_struct(const json& j, S& s, const std::string& where) {
  if (!j.is_object()) config_error(where, "expected a mapping of fields");
  std::set<std::string> known;
  fields::Fields<S>::visit(Reader<S>{j, s, where, known});
  for (const auto& item : j.items())
    if (!known.count(item.key())) config_error(where, "unknown field '" + item.key() + "'");
}

PlannerConfig from_tree(const json& j, const std::string& source) {
  PlannerConfig c;
  read_struct(j, c, source);
  try {
    c.validate();
  } catch (const std::invalid_argument& e) {
    throw ConfigError(source + ": " + e.what());
  }
  return c;
}

json to_tree(const PlannerConfig& c) { return write_struct(c); }

}  // namespace

namespace detail {

// Every option whose nonsense value would only fail in the middle of the first plan() (or wrap
// silently into a different value) is checked here, named by its key in the config file.
void check_config_values(const PlannerConfig& c) {
  constexpr double kMaxCoarseSigma2 = 100.0;
  constexpr double kMaxIkPositionTolerance = kIkMaxPositionTolerance;
  constexpr double kMaxIkOrientationTolerance = kIkMaxOrientationTolerance;
  auto fail = [](const std::string& key, const std::string& want, double v) {
    std::ostringstream m;
    m << key << ": must be " << want << " (got " << v << ")";
    throw std::invalid_argument(m.str());
  };
  auto positive = [&](double v, const std::string& key) {
    if (!(v > 0.0) || !std::isfinite(v)) fail(key, "positive and finite", v);
  };
  auto non_negative = [&](double v, const std::string& key) {
    if (!(v >= 0.0) || !std::isfinite(v)) fail(key, ">= 0 and finite", v);
  };
  auto between = [&](double v, double lo, double hi, const std::string& key, const char* want) {
    if (!(v >= lo && v <= hi)) fail(key, want, v);
  };
  auto in_range = [&](int v, int lo, int hi, const std::string& key) {
    if (v < lo || v > hi) fail(key, "in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]", v);
  };
  if (c.ik_seed.size() > 64) fail("ik_seed", "at most 64 joint values long", static_cast<double>(c.ik_seed.size()));
  in_range(c.num_threads, 0, 4096, "num_threads");
  in_range(c.template_fallbacks, 0, 1000000, "template_fallbacks");
  between(c.max_covered, 0.0, 1.0, "max_covered", "in [0, 1]");

  const AlignOptions& a = c.recognition.align;
  const std::string al = "recognition.align.";
  in_range(a.yaw_steps, 1, 3600, al + "yaw_steps");
  in_range(a.coarse_points, 10, 1000000, al + "coarse_points");
  in_range(a.fine_points, 10, 1000000, al + "fine_points");
  in_range(a.nonrigid_points, 10, 1000000, al + "nonrigid_points");
  in_range(a.nonrigid_target_points, 10, 1000000, al + "nonrigid_target_points");
  in_range(a.coarse_iterations, 1, 1000000, al + "coarse_iterations");
  in_range(a.fine_iterations, 0, 1000000, al + "fine_iterations");
  in_range(a.nonrigid_iterations, 1, 1000000, al + "nonrigid_iterations");
  in_range(a.keep, 1, 10000, al + "keep");
  in_range(a.nonrigid_starts, 1, 10000, al + "nonrigid_starts");
  in_range(a.extra_starts, 0, 10000, al + "extra_starts");
  non_negative(a.extra_start_strain, al + "extra_start_strain");
  non_negative(a.strain_weight, al + "strain_weight");
  positive(a.coarse_sigma2, al + "coarse_sigma2");
  if (a.coarse_sigma2 > kMaxCoarseSigma2)
    fail(al + "coarse_sigma2", "at most 100 (units of the object's squared RMS radius)", a.coarse_sigma2);
  positive(a.beta, al + "beta");
  positive(a.lambda, al + "lambda");
  if (!(a.w >= 0.0 && a.w < 1.0)) fail(al + "w", "in [0, 1)", a.w);
  positive(a.tol, al + "tol");

  const RecognitionOptions& r = c.recognition;
  positive(r.unknown_threshold, "recognition.unknown_threshold");
  between(r.min_rigid_coverage, 0.0, 1.0, "recognition.min_rigid_coverage", "in [0, 1]");
  non_negative(r.shape_weight, "recognition.shape_weight");
  positive(r.shape_radius, "recognition.shape_radius");
  non_negative(r.intrinsic_weight, "recognition.intrinsic_weight");
  in_range(r.intrinsic_points, 10, 1000000, "recognition.intrinsic_points");
  in_range(r.shortlist_min, 1, 1000000, "recognition.shortlist_min");
  if (!(r.max_size_ratio == 0.0 || (r.max_size_ratio >= 1.0 && std::isfinite(r.max_size_ratio))))
    fail("recognition.max_size_ratio", "0 (no size check) or a finite ratio >= 1", r.max_size_ratio);
  non_negative(r.shortlist_margin, "recognition.shortlist_margin");

  const QualityOptions& q = c.quality;
  positive(q.search_radius, "quality.search_radius");
  non_negative(q.contact_depth, "quality.contact_depth");
  non_negative(q.axis_tolerance, "quality.axis_tolerance");
  positive(q.friction, "quality.friction");
  non_negative(q.torsional_friction, "quality.torsional_friction");
  in_range(q.friction_cone_edges, 3, 64, "quality.friction_cone_edges");
  non_negative(q.characteristic_length, "quality.characteristic_length");
  if (q.centre_of_mass && !q.centre_of_mass->allFinite())
    throw std::invalid_argument("quality.centre_of_mass: must be finite");

  const RefinementOptions& f = c.refinement;
  in_range(f.num_rotations, 1, 3600, "refinement.num_rotations");
  if (!(f.infeasible_cost > 1.0) || !std::isfinite(f.infeasible_cost))
    fail("refinement.infeasible_cost", "finite and above 1, the largest deviation", f.infeasible_cost);
  in_range(f.max_candidates, 0, 1000000000, "refinement.max_candidates");
  non_negative(f.backoff_step, "refinement.backoff_step");
  if (!(std::abs(f.min_tip_reach) <= c.gripper.finger_length))
    fail("refinement.min_tip_reach", "finite and within +- gripper.finger_length", f.min_tip_reach);
  between(f.min_pad_cover, 0.0, 1.0, "refinement.min_pad_cover", "in [0, 1]");
  non_negative(f.approach_distance, "refinement.approach_distance");
  if (!f.approach_cone_axis.allFinite()) throw std::invalid_argument("refinement.approach_cone_axis: must be finite");
  if (!(f.approach_cone_angle > 0.0 && f.approach_cone_angle <= M_PI))
    fail("refinement.approach_cone_angle", "in (0, pi] rad", f.approach_cone_angle);
  between(f.min_approach_elevation, -M_PI / 2, M_PI / 2, "refinement.min_approach_elevation", "in [-pi/2, pi/2] rad");
  positive(c.collision.resolution, "collision.resolution");
  if (c.keep_out.size() > 1000) fail("keep_out", "at most 1000 boxes", static_cast<double>(c.keep_out.size()));
  for (std::size_t i = 0; i < c.keep_out.size(); ++i) {
    const KeepOutBox& k = c.keep_out[i];
    const std::string where = "keep_out[" + std::to_string(i) + "]";
    if (!k.center.allFinite() || !(k.center.norm() <= 100.0))
      fail(where + ".center", "finite and within 100 m of the robot base (metres)", k.center.norm());
    for (int a = 0; a < 3; ++a)
      if (!(k.extents[a] > 0.0 && k.extents[a] <= 100.0))
        fail(where + ".extents", "positive and at most 100 m on every side", k.extents[a]);
    check_rotation(k.rotation, (where + ".rotation").c_str());
  }

  const IkOptions& k = c.ik;
  positive(k.position_tolerance, "ik.position_tolerance");
  positive(k.orientation_tolerance, "ik.orientation_tolerance");
  if (k.position_tolerance > kMaxIkPositionTolerance)
    fail("ik.position_tolerance", "at most 0.001 m (a grasp pose missed by more is not the planned grasp)",
         k.position_tolerance);
  between(k.orientation_tolerance, 0.0, kMaxIkOrientationTolerance, "ik.orientation_tolerance", "at most 0.01 rad");
  // Frames: a camera or a tool further away than this is a unit mistake, not a cell.
  if (!(c.T_base_camera.translation().norm() <= 100.0))
    fail("T_base_camera", "a pose within 100 m of the robot base (metres)", c.T_base_camera.translation().norm());
  if (!(c.T_flange_grasp.translation().norm() <= 2.0))
    fail("T_flange_grasp", "a tool offset of at most 2 m (metres)", c.T_flange_grasp.translation().norm());
  non_negative(k.timeout, "ik.timeout");
  in_range(k.max_iterations, 1, 100000000, "ik.max_iterations");
}

}  // namespace detail

std::string PlannerConfig::to_json() const { return to_tree(*this).dump(2); }

PlannerConfig PlannerConfig::from_json(const std::string& text, const std::string& source) {
  return from_tree(detail::parse_config_json(text, source), source);
}

PlannerConfig PlannerConfig::load(const std::string& path) { return from_tree(detail::read_config_tree(path), path); }

void PlannerConfig::save(const std::string& path) const {
  std::string text;
  if (detail::is_yaml_path(path)) {
    text = detail::tree_to_yaml(to_tree(*this)) + "\n";
  } else {
    text = to_json() + "\n";
  }
  try {
    io::write_file_atomically(path, text);
  } catch (const IOError& e) {
    throw ConfigError(std::string(e.what()) + " (the config file)");
  }
}

}  // namespace graspxfer
