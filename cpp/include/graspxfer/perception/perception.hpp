#pragma once
/// From a depth-camera scene to one clean cloud per object (the paper's preprocessing, Fig. 4):
/// workspace crop -> background removal (empty-workspace snapshot) or table-plane removal (RANSAC)
/// -> voxel grid -> statistical outlier removal -> clustering -> cluster size limits -> normals.
/// Clustering is LCCP on supervoxels by default (geometry and, when given, colour; smooth seams and
/// the insides of containers joined again), which separates touching and stacked objects; the
/// paper's DBSCAN (with a concave-crease cut) keeps articulated parts whole more often but joins
/// objects that touch (SegmentationConfig::method; benchmarks/README.md).
///
/// Every step is usable alone and returns indices into its input, so results map back to the
/// scene's rows (for an organised cloud read with keep_invalid, rows are pixels). segment() chains
/// them with one SegmentationConfig. Scenes may hold NaN rows (invalid pixels); they are skipped.
/// Every call is single-threaded and keeps no state, so concurrent calls are safe.

#include <graspxfer/core/types.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace graspxfer {
namespace perception {

/// An oriented box: centre, axes (the columns of `rotation`) and full side lengths.
struct OrientedBox {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();        ///< m
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  ///< columns = box axes (right-handed)
  Eigen::Vector3d extents = Eigen::Vector3d::Zero();       ///< full side lengths along the axes, m

  /// True when `p` (same frame as the box) lies inside or on the box.
  bool contains(const Eigen::Vector3d& p) const;
  /// The box pose T_frame_box as a 4x4 matrix.
  Eigen::Matrix4d pose() const;
};

/// The frame a workspace box is given in.
enum class Frame { Camera, Base };

/// How segment() splits the foreground into objects.
enum class ClusterMethod {
  /// Density clusters (Ester et al. 1996), cut where surfaces meet in a sharp concave crease
  /// (crease_angle; 0 = the paper's plain DBSCAN). Keeps articulated parts whole; joins objects that touch.
  Dbscan,
  /// Supervoxels (Papon et al. CVPR 2013, colour-aware when colours are given) joined across convex
  /// connections: Locally Convex Connected Patches (Stein et al. CVPR 2014). Touching and stacked
  /// objects separate at the concave seam where they meet, even where a few points bridge it.
  /// Then every segment whose surface is seen from inside (the inside of a cup or bowl) joins the
  /// segments that close it (merge_containers). The default.
  Lccp,
};

/// Settings of segment(). Defaults are physical (metres) for a tabletop seen from 0.5-1.5 m.
struct SegmentationConfig {
  // workspace crop
  bool crop = false;                ///< keep only points inside `roi`
  OrientedBox roi;                  ///< the workspace box, in `roi_frame`
  Frame roi_frame = Frame::Camera;  ///< Base: `roi` is in the robot base frame, placed by T_base_camera
  Eigen::Isometry3d T_base_camera = Eigen::Isometry3d::Identity();  ///< camera pose in the base frame

  // background: used when segment() is given an empty-workspace snapshot
  double background_distance = 0.01;  ///< m; scene points this close to the snapshot are background

  // support plane: used when no snapshot is given
  int max_planes = 3;            ///< remove up to this many dominant planes (table, floor, wall); 0 = none
  double plane_distance = 0.01;  ///< m; RANSAC inlier threshold and the widest removal band
  /// The removal band adapts to the sensor: plane_noise_sigmas times the robust (MAD) standard
  /// deviation of the inliers' residuals, within [plane_distance / 4, plane_distance]. 0 = always plane_distance.
  double plane_noise_sigmas = 4.0;
  /// Flat parts lying on the table (a wrench, pliers) sink into the removal band of the support plane
  /// or of the background snapshot. Removed points higher than this many noise sigmas (robust, of the
  /// band) above the surface around them (the band's median within 4 cluster_eps; at least
  /// plane_distance / 8, or background_distance / 8) come back when they are dense: cluster_min_points
  /// of them, or of the points kept, within cluster_eps. Table noise that high is scattered. 0 = off.
  double low_part_sigmas = 2.5;
  int plane_iterations = 1000;      ///< RANSAC iteration cap
  double plane_min_fraction = 0.1;  ///< a plane needs this fraction of the (voxelised) points to be removed
  bool remove_below_plane = true;   ///< also drop what lies behind the plane as seen from the sensor
  Eigen::Vector3d plane_axis = Eigen::Vector3d::Zero();  ///< expected plane normal (scene frame); zero = any
  double plane_angle = 0.35;                             ///< rad; allowed deviation from plane_axis

