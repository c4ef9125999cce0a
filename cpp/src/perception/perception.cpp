#include "graspxfer/perception/perception.hpp"
#include "common/pcl_bridge.hpp"
#include "common/timer.hpp"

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
#include <tuple>
#include <sstream>

namespace graspxfer {
namespace perception {
namespace {

using XYZ = pcl::PointCloud<pcl::PointXYZ>;
using detail::Clock;

constexpr double kSupervoxelVoxel = 0.005;  // m; the supervoxel voxel when segment() keeps every point

using detail::quiet_pcl;
using detail::to_pcl;
const auto since = detail::seconds_since;

bool finite_row(const CloudRef& p, Eigen::Index i) {
  return std::isfinite(p(i, 0)) && std::isfinite(p(i, 1)) && std::isfinite(p(i, 2));
}

[[noreturn]] void bad(const std::string& name, const std::string& what, double value) {
  std::ostringstream s;
  s << name << ": " << what << " (got " << value << ")";
  throw std::invalid_argument(s.str());
}

void check_positive(double v, const char* name) {
  if (!(v > 0.0) || !std::isfinite(v)) bad(name, "must be positive and finite", v);
}
void check_non_negative(double v, const char* name) {
  if (!(v >= 0.0) || !std::isfinite(v)) bad(name, "must be non-negative and finite", v);
}

std::vector<int> finite_rows(const CloudRef& points) {
  std::vector<int> rows;
  rows.reserve(static_cast<std::size_t>(points.rows()));
  for (Eigen::Index i = 0; i < points.rows(); ++i)
    if (finite_row(points, i)) rows.push_back(static_cast<int>(i));
  return rows;
}

Cloud gather(const CloudRef& points, const std::vector<int>& rows) {
  Cloud out(static_cast<Eigen::Index>(rows.size()), 3);
  for (std::size_t k = 0; k < rows.size(); ++k) out.row(static_cast<Eigen::Index>(k)) = points.row(rows[k]);
  return out;
}

// Voxels with the input points of each in CSR form (members[offsets[v] .. offsets[v+1]]).
struct Voxels {
  Cloud centroids;
  std::vector<int> voxel_of, counts, offsets, members;
};

// Our own voxel grid rather than pcl::VoxelGrid: segment() needs every input point's voxel to map
// objects back to scene rows, and PCL only offers that through a dense leaf layout over the
// bounding box. An open-addressing hash keeps it O(N) and deterministic (voxels in first-seen order).
Voxels voxelise(const CloudRef& points, double size, const std::vector<int>* rows = nullptr) {
  const std::size_t n = rows ? rows->size() : static_cast<std::size_t>(points.rows());
  Voxels v;
  v.voxel_of.assign(static_cast<std::size_t>(points.rows()), -1);
  const auto row = [&](std::size_t k) {
    return rows ? static_cast<Eigen::Index>((*rows)[k]) : static_cast<Eigen::Index>(k);
  };
  std::vector<Eigen::Index> order;
  order.reserve(n);
  Eigen::RowVector3d lo = Eigen::RowVector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::RowVector3d hi = -lo;
  for (std::size_t k = 0; k < n; ++k) {
    const Eigen::Index i = row(k);
    if (!finite_row(points, i)) continue;
    order.push_back(i);
    lo = lo.cwiseMin(points.row(i));
    hi = hi.cwiseMax(points.row(i));
  }
  std::vector<double> sums;
  if (size <= 0.0) {
    v.centroids.resize(static_cast<Eigen::Index>(order.size()), 3);
    for (std::size_t k = 0; k < order.size(); ++k) {
      v.voxel_of[static_cast<std::size_t>(order[k])] = static_cast<int>(k);
      v.centroids.row(static_cast<Eigen::Index>(k)) = points.row(order[k]);
    }
    v.counts.assign(order.size(), 1);
  } else {
    if (!order.empty() && ((hi - lo) / size).maxCoeff() >= double(1 << 21) - 2)
      bad("voxel_size", "too small for the extent of the cloud", size);
    std::size_t cap = 16;
    while (cap < 2 * order.size()) cap <<= 1;
    std::vector<std::uint64_t> keys(cap, ~std::uint64_t{0});
    std::vector<int> slots(cap, -1);
    const double inv = 1.0 / size;
    v.counts.reserve(order.size() / 4 + 16);
    sums.reserve(3 * (order.size() / 4 + 16));
    std::uint64_t last_key = ~std::uint64_t{0};
    int last_id = -1;
    for (const Eigen::Index i : order) {
      const auto cell = [&](int a) { return static_cast<std::uint64_t>((points(i, a) - lo[a]) * inv); };
      const std::uint64_t key = (cell(0) << 42) | (cell(1) << 21) | cell(2);
      // Neighbouring pixels of an organised scan mostly share a voxel: skip the hash for runs.
      if (key != last_key) {
        std::size_t s = static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> 20) & (cap - 1);
        while (keys[s] != key && keys[s] != ~std::uint64_t{0}) s = (s + 1) & (cap - 1);
        if (keys[s] != key) {
          keys[s] = key;
          slots[s] = static_cast<int>(v.counts.size());
          v.counts.push_back(0);
          sums.insert(sums.end(), {0.0, 0.0, 0.0});
        }
        last_key = key;
        last_id = slots[s];
      }
      const int id = last_id;
      v.voxel_of[static_cast<std::size_t>(i)] = id;
      ++v.counts[static_cast<std::size_t>(id)];
      for (int a = 0; a < 3; ++a) sums[3 * static_cast<std::size_t>(id) + static_cast<std::size_t>(a)] += points(i, a);
    }
    v.centroids.resize(static_cast<Eigen::Index>(v.counts.size()), 3);
    for (std::size_t id = 0; id < v.counts.size(); ++id)
      for (int a = 0; a < 3; ++a)
        v.centroids(static_cast<Eigen::Index>(id), a) = sums[3 * id + static_cast<std::size_t>(a)] / v.counts[id];
  }
  v.offsets.assign(v.counts.size() + 1, 0);
  for (std::size_t id = 0; id < v.counts.size(); ++id) v.offsets[id + 1] = v.offsets[id] + v.counts[id];
  v.members.resize(order.size());
  std::vector<int> fill(v.offsets.begin(), v.offsets.end() - 1);
  for (const Eigen::Index i : order)
    v.members[static_cast<std::size_t>(fill[static_cast<std::size_t>(v.voxel_of[static_cast<std::size_t>(i)])]++)] =
        static_cast<int>(i);
  return v;
}

void check_background_args(double distance) { check_positive(distance, "distance"); }

// Mean colour of each voxel's members.
Colors voxel_colors(const Voxels& v, const Colors& colors) {
  Colors out(static_cast<Eigen::Index>(v.counts.size()), 3);
  for (std::size_t id = 0; id < v.counts.size(); ++id) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int k = v.offsets[id]; k < v.offsets[id + 1]; ++k)
      sum += colors.row(v.members[static_cast<std::size_t>(k)]).cast<double>().transpose();
    const Eigen::Vector3d mean = sum / std::max(1, v.counts[id]);
    for (int a = 0; a < 3; ++a) out(static_cast<Eigen::Index>(id), a) = static_cast<std::uint8_t>(std::lround(mean[a]));
  }
  return out;
}

