#pragma once
/// Basic types and validation helpers shared by every graspxfer module.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace graspxfer {

/// A point cloud: one point per row, metres. Row-major so that numpy C-order arrays map without copy.
using Cloud = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// A read-only view of a cloud (no copy for C-contiguous float64 numpy arrays).
using CloudRef = Eigen::Ref<const Cloud>;
/// Per-point colours, 8 bits per channel (red, green, blue), one row per point of a cloud.
using Colors = Eigen::Matrix<std::uint8_t, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// One 3x3 matrix per point, e.g. the Jacobians of a warp.
using Matrix3dList = std::vector<Eigen::Matrix3d, Eigen::aligned_allocator<Eigen::Matrix3d>>;
/// A list of rigid poses.
using PoseList = std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>>;

/// Base of the errors graspxfer raises for I/O and configuration problems (Python: graspxfer.Error).
/// Invalid arguments raise std::invalid_argument (Python: ValueError) instead.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};
/// A file could not be read or written, or its contents are malformed (Python: graspxfer.IOError).
class IOError : public Error {
 public:
  using Error::Error;
};
/// A configuration (options file, robot model, template database) is invalid (Python: graspxfer.ConfigError).
class ConfigError : public Error {
 public:
  using Error::Error;
};

/// Largest |coordinate| a cloud may hold, metres. Far beyond any workspace, and small enough that
/// float32 neighbour searches and squared distances stay finite.
constexpr double kMaxCoordinate = 1e9;

/// Throws std::invalid_argument("<name>: ...") unless every coordinate of `points` is finite and
/// within +-kMaxCoordinate, and there are at least `min_points` rows.
void check_cloud(const CloudRef& points, const char* name, Eigen::Index min_points = 1);

/// The range half of check_cloud for clouds that may hold non-finite rows (a scene's missing
/// returns, which the perception steps skip): throws std::invalid_argument naming the first finite
/// row beyond +-kMaxCoordinate (in float32, where the neighbour searches work, it is infinite).
void check_cloud_in_range(const CloudRef& points, const char* name);

/// Throws std::invalid_argument("<name>: row i ...") unless every row is a finite unit vector
/// (length within 1 +- tol).
void check_normals(const CloudRef& normals, const char* name, double tol = 1e-3);

/// Throws std::invalid_argument unless `R` is a rotation (orthonormal to `tol`, determinant +1).
void check_rotation(const Eigen::Matrix3d& R, const char* name, double tol = 1e-6);

/// Throws std::invalid_argument unless `T` is a rigid homogeneous transform (rotation block,
/// finite translation, last row 0 0 0 1).
void check_pose(const Eigen::Matrix4d& T, const char* name, double tol = 1e-6);

}  // namespace graspxfer
