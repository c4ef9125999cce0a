#include "graspxfer/core/types.hpp"

#include <cmath>
#include <sstream>

namespace graspxfer {

namespace {

// The one message of a refused point: not finite, or beyond +-kMaxCoordinate.
[[noreturn]] void bad_point(const CloudRef& points, Eigen::Index i, const char* name, bool finite,
                            bool skips_non_finite) {
  std::ostringstream msg;
  msg << name << ": point " << i << (finite ? " is out of range" : " is not finite") << " (" << points(i, 0) << ", "
      << points(i, 1) << ", " << points(i, 2) << "); coordinates must be "
      << (skips_non_finite ? "within +-1e9 m (non-finite points are missing returns and are skipped; "
                           : "finite and within +-1e9 m (")
      << "the neighbour searches work in float32 and square the coordinates)";
  throw std::invalid_argument(msg.str());
}

}  // namespace

void check_cloud(const CloudRef& points, const char* name, Eigen::Index min_points) {
  if (points.rows() < min_points) {
    std::ostringstream msg;
    msg << name << ": needs at least " << min_points << " points, got " << points.rows();
    throw std::invalid_argument(msg.str());
  }
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    const bool finite = points.row(i).allFinite();
    if (!finite || points.row(i).cwiseAbs().maxCoeff() > kMaxCoordinate) bad_point(points, i, name, finite, false);
  }
}

void check_cloud_in_range(const CloudRef& points, const char* name) {
  for (Eigen::Index i = 0; i < points.rows(); ++i)
    if (points.row(i).allFinite() && points.row(i).cwiseAbs().maxCoeff() > kMaxCoordinate)
      bad_point(points, i, name, true, true);
}

void check_normals(const CloudRef& normals, const char* name, double tol) {
  for (Eigen::Index i = 0; i < normals.rows(); ++i) {
    const double len = normals.row(i).norm();
    if (!normals.row(i).allFinite() || !(std::abs(len - 1.0) <= tol)) {
      std::ostringstream msg;
      msg << name << ": row " << i << " is not a finite unit vector (" << normals(i, 0) << ", " << normals(i, 1) << ", "
          << normals(i, 2) << "; length " << len << ", allowed 1 +- " << tol << ")";
      throw std::invalid_argument(msg.str());
    }
  }
}

void check_rotation(const Eigen::Matrix3d& R, const char* name, double tol) {
  std::ostringstream msg;
  if (!R.allFinite()) {
    msg << name << ": rotation has non-finite entries";
    throw std::invalid_argument(msg.str());
  }
  const double ortho = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  const double det = R.determinant();
  if (ortho > tol || std::abs(det - 1.0) > tol) {
    msg << name << ": not a rotation matrix (|R^T R - I|_max = " << ortho << ", det = " << det << ")";
    throw std::invalid_argument(msg.str());
  }
}

void check_pose(const Eigen::Matrix4d& T, const char* name, double tol) {
  std::ostringstream msg;
  if (!T.allFinite()) {
    msg << name << ": pose has non-finite entries";
    throw std::invalid_argument(msg.str());
  }
  if ((T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > tol) {
    msg << name << ": last row of a pose must be (0, 0, 0, 1)";
    throw std::invalid_argument(msg.str());
  }
  check_rotation(T.topLeftCorner<3, 3>(), name, tol);
}

}  // namespace graspxfer

#include "graspxfer/core/grasp.hpp"

namespace graspxfer {

void check_grasp(const Grasp& grasp, const char* name) {
  const std::string where = std::string(name) + " '" + grasp.name + "'";
  check_pose(grasp.pose.matrix(), (where + " pose").c_str());
  if (!(grasp.width > 0.0) || !std::isfinite(grasp.width)) {
    std::ostringstream msg;
    msg << where << ": width must be positive and finite (got " << grasp.width << ")";
    throw std::invalid_argument(msg.str());
  }
}

}  // namespace graspxfer
