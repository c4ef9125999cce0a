// Oriented boxes and the single steps of segmentation: crop, background, plane, voxel grid, outliers, DBSCAN.
#include "perception/internal.hpp"

#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/console/print.h>
#include <pcl/features/normal_3d.h>
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <numeric>
#include <queue>
#include <sstream>
#include <tuple>

namespace graspxfer {
namespace perception {
using namespace internal;
// ------------------------------------------------------------------ boxes

bool OrientedBox::contains(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d q = rotation.transpose() * (p - center);
  return (q.cwiseAbs().array() <= 0.5 * extents.array()).all();
}

Eigen::Matrix4d OrientedBox::pose() const {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = rotation;
  T.topRightCorner<3, 1>() = center;
  return T;
}

OrientedBox oriented_bounding_box(const CloudRef& points) {
  check_cloud(points, "points");
  OrientedBox box;
  const Eigen::RowVector3d mean = points.colwise().mean();
  const Cloud c = points.rowwise() - mean;
  const Eigen::Matrix3d cov = c.transpose() * c / static_cast<double>(points.rows());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  Eigen::Matrix3d R;
  // Eigen sorts eigenvalues ascending; the box's first axis is the largest spread.
  R.col(0) = es.eigenvectors().col(2);
  R.col(1) = es.eigenvectors().col(1);
  R.col(2) = R.col(0).cross(R.col(1));
  const Cloud local = c * R;
  const Eigen::RowVector3d lo = local.colwise().minCoeff(), hi = local.colwise().maxCoeff();
  box.rotation = R;
  box.extents = (hi - lo).transpose();
  box.center = mean.transpose() + R * (0.5 * (lo + hi)).transpose();
  return box;
}

// ------------------------------------------------------------------ single steps

std::vector<int> crop_box(const CloudRef& points, const OrientedBox& box, const Eigen::Isometry3d& T_frame_points) {
  check_rotation(box.rotation, "box.rotation");
  if (!box.extents.allFinite() || (box.extents.array() < 0).any())
    throw std::invalid_argument("box.extents: must be finite and non-negative");
  check_pose(T_frame_points.matrix(), "T_frame_points");
  check_cloud_in_range(points, "points");
  // Points straight into box coordinates: q = R^T (T p - c).
  const Eigen::Matrix3d A = box.rotation.transpose() * T_frame_points.linear();
  const Eigen::Vector3d b = box.rotation.transpose() * (T_frame_points.translation() - box.center);
  const Eigen::Array3d half = 0.5 * box.extents.array();
  std::vector<int> rows;
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    if (!finite_row(points, i)) continue;
    const Eigen::Vector3d q = A * points.row(i).transpose() + b;
    if ((q.array().abs() <= half).all()) rows.push_back(static_cast<int>(i));
  }
  return rows;
}

std::vector<int> remove_background(const CloudRef& points, const CloudRef& background, double distance) {
  quiet_pcl();
  check_background_args(distance);
  check_cloud_in_range(points, "points");
  check_cloud_in_range(background, "background");
  const std::vector<int> rows = finite_rows(points);
  const std::vector<int> bg = finite_rows(background);
  if (bg.empty()) return rows;
  pcl::KdTreeFLANN<pcl::PointXYZ> tree(false);
  tree.setInputCloud(to_pcl(background, &bg));
  return far_from(points, rows, tree, distance);
}

PlaneResult remove_plane(const CloudRef& points, double distance, double noise_sigmas, int max_iterations,
                         double min_fraction, bool remove_below, const Eigen::Vector3d& viewpoint,
                         const Eigen::Vector3d& axis, double angle) {
  quiet_pcl();
  check_positive(distance, "distance");
  check_non_negative(noise_sigmas, "noise_sigmas");
  if (max_iterations < 1) bad("max_iterations", "must be at least 1", max_iterations);
  if (!(min_fraction >= 0 && min_fraction <= 1)) bad("min_fraction", "must be in [0, 1]", min_fraction);
  if (!viewpoint.allFinite()) throw std::invalid_argument("viewpoint: must be finite");
  if (!axis.allFinite()) throw std::invalid_argument("axis: must be finite");
  check_non_negative(angle, "angle");
  check_cloud_in_range(points, "points");
  const std::vector<int> rows = finite_rows(points);
  return plane_of(points, rows, distance, noise_sigmas, max_iterations,
                  static_cast<std::size_t>(std::ceil(min_fraction * static_cast<double>(rows.size()))), remove_below,
                  viewpoint, axis, angle);
}

VoxelGridResult voxel_grid(const CloudRef& points, double voxel_size) {
  check_non_negative(voxel_size, "voxel_size");
  check_cloud_in_range(points, "points");
  Voxels v = voxelise(points, voxel_size);
  VoxelGridResult r;
  r.points = std::move(v.centroids);
  r.voxel_of = std::move(v.voxel_of);
  r.counts = std::move(v.counts);
  return r;
}

std::vector<int> remove_outliers(const CloudRef& points, int neighbours, double std_ratio) {
  quiet_pcl();
  if (neighbours < 1) bad("neighbours", "must be at least 1", neighbours);
  check_non_negative(std_ratio, "std_ratio");
  check_cloud_in_range(points, "points");
  return sor(points, finite_rows(points), neighbours, std_ratio);
}

DbscanResult dbscan(const CloudRef& points, double eps, int min_points, const Cloud* normals, double crease_angle,
                    double crease_fraction) {
  quiet_pcl();
  check_positive(eps, "eps");
  if (min_points < 1) bad("min_points", "must be at least 1", min_points);
  check_cloud(points, "points", 0);
  check_non_negative(crease_angle, "crease_angle");
  if (!(crease_fraction >= 0 && crease_fraction <= 1)) bad("crease_fraction", "must be in [0, 1]", crease_fraction);
  const bool creases = normals && crease_angle > 0;
  if (normals) {
    if (normals->rows() != points.rows())
      throw std::invalid_argument("normals: expected " + std::to_string(points.rows()) + " rows, got " +
                                  std::to_string(normals->rows()));
    if (!normals->allFinite()) throw std::invalid_argument("normals: must be finite");
  }
  const double cos_crease = std::cos(crease_angle);
  constexpr int kUnclassified = -2, kNoise = -1;
  const std::size_t n = static_cast<std::size_t>(points.rows());
  DbscanResult r;
  r.labels.assign(n, kUnclassified);
  r.core.assign(n, 0);
  if (n == 0) return r;
  // Zero normals have no orientation and never make a crease.
  std::vector<std::uint8_t> known(n, 0);
  if (creases)
    for (std::size_t i = 0; i < n; ++i) known[i] = normals->row(static_cast<Eigen::Index>(i)).squaredNorm() > 0;
  XYZ::Ptr cloud = to_pcl(points);
  pcl::KdTreeFLANN<pcl::PointXYZ> tree(false);
  tree.setInputCloud(cloud);
  pcl::Indices nb;
  std::vector<float> d2;
  std::vector<int> queue;
  // N_eps(p) includes p itself, as in the paper. Returns whether p is core; `nb` holds N_eps(p).
  const auto region = [&](std::size_t p) {
    tree.radiusSearch((*cloud)[p], eps, nb, d2);
    if (!creases) return static_cast<int>(nb.size()) >= min_points;
    std::size_t sharp = 0;
    std::size_t kept = 0;
    const Eigen::RowVector3d np = normals->row(static_cast<Eigen::Index>(p)),
                             xp = points.row(static_cast<Eigen::Index>(p));
    for (const auto q : nb) {
      const Eigen::Index qi = static_cast<Eigen::Index>(q);
      const Eigen::RowVector3d nq = normals->row(qi);
      const bool concave = (np - nq).dot(xp - points.row(qi)) < 0;
      if (static_cast<std::size_t>(q) != p && concave && np.dot(nq) < cos_crease && known[p] &&
          known[static_cast<std::size_t>(q)])
        ++sharp;
      else
        nb[kept++] = q;
    }
    const std::size_t total = nb.size();
    nb.resize(kept);
    // One noisy normal makes a sharp pair now and then; a crease gives it a share of the neighbourhood.
    const bool on_crease = sharp > 0 && static_cast<double>(sharp) >= crease_fraction * static_cast<double>(total);
    return !on_crease && static_cast<int>(kept) >= min_points;
  };
  for (std::size_t p = 0; p < n; ++p) {
    if (r.labels[p] != kUnclassified) continue;
    if (!region(p)) {
      r.labels[p] = kNoise;  // may still become a border point of a later cluster
      continue;
    }
    const int c = r.num_clusters++;
    r.labels[p] = c;
    r.core[p] = 1;
    queue.clear();
    const auto absorb = [&]() {
      for (const auto q : nb) {
        int& l = r.labels[static_cast<std::size_t>(q)];
        if (l == kUnclassified) {
          l = c;
          queue.push_back(static_cast<int>(q));
        } else if (l == kNoise) {
          l = c;  // a border point: it was already found not to be core, so it is not expanded
        }
      }
    };
    absorb();
    for (std::size_t k = 0; k < queue.size(); ++k) {
      const auto q = static_cast<std::size_t>(queue[k]);
      if (region(q)) {
        r.core[q] = 1;
        absorb();
      }
    }
  }
  return r;
}

}  // namespace perception
}  // namespace graspxfer