// Labels (-1 = none) renumbered 0..k-1 in the order of each label's first row; returns k.
int compact_labels(std::vector<int>& labels) {
  std::map<int, int> id;
  for (int& l : labels) {
    if (l < 0) continue;
    const auto it = id.emplace(l, static_cast<int>(id.size())).first;
    l = it->second;
  }
  return static_cast<int>(id.size());
}

Cloud normals_of(const CloudRef& points, double radius, const Eigen::Vector3d& viewpoint);

// The crease test compares normals at the clustering scale: estimated within eps, not normal_radius.
// Where the surface is seen edge-on, the flip towards the sensor is a coin toss: such normals
// (within crease_angle / 2 of perpendicular to the line of sight) are zero and take no part in it.
Cloud crease_normals(const Cloud& P, const SegmentationConfig& config) {
  Cloud N = normals_of(P, config.cluster_eps, config.viewpoint);
  const double edge_on = std::sin(0.5 * config.crease_angle);
  for (Eigen::Index i = 0; i < N.rows(); ++i) {
    const Eigen::RowVector3d sight = (config.viewpoint.transpose() - P.row(i)).normalized();
    if (std::abs(N.row(i).dot(sight)) < edge_on) N.row(i).setZero();
  }
  return N;
}

// Segments that meet in a smooth seam join again: of the point pairs within cluster_eps across the
// seam of two segments, fewer than crease_fraction meet sharply concavely (DBSCAN's crease test with
// crease_angle). LCCP's local test cuts at any concave supervoxel connection, also inside one part
// (the joint of pliers); a seam between two objects is a crease along most of its length, and a few
// bridging points, which would join them in DBSCAN, do not. Relabels to 0..k-1; returns k.
int join_smooth_seams(const Cloud& P, std::vector<int>& labels, const SegmentationConfig& config) {
  int k = 0;
  for (const int l : labels) k = std::max(k, l + 1);
  if (k < 2 || config.crease_angle <= 0) return compact_labels(labels);
  const Cloud N = crease_normals(P, config);
  const double cos_crease = std::cos(config.crease_angle);
  pcl::KdTreeFLANN<pcl::PointXYZ> tree(false);
  XYZ::Ptr cloud = to_pcl(P);
  tree.setInputCloud(cloud);
  std::map<std::pair<int, int>, std::pair<long, long>> seam;  // (a < b) -> (pairs, sharp pairs)
  pcl::Indices nb;
  std::vector<float> d2;
  for (std::size_t p = 0; p < labels.size(); ++p) {
    const int a = labels[p];
    if (a < 0) continue;
    tree.radiusSearch((*cloud)[p], config.cluster_eps, nb, d2);
    const Eigen::RowVector3d np = N.row(static_cast<Eigen::Index>(p)), xp = P.row(static_cast<Eigen::Index>(p));
    for (const auto q : nb) {
      const int b = labels[static_cast<std::size_t>(q)];
      if (b <= a) continue;  // each pair of segments once, from its lower label
      const Eigen::RowVector3d nq = N.row(static_cast<Eigen::Index>(q));
      auto& s = seam[{a, b}];
      ++s.first;
      if (np.squaredNorm() > 0 && nq.squaredNorm() > 0 && (np - nq).dot(xp - P.row(static_cast<Eigen::Index>(q))) < 0 &&
          np.dot(nq) < cos_crease)
        ++s.second;
    }
  }
  std::vector<int> parent(static_cast<std::size_t>(k));
  std::iota(parent.begin(), parent.end(), 0);
  const auto find = [&](int a) {
    while (parent[static_cast<std::size_t>(a)] != a) a = parent[static_cast<std::size_t>(a)];
    return a;
  };
  for (const auto& [ab, s] : seam)
    if (static_cast<double>(s.second) < config.crease_fraction * static_cast<double>(s.first)) {
      const int ra = find(ab.first), rb = find(ab.second);
      if (ra != rb) parent[static_cast<std::size_t>(std::max(ra, rb))] = std::min(ra, rb);
    }
  for (int& l : labels)
    if (l >= 0) l = find(l);
  return compact_labels(labels);
}


// Subset of `rows` farther than `distance` from every point of the kd-tree.
std::vector<int> far_from(const CloudRef& points, const std::vector<int>& rows,
                          const pcl::KdTreeFLANN<pcl::PointXYZ>& tree, double distance) {
  std::vector<int> kept;
  pcl::Indices nn;
  std::vector<float> d2;
  for (const int i : rows) {
    pcl::PointXYZ q(static_cast<float>(points(i, 0)), static_cast<float>(points(i, 1)),
                    static_cast<float>(points(i, 2)));
    if (tree.radiusSearch(q, distance, nn, d2, 1) == 0) kept.push_back(i);
  }
  return kept;
}

// Flat parts in the background's removal band (SegmentationConfig::low_part_sigmas): `kept` plus the
// rows of `band` (removed as background, with their heights above it) higher than the bound above
// the background around them that have cluster_min_points of such rows or of `kept` within
// cluster_eps. The bound is low_part_sigmas * sigma, at least `floor`. Sorted rows.
std::vector<int> with_low_parts(const CloudRef& points, const std::vector<int>& kept, const std::vector<int>& band,
                                const std::vector<double>& heights, double sigma, double floor,
                                const SegmentationConfig& config) {
  const double bound = std::max(config.low_part_sigmas * sigma, floor);
  std::vector<std::size_t> high, flat;
  for (std::size_t k = 0; k < band.size(); ++k) (heights[k] > bound ? high : flat).push_back(k);
  if (high.empty() || flat.empty()) return kept;
  // Heights are taken against the background around the point (the median of the band's other
  // points within 4 cluster_eps): a real table bends by more than its noise over its width, a part
  // is a step.
  std::vector<int> flat_rows;
  for (const std::size_t k : flat) flat_rows.push_back(band[k]);
  pcl::KdTreeFLANN<pcl::PointXYZ> flat_tree(false);
  flat_tree.setInputCloud(to_pcl(points, &flat_rows));
  const auto at = [&](int i) {
    return pcl::PointXYZ(static_cast<float>(points(i, 0)), static_cast<float>(points(i, 1)),
                         static_cast<float>(points(i, 2)));
  };
  std::vector<int> low;
  pcl::Indices nn;
  std::vector<float> d2;
  std::vector<double> h;
  for (const std::size_t k : high) {
    if (flat_tree.radiusSearch(at(band[k]), 4.0 * config.cluster_eps, nn, d2) < 3) continue;
    h.clear();
    for (const auto j : nn) h.push_back(heights[flat[static_cast<std::size_t>(j)]]);
    std::nth_element(h.begin(), h.begin() + static_cast<std::ptrdiff_t>(h.size() / 2), h.end());
    if (heights[k] - h[h.size() / 2] > bound) low.push_back(band[k]);
  }
  if (low.empty()) return kept;
  std::vector<int> both = kept;
  both.insert(both.end(), low.begin(), low.end());
  pcl::KdTreeFLANN<pcl::PointXYZ> tree(false);
  tree.setInputCloud(to_pcl(points, &both));
  std::vector<int> out = kept;
  const auto need = static_cast<std::size_t>(std::max(1, config.cluster_min_points));
  for (const int i : low)
    if (static_cast<std::size_t>(tree.radiusSearch(at(i), config.cluster_eps, nn, d2, static_cast<unsigned int>(need))) >= need)
      out.push_back(i);
  std::sort(out.begin(), out.end());
  return out;
}

