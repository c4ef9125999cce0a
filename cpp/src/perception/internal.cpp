// The perception layer's shared helpers (internal.hpp).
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
namespace internal {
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

// Our own voxel grid rather than pcl::VoxelGrid: segment() needs every input point's voxel to map
// objects back to scene rows, and PCL only offers that through a dense leaf layout over the
// bounding box. An open-addressing hash keeps it O(N) and deterministic (voxels in first-seen order).
Voxels voxelise(const CloudRef& points, double size, const std::vector<int>* rows) {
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
std::vector<Eigen::Vector3d> segment_chromaticity(const std::vector<int>& labels, const Colors& colors, int k) {
  std::vector<Eigen::Vector3d> sum(static_cast<std::size_t>(k), Eigen::Vector3d::Zero());
  std::vector<int> count(static_cast<std::size_t>(k), 0);
  for (std::size_t p = 0; p < labels.size(); ++p) {
    const int a = labels[p];
    if (a < 0) continue;
    sum[static_cast<std::size_t>(a)] += colors.row(static_cast<Eigen::Index>(p)).transpose().cast<double>();
    ++count[static_cast<std::size_t>(a)];
  }
  // The chromaticity of the segment's mean colour; NaN where that colour is too dark (mean
  // channel below kMinChromaIntensity of 255) for its hue to be told from the camera's noise and a
  // shadow's cast: colour then says nothing about the segment.
  std::vector<Eigen::Vector3d> out(static_cast<std::size_t>(k), Eigen::Vector3d::Constant(std::nan("")));
  for (int a = 0; a < k; ++a) {
    const auto u = static_cast<std::size_t>(a);
    if (count[u] == 0) continue;
    const double total = sum[u].sum();
    if (total / (3.0 * count[u]) >= kMinChromaIntensity) out[u] = sum[u] / total;
  }
  return out;
}

int join_smooth_seams(const Cloud& P, std::vector<int>& labels, const SegmentationConfig& config,
                      const Colors* colors) {
  int k = 0;
  for (const int l : labels) k = std::max(k, l + 1);
  if (k < 2 || config.crease_angle <= 0) return compact_labels(labels);
  // Segments of clearly different colour are different objects: their seam is not joined.
  const std::vector<Eigen::Vector3d> chroma = colors && config.seam_color_distance > 0
                                                  ? segment_chromaticity(labels, *colors, k)
                                                  : std::vector<Eigen::Vector3d>();
  const auto same_colour = [&](int a, int b) {
    // A comparison with a NaN (a dark segment) is false: not told apart.
    return chroma.empty() || !((chroma[static_cast<std::size_t>(a)] - chroma[static_cast<std::size_t>(b)]).norm() >
                               config.seam_color_distance);
  };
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
    if (static_cast<double>(s.second) < config.crease_fraction * static_cast<double>(s.first) &&
        same_colour(ab.first, ab.second)) {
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
    if (static_cast<std::size_t>(
            tree.radiusSearch(at(i), config.cluster_eps, nn, d2, static_cast<unsigned int>(need))) >= need)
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

}  // namespace internal
}  // namespace perception
}  // namespace graspxfer
