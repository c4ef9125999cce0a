// The whole chain: segment().
#include "perception/fields.hpp"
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
// ------------------------------------------------------------------ the chain

void check_config(const SegmentationConfig& c, const std::string& prefix) {
  fields::check_fields(c, prefix);
  if (c.crop) {
    check_rotation(c.roi.rotation, (prefix + "roi.rotation").c_str());
    if (!(c.roi.extents.array() > 0).all())
      bad(prefix + "roi.extents", "must be positive on every side where it crops", c.roi.extents.minCoeff());
    check_pose(c.T_base_camera.matrix(), (prefix + "T_base_camera").c_str());
  }
  if (c.max_cluster_points < c.min_cluster_points)
    bad(prefix + "max_cluster_points", "must be >= min_cluster_points", c.max_cluster_points);
  if (c.method != ClusterMethod::Dbscan && c.method != ClusterMethod::Lccp)
    bad(prefix + "method", "must be ClusterMethod.Dbscan or ClusterMethod.Lccp", static_cast<int>(c.method));
  const double resolution = c.voxel_size > 0 ? c.voxel_size : kSupervoxelVoxel;
  if (c.method == ClusterMethod::Lccp && c.supervoxel_seed <= resolution)
    bad(prefix + "supervoxel_seed", "must be larger than the supervoxel voxel (voxel_size, or 5 mm when it is 0)",
        c.supervoxel_seed);
}

namespace {

// The background snapshot's removal (step 3 with a snapshot): the voxels of V farther than
// background_distance from the snapshot (cropped to the workspace grown by that distance, thinned
// like the scene), with the flat parts of objects in its band kept (low_part_sigmas).
std::vector<int> off_the_background(const Cloud& V, const std::vector<int>& all, const Cloud& background,
                                    const SegmentationConfig& config, const Eigen::Isometry3d& T_roi_scene) {
  std::vector<int> bg_rows;
  if (config.crop) {
    OrientedBox grown = config.roi;
    grown.extents.array() += 2.0 * config.background_distance;
    bg_rows = crop_box(background, grown, T_roi_scene);
  } else {
    bg_rows = finite_rows(background);
  }
  const double size = config.voxel_size > 0 ? std::min(config.voxel_size, config.background_distance) : 0.0;
  const Voxels bvox = voxelise(background, size, &bg_rows);
  if (bvox.centroids.rows() == 0) return all;
  pcl::KdTreeFLANN<pcl::PointXYZ> tree(false);
  tree.setInputCloud(to_pcl(bvox.centroids));
  std::vector<int> fg = far_from(V, all, tree, config.background_distance);
  if (config.low_part_sigmas <= 0 || fg.size() == all.size()) return fg;
  // Heights above the snapshot's surface (along its normal at the nearest snapshot point) of what
  // was removed; their robust spread is the sensor's noise there.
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
  return with_low_parts(V, fg, band, heights, sigma, config.background_distance / 8.0, config);
}

// Step 3 without a snapshot: up to max_planes dominant planes removed (floor, wall, table: the
// support is among them, and what lies behind each, seen from the sensor, is not on the support),
// with the flat parts of objects in the support's band kept. Fills res.planes and res.plane_bands.
std::vector<int> off_the_planes(const Cloud& V, const std::vector<int>& all, const SegmentationConfig& config,
                                SegmentationResult& res) {
  const auto min_inliers =
      static_cast<std::size_t>(std::ceil(config.plane_min_fraction * static_cast<double>(all.size())));
  std::vector<int> fg = all;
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
  return fg;
}

struct Labels {
  std::vector<int> of_point;  // cluster of each point of P, -1 for none
  int clusters = 0;
};

// Step 5: the clusters of P (rows inl of the voxel grid vox): LCCP on supervoxels with the seam and
// container joins (and, with colours, the pieces an occluder splits), or DBSCAN with the crease cut.
Labels cluster(const Cloud& P, const Cloud& V, const Voxels& vox, const std::vector<int>& inl, const Colors* colors,
               const SegmentationConfig& config, const SegmentationResult& res) {
  Labels out;
  if (config.method != ClusterMethod::Lccp) {
    const Cloud N = config.crease_angle > 0 ? crease_normals(P, config) : Cloud();
    DbscanResult db = dbscan(P, config.cluster_eps, config.cluster_min_points, config.crease_angle > 0 ? &N : nullptr,
                             config.crease_angle, config.crease_fraction);
    out.of_point = std::move(db.labels);
    out.clusters = db.num_clusters;
    return out;
  }
  Colors PC;
  if (colors) {
    const Colors VC = voxel_colors(vox, *colors);
    PC.resize(static_cast<Eigen::Index>(inl.size()), 3);
    for (std::size_t k = 0; k < inl.size(); ++k) PC.row(static_cast<Eigen::Index>(k)) = VC.row(inl[k]);
  }
  const Colors* pc = colors ? &PC : nullptr;
  LccpResult lr = lccp(P, config.voxel_size > 0 ? config.voxel_size : kSupervoxelVoxel, config, pc);
  out.of_point = std::move(lr.labels);
  out.clusters = config.join_smooth_seams ? join_smooth_seams(P, out.of_point, config, pc) : lr.num_segments;
  if (config.merge_containers) {
    const Eigen::Vector3d up = res.planes.empty() ? Eigen::Vector3d::Zero() : Eigen::Vector3d(res.planes[0].head<3>());
    out.clusters = merge_containers(P, out.of_point, config, up, pc);
  }
  if (config.split_colours && pc) out.clusters = split_colours(P, out.of_point, config, pc);
  if (config.join_occluded && pc) out.clusters = join_occluded(P, out.of_point, V, config, pc);
  return out;
}

// The clusters within the size limits, largest first (ties by first point, so the order is
// deterministic), as rows of P.
std::vector<std::vector<int>> sized_clusters(const Labels& labels, const SegmentationConfig& config) {
  std::vector<std::vector<int>> members(static_cast<std::size_t>(labels.clusters));
  for (std::size_t k = 0; k < labels.of_point.size(); ++k)
    if (labels.of_point[k] >= 0) members[static_cast<std::size_t>(labels.of_point[k])].push_back(static_cast<int>(k));
  std::vector<std::vector<int>> kept;
  for (auto& m : members)
    if (static_cast<int>(m.size()) >= config.min_cluster_points &&
        static_cast<int>(m.size()) <= config.max_cluster_points)
      kept.push_back(std::move(m));
  std::stable_sort(kept.begin(), kept.end(), [](const auto& a, const auto& b) { return a.size() > b.size(); });
  return kept;
}

// Step 6: one object per kept cluster: its cloud, normals, centroid, box and scene rows.
SegmentedObject object_of(const Cloud& P, const std::vector<int>& members, const std::vector<int>& inl,
                          const Voxels& vox, const SegmentationConfig& config) {
  SegmentedObject o;
  o.cloud = gather(P, members);
  o.normals = normals_of(o.cloud, config.normal_radius, config.viewpoint);
  o.centroid = o.cloud.colwise().mean().transpose();
  o.box = oriented_bounding_box(o.cloud);
  for (const int k : members) {
    const auto v = static_cast<std::size_t>(inl[static_cast<std::size_t>(k)]);
    o.indices.insert(o.indices.end(), vox.members.begin() + vox.offsets[v], vox.members.begin() + vox.offsets[v + 1]);
  }
  std::sort(o.indices.begin(), o.indices.end());
  return o;
}

}  // namespace