// The support plane's band as with_low_parts() takes it.
std::vector<int> with_low_parts(const CloudRef& points, const std::vector<int>& kept, const PlaneResult& plane,
                                const SegmentationConfig& config) {
  std::vector<double> heights;
  for (const int i : plane.inliers)
    heights.push_back(plane.coefficients.head<3>().dot(points.row(i).transpose()) + plane.coefficients[3]);
  return with_low_parts(points, kept, plane.inliers, heights, plane.sigma, config.plane_distance / 8.0, config);
}

// Rows `rows` of `points` fitted with one plane; indices returned are into `points`.
PlaneResult plane_of(const CloudRef& points, const std::vector<int>& rows, double distance, double noise_sigmas,
                     int max_iterations, std::size_t min_inliers, bool remove_below, const Eigen::Vector3d& viewpoint,
                     const Eigen::Vector3d& axis, double angle) {
  PlaneResult r;
  if (rows.size() < std::max<std::size_t>(3, min_inliers)) {
    r.kept = rows;
    return r;
  }
  // RANSAC hypotheses only need a sample of the cloud; the plane is then refitted to all inliers.
  constexpr std::size_t kSample = 20000;
  std::vector<int> sample;
  const std::size_t stride = (rows.size() + kSample - 1) / kSample;
  for (std::size_t k = 0; k < rows.size(); k += stride) sample.push_back(rows[k]);
  XYZ::Ptr cloud = to_pcl(points, &sample);
  pcl::SACSegmentation<pcl::PointXYZ> sac;
  sac.setOptimizeCoefficients(false);
  const bool constrained = axis.norm() > 0;
  sac.setModelType(constrained ? pcl::SACMODEL_PERPENDICULAR_PLANE : pcl::SACMODEL_PLANE);
  if (constrained) {
    sac.setAxis(axis.normalized().cast<float>());
    sac.setEpsAngle(angle);
  }
  sac.setMethodType(pcl::SAC_RANSAC);
  sac.setDistanceThreshold(distance);
  sac.setMaxIterations(max_iterations);
  sac.setInputCloud(cloud);
  pcl::PointIndices inl;
  pcl::ModelCoefficients coef;
  sac.segment(inl, coef);
  if (coef.values.size() != 4 || inl.indices.size() < 3) {
    r.kept = rows;
    return r;
  }
  Eigen::Vector4d c(coef.values[0], coef.values[1], coef.values[2], coef.values[3]);
  double norm = c.head<3>().norm();
  if (!(norm > 0) || !c.allFinite()) {
    r.kept = rows;
    return r;
  }
  c /= norm;
  // Least-squares refit (centroid and smallest principal axis) to the inliers among all rows.
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
    std::size_t count = 0;
    for (const int i : rows) {
      const Eigen::Vector3d x = points.row(i).transpose();
      if (std::abs(c.head<3>().dot(x) + c[3]) > distance) continue;
      mean += x;
      second += x * x.transpose();
      ++count;
    }
    if (count < std::max<std::size_t>(3, min_inliers)) {
      r.kept = rows;
      return r;
    }
    mean /= static_cast<double>(count);
    const Eigen::Matrix3d cov = second / static_cast<double>(count) - mean * mean.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    const Eigen::Vector3d n = es.eigenvectors().col(0);
    if (!n.allFinite()) break;
    c.head<3>() = n.dot(c.head<3>()) < 0 ? Eigen::Vector3d(-n) : n;
    c[3] = -c.head<3>().dot(mean);
  }
  if (c.head<3>().dot(viewpoint) + c[3] < 0) c = -c;
  r.found = true;
  r.coefficients = c;
  std::vector<double> dist(rows.size()), resid;
  for (std::size_t k = 0; k < rows.size(); ++k) {
    dist[k] = c.head<3>().dot(points.row(rows[k]).transpose()) + c[3];
    if (std::abs(dist[k]) <= distance) resid.push_back(dist[k]);
  }
  // Robust spread of the inliers: 1.4826 * median absolute deviation is sigma for Gaussian noise.
  const auto median = [](std::vector<double>& v) {
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  const double mid = median(resid);
  for (double& x : resid) x = std::abs(x - mid);
  r.sigma = 1.4826 * median(resid);
  r.band = noise_sigmas > 0 ? std::clamp(noise_sigmas * r.sigma, 0.25 * distance, distance) : distance;
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const int i = rows[k];
    const double s = dist[k];
    if (std::abs(s) <= r.band)
      r.inliers.push_back(i);
    else if (s > 0 || !remove_below)
      r.kept.push_back(i);
  }
  return r;
}

std::vector<int> sor(const CloudRef& points, const std::vector<int>& rows, int neighbours, double std_ratio) {
  if (neighbours <= 0 || rows.size() <= static_cast<std::size_t>(neighbours)) return rows;
  XYZ::Ptr cloud = to_pcl(points, &rows);
  pcl::StatisticalOutlierRemoval<pcl::PointXYZ> f;
  f.setInputCloud(cloud);
  f.setMeanK(neighbours);
  f.setStddevMulThresh(std_ratio);
  pcl::Indices keep;
  f.filter(keep);
  std::vector<int> out;
  out.reserve(keep.size());
  for (const auto k : keep) out.push_back(rows[static_cast<std::size_t>(k)]);
  std::sort(out.begin(), out.end());
  return out;
}

Cloud normals_of(const CloudRef& points, double radius, const Eigen::Vector3d& viewpoint) {
  const Eigen::Index n = points.rows();
  Cloud out(n, 3);
  if (n == 0) return out;
  XYZ::Ptr cloud = to_pcl(points);
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  tree->setInputCloud(cloud);
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  ne.setInputCloud(cloud);
  ne.setSearchMethod(tree);
  ne.setRadiusSearch(radius);
  ne.setViewPoint(static_cast<float>(viewpoint.x()), static_cast<float>(viewpoint.y()),
                  static_cast<float>(viewpoint.z()));
  pcl::PointCloud<pcl::Normal> normals;
  ne.compute(normals);
  pcl::Indices nn;
  std::vector<float> d2;
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto& q = normals[static_cast<std::size_t>(i)];
    Eigen::Vector3d v(q.normal_x, q.normal_y, q.normal_z);
    if (!v.allFinite() || v.norm() < 0.5) {
      // Too few neighbours within the radius: fall back to the nearest ones.
      Eigen::Vector4f plane;
      float curvature = 0;
      const int k = static_cast<int>(std::min<Eigen::Index>(n, 8));
      tree->nearestKSearch((*cloud)[static_cast<std::size_t>(i)], k, nn, d2);
      if (nn.size() >= 3 && pcl::computePointNormal(*cloud, nn, plane, curvature) && plane.head<3>().allFinite()) {
        pcl::flipNormalTowardsViewpoint((*cloud)[static_cast<std::size_t>(i)], static_cast<float>(viewpoint.x()),
                                        static_cast<float>(viewpoint.y()), static_cast<float>(viewpoint.z()), plane);
        v = plane.head<3>().cast<double>();
      } else {
        // Two or fewer points: the best guess for a surface seen by the sensor faces it.
        v = viewpoint - points.row(i).transpose();
        if (v.norm() == 0) v = Eigen::Vector3d::UnitZ();
      }
    }
    out.row(i) = v.normalized().transpose();
  }
  return out;
}

}  // namespace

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
  const std::vector<int> rows = finite_rows(points);
  return plane_of(points, rows, distance, noise_sigmas, max_iterations,
                  static_cast<std::size_t>(std::ceil(min_fraction * static_cast<double>(rows.size()))), remove_below,
                  viewpoint, axis, angle);
}

