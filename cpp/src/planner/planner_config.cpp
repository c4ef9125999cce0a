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
  if (!fits) config_error(where, "must be an integer within +-" + std::to_string(INT_MAX) + " (got " + brief(j) + ")");
  v = j.get<int>();
}
void from_j(const json& j, std::uint64_t& v, const std::string& where) {
  if (!j.is_number_unsigned() && !(j.is_number_integer() && j.get<std::int64_t>() >= 0))
    config_error(where, "must be a non-negative integer (got " + brief(j) + ")");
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

// `where` names the mapping in errors: the file (at the top), then the dotted field,
// "cell.yaml: recognition.align" (config_error adds ": <what>").
template <class S>
void read_struct(const json& j, S& s, const std::string& where, bool top = false);

template <class S>
struct Reader {
  const json& in;
  S& out;
  const std::string& where;
  bool top;
  std::set<std::string>& known;
  template <class T>
  void operator()(const Field& field, T S::*member) {
    if (!field.in_config()) return;
    known.insert(field.key);
    const char* key = field.key;
    if (field.was) {  // a renamed field: the old key still reads, not both
      known.insert(field.was);
      if (in.contains(field.was) && in.contains(field.key))
        config_error(where + (top ? ": " : ".") + field.key,
                     std::string("given twice, also as '") + field.was + "' (its old name)");
      if (in.contains(field.was)) key = field.was;
    }
    if (!in.contains(key)) return;
    const std::string here = where + (top ? ": " : ".") + key;
    if constexpr (has_fields_v<T>) {
      read_struct(in[key], out.*member, here);
    } else if constexpr (is_struct_list<T>::value) {
      const json& a = in[key];
      if (!a.is_array()) config_error(here, "expected a list, got " + brief(a));
      if (a.size() > kMaxListEntries) config_error(here, "more than " + std::to_string(kMaxListEntries) + " entries");
      T list(a.size());
      for (std::size_t i = 0; i < a.size(); ++i) read_struct(a[i], list[i], here + "[" + std::to_string(i) + "]");
      out.*member = std::move(list);
    } else {
      from_j(in[key], out.*member, here);
    }
  }
};

template <class S>
void read_struct(const json& j, S& s, const std::string& where, bool top) {
  if (!j.is_object()) config_error(where, "expected a mapping of fields");
  std::set<std::string> known;
  fields::Fields<S>::visit(Reader<S>{j, s, where, top, known});
  for (const auto& item : j.items())
    if (!known.count(item.key())) config_error(where, "unknown field '" + item.key() + "'");
}

PlannerConfig from_tree(const json& j, const std::string& source) {
  PlannerConfig c;
  read_struct(j, c, source, /*top=*/true);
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
  fields::check_fields(c, "", fields::kConfig);
  auto fail = [](const std::string& key, const std::string& want, double v) {
    throw std::invalid_argument(key + ": must be " + want + " (got " + fields::format_number(v) + ")");
  };
  // The rules that tie fields together, or that a range of one number cannot say.
  if (c.ik_seed.size() > 64) fail("ik_seed", "at most 64 joint values long", static_cast<double>(c.ik_seed.size()));
  if (c.recognition.max_size_ratio != 0.0 && c.recognition.max_size_ratio < 1.0)
    fail("recognition.max_size_ratio", "0 (no size check) or a finite ratio >= 1", c.recognition.max_size_ratio);
  if (!(std::abs(c.orientation_search.min_tip_reach) <= c.gripper.finger_length))
    fail("orientation_search.min_tip_reach", "finite and within +- gripper.finger_length",
         c.orientation_search.min_tip_reach);
  for (std::size_t i = 0; i < c.keep_out.size(); ++i) {
    const KeepOutBox& k = c.keep_out[i];
    const std::string where = "keep_out[" + std::to_string(i) + "]";
    if (!(k.center.norm() <= 100.0))
      fail(where + ".center", "within 100 m of the robot base (metres)", k.center.norm());
    check_rotation(k.rotation, (where + ".rotation").c_str());
  }
  // Frames: a camera or a tool further away than this is a unit mistake, not a cell.
  check_pose(c.T_base_camera.matrix(), "T_base_camera");
  check_pose(c.T_flange_grasp.matrix(), "T_flange_grasp");
  if (!(c.T_base_camera.translation().norm() <= 100.0))
    fail("T_base_camera", "a pose within 100 m of the robot base (metres)", c.T_base_camera.translation().norm());
  if (!(c.T_flange_grasp.translation().norm() <= 2.0))
    fail("T_flange_grasp", "a tool offset of at most 2 m (metres)", c.T_flange_grasp.translation().norm());
  if (c.table_plane && !(c.table_plane->head<3>().norm() >= 1e-9))
    fail("table_plane", "(a, b, c, d) with a non-zero normal (a, b, c)", c.table_plane->head<3>().norm());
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
