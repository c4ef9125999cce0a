#pragma once
// Private to the perception layer: the helpers its files share (steps.cpp, lccp.cpp, segment.cpp,
// internal.cpp).
#include "core/detail/pcl_bridge.hpp"
#include "core/detail/timer.hpp"
#include "graspxfer/perception/perception.hpp"

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <string>
#include <vector>

namespace graspxfer {
namespace perception {
namespace internal {

using XYZ = pcl::PointCloud<pcl::PointXYZ>;
using detail::Clock;
constexpr double kSupervoxelVoxel = 0.005;  // m; the supervoxel voxel when segment() keeps every point
using detail::quiet_pcl;
using detail::to_pcl;
const auto since = detail::seconds_since;

// Voxels with the input points of each in CSR form (members[offsets[v] .. offsets[v+1]]).
struct Voxels {
  Cloud centroids;
  std::vector<int> voxel_of, counts, offsets, members;
};

bool finite_row(const CloudRef& p, Eigen::Index i);

[[noreturn]] void bad(const std::string& name, const std::string& what, double value);

void check_positive(double v, const char* name);

void check_non_negative(double v, const char* name);

std::vector<int> finite_rows(const CloudRef& points);

Cloud gather(const CloudRef& points, const std::vector<int>& rows);

// Our own voxel grid rather than pcl::VoxelGrid: segment() needs every input point's voxel to map
// objects back to scene rows, and PCL only offers that through a dense leaf layout over the
// bounding box. An open-addressing hash keeps it O(N) and deterministic (voxels in first-seen order).
Voxels voxelise(const CloudRef& points, double size, const std::vector<int>* rows = nullptr);

void check_background_args(double distance);

// Mean colour of each voxel's members.
Colors voxel_colors(const Voxels& v, const Colors& colors);

// Labels (-1 = none) renumbered 0..k-1 in the order of each label's first row; returns k.
int compact_labels(std::vector<int>& labels);

// The crease test compares normals at the clustering scale: estimated within eps, not normal_radius.
// Where the surface is seen edge-on, the flip towards the sensor is a coin toss: such normals
// (within crease_angle / 2 of perpendicular to the line of sight) are zero and take no part in it.
Cloud crease_normals(const Cloud& P, const SegmentationConfig& config);

// Segments that meet in a smooth seam join again: of the point pairs within cluster_eps across the
// seam of two segments, fewer than crease_fraction meet sharply concavely (DBSCAN's crease test with
// crease_angle). LCCP's local test cuts at any concave supervoxel connection, also inside one part
// (the joint of pliers); a seam between two objects is a crease along most of its length, and a few
// bridging points, which would join them in DBSCAN, do not. Relabels to 0..k-1; returns k.
int join_smooth_seams(const Cloud& P, std::vector<int>& labels, const SegmentationConfig& config,
                      const Colors* colors = nullptr);
/// Mean channel value (0-255) below which a segment's colour is too dark to compare hues.
constexpr double kMinChromaIntensity = 50.0;
/// Chromaticity (r, g, b) / (r + g + b) of the mean colour of each of the k segments of `labels`
/// (-1: none); NaN for a segment darker than kMinChromaIntensity.
std::vector<Eigen::Vector3d> segment_chromaticity(const std::vector<int>& labels, const Colors& colors, int k);

// Subset of `rows` farther than `distance` from every point of the kd-tree.
std::vector<int> far_from(const CloudRef& points, const std::vector<int>& rows,
                          const pcl::KdTreeFLANN<pcl::PointXYZ>& tree, double distance);

// Flat parts in the background's removal band (SegmentationConfig::low_part_sigmas): `kept` plus the
// rows of `band` (removed as background, with their heights above it) higher than the bound above
// the background around them that have cluster_min_points of such rows or of `kept` within
// cluster_eps. The bound is low_part_sigmas * sigma, at least `floor`. Sorted rows.
std::vector<int> with_low_parts(const CloudRef& points, const std::vector<int>& kept, const std::vector<int>& band,
                                const std::vector<double>& heights, double sigma, double floor,
                                const SegmentationConfig& config);

// The support plane's band as with_low_parts() takes it.
std::vector<int> with_low_parts(const CloudRef& points, const std::vector<int>& kept, const PlaneResult& plane,
                                const SegmentationConfig& config);

// Rows `rows` of `points` fitted with one plane; indices returned are into `points`.
PlaneResult plane_of(const CloudRef& points, const std::vector<int>& rows, double distance, double noise_sigmas,
                     int max_iterations, std::size_t min_inliers, bool remove_below, const Eigen::Vector3d& viewpoint,
                     const Eigen::Vector3d& axis, double angle);

std::vector<int> sor(const CloudRef& points, const std::vector<int>& rows, int neighbours, double std_ratio);

Cloud normals_of(const CloudRef& points, double radius, const Eigen::Vector3d& viewpoint);

}  // namespace internal
}  // namespace perception
}  // namespace graspxfer