VoxelGridResult voxel_grid(const CloudRef& points, double voxel_size) {
  check_non_negative(voxel_size, "voxel_size");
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

namespace {

// Supervoxels and their adjacency, for lccp().
struct SupervoxelGraph {
  std::vector<int> label;  // supervoxel of each point
  std::vector<Eigen::Vector3d> centroid, normal;
  std::vector<std::pair<int, int>> edges;  // adjacent supervoxels (a < b), sorted
};

// Supervoxels after VCCS (Papon et al. CVPR 2013): seeds on a grid of the seed spacing grow over the
// voxel adjacency graph (voxels within cluster_eps, at least the 26-neighbourhood), every voxel taken by the seed it is closest to in
//   normal_importance (1 - |n.n_s|) + color_importance |rgb - rgb_s| / 255 + spatial_importance |p - p_s| / seed,
// and no farther than one seed spacing from it; two rounds, the second from the first's centroids.
// Written here rather than taken from PCL: pcl::SupervoxelClustering orders voxels by their address
// in memory, so its result changes from run to run. This one is a function of its input.
SupervoxelGraph make_supervoxels(const Cloud& P, const Colors* C, double res, const SegmentationConfig& cfg) {
  const auto n = static_cast<std::size_t>(P.rows());
  const double seed = cfg.supervoxel_seed;
  // voxel adjacency (CSR)
  pcl::KdTreeFLANN<pcl::PointXYZ> tree(true);
  tree.setInputCloud(to_pcl(P));
  std::vector<int> off(n + 1, 0), adj;
  pcl::Indices idx;
  std::vector<float> d2;
  for (std::size_t i = 0; i < n; ++i) {
    const pcl::PointXYZ q(static_cast<float>(P(static_cast<Eigen::Index>(i), 0)),
                          static_cast<float>(P(static_cast<Eigen::Index>(i), 1)),
                          static_cast<float>(P(static_cast<Eigen::Index>(i), 2)));
    tree.radiusSearch(q, std::max(1.8 * res, cfg.cluster_eps), idx, d2);
    std::sort(idx.begin(), idx.end());
    for (const auto j : idx)
      if (static_cast<std::size_t>(j) != i) adj.push_back(static_cast<int>(j));
    off[i + 1] = static_cast<int>(adj.size());
  }
  const Cloud N = normals_of(P, std::max(2.0 * res, 0.5 * seed), cfg.viewpoint);
  const auto rgb = [&](std::size_t i) -> Eigen::Vector3d {
    if (!C) return Eigen::Vector3d::Zero();
    return C->row(static_cast<Eigen::Index>(i)).cast<double>().transpose();
  };
  const double wc = C ? cfg.color_importance : 0.0;
  struct Feature {
    Eigen::Vector3d p, n, c;
  };
  std::vector<int> start;  // seed point of each supervoxel
  {
    const Voxels cells = voxelise(P, seed);
    for (std::size_t id = 0; id < cells.counts.size(); ++id) {
      const Eigen::RowVector3d c = cells.centroids.row(static_cast<Eigen::Index>(id));
      int best = -1;
      double bd = std::numeric_limits<double>::infinity();
      for (int k = cells.offsets[id]; k < cells.offsets[id + 1]; ++k) {
        const int i = cells.members[static_cast<std::size_t>(k)];
        const double d = (P.row(i) - c).squaredNorm();
        if (d < bd || (d == bd && i < best)) bd = d, best = i;
      }
      start.push_back(best);
    }
  }
  std::vector<Feature> feat;
  for (const int i : start)
    feat.push_back({P.row(i).transpose(), N.row(i).transpose(), rgb(static_cast<std::size_t>(i))});
  std::vector<int> label(n, -1);
  using Entry = std::tuple<double, int, int>;  // cost, point, supervoxel: ties resolved by index
  const auto grow = [&]() {
    std::fill(label.begin(), label.end(), -1);
    std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> heap;
    const auto flood = [&]() {
      while (!heap.empty()) {
        const auto [cost, i, k] = heap.top();
        heap.pop();
        if (label[static_cast<std::size_t>(i)] >= 0) continue;
        label[static_cast<std::size_t>(i)] = k;
        const Feature& f = feat[static_cast<std::size_t>(k)];
        for (int a = off[static_cast<std::size_t>(i)]; a < off[static_cast<std::size_t>(i) + 1]; ++a) {
          const int j = adj[static_cast<std::size_t>(a)];
          if (label[static_cast<std::size_t>(j)] >= 0) continue;
          const double ds = (P.row(j).transpose() - f.p).norm() / seed;
          if (ds > 1.0) continue;
          const double dn = 1.0 - std::abs(N.row(j).dot(f.n.transpose()));
          const double dc = wc > 0 ? (rgb(static_cast<std::size_t>(j)) - f.c).norm() / 255.0 : 0.0;
          heap.emplace(cfg.normal_importance * dn + wc * dc + cfg.spatial_importance * ds, j, k);
        }
      }
    };
    for (std::size_t k = 0; k < start.size(); ++k) heap.emplace(0.0, start[k], static_cast<int>(k));
    flood();
    // Points no seed reached (islands, or farther than a spacing) start supervoxels of their own.
    for (std::size_t i = 0; i < n; ++i)
      if (label[i] < 0) {
        start.push_back(static_cast<int>(i));
        feat.push_back({P.row(static_cast<Eigen::Index>(i)).transpose(), N.row(static_cast<Eigen::Index>(i)).transpose(),
                        rgb(i)});
        heap.emplace(0.0, static_cast<int>(i), static_cast<int>(start.size() - 1));
        flood();
      }
  };
  const auto members_of = [&]() {
    std::vector<std::vector<int>> m(start.size());
    for (std::size_t i = 0; i < n; ++i) m[static_cast<std::size_t>(label[i])].push_back(static_cast<int>(i));
    return m;
  };
  grow();
  {  // second round from the centroids of the first
    const auto m = members_of();
    std::vector<int> s2;
    std::vector<Feature> f2;
    for (const auto& mk : m) {
      if (mk.empty()) continue;
      Feature f{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
      for (const int i : mk) {
        f.p += P.row(i).transpose();
        f.n += N.row(i).transpose();
        f.c += rgb(static_cast<std::size_t>(i));
      }
      f.p /= static_cast<double>(mk.size());
      f.c /= static_cast<double>(mk.size());
      f.n = f.n.norm() > 0 ? Eigen::Vector3d(f.n.normalized()) : Eigen::Vector3d::UnitZ();
      int best = mk.front();
      double bd = std::numeric_limits<double>::infinity();
      for (const int i : mk) {
        const double d = (P.row(i).transpose() - f.p).squaredNorm();
        if (d < bd) bd = d, best = i;
      }
      s2.push_back(best);
      f2.push_back(f);
    }
    start = std::move(s2);
    feat = std::move(f2);
  }
  grow();
  SupervoxelGraph g;
  const auto m = members_of();
  std::vector<int> id(m.size(), -1);
  for (std::size_t k = 0; k < m.size(); ++k) {
    if (m[k].empty()) continue;
    id[k] = static_cast<int>(g.centroid.size());
    const Cloud S = gather(P, m[k]);
    const Eigen::Vector3d c = S.colwise().mean().transpose();
    Eigen::Vector3d nk = Eigen::Vector3d::Zero();
    for (const int i : m[k]) nk += N.row(i).transpose();
    if (S.rows() >= 3) {
      const Cloud D = S.rowwise() - c.transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(D.transpose() * D);
      const Eigen::Vector3d pca = es.eigenvectors().col(0);
      if (es.info() == Eigen::Success && pca.allFinite()) nk = pca.dot(cfg.viewpoint - c) < 0 ? Eigen::Vector3d(-pca) : pca;
    }
    g.centroid.push_back(c);
    g.normal.push_back(nk.norm() > 0 ? Eigen::Vector3d(nk.normalized()) : Eigen::Vector3d::UnitZ());
  }
  g.label.resize(n);
  for (std::size_t i = 0; i < n; ++i) g.label[i] = id[static_cast<std::size_t>(label[i])];
  for (std::size_t i = 0; i < n; ++i)
    for (int a = off[i]; a < off[i + 1]; ++a) {
      const int u = g.label[i], v = g.label[static_cast<std::size_t>(adj[static_cast<std::size_t>(a)])];
      if (u != v) g.edges.emplace_back(std::min(u, v), std::max(u, v));
    }
  std::sort(g.edges.begin(), g.edges.end());
  g.edges.erase(std::unique(g.edges.begin(), g.edges.end()), g.edges.end());
  return g;
}

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / M_PI;
}

// LCCP's connection test (Stein et al. CVPR 2014, as in PCL's LCCPSegmentation::connIsConvex without
// the smoothness check): the connection is convex when the normals open away from each other along
// the line between the centroids, or concave by less than the tolerance; it is undefined (not joined)
// when the line runs nearly along the intersection of the two patches' planes (sanity criterion).
bool convex_connection(const Eigen::Vector3d& cs, const Eigen::Vector3d& ns, const Eigen::Vector3d& ct,
                       const Eigen::Vector3d& nt, double tolerance_deg) {
  const double normal_angle = angle_deg(ns, nt);
  const Eigen::Vector3d t_to_s = cs - ct;
  const Eigen::Vector3d cross = ns.cross(nt);
  const double ia = angle_deg(cross, t_to_s);
  const double min_intersect = ia < 90.0 ? ia : 180.0 - ia;
  if (cross.norm() > 0 && min_intersect < 60.0 / (1.0 + std::exp(-0.25 * (normal_angle - 25.0)))) return false;
  if (angle_deg(t_to_s, ns) - angle_deg(t_to_s, nt) <= 0) return true;
  return normal_angle < tolerance_deg;
}

}  // namespace

LccpResult lccp(const CloudRef& points, double resolution, const SegmentationConfig& config, const Colors* colors) {
  quiet_pcl();
  check_positive(resolution, "resolution");
  if (!(config.supervoxel_seed > resolution) || !std::isfinite(config.supervoxel_seed))
    bad("supervoxel_seed", "must be finite and larger than the voxel resolution", config.supervoxel_seed);
  if (colors && colors->rows() != points.rows())
    throw std::invalid_argument("colors: expected one row per point (" + std::to_string(points.rows()) + "), got " +
                                std::to_string(colors->rows()));
  LccpResult out;
  out.labels.assign(static_cast<std::size_t>(points.rows()), -1);
  const std::vector<int> rows = finite_rows(points);
  if (rows.empty()) return out;
  const Cloud P = gather(points, rows);
  if (((P.colwise().maxCoeff() - P.colwise().minCoeff()) / resolution).maxCoeff() >= double(1 << 21) - 2)
    bad("voxel_size", "too small for the extent of the points: supervoxels need at most 2^21 voxels a side",
        resolution);
  if (P.rows() < 3) {
    for (const int i : rows) out.labels[static_cast<std::size_t>(i)] = 0;
    out.num_segments = out.supervoxels = 1;
    return out;
  }
  Colors PC;
  if (colors) {
    PC.resize(P.rows(), 3);
    for (std::size_t k = 0; k < rows.size(); ++k) PC.row(static_cast<Eigen::Index>(k)) = colors->row(rows[k]);
  }
  const SupervoxelGraph g = make_supervoxels(P, colors ? &PC : nullptr, resolution, config);
  const auto K = static_cast<int>(g.centroid.size());
  out.supervoxels = K;
  // Segments: supervoxels joined across convex connections.
  std::vector<int> parent(static_cast<std::size_t>(K));
  std::iota(parent.begin(), parent.end(), 0);
  const auto find = [&](int a) {
    while (parent[static_cast<std::size_t>(a)] != a) a = parent[static_cast<std::size_t>(a)];
    return a;
  };
  const auto join = [&](int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
  };
  const double tol = config.concavity_tolerance * 180.0 / M_PI;
  for (const auto& [a, b] : g.edges)
    if (convex_connection(g.centroid[static_cast<std::size_t>(a)], g.normal[static_cast<std::size_t>(a)],
                          g.centroid[static_cast<std::size_t>(b)], g.normal[static_cast<std::size_t>(b)], tol))
      join(a, b);
  // Small segments join their largest neighbour, smallest first (ties: lowest index).
  if (config.min_segment_supervoxels > 0) {
    std::vector<int> size(static_cast<std::size_t>(K)), best(static_cast<std::size_t>(K));
    for (;;) {
      std::fill(size.begin(), size.end(), 0);
      std::fill(best.begin(), best.end(), -1);
      for (int k = 0; k < K; ++k) ++size[static_cast<std::size_t>(find(k))];
      const auto larger = [&](int u, int v) {  // u ranks above v as a neighbour to join
        return v < 0 || size[static_cast<std::size_t>(u)] > size[static_cast<std::size_t>(v)] ||
               (size[static_cast<std::size_t>(u)] == size[static_cast<std::size_t>(v)] && u < v);
      };
      for (const auto& [a, b] : g.edges) {
        const int ra = find(a), rb = find(b);
        if (ra == rb) continue;
        if (larger(rb, best[static_cast<std::size_t>(ra)])) best[static_cast<std::size_t>(ra)] = rb;
        if (larger(ra, best[static_cast<std::size_t>(rb)])) best[static_cast<std::size_t>(rb)] = ra;
      }
      int small = -1;
      for (int k = 0; k < K; ++k)
        if (find(k) == k && best[static_cast<std::size_t>(k)] >= 0 &&
            size[static_cast<std::size_t>(k)] < config.min_segment_supervoxels &&
            (small < 0 || size[static_cast<std::size_t>(k)] < size[static_cast<std::size_t>(small)]))
          small = k;
      if (small < 0) break;
      parent[static_cast<std::size_t>(small)] = best[static_cast<std::size_t>(small)];
    }
  }
  for (std::size_t k = 0; k < rows.size(); ++k)
    out.labels[static_cast<std::size_t>(rows[k])] = find(g.label[k]);
  out.num_segments = compact_labels(out.labels);
  return out;
}

int merge_containers(const CloudRef& points, std::vector<int>& labels, const SegmentationConfig& config,
                     const Eigen::Vector3d& up) {
  quiet_pcl();
  if (!up.allFinite()) throw std::invalid_argument("up: must be finite");
  if (labels.size() != static_cast<std::size_t>(points.rows()))
    throw std::invalid_argument("labels: expected one per point (" + std::to_string(points.rows()) + "), got " +
                                std::to_string(labels.size()));
  int k = 0;
  for (std::size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] >= 0 && !finite_row(points, static_cast<Eigen::Index>(i))) labels[i] = -1;
    k = std::max(k, labels[i] + 1);
  }
  std::vector<std::vector<int>> members(static_cast<std::size_t>(k));
  for (std::size_t i = 0; i < labels.size(); ++i)
    if (labels[i] >= 0) members[static_cast<std::size_t>(labels[i])].push_back(static_cast<int>(i));
  std::vector<int> parent(static_cast<std::size_t>(k));
  std::iota(parent.begin(), parent.end(), 0);
  const auto find = [&](int a) {
    while (parent[static_cast<std::size_t>(a)] != a) a = parent[static_cast<std::size_t>(a)];
    return a;
  };
  std::vector<std::unique_ptr<pcl::KdTreeFLANN<pcl::PointXYZ>>> trees(static_cast<std::size_t>(k));
  const auto tree = [&](int j) -> pcl::KdTreeFLANN<pcl::PointXYZ>& {
    auto& t = trees[static_cast<std::size_t>(j)];
    if (!t) {
      t = std::make_unique<pcl::KdTreeFLANN<pcl::PointXYZ>>(false);
      t->setInputCloud(to_pcl(points, &members[static_cast<std::size_t>(j)]));
    }
    return *t;
  };
  // Normals once for all labelled points; boxes to skip segments too far apart to join.
  std::vector<int> all;
  for (int j = 0; j < k; ++j) all.insert(all.end(), members[static_cast<std::size_t>(j)].begin(), members[static_cast<std::size_t>(j)].end());
  const Cloud NA = normals_of(gather(points, all), config.normal_radius, config.viewpoint);
  std::vector<Eigen::Index> normal_row(labels.size(), -1);
  for (std::size_t r = 0; r < all.size(); ++r) normal_row[static_cast<std::size_t>(all[r])] = static_cast<Eigen::Index>(r);
  std::vector<Eigen::Vector3d> lo(static_cast<std::size_t>(k)), hi(static_cast<std::size_t>(k));
  for (int j = 0; j < k; ++j) {
    const auto& m = members[static_cast<std::size_t>(j)];
    if (m.empty()) continue;
    const Cloud S = gather(points, m);
    lo[static_cast<std::size_t>(j)] = S.colwise().minCoeff().transpose();
    hi[static_cast<std::size_t>(j)] = S.colwise().maxCoeff().transpose();
  }
  const double reach = std::max(config.cluster_eps, config.container_distance);
  // "Up" in the scene: the table's normal when known, else the image's up (a camera frame) or +z (a
  // robot base frame).
  const Eigen::Vector3d scene_up = up.norm() > 0                   ? Eigen::Vector3d(up.normalized())
                                   : config.viewpoint.norm() == 0.0 ? Eigen::Vector3d(0.0, -1.0, 0.0)
                                                                    : Eigen::Vector3d::UnitZ();
  // Lateral extent of segment j as seen from the viewpoint: tangents of the angle along `across`,
  // the direction parallel to the table and perpendicular to the line of sight `sight`.
  const auto lateral = [&](int j, const Eigen::Vector3d& sight, const Eigen::Vector3d& across) {
    double lo_s = std::numeric_limits<double>::infinity(), hi_s = -lo_s;
    for (const int r : members[static_cast<std::size_t>(j)]) {
      const Eigen::Vector3d d = points.row(r).transpose() - config.viewpoint;
      const double depth = d.dot(sight);
      if (!(depth > 0)) continue;
      const double s = d.dot(across) / depth;
      lo_s = std::min(lo_s, s);
      hi_s = std::max(hi_s, s);
    }
    return std::make_pair(lo_s, hi_s);
  };
  for (int i = 0; i < k; ++i) {
    const auto& m = members[static_cast<std::size_t>(i)];
    if (static_cast<int>(m.size()) < std::max(3, config.min_cluster_points)) continue;
    // Seen from inside: the normals (towards the viewpoint) point towards the segment's centroid.
    const Cloud S = gather(points, m);
    Cloud N(S.rows(), 3);
    for (std::size_t r = 0; r < m.size(); ++r) N.row(static_cast<Eigen::Index>(r)) = NA.row(normal_row[static_cast<std::size_t>(m[r])]);
    const Eigen::RowVector3d c = S.colwise().mean();
    const Cloud D = (-S).rowwise() + c;
    const double rms = std::sqrt(D.rowwise().squaredNorm().mean());
    if (!(rms > 0) || (D.cwiseProduct(N).rowwise().sum().mean() / rms) <= config.container_score) continue;
    // It joins what touches it, or else what is nearest within container_distance, among the
    // segments that enclose it across the view: the inside of a cup is seen through its opening,
    // between the left and right ends of its outer wall. (Along the line of sight the far inner wall
    // lies beyond the near outer wall, and across it, along the table's normal, the far rim rises
    // above the outer wall; so only this one direction is tested.)
    const Eigen::Vector3d sight = (c.transpose() - config.viewpoint).normalized();
    Eigen::Vector3d across = scene_up.cross(sight);
    if (across.norm() < 0.2) across = sight.unitOrthogonal();  // seen along "up": any direction across
    across.normalize();
    const auto [lo_i, hi_i] = lateral(i, sight, across);
    const double depth_i = (c.transpose() - config.viewpoint).dot(sight);
    const double slack = depth_i > 0 ? config.cluster_eps / depth_i : 0.0;
    const auto encloses = [&](int j) {
      const auto [lo_j, hi_j] = lateral(j, sight, across);
      return lo_i >= lo_j - slack && hi_i <= hi_j + slack;
    };
    int nearest = -1;
    double nearest_d = std::numeric_limits<double>::infinity();
    for (int j = 0; j < k; ++j) {
      if (j == i || members[static_cast<std::size_t>(j)].empty()) continue;
      const auto ui = static_cast<std::size_t>(i), uj = static_cast<std::size_t>(j);
      if (((lo[uj].array() - hi[ui].array()) > reach).any() || ((lo[ui].array() - hi[uj].array()) > reach).any())
        continue;
      if (!encloses(j)) continue;
      auto& t = tree(j);
      double dmin = std::numeric_limits<double>::infinity();
      std::vector<int> idx(1);
      std::vector<float> d2(1);
      for (const int r : m) {
        pcl::PointXYZ q(static_cast<float>(points(r, 0)), static_cast<float>(points(r, 1)),
                        static_cast<float>(points(r, 2)));
        if (t.nearestKSearch(q, 1, idx, d2) > 0) dmin = std::min(dmin, std::sqrt(static_cast<double>(d2[0])));
      }
      if (dmin <= config.cluster_eps) parent[static_cast<std::size_t>(find(j))] = find(i);
      if (dmin < nearest_d) {
        nearest_d = dmin;
        nearest = j;
      }
    }
    if (nearest >= 0 && nearest_d > config.cluster_eps && nearest_d <= config.container_distance)
      parent[static_cast<std::size_t>(find(nearest))] = find(i);
  }
  for (int& l : labels)
    if (l >= 0) l = find(l);
  return compact_labels(labels);
}

