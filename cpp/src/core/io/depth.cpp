#include "graspxfer/core/depth.hpp"

#include "core/config_tree.hpp"

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace graspxfer {
namespace io {
namespace {

std::string num(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

}  // namespace

void check_intrinsics(const Eigen::Matrix3d& K, const char* name) {
  const std::string n(name);
  if (!K.allFinite()) throw std::invalid_argument(n + ": every entry must be finite");
  const double fx = K(0, 0), fy = K(1, 1);
  if (!(fx > 0.0)) throw std::invalid_argument(n + ": focal length fx = K[0, 0] must be > 0, got " + num(fx));
  if (!(fy > 0.0)) throw std::invalid_argument(n + ": focal length fy = K[1, 1] must be > 0, got " + num(fy));
  if (K(1, 0) != 0.0 || K(2, 0) != 0.0 || K(2, 1) != 0.0 || K(2, 2) != 1.0)
    throw std::invalid_argument(n + ": expected [[fx, s, cx], [0, fy, cy], [0, 0, 1]], got the rows (" + num(K(1, 0)) +
                                ", ., .) and (" + num(K(2, 0)) + ", " + num(K(2, 1)) + ", " + num(K(2, 2)) + ")");
  // A focal length beyond 1e8 px (or below 1e-8) is a unit mistake, and its inverse loses all digits.
  if (fx > 1e8 || fy > 1e8 || fx < 1e-8 || fy < 1e-8)
    throw std::invalid_argument(n + ": focal lengths must lie in [1e-8, 1e8] pixels, got fx " + num(fx) + ", fy " +
                                num(fy));
}

CloudData cloud_from_depth(const DepthImage& depth, const Eigen::Matrix3d& K, double depth_scale, const Colors* rgb) {
  const std::int64_t rows = depth.rows(), cols = depth.cols();
  if (rows <= 0 || cols <= 0)
    throw std::invalid_argument("depth: empty image (" + std::to_string(rows) + " x " + std::to_string(cols) + ")");
  if (rows * cols > kMaxDepthPixels)
    throw std::invalid_argument("depth: " + std::to_string(cols) + " x " + std::to_string(rows) +
                                " pixels exceeds the " + std::to_string(kMaxDepthPixels) +
                                "-pixel limit (a wrong shape?)");
  if (rows > std::numeric_limits<int>::max() || cols > std::numeric_limits<int>::max())
    throw std::invalid_argument("depth: image too large");
  check_intrinsics(K, "K");
  if (!(std::isfinite(depth_scale) && depth_scale > 0.0))
    throw std::invalid_argument("depth_scale: metres per depth unit must be finite and > 0, got " + num(depth_scale));
  const std::int64_t n = rows * cols;
  if (rgb && rgb->rows() != n)
    throw std::invalid_argument("rgb: expected " + std::to_string(n) + " rows (one per pixel of the " +
                                std::to_string(cols) + " x " + std::to_string(rows) + " depth image), got " +
                                std::to_string(rgb->rows()));

  const double fx = K(0, 0), fy = K(1, 1), s = K(0, 1), cx = K(0, 2), cy = K(1, 2);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CloudData out;
  out.points.resize(n, 3);
  out.width = static_cast<int>(cols);
  out.height = static_cast<int>(rows);
  out.indices.resize(static_cast<std::size_t>(n));
  for (std::int64_t v = 0; v < rows; ++v) {
    // K^-1 (u, v, 1): y = (v - cy) / fy, x = (u - cx - s y) / fx.
    const double y = (static_cast<double>(v) - cy) / fy;
    for (std::int64_t u = 0; u < cols; ++u) {
      const std::int64_t i = v * cols + u;
      out.indices[static_cast<std::size_t>(i)] = static_cast<int>(i);
      const double z = depth(v, u) * depth_scale;
      const double x = (static_cast<double>(u) - cx - s * y) / fx;
      const double px = z * x, py = z * y;
      if (std::isfinite(z) && z > 0.0 && std::abs(px) <= kMaxCoordinate && std::abs(py) <= kMaxCoordinate &&
          z <= kMaxCoordinate) {
        out.points(i, 0) = px;
        out.points(i, 1) = py;
        out.points(i, 2) = z;
      } else {
        out.points.row(i).setConstant(nan);
      }
    }
  }
  out.normals.resize(0, 3);
  if (rgb)
    out.colors = *rgb;
  else
    out.colors.resize(0, 3);
  return out;
}

namespace {

using nlohmann::json;

[[noreturn]] void bad(const std::string& path, const std::string& what) { throw IOError(path + ": " + what); }

double number(const json& j, const std::string& path, const std::string& key) {
  if (!j.is_number())
    bad(path, key + ": expected a number, got " + j.dump(-1, ' ', false, json::error_handler_t::replace).substr(0, 60));
  const double v = j.get<double>();
  if (!std::isfinite(v)) bad(path, key + ": must be finite");
  return v;
}

Eigen::Matrix3d matrix3(const json& j, const std::string& path, const std::string& key) {
  std::vector<double> v;
  const json* data = &j;
  if (j.is_object()) {
    if (!j.contains("data")) bad(path, key + ": expected a 3x3 matrix, 9 numbers or {rows, cols, data}");
    if (j.contains("rows") && j["rows"] != 3) bad(path, key + ".rows: expected 3");
    if (j.contains("cols") && j["cols"] != 3) bad(path, key + ".cols: expected 3");
    data = &j["data"];
  }
  if (!data->is_array()) bad(path, key + ": expected a 3x3 matrix or 9 numbers");
  if (data->size() == 3) {
    for (std::size_t r = 0; r < 3; ++r) {
      const json& row = (*data)[r];
      if (!row.is_array() || row.size() != 3)
        bad(path, key + "[" + std::to_string(r) + "]: expected a row of 3 numbers");
      for (std::size_t c = 0; c < 3; ++c)
        v.push_back(number(row[c], path, key + "[" + std::to_string(r) + "][" + std::to_string(c) + "]"));
    }
  } else if (data->size() == 9) {
    for (std::size_t i = 0; i < 9; ++i) v.push_back(number((*data)[i], path, key + "[" + std::to_string(i) + "]"));
  } else {
    bad(path, key + ": expected a 3x3 matrix or 9 numbers, got " + std::to_string(data->size()) + " entries");
  }
  Eigen::Matrix3d K;
  for (int i = 0; i < 9; ++i) K(i / 3, i % 3) = v[static_cast<std::size_t>(i)];
  return K;
}

int pixels(const json& j, const std::string& path, const std::string& key) {
  const double v = number(j, path, key);
  if (!(v >= 1 && v <= 1e6 && v == std::floor(v))) bad(path, key + ": expected a whole number of pixels in [1, 1e6]");
  return static_cast<int>(v);
}

}  // namespace

Intrinsics read_intrinsics(const std::string& path) {
  json root;
  try {
    root = detail::read_config_tree(path);
  } catch (const ConfigError& e) {
    throw IOError(e.what());
  }
  if (!root.is_object()) bad(path, "expected a mapping of intrinsics (fx, fy, cx, cy or K)");
  const json* node = &root;
  std::string prefix;
  for (const char* section : {"intrinsics", "camera", "depth"}) {
    if (root.contains(section) && root[section].is_object()) {
      node = &root[section];
      prefix = std::string(section) + ".";
      break;
    }
  }
  const json& j = *node;
  Intrinsics out;
  const char* matrix_keys[] = {"K", "camera_matrix", "intrinsics_matrix"};
  const char* found = nullptr;
  for (const char* k : matrix_keys)
    if (j.contains(k)) found = k;
  const bool has_f = j.contains("fx") || j.contains("fy") || j.contains("cx") || j.contains("cy");
  if (found && has_f) bad(path, "gives both " + prefix + found + " and fx/fy/cx/cy: keep one");
  if (found) {
    out.K = matrix3(j[found], path, prefix + found);
  } else if (has_f) {
    out.K.setIdentity();
    for (const char* k : {"fx", "fy", "cx", "cy"})
      if (!j.contains(k)) bad(path, "missing " + prefix + k + " (fx, fy, cx, cy are all needed)");
    out.K(0, 0) = number(j["fx"], path, prefix + "fx");
    out.K(1, 1) = number(j["fy"], path, prefix + "fy");
    out.K(0, 2) = number(j["cx"], path, prefix + "cx");
    out.K(1, 2) = number(j["cy"], path, prefix + "cy");
    if (j.contains("skew")) out.K(0, 1) = number(j["skew"], path, prefix + "skew");
  } else {
    bad(path, "no intrinsics: expected fx, fy, cx, cy or a 3x3 K (K, camera_matrix, intrinsics_matrix)");
  }
  try {
    check_intrinsics(out.K, (path + ": " + prefix + (found ? found : "K")).c_str());
  } catch (const std::invalid_argument& e) {
    throw IOError(e.what());
  }
  for (const char* k : {"width", "image_width"})
    if (j.contains(k)) out.width = pixels(j[k], path, prefix + k);
  for (const char* k : {"height", "image_height"})
    if (j.contains(k)) out.height = pixels(j[k], path, prefix + k);
  if (j.contains("depth_scale")) {
    out.depth_scale = number(j["depth_scale"], path, prefix + "depth_scale");
    if (!(out.depth_scale > 0.0)) bad(path, prefix + "depth_scale: metres per depth unit must be > 0");
  }
  return out;
}

}  // namespace io
}  // namespace graspxfer
