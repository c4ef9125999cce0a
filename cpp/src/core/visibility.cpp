#include "graspxfer/core/visibility.hpp"

#include "core/detail/point_search.hpp"
#include "core/fields.hpp"
#include "core/visibility_rays.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace graspxfer {
namespace detail {

RayIndex::RayIndex(const CloudRef& points, const Eigen::Vector3d& viewpoint) : origin(viewpoint) {
  const Eigen::Index n = points.rows();
  directions.resize(n, 3);
  ranges.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d d = points.row(i).transpose() - viewpoint;
    const double r = d.norm();
    ranges[i] = r;
    directions.row(i) = r > 0.0 ? Eigen::RowVector3d(d.transpose() / r) : Eigen::RowVector3d(0.0, 0.0, 1.0);
  }
  tree = std::make_unique<KdTree>(directions);
}

double RayIndex::median_range() const {
  if (ranges.size() == 0) return 0.0;
  std::vector<double> r(ranges.data(), ranges.data() + ranges.size());
  std::nth_element(r.begin(), r.begin() + static_cast<std::ptrdiff_t>(r.size() / 2), r.end());
  return r[r.size() / 2];
}

double RayIndex::nearest_range(const Eigen::Vector3d& p, double angle, Eigen::Index skip) const {
  const Eigen::Vector3d d = p - origin;
  const double r = d.norm();
  if (!(r > 0.0)) return 0.0;
  const Eigen::RowVector3d u = d.transpose() / r;
  const double chord = 2.0 * std::sin(0.5 * angle);
  double best = std::numeric_limits<double>::infinity();
  tree->for_each_within(u, chord * chord, [&](Eigen::Index j) {
    if (j != skip) best = std::min(best, ranges[j]);
  });
  return best;
}

double mean_spacing(const CloudRef& points) {
  const Cloud c = points;
  const KdTree tree(c);
  return tree.mean_spacing();
}

// Unoriented unit normals by PCA of the neighbours within `radius` (zero where fewer than 5).
Cloud pca_normals(const Cloud& points, double radius) {
  const KdTree tree(points);
  Cloud out = Cloud::Zero(points.rows(), 3);
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    int k = 0;
    tree.for_each_within(points.row(i), radius * radius, [&](Eigen::Index j) {
      const Eigen::Vector3d q = points.row(j).transpose();
      mean += q;
      cov += q * q.transpose();
      ++k;
    });
    if (k < 5) continue;
    mean /= k;
    cov = cov / k - mean * mean.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    out.row(i) = es.eigenvectors().col(0).transpose();
  }
  return out;
}

}  // namespace detail

Mask visible_points(const CloudRef& points, const Cloud* normals, const VisibilityOptions& o) {
  check_cloud(points, "points");
  if (normals && normals->rows() != points.rows()) {
    std::ostringstream m;
    m << "normals: " << normals->rows() << " rows for " << points.rows() << " points";
    throw std::invalid_argument(m.str());
  }
  if (normals) check_cloud(*normals, "normals");
  fields::check_fields(o, "options.");

  const detail::RayIndex rays(points, o.viewpoint);
  const double spacing = (o.angle > 0.0 && o.depth_tolerance > 0.0) ? 0.0 : detail::mean_spacing(points);
  const double median = std::max(rays.median_range(), 1e-9);
  const double angle = o.angle > 0.0 ? o.angle : std::min(2.5 * spacing / median, 0.5);
  const double tol = o.depth_tolerance > 0.0 ? o.depth_tolerance : 2.0 * spacing;
  // Without normals, tangent planes from the neighbourhood (unoriented: no back-face test).
  Cloud estimated;
  if (!normals) {
    const double s = spacing > 0.0 ? spacing : detail::mean_spacing(points);
    estimated = detail::pca_normals(points, 2.5 * s);
  }
  const Cloud* planes = normals ? normals : &estimated;
  Mask visible(points.rows());
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    const Eigen::Vector3d p = points.row(i).transpose();
    bool v = true;
    if (normals) {
      const Eigen::Vector3d n = normals->row(i).transpose();
      const double len = n.norm();
      const Eigen::Vector3d to_camera = (o.viewpoint - p).normalized();
      if (len > 0.0 && n.dot(to_camera) / len < -o.backface_cosine) v = false;
    }
    if (v && angle > 0.0) {
      // An occluder lies on the ray, nearer by more than the tolerance, and off the point's own
      // surface: farther than the tolerance from its tangent plane (given normals, else a PCA
      // plane of its neighbours); an isolated point without a plane is hidden only by a point
      // nearer than a surface sloping at up to 72 degrees to the ray would be.
      const double ri = rays.ranges[i];
      const Eigen::Vector3d u = rays.directions.row(i).transpose();
      const Eigen::Vector3d ni = planes->row(i).transpose().normalized();
      const bool has_plane = ni.allFinite() && ni.norm() > 0.5;
      rays.for_each_on_ray(p, angle, [&](Eigen::Index j) {
        if (!v || j == i || !(rays.ranges[j] < ri - tol)) return;
        const Eigen::Vector3d d = points.row(j).transpose() - p;
        if (has_plane) {
          if (std::abs(d.dot(ni)) > tol) v = false;
        } else {
          const double lateral = (d - d.dot(u) * u).norm();
          if (ri - rays.ranges[j] > tol + 3.0 * lateral) v = false;
        }
      });
    }
    visible[i] = v;
  }
  return visible;
}

bool is_single_view(const CloudRef& points, const Eigen::Vector3d& viewpoint, double min_visible) {
  check_cloud(points, "points");
  if (!viewpoint.allFinite()) throw std::invalid_argument("viewpoint: must be finite");
  if (points.rows() < 3) return false;
  const Eigen::RowVector3d c = points.colwise().mean();
  const double rms = std::sqrt((points.rowwise() - c).rowwise().squaredNorm().mean());
  if ((c.transpose() - viewpoint).norm() <= 2.0 * rms) return false;
  // Rays one point spacing wide: a view of a concave part (a cup from above) has rims close in
  // front of its inside, which wider rays would take for occluders.
  VisibilityOptions o;
  o.viewpoint = viewpoint;
  const detail::RayIndex rays(points, viewpoint);
  o.angle = std::min(detail::mean_spacing(points) / std::max(rays.median_range(), 1e-9), 0.5);
  if (!(o.angle > 0.0)) return false;
  const Mask v = visible_points(points, nullptr, o);
  return static_cast<double>(v.count()) >= min_visible * static_cast<double>(points.rows());
}

}  // namespace graspxfer