Cloud estimate_normals(const CloudRef& points, double radius, const Eigen::Vector3d& viewpoint) {
  quiet_pcl();
  check_positive(radius, "radius");
  check_cloud(points, "points", 0);
  if (!viewpoint.allFinite()) throw std::invalid_argument("viewpoint: must be finite");
  return normals_of(points, radius, viewpoint);
}

// ------------------------------------------------------------------ the chain

void check_config(const SegmentationConfig& c) {
  if (c.crop) {
    check_rotation(c.roi.rotation, "roi.rotation");
    if (!c.roi.center.allFinite()) throw std::invalid_argument("roi.center: must be finite");
    if (!c.roi.extents.allFinite() || (c.roi.extents.array() <= 0).any())
      throw std::invalid_argument("roi.extents: every side must be positive and finite");
    check_pose(c.T_base_camera.matrix(), "T_base_camera");
  }
  check_positive(c.background_distance, "background_distance");
  check_positive(c.plane_distance, "plane_distance");
  check_non_negative(c.plane_noise_sigmas, "plane_noise_sigmas");
  check_non_negative(c.low_part_sigmas, "low_part_sigmas");
  if (c.max_planes < 0) bad("max_planes", "must be non-negative", c.max_planes);
  if (c.plane_iterations < 1) bad("plane_iterations", "must be at least 1", c.plane_iterations);
  if (!(c.plane_min_fraction >= 0 && c.plane_min_fraction <= 1))
    bad("plane_min_fraction", "must be in [0, 1]", c.plane_min_fraction);
  if (!c.plane_axis.allFinite()) throw std::invalid_argument("plane_axis: must be finite");
  check_non_negative(c.plane_angle, "plane_angle");
  check_non_negative(c.voxel_size, "voxel_size");
  if (c.outlier_neighbours < 0) bad("outlier_neighbours", "must be non-negative", c.outlier_neighbours);
  check_non_negative(c.outlier_std_ratio, "outlier_std_ratio");
  check_positive(c.cluster_eps, "cluster_eps");
  check_non_negative(c.crease_angle, "crease_angle");
  if (!(c.crease_fraction >= 0 && c.crease_fraction <= 1))
    bad("crease_fraction", "must be in [0, 1]", c.crease_fraction);
  if (c.cluster_min_points < 1) bad("cluster_min_points", "must be at least 1", c.cluster_min_points);
  if (c.min_cluster_points < 1) bad("min_cluster_points", "must be at least 1", c.min_cluster_points);
  if (c.max_cluster_points < c.min_cluster_points)
    bad("max_cluster_points", "must be >= min_cluster_points", c.max_cluster_points);
  check_positive(c.normal_radius, "normal_radius");
  if (!c.viewpoint.allFinite()) throw std::invalid_argument("viewpoint: must be finite");
  if (c.method != ClusterMethod::Dbscan && c.method != ClusterMethod::Lccp)
    bad("method", "must be ClusterMethod.Dbscan or ClusterMethod.Lccp", static_cast<int>(c.method));
  check_positive(c.supervoxel_seed, "supervoxel_seed");
  const double resolution = c.voxel_size > 0 ? c.voxel_size : kSupervoxelVoxel;
  if (c.method == ClusterMethod::Lccp && c.supervoxel_seed <= resolution)
    bad("supervoxel_seed", "must be larger than the supervoxel voxel (voxel_size, or 5 mm when it is 0)",
        c.supervoxel_seed);
  check_non_negative(c.color_importance, "color_importance");
  check_non_negative(c.spatial_importance, "spatial_importance");
  check_non_negative(c.normal_importance, "normal_importance");
  if (!(c.concavity_tolerance >= 0 && c.concavity_tolerance <= M_PI))
    bad("concavity_tolerance", "must be in [0, pi] rad", c.concavity_tolerance);
  if (c.min_segment_supervoxels < 0)
    bad("min_segment_supervoxels", "must be non-negative", c.min_segment_supervoxels);
  if (!std::isfinite(c.container_score)) bad("container_score", "must be finite", c.container_score);
  check_non_negative(c.container_distance, "container_distance");
}