  // voxel grid
  double voxel_size = 0.005;  ///< m; 0 keeps every point

  // statistical outlier removal
  int outlier_neighbours = 10;     ///< k of the mean k-NN distance; 0 switches the step off
  double outlier_std_ratio = 2.0;  ///< drop points whose mean distance exceeds mean + ratio * stddev

  // DBSCAN (Ester et al. 1996)
  double cluster_eps = 0.01;   ///< m; neighbourhood radius (at least ~2 voxel sizes)
  int cluster_min_points = 6;  ///< a point is core when its eps-neighbourhood (itself included) has this many
  /// rad; objects that touch meet in a concave crease: two points whose normals close up by more than
  /// this are not neighbours, and a point on such a crease is not core. 0 = plain distance DBSCAN.
  double crease_angle = 0.35;
  /// a point is on a crease when at least this share of its eps-neighbourhood meets it sharply concavely
  /// (normals for this test are estimated within cluster_eps)
  double crease_fraction = 0.3;

  // clustering
  ClusterMethod method = ClusterMethod::Lccp;

  // LCCP on supervoxels (method Lccp); the supervoxel voxel is voxel_size (5 mm when voxel_size is 0),
  // and voxels within cluster_eps (at least the 26-neighbourhood) are adjacent
  double supervoxel_seed = 0.025;  ///< m; spacing of the supervoxel seeds (LCCP's paper: 3 cm)
  double color_importance =
      0.2;  ///< weight of colour (RGB distance / 255) in supervoxel growth; used when colours are given
  double spatial_importance = 1.0;  ///< weight of distance in supervoxel growth
  double normal_importance = 4.0;   ///< weight of normal difference in supervoxel growth
  /// rad; two adjacent supervoxels whose surfaces meet concavely at more than this angle are not
  /// joined (LCCP's concavity tolerance; convex connections always join)
  double concavity_tolerance = 0.35;
  int min_segment_supervoxels = 8;  ///< a segment of fewer supervoxels joins its largest neighbour
  /// LCCP cuts at any concave supervoxel connection, also inside one part (the joint of pliers):
  /// two segments join again when fewer than crease_fraction of the point pairs within cluster_eps
  /// across their seam meet in a sharp concave crease (crease_angle), as DBSCAN's crease test
  bool join_smooth_seams = true;
  /// With colours: two segments join across a smooth seam (join_smooth_seams) or as a container's
  /// inside and outside (merge_containers) only when the chromaticities (r, g, b) / (r + g + b) of
  /// their mean colours, which shading does not change, differ by at most this (Euclidean):
  /// touching parts of different colours are different objects. A segment whose mean channel is
  /// below 50 of 255 is too dark to tell hues apart and joins as without colour (the shadowed inside
  /// of a dark mug). 0: colour is ignored.
  double seam_color_distance = 0.08;

  // containers (method Lccp): LCCP cuts the concave inside of a cup or bowl off its convex outside
  bool merge_containers = true;
  /// a segment is seen from inside when mean((c - p).n) / rms(|c - p|) over its points p with
  /// normals n (towards the viewpoint) and centroid c exceeds this: convex shapes score below 0,
  /// flat ones 0, the inside of a cup 0.05-0.5 (its rim and floor flatten the score)
  double container_score = 0.05;
  /// m; such a segment joins every segment within cluster_eps of it, or else the nearest one within
  /// this distance (a rim seen edge-on leaves a gap of a few centimetres between inside and outside)
  double container_distance = 0.04;

  // colour after the joins (method Lccp, with colours)
  /// A segment is of one colour when the median distance of its points' chromaticities
  /// (r, g, b) / (r + g + b) from its mean chromaticity is at most this.
  double color_uniformity = 0.04;
  /// A segment of two colours (not of one colour, color_uniformity) splits in two by its points'
  /// chromaticities (2-means) when the two mean chromaticities differ by more than
  /// seam_color_distance, each part has min_cluster_points, and the boundary between them is a
  /// crease or a step, not a print on one smooth surface: of the point pairs within cluster_eps
  /// across it, at least crease_fraction leave both points' tangent planes by more than crease_angle
  /// or meet in a sharp concave crease (touching objects of two colours that LCCP did not part).
  /// Off by default: it finds more objects whole in physics piles but the pile clearing picked fewer
  /// with it (benchmarks/README.md, "Segments of two colours split").
  bool split_colours = false;