SegmentationResult segment(const CloudRef& scene, const SegmentationConfig& config, const Cloud* background,
                           const Colors* colors) {
  quiet_pcl();
  check_config(config);
  if (colors && colors->rows() != scene.rows())
    throw std::invalid_argument("colors: expected one row per scene row (" + std::to_string(scene.rows()) + "), got " +
                                std::to_string(colors->rows()));
  check_cloud_in_range(scene, "scene");
  if (background) check_cloud_in_range(*background, "background");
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
  std::vector<int> fg = all;
  if (background) {
    fg = off_the_background(V, all, *background, config, T_roi_scene);
    step("background", fg.size(), t0);
  } else if (config.max_planes > 0) {
    fg = off_the_planes(V, all, config, res);
    step("plane", fg.size(), t0);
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
  const Labels labels = cluster(P, V, vox, inl, colors, config, res);
  res.clusters = labels.clusters;
  const std::vector<std::vector<int>> kept = sized_clusters(labels, config);
  std::size_t clustered = 0;
  for (const auto& m : kept) clustered += m.size();
  step("clusters", clustered, t0);

  // 6. per object: cloud, normals, centroid, box, scene rows.
  t0 = Clock::now();
  for (const auto& m : kept) res.objects.push_back(object_of(P, m, inl, vox, config));
  step("normals", clustered, t0);
  if (res.objects.empty())
    return finish(SegmentationStatus::NoObjects,
                  std::to_string(labels.clusters) + " clusters, none within the size limits");
  return finish(SegmentationStatus::Ok, "");
}

}  // namespace perception
}  // namespace graspxfer