SegmentationResult segment(const CloudRef& scene, const SegmentationConfig& config, const Cloud* background,
                           const Colors* colors) {
  quiet_pcl();
  check_config(config);
  if (colors && colors->rows() != scene.rows())
    throw std::invalid_argument("colors: expected one row per scene row (" + std::to_string(scene.rows()) +
                                "), got " + std::to_string(colors->rows()));
  const auto t_start = Clock::now();
  SegmentationResult res;
  const auto step = [&](const char* name, std::size_t points, Clock::time_point t0) {
    res.steps.push_back({name, static_cast<int>(points), since(t0)});
  };
  const auto finish = [&](SegmentationStatus s, const std::string& why) {
    res.status = s;
    res.message = why;
    res.seconds = since(t_start);
    return res;
  };
  res.steps.push_back({"input", static_cast<int>(scene.rows()), 0.0});

  // 1. finite points inside the workspace, at full resolution.
  auto t0 = Clock::now();
  Eigen::Isometry3d T_roi_scene = Eigen::Isometry3d::Identity();
  if (config.crop && config.roi_frame == Frame::Base) T_roi_scene = config.T_base_camera;
  const std::vector<int> rows = config.crop ? crop_box(scene, config.roi, T_roi_scene) : finite_rows(scene);
  step("crop", rows.size(), t0);
  if (rows.empty()) return finish(SegmentationStatus::NoPoints, "no finite point inside the workspace");

  // 2. voxel grid: from here on the points are voxel centroids; members map them back to rows.
  t0 = Clock::now();
  const Voxels vox = voxelise(scene, config.voxel_size, &rows);
  const Cloud& V = vox.centroids;
  std::vector<int> all(static_cast<std::size_t>(V.rows()));
  std::iota(all.begin(), all.end(), 0);
  step("voxel", all.size(), t0);

  // 3. background: the snapshot when given, else the support plane.
  t0 = Clock::now();
  std::vector<int> fg;
  if (background) {
    // The snapshot is cropped to the workspace grown by the distance, then thinned like the scene.
    std::vector<int> bg_rows;
    if (config.crop) {
      OrientedBox grown = config.roi;
      grown.extents.array() += 2.0 * config.background_distance;
      bg_rows = crop_box(*background, grown, T_roi_scene);
    } else {
      bg_rows = finite_rows(*background);
    }
    const double size = config.voxel_size > 0 ? std::min(config.voxel_size, config.background_distance) : 0.0;
    const Voxels bvox = voxelise(*background, size, &bg_rows);
    if (bvox.centroids.rows() == 0) {
      fg = all;
    } else {
      pcl::KdTreeFLANN<pcl::PointXYZ> tree(false);
      tree.setInputCloud(to_pcl(bvox.centroids));
      fg = far_from(V, all, tree, config.background_distance);
      if (config.low_part_sigmas > 0 && fg.size() < all.size()) {
        // Heights above the snapshot's surface (along its normal at the nearest snapshot point) of
        // what was removed; their robust spread is the sensor's noise there.
        const Cloud BN = normals_of(bvox.centroids, config.normal_radius, config.viewpoint);
        std::vector<int> band;
        std::vector<double> heights;
        std::vector<char> is_fg(all.size(), 0);
        for (const int i : fg) is_fg[static_cast<std::size_t>(i)] = 1;
        pcl::Indices nn(1);
        std::vector<float> d2(1);
        for (const int i : all) {
          if (is_fg[static_cast<std::size_t>(i)]) continue;
          const pcl::PointXYZ q(static_cast<float>(V(i, 0)), static_cast<float>(V(i, 1)), static_cast<float>(V(i, 2)));
          if (tree.nearestKSearch(q, 1, nn, d2) < 1) continue;
          band.push_back(i);
          heights.push_back(BN.row(nn[0]).dot(V.row(i) - bvox.centroids.row(nn[0])));
        }
        std::vector<double> dev = heights;
        const auto median = [](std::vector<double>& v) {
          std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
          return v[v.size() / 2];
        };
        const double mid = median(dev);
        for (double& x : dev) x = std::abs(x - mid);
        const double sigma = 1.4826 * median(dev);
        fg = with_low_parts(V, fg, band, heights, sigma, config.background_distance / 8.0, config);
      }
    }
    step("background", fg.size(), t0);
  } else if (config.max_planes > 0) {
    // Several planes may hold a large share of the workspace (floor, wall, table); the support is
    // among them, and what lies behind each, seen from the sensor, is not on the support.
    const auto min_inliers =
        static_cast<std::size_t>(std::ceil(config.plane_min_fraction * static_cast<double>(all.size())));
    fg = all;
    PlaneResult support;
    for (int k = 0; k < config.max_planes; ++k) {
      PlaneResult pr =
          plane_of(V, fg, config.plane_distance, config.plane_noise_sigmas, config.plane_iterations, min_inliers,
                   config.remove_below_plane, config.viewpoint, config.plane_axis, config.plane_angle);
      if (!pr.found) break;
      res.planes.push_back(pr.coefficients);
      res.plane_bands.push_back(pr.band);
      fg = std::move(pr.kept);
      if (k == 0) support = std::move(pr);
    }
    if (support.found && config.low_part_sigmas > 0) fg = with_low_parts(V, fg, support, config);
    step("plane", fg.size(), t0);
  } else {
    fg = all;
  }
  if (fg.empty()) return finish(SegmentationStatus::NoPoints, "nothing left after background removal");

  // 4. statistical outliers.
  t0 = Clock::now();
  const std::vector<int> inl =
      config.outlier_neighbours > 0 ? sor(V, fg, config.outlier_neighbours, config.outlier_std_ratio) : fg;
  step("outliers", inl.size(), t0);

  // 5. clusters and the size limits.
  t0 = Clock::now();
  const Cloud P = gather(V, inl);
  std::vector<int> labels;
  int num_clusters = 0;
  if (config.method == ClusterMethod::Lccp) {
    Colors PC;
    if (colors) {
      const Colors VC = voxel_colors(vox, *colors);
      PC.resize(static_cast<Eigen::Index>(inl.size()), 3);
      for (std::size_t k = 0; k < inl.size(); ++k) PC.row(static_cast<Eigen::Index>(k)) = VC.row(inl[k]);
    }
    LccpResult lr = lccp(P, config.voxel_size > 0 ? config.voxel_size : kSupervoxelVoxel, config,
                         colors ? &PC : nullptr);
    labels = std::move(lr.labels);
    num_clusters = config.join_smooth_seams ? join_smooth_seams(P, labels, config) : lr.num_segments;
    if (config.merge_containers)
      num_clusters = merge_containers(P, labels, config,
                                      res.planes.empty() ? Eigen::Vector3d::Zero() : Eigen::Vector3d(res.planes[0].head<3>()));
  } else {
    const Cloud N = config.crease_angle > 0 ? crease_normals(P, config) : Cloud();
    DbscanResult db = dbscan(P, config.cluster_eps, config.cluster_min_points, config.crease_angle > 0 ? &N : nullptr,
                             config.crease_angle, config.crease_fraction);
    labels = std::move(db.labels);
    num_clusters = db.num_clusters;
  }
  res.clusters = num_clusters;
  std::vector<std::vector<int>> members(static_cast<std::size_t>(num_clusters));
  for (std::size_t k = 0; k < labels.size(); ++k)
    if (labels[k] >= 0) members[static_cast<std::size_t>(labels[k])].push_back(static_cast<int>(k));
  std::vector<std::vector<int>> kept;
  std::size_t clustered = 0;
  for (auto& m : members)
    if (static_cast<int>(m.size()) >= config.min_cluster_points &&
        static_cast<int>(m.size()) <= config.max_cluster_points) {
      clustered += m.size();
      kept.push_back(std::move(m));
    }
  // Largest first; ties by first point so the order is deterministic.
  std::stable_sort(kept.begin(), kept.end(), [](const auto& a, const auto& b) { return a.size() > b.size(); });
  step("clusters", clustered, t0);

  // 6. per object: cloud, normals, centroid, box, scene rows.
  t0 = Clock::now();
  for (const auto& m : kept) {
    SegmentedObject o;
    o.cloud = gather(P, m);
    o.normals = normals_of(o.cloud, config.normal_radius, config.viewpoint);
    o.centroid = o.cloud.colwise().mean().transpose();
    o.box = oriented_bounding_box(o.cloud);
    for (const int k : m) {
      const auto v = static_cast<std::size_t>(inl[static_cast<std::size_t>(k)]);
      o.indices.insert(o.indices.end(), vox.members.begin() + vox.offsets[v], vox.members.begin() + vox.offsets[v + 1]);
    }
    std::sort(o.indices.begin(), o.indices.end());
    res.objects.push_back(std::move(o));
  }
  step("normals", clustered, t0);
  if (res.objects.empty())
    return finish(SegmentationStatus::NoObjects,
                  std::to_string(num_clusters) + " clusters, none within the size limits");
  return finish(SegmentationStatus::Ok, "");
}

}  // namespace perception
}  // namespace graspxfer