  /// An object partly hidden behind another is seen as separate pieces. Two segments of at least
  /// min_cluster_points that do not touch (their nearest points more than cluster_eps apart) join
  /// when they are nearer than
  /// `occluded_gap`, their mean chromaticities differ by at most `occluded_color_distance`, and the
  /// camera saw the gap between them as hidden: along the line between their nearest points, the
  /// scene (every point, the table included) lies nearer the camera by more than cluster_eps at
  /// least once and never farther (the camera did not see past the gap, onto the table). Without
  /// colours nothing joins; nor does a segment too dark for its hue (mean channel below 50 of 255)
  /// or not of one colour (color_uniformity: two objects in one segment, a printed box).
  bool join_occluded = true;
  double occluded_gap = 0.05;  ///< m; pieces farther apart stay apart (0 = off)
  /// Pieces with no seam between them are one object only on strong colour evidence: a tighter bound
  /// than seam_color_distance.
  double occluded_color_distance = 0.02;

  // cluster size limits, in points of the voxelised cloud
  int min_cluster_points = 20;
  int max_cluster_points = 25000;

  // normals
  double normal_radius = 0.015;                         ///< m; PCL normal estimation radius
  Eigen::Vector3d viewpoint = Eigen::Vector3d::Zero();  ///< sensor position in the scene frame (camera origin)
};

/// One segmented object.
struct SegmentedObject {
  Cloud cloud;    ///< the object's points after the voxel grid (scene frame)
  Cloud normals;  ///< unit normals, one per cloud row, pointing towards the viewpoint
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  OrientedBox box;           ///< oriented bounding box (PCA axes, largest extent first)
  std::vector<int> indices;  ///< ascending rows of the input scene that belong to the object
};

/// What one pipeline step left and how long it took.
struct Step {
  std::string name;  ///< "input", "crop", "voxel", "background" or "plane", "outliers", "clusters", "normals"
  int points = 0;    ///< points after the step (scene points up to "crop", voxel points after)
  double seconds = 0.0;
};

/// Outcome of segment(): Ok with at least one object, or why there is none.
enum class SegmentationStatus { Ok, NoPoints, NoObjects };

struct SegmentationResult {
  SegmentationStatus status = SegmentationStatus::NoPoints;
  std::string message;                   ///< why, when status is not Ok
  std::vector<SegmentedObject> objects;  ///< largest first
  std::vector<Step> steps;               ///< per-step point counts and timings, in order
  /// Planes removed, largest first, as (n, d): n.p + d = 0 with n unit and towards the viewpoint.
  std::vector<Eigen::Vector4d, Eigen::aligned_allocator<Eigen::Vector4d>> planes;
  std::vector<double> plane_bands;  ///< m; half-width of the band removed around each plane
  int clusters = 0;                 ///< clusters before the size limits (after merging containers)
  double seconds = 0.0;             ///< total wall time
};

/// Rows of `points` that are finite and inside `box`; the box is in a frame F and T_frame_points
/// maps point coordinates into F (identity when both share a frame, T_base_camera for a box in the
/// robot frame and a scene in the camera frame).
std::vector<int> crop_box(const CloudRef& points, const OrientedBox& box,
                          const Eigen::Isometry3d& T_frame_points = Eigen::Isometry3d::Identity());

/// Rows of `points` that are finite and farther than `distance` from every finite point of
/// `background` (a snapshot of the empty workspace in the same frame).
std::vector<int> remove_background(const CloudRef& points, const CloudRef& background, double distance);

/// Result of remove_plane().
struct PlaneResult {
  bool found = false;
  Eigen::Vector4d coefficients = Eigen::Vector4d::Zero();  ///< (n, d), n unit and towards the viewpoint
  double sigma = 0.0;        ///< m; robust standard deviation of the RANSAC inliers' distances
  double band = 0.0;         ///< m; points this close to the plane were removed
  std::vector<int> inliers;  ///< rows within `band` of the plane
  std::vector<int> kept;     ///< rows left after removal (all finite rows when no plane was found)
};

/// Finds the dominant plane by RANSAC (PCL, inlier threshold `distance`) and removes the points
/// within the band (see SegmentationConfig::plane_noise_sigmas), and with remove_below also every
/// point on the far side of the plane from `viewpoint`. A plane with fewer than min_fraction of the
/// points, or off `axis` by more than `angle` (when axis is non-zero), is not found.
PlaneResult remove_plane(const CloudRef& points, double distance = 0.01, double noise_sigmas = 4.0,
                         int max_iterations = 1000, double min_fraction = 0.1, bool remove_below = true,
                         const Eigen::Vector3d& viewpoint = Eigen::Vector3d::Zero(),
                         const Eigen::Vector3d& axis = Eigen::Vector3d::Zero(), double angle = 0.35);

/// The parameters of remove_plane() as one struct (the defaults are those of the positional form).
struct PlaneOptions {
  double distance = 0.01;  ///< m; RANSAC inlier threshold and the widest removal band
  /// The removal band is this many robust standard deviations of the inliers' distances, within
  /// [distance / 4, distance]; 0 = always distance.
  double noise_sigmas = 4.0;
  int max_iterations = 1000;  ///< RANSAC iteration cap
  double min_fraction = 0.1;  ///< a plane with fewer inliers than this fraction of the points is not found
  bool remove_below = true;   ///< also remove the points on the far side of the plane from `viewpoint`
  Eigen::Vector3d viewpoint = Eigen::Vector3d::Zero();  ///< the sensor, in the points' frame
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();       ///< expected plane normal; zero = any
  double angle = 0.35;                                  ///< rad; allowed deviation of the normal from `axis`
};

/// remove_plane() with its parameters in a struct.
inline PlaneResult remove_plane(const CloudRef& points, const PlaneOptions& o) {
  return remove_plane(points, o.distance, o.noise_sigmas, o.max_iterations, o.min_fraction, o.remove_below, o.viewpoint,
                      o.axis, o.angle);
}

/// Result of voxel_grid().
struct VoxelGridResult {
  Cloud points;               ///< one point per occupied voxel: the centroid of its points
  std::vector<int> voxel_of;  ///< for each input row, its voxel (row of `points`), -1 when not finite
  std::vector<int> counts;    ///< input points per voxel
};

/// Averages the points in each cubic voxel of side `voxel_size` (0: every finite point is its own voxel).
VoxelGridResult voxel_grid(const CloudRef& points, double voxel_size);

/// Rows kept by statistical outlier removal (PCL): a point goes when its mean distance to its
/// `neighbours` nearest neighbours exceeds the mean over all points plus std_ratio standard deviations.
std::vector<int> remove_outliers(const CloudRef& points, int neighbours = 10, double std_ratio = 2.0);

/// Result of dbscan().
struct DbscanResult {
  std::vector<int> labels;         ///< cluster of each row, 0..num_clusters-1, or -1 for noise
  std::vector<std::uint8_t> core;  ///< 1 for core points
  int num_clusters = 0;
};

/// DBSCAN (Ester, Kriegel, Sander, Xu 1996) on a PCL kd-tree. A point is core when at least
/// `min_points` points (itself included) lie within `eps`; clusters are the core points that are
/// density-connected plus the border points within eps of one of their cores; everything else is
/// noise. A border point reachable from two clusters joins the one found first (rows in order).
///
/// With `normals` (one per row, oriented consistently, e.g. towards the sensor) and crease_angle > 0,
/// the neighbourhood is the generalised one of GDBSCAN (Sander et al. 1998): p and q within eps are
/// not neighbours when their surfaces meet concavely, (n_p - n_q).(p - q) < 0, at an angle between
/// the normals above crease_angle; and a point for which such pairs make up at least crease_fraction
/// of its eps-neighbourhood lies on a crease and is not core. Touching objects are so cut where they
/// meet, while convex edges and smoothly curved (also concave) surfaces stay whole. Zero rows of
/// `normals` mark an unknown orientation and never make a crease.
DbscanResult dbscan(const CloudRef& points, double eps, int min_points, const Cloud* normals = nullptr,
                    double crease_angle = 0.0, double crease_fraction = 0.3);

/// The parameters of dbscan() as one struct (eps and min_points default to SegmentationConfig's).
struct DbscanOptions {
  double eps = 0.01;   ///< m; neighbourhood radius
  int min_points = 6;  ///< a point is core when its eps-neighbourhood (itself included) has this many
  /// rad; with normals, points meeting in a concave crease sharper than this are not neighbours
  /// (0 = the paper's plain DBSCAN)
  double crease_angle = 0.0;
  double crease_fraction =
      0.3;  ///< share of sharp concave pairs in its neighbourhood that puts a point on a crease (not core)
};

/// dbscan() with its parameters in a struct.
inline DbscanResult dbscan(const CloudRef& points, const DbscanOptions& o, const Cloud* normals = nullptr) {
  return dbscan(points, o.eps, o.min_points, normals, o.crease_angle, o.crease_fraction);
}

/// Unit normals by PCL normal estimation within `radius`, flipped towards `viewpoint`. Points with
/// fewer than three neighbours use their nearest neighbours instead.
Cloud estimate_normals(const CloudRef& points, double radius,
                       const Eigen::Vector3d& viewpoint = Eigen::Vector3d::Zero());

/// The oriented bounding box along the principal axes of `points` (largest extent first).
OrientedBox oriented_bounding_box(const CloudRef& points);

/// Result of lccp().
struct LccpResult {
  std::vector<int> labels;  ///< segment of each row, 0..num_segments-1, or -1 where no supervoxel holds it
  int num_segments = 0;
  int supervoxels = 0;
};

/// Supervoxels of `points` (our own deterministic VCCS-style clustering: voxel `resolution`, seeds
/// `config.supervoxel_seed` apart, colour-aware when `colors` has one row per point) joined by LCCP with the concavity
/// tolerance and minimum segment size of `config`. Labels are ordered by each segment's first row.
LccpResult lccp(const CloudRef& points, double resolution, const SegmentationConfig& config,
                const Colors* colors = nullptr);

/// Joins segments seen from inside to those that close them (see SegmentationConfig::merge_containers):
/// a segment seen from inside joins the segments within cluster_eps of it, or else the nearest one within
/// container_distance, of those that enclose it across the view (along the direction parallel to the
/// table and perpendicular to the line of sight, with cluster_eps of slack). `up` is the table's normal in
/// the scene frame (segment() passes the support plane's); zero = the image's up (-y) when the viewpoint
/// is the origin (a camera frame), else +z (a robot base frame).
/// With `colors` (one row per point) and seam_color_distance > 0, segments of clearly different
/// mean chromaticity are not joined.
/// `labels` (one per row of `points`, -1 = none) are relabelled in place to 0..k-1; returns k.
int merge_containers(const CloudRef& points, std::vector<int>& labels, const SegmentationConfig& config,
                     const Eigen::Vector3d& up = Eigen::Vector3d::Zero(), const Colors* colors = nullptr);

/// Splits segments of two colours whose colour boundary is a crease or a step (see
/// SegmentationConfig::split_colours). `points`, `labels` and `colors` as join_occluded (without
/// colours nothing splits). Relabels in place to 0..k-1; returns k.
int split_colours(const CloudRef& points, std::vector<int>& labels, const SegmentationConfig& config,
                  const Colors* colors);

/// Joins pieces of one object that an occluder splits (see SegmentationConfig::join_occluded).
/// `points` and `labels` as merge_containers; `scene` is everything the camera saw (the table and
/// the other objects included, same frame, camera at config.viewpoint); `colors` one row per point
/// (without them nothing joins). Relabels in place to 0..k-1; returns k.
int join_occluded(const CloudRef& points, std::vector<int>& labels, const CloudRef& scene,
                  const SegmentationConfig& config, const Colors* colors);

/// The whole chain. `background` (optional) is a snapshot of the empty workspace in the scene's
/// frame; when given, it replaces the plane removal. `colors` (optional) has one row per scene row
/// and guides the supervoxels of method Lccp.
SegmentationResult segment(const CloudRef& scene, const SegmentationConfig& config = {},
                           const Cloud* background = nullptr, const Colors* colors = nullptr);

/// Throws std::invalid_argument naming the field (after `prefix`, e.g. "segmentation.") unless every
/// setting of `config` is usable.
void check_config(const SegmentationConfig& config, const std::string& prefix = "");

}  // namespace perception
}  // namespace graspxfer
