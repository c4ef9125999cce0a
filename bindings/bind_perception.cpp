#include <graspxfer/perception/perception.hpp>

#include "common.hpp"

#include <cstring>
#include <sstream>

namespace graspxfer::bindings {
namespace {

py::array_t<int> int_array(const std::vector<int>& v) {
  py::array_t<int> out(static_cast<py::ssize_t>(v.size()));
  if (!v.empty()) std::memcpy(out.mutable_data(), v.data(), v.size() * sizeof(int));
  return out;
}

Eigen::Isometry3d isometry(const Eigen::Matrix4d& T, const char* name) {
  check_pose(T, name);
  Eigen::Isometry3d out;
  out.matrix() = T;
  return out;
}

}  // namespace

void bind_perception(py::module_& root) {
  using namespace perception;
  py::module_ m = root.def_submodule("perception", "From a scene cloud to one clean cloud per object.");

  py::enum_<Frame>(m, "Frame", "The frame a workspace box is given in.")
      .value("Camera", Frame::Camera)
      .value("Base", Frame::Base);
  py::enum_<ClusterMethod>(m, "ClusterMethod", "How segment() splits the foreground into objects.")
      .value("Dbscan", ClusterMethod::Dbscan, "Density clusters cut at sharp concave creases (crease_angle).")
      .value("Lccp", ClusterMethod::Lccp,
             "Supervoxels joined across convex connections (LCCP), container insides joined to their outsides.");
  py::enum_<SegmentationStatus>(m, "SegmentationStatus")
      .value("Ok", SegmentationStatus::Ok)
      .value("NoPoints", SegmentationStatus::NoPoints)
      .value("NoObjects", SegmentationStatus::NoObjects);

  py::class_<OrientedBox>(m, "OrientedBox", "An oriented box: centre, axes (columns of rotation), full side lengths.")
      .def(py::init([](const Eigen::Vector3d& center, const Eigen::Matrix3d& rotation, const Eigen::Vector3d& extents) {
             OrientedBox b;
             b.center = center;
             b.rotation = rotation;
             b.extents = extents;
             return b;
           }),
           py::arg("center") = Eigen::Vector3d::Zero().eval(), py::arg("rotation") = Eigen::Matrix3d::Identity().eval(),
           py::arg("extents") = Eigen::Vector3d::Zero().eval())
      .def_readwrite("center", &OrientedBox::center, "Centre, m.")
      .def_readwrite("rotation", &OrientedBox::rotation, "3x3; columns are the box axes.")
      .def_readwrite("extents", &OrientedBox::extents, "Full side lengths along the axes, m.")
      .def("contains", &OrientedBox::contains, py::arg("point"), "True when the point lies inside or on the box.")
      .def_property_readonly("pose", &OrientedBox::pose, "T_frame_box as a 4x4 matrix.")
      .def("__repr__", [](const OrientedBox& b) {
        std::ostringstream s;
        s << "<OrientedBox center=(" << b.center.transpose() << ") extents=(" << b.extents.transpose() << ")>";
        return s.str();
      });

  py::class_<SegmentationConfig> cfg(m, "SegmentationConfig",
                                     "Settings of segment(); metres and radians. Keyword arguments set fields.");
  cfg.def(py::init([](const py::kwargs& kwargs) {
       py::object self = py::cast(SegmentationConfig());
       for (const auto& item : kwargs) {
         const std::string key = py::str(item.first);
         if (!py::hasattr(self, key.c_str())) throw py::type_error("SegmentationConfig: unknown field '" + key + "'");
         self.attr(key.c_str()) = item.second;
       }
       return self.cast<SegmentationConfig>();
     }))
      .def_readwrite("crop", &SegmentationConfig::crop, "Keep only points inside roi.")
      .def_readwrite("roi", &SegmentationConfig::roi, "The workspace OrientedBox, in roi_frame.")
      .def_readwrite("roi_frame", &SegmentationConfig::roi_frame,
                     "Frame.Camera or Frame.Base (placed by T_base_camera).")
      .def_property(
          "T_base_camera", [](const SegmentationConfig& c) { return Eigen::Matrix4d(c.T_base_camera.matrix()); },
          [](SegmentationConfig& c, const Eigen::Matrix4d& T) { c.T_base_camera = isometry(T, "T_base_camera"); },
          "4x4 camera pose in the robot base frame.")
      .def_readwrite("background_distance", &SegmentationConfig::background_distance,
                     "m; scene points this close to the snapshot are background.")
      .def_readwrite("max_planes", &SegmentationConfig::max_planes,
                     "Without a snapshot, remove up to this many dominant planes (table, floor, wall); 0 = none.")
      .def_readwrite("plane_distance", &SegmentationConfig::plane_distance,
                     "m; RANSAC inlier threshold and the widest removal band.")
      .def_readwrite("plane_noise_sigmas", &SegmentationConfig::plane_noise_sigmas,
                     "Removal band = this many robust sigmas of the plane inliers, within [plane_distance/4, "
                     "plane_distance]; 0 = plane_distance.")
      .def_readwrite("plane_iterations", &SegmentationConfig::plane_iterations)
      .def_readwrite("plane_min_fraction", &SegmentationConfig::plane_min_fraction,
                     "A plane needs this fraction of the points to count as the support.")
      .def_readwrite("remove_below_plane", &SegmentationConfig::remove_below_plane,
                     "Also drop what lies behind the plane as seen from the sensor.")
      .def_readwrite("plane_axis", &SegmentationConfig::plane_axis, "Expected plane normal (scene frame); zero = any.")
      .def_readwrite("plane_angle", &SegmentationConfig::plane_angle, "rad; allowed deviation from plane_axis.")
      .def_readwrite("voxel_size", &SegmentationConfig::voxel_size, "m; 0 keeps every point.")
      .def_readwrite("outlier_neighbours", &SegmentationConfig::outlier_neighbours,
                     "k of statistical outlier removal; 0 = off.")
      .def_readwrite("outlier_std_ratio", &SegmentationConfig::outlier_std_ratio)
      .def_readwrite("cluster_eps", &SegmentationConfig::cluster_eps, "m; DBSCAN neighbourhood radius.")
      .def_readwrite("cluster_min_points", &SegmentationConfig::cluster_min_points,
                     "DBSCAN: points (itself included) within eps that make a point core.")
      .def_readwrite("crease_angle", &SegmentationConfig::crease_angle,
                     "rad; points meeting in a concave crease sharper than this are not DBSCAN neighbours; 0 = off.")
      .def_readwrite("crease_fraction", &SegmentationConfig::crease_fraction,
                     "A point whose eps-neighbourhood has this share of sharp concave pairs is on a crease, not core.")
      .def_readwrite("method", &SegmentationConfig::method, "ClusterMethod.Dbscan (default) or ClusterMethod.Lccp.")
      .def_readwrite("supervoxel_seed", &SegmentationConfig::supervoxel_seed, "m; spacing of the supervoxel seeds (Lccp).")
      .def_readwrite("color_importance", &SegmentationConfig::color_importance,
                     "Weight of colour in supervoxel growth; used when colours are given (Lccp).")
      .def_readwrite("spatial_importance", &SegmentationConfig::spatial_importance,
                     "Weight of distance in supervoxel growth (Lccp).")
      .def_readwrite("normal_importance", &SegmentationConfig::normal_importance,
                     "Weight of normal difference in supervoxel growth (Lccp).")
      .def_readwrite("concavity_tolerance", &SegmentationConfig::concavity_tolerance,
                     "rad; adjacent supervoxels meeting concavely at more than this are not joined (Lccp).")
      .def_readwrite("min_segment_supervoxels", &SegmentationConfig::min_segment_supervoxels,
                     "A segment of fewer supervoxels joins its largest neighbour (Lccp).")
      .def_readwrite("join_smooth_seams", &SegmentationConfig::join_smooth_seams,
                     "Rejoin LCCP segments whose seam has fewer sharp concave pairs than crease_fraction (Lccp).")
      .def_readwrite("merge_containers", &SegmentationConfig::merge_containers,
                     "Join segments seen from inside (a cup's inside) to the segments that close them (Lccp).")
      .def_readwrite("container_score", &SegmentationConfig::container_score,
                     "A segment with mean((c - p).n) / rms|c - p| above this is seen from inside.")
      .def_readwrite("container_distance", &SegmentationConfig::container_distance,
                     "m; a container inside joins what is within cluster_eps, else the nearest segment within this.")
      .def_readwrite("min_cluster_points", &SegmentationConfig::min_cluster_points, "In voxelised points.")
      .def_readwrite("max_cluster_points", &SegmentationConfig::max_cluster_points, "In voxelised points.")
      .def_readwrite("normal_radius", &SegmentationConfig::normal_radius, "m; PCL normal estimation radius.")
      .def_readwrite("viewpoint", &SegmentationConfig::viewpoint, "Sensor position in the scene frame.")
      .def("check", &check_config, "Raises ValueError naming the first unusable field.")
      .def("__repr__", [](const SegmentationConfig& c) {
        std::ostringstream s;
        s << "SegmentationConfig(crop=" << (c.crop ? "True" : "False") << ", voxel_size=" << c.voxel_size
          << ", background_distance=" << c.background_distance << ", max_planes=" << c.max_planes
          << ", plane_distance=" << c.plane_distance << ", plane_noise_sigmas=" << c.plane_noise_sigmas
          << ", outlier_neighbours=" << c.outlier_neighbours << ", outlier_std_ratio=" << c.outlier_std_ratio
          << ", cluster_eps=" << c.cluster_eps << ", cluster_min_points=" << c.cluster_min_points
          << ", crease_angle=" << c.crease_angle << ", crease_fraction=" << c.crease_fraction
          << ", method=" << (c.method == ClusterMethod::Lccp ? "Lccp" : "Dbscan")
          << ", supervoxel_seed=" << c.supervoxel_seed << ", concavity_tolerance=" << c.concavity_tolerance
          << ", min_cluster_points=" << c.min_cluster_points << ", max_cluster_points=" << c.max_cluster_points
          << ", normal_radius=" << c.normal_radius << ")";
        return s.str();
      });

  py::class_<SegmentedObject>(m, "SegmentedObject", "One object: voxelised cloud, normals, centroid, box, scene rows.")
      .def_readonly("cloud", &SegmentedObject::cloud, "(K, 3) points after the voxel grid.")
      .def_readonly("normals", &SegmentedObject::normals, "(K, 3) unit normals towards the viewpoint.")
      .def_readonly("centroid", &SegmentedObject::centroid)
      .def_readonly("box", &SegmentedObject::box, "Oriented bounding box (PCA axes, largest extent first).")
      .def_property_readonly(
          "indices", [](const SegmentedObject& o) { return int_array(o.indices); },
          "Ascending rows of the input scene that belong to the object (pixels of an organised scene).");

  py::class_<Step>(m, "Step", "Points left by one pipeline step and its wall time.")
      .def_readonly("name", &Step::name)
      .def_readonly("points", &Step::points)
      .def_readonly("seconds", &Step::seconds)
      .def("__repr__", [](const Step& s) {
        return "<Step " + s.name + ": " + std::to_string(s.points) + " points, " + std::to_string(s.seconds * 1e3) +
               " ms>";
      });

  py::class_<SegmentationResult>(m, "SegmentationResult")
      .def_readonly("status", &SegmentationResult::status)
      .def_readonly("message", &SegmentationResult::message)
      .def_readonly("objects", &SegmentationResult::objects, "Largest first.")
      .def_readonly("steps", &SegmentationResult::steps)
      .def_property_readonly(
          "planes",
          [](const SegmentationResult& r) {
            Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor> out(static_cast<Eigen::Index>(r.planes.size()),
                                                                          4);
            for (std::size_t i = 0; i < r.planes.size(); ++i)
              out.row(static_cast<Eigen::Index>(i)) = r.planes[i].transpose();
            return out;
          },
          "(P, 4) planes removed, largest first: n.p + d = 0, n unit, towards the viewpoint.")
      .def_readonly("plane_bands", &SegmentationResult::plane_bands,
                    "m; half-width of the band removed around each plane.")
      .def_readonly("clusters", &SegmentationResult::clusters, "DBSCAN clusters before the size limits.")
      .def_readonly("seconds", &SegmentationResult::seconds);

  py::class_<PlaneResult>(m, "PlaneResult")
      .def_readonly("found", &PlaneResult::found)
      .def_readonly("sigma", &PlaneResult::sigma, "m; robust standard deviation of the inliers' distances.")
      .def_readonly("band", &PlaneResult::band, "m; points this close to the plane were removed.")
      .def_readonly("coefficients", &PlaneResult::coefficients)
      .def_property_readonly("inliers", [](const PlaneResult& r) { return int_array(r.inliers); })
      .def_property_readonly("kept", [](const PlaneResult& r) { return int_array(r.kept); });
  py::class_<VoxelGridResult>(m, "VoxelGridResult")
      .def_readonly("points", &VoxelGridResult::points, "One centroid per occupied voxel.")
      .def_property_readonly(
          "voxel_of", [](const VoxelGridResult& r) { return int_array(r.voxel_of); },
          "Voxel of each input row, -1 when not finite.")
      .def_property_readonly("counts", [](const VoxelGridResult& r) { return int_array(r.counts); });
  py::class_<DbscanResult>(m, "DbscanResult")
      .def_property_readonly(
          "labels", [](const DbscanResult& r) { return int_array(r.labels); }, "Cluster per row, -1 for noise.")
      .def_property_readonly(
          "core",
          [](const DbscanResult& r) {
            py::array_t<bool> out(static_cast<py::ssize_t>(r.core.size()));
            for (std::size_t i = 0; i < r.core.size(); ++i) out.mutable_data()[i] = r.core[i] != 0;
            return out;
          },
          "True for core points.")
      .def_readonly("num_clusters", &DbscanResult::num_clusters);

  m.def(
      "crop_box",
      [](const py::object& points, const OrientedBox& box, const Eigen::Matrix4d& T_frame_points) {
        const CloudArray a = cloud_array(points, "points");
        const Eigen::Isometry3d T = isometry(T_frame_points, "T_frame_points");
        std::vector<int> rows;
        {
          py::gil_scoped_release nogil;
          rows = crop_box(view(a), box, T);
        }
        return int_array(rows);
      },
      py::arg("points"), py::arg("box"), py::arg("T_frame_points") = Eigen::Matrix4d::Identity().eval(),
      "Rows of points that are finite and inside box; T_frame_points maps points into the box's frame.");
  m.def(
      "remove_background",
      [](const py::object& points, const py::object& background, double distance) {
        const CloudArray a = cloud_array(points, "points"), b = cloud_array(background, "background");
        std::vector<int> rows;
        {
          py::gil_scoped_release nogil;
          rows = remove_background(view(a), view(b), distance);
        }
        return int_array(rows);
      },
      py::arg("points"), py::arg("background"), py::arg("distance") = 0.01,
      "Rows of points that are finite and farther than distance from every point of the empty-workspace snapshot.");
  m.def(
      "remove_plane",
      [](const py::object& points, double distance, double noise_sigmas, int max_iterations, double min_fraction,
         bool remove_below, const Eigen::Vector3d& viewpoint, const Eigen::Vector3d& axis, double angle) {
        const CloudArray a = cloud_array(points, "points");
        py::gil_scoped_release nogil;
        return remove_plane(view(a), distance, noise_sigmas, max_iterations, min_fraction, remove_below, viewpoint,
                            axis, angle);
      },
      py::arg("points"), py::arg("distance") = 0.01, py::arg("noise_sigmas") = 4.0, py::arg("max_iterations") = 1000,
      py::arg("min_fraction") = 0.1, py::arg("remove_below") = true,
      py::arg("viewpoint") = Eigen::Vector3d::Zero().eval(), py::arg("axis") = Eigen::Vector3d::Zero().eval(),
      py::arg("angle") = 0.35,
      R"doc(Finds the dominant plane by RANSAC and removes it (and what lies behind it from the viewpoint).

Parameters
----------
    points : (N, 3) array, NaN rows allowed
    distance : float
        RANSAC inlier threshold and the widest removal band, m.
    noise_sigmas : float
        The band is noise_sigmas robust standard deviations of the inliers' distances, within
        [distance / 4, distance]; 0 always removes within distance.
    max_iterations : int
    min_fraction : float
        A plane with fewer inliers than this fraction of the points is not found.
    remove_below : bool
        Also remove points on the far side of the plane from the viewpoint.
    viewpoint : (3,) array
        Sensor position; the returned normal points towards it.
    axis, angle : (3,) array, float
        When axis is non-zero, only planes whose normal is within angle (rad) of it.)doc");
  m.def(
      "voxel_grid",
      [](const py::object& points, double voxel_size) {
        const CloudArray a = cloud_array(points, "points");
        py::gil_scoped_release nogil;
        return voxel_grid(view(a), voxel_size);
      },
      py::arg("points"), py::arg("voxel_size") = 0.005, "Centroid of the points in each voxel of side voxel_size (m).");
  m.def(
      "remove_outliers",
      [](const py::object& points, int neighbours, double std_ratio) {
        const CloudArray a = cloud_array(points, "points");
        std::vector<int> rows;
        {
          py::gil_scoped_release nogil;
          rows = remove_outliers(view(a), neighbours, std_ratio);
        }
        return int_array(rows);
      },
      py::arg("points"), py::arg("neighbours") = 10, py::arg("std_ratio") = 2.0,
      "Rows kept by statistical outlier removal (mean distance to the k nearest neighbours).");
  m.def(
      "dbscan",
      [](const py::object& points, double eps, int min_points, const py::object& normals, double crease_angle,
         double crease_fraction) {
        const CloudArray a = cloud_array(points, "points");
        const bool has_normals = !normals.is_none();
        Cloud n;
        if (has_normals) {
          const CloudArray b = cloud_array(normals, "normals");
          n = view(b);
        }
        py::gil_scoped_release nogil;
        return dbscan(view(a), eps, min_points, has_normals ? &n : nullptr, crease_angle, crease_fraction);
      },
      py::arg("points"), py::arg("eps"), py::arg("min_points"), py::arg("normals") = py::none(),
      py::arg("crease_angle") = 0.0, py::arg("crease_fraction") = 0.3,
      R"doc(DBSCAN (Ester et al. 1996): core points have at least min_points points (themselves included)
within eps; border points join the first cluster that reaches them; the rest is noise (-1).

With normals and crease_angle > 0 (rad), two points meeting in a concave crease sharper than
crease_angle are not neighbours, and a point for which such pairs make up at least crease_fraction
of its neighbourhood is on a crease and not core (a GDBSCAN neighbourhood): objects that touch are
cut apart where they meet.)doc");
  m.def(
      "estimate_normals",
      [](const py::object& points, double radius, const Eigen::Vector3d& viewpoint) {
        const CloudArray a = cloud_array(points, "points");
        py::gil_scoped_release nogil;
        return estimate_normals(view(a), radius, viewpoint);
      },
      py::arg("points"), py::arg("radius") = 0.015, py::arg("viewpoint") = Eigen::Vector3d::Zero().eval(),
      "Unit normals (PCL normal estimation within radius), flipped towards the viewpoint.");
  m.def(
      "oriented_bounding_box",
      [](const py::object& points) {
        const CloudArray a = cloud_array(points, "points");
        return oriented_bounding_box(view(a));
      },
      py::arg("points"), "The box along the principal axes of points (largest extent first).");
  py::class_<LccpResult>(m, "LccpResult", "Segments of lccp(): a label per row (-1 = none).")
      .def_property_readonly("labels", [](const LccpResult& r) { return int_array(r.labels); })
      .def_readonly("num_segments", &LccpResult::num_segments)
      .def_readonly("supervoxels", &LccpResult::supervoxels);
  m.def(
      "lccp",
      [](const py::object& points, double resolution, const SegmentationConfig& config, const py::object& colors) {
        const CloudArray a = cloud_array(points, "points");
        const std::optional<Colors> rgb = optional_colors(colors, "colors");
        py::gil_scoped_release nogil;
        return lccp(view(a), resolution, config, rgb ? &*rgb : nullptr);
      },
      py::arg("points"), py::arg("resolution") = 0.005, py::arg("config") = SegmentationConfig(),
      py::arg("colors") = py::none(),
      "Supervoxels (voxel `resolution`, seeds config.supervoxel_seed apart) joined by LCCP; colour-aware with colors.");
  m.def(
      "segment",
      [](const py::object& scene, const SegmentationConfig& config, const py::object& background,
         const py::object& colors) {
        const CloudArray a = cloud_array(scene, "scene");
        const bool has_bg = !background.is_none();
        Cloud bg;
        if (has_bg) {
          const CloudArray b = cloud_array(background, "background");
          bg = view(b);
        }
        const std::optional<Colors> rgb = optional_colors(colors, "colors");
        py::gil_scoped_release nogil;
        return segment(view(a), config, has_bg ? &bg : nullptr, rgb ? &*rgb : nullptr);
      },
      py::arg("scene"), py::arg("config") = SegmentationConfig(), py::arg("background") = py::none(),
      py::arg("colors") = py::none(),
      R"doc(Crop, background or plane removal, voxel grid, outlier removal, clustering (LCCP or DBSCAN), size limits, normals.

Parameters
----------
    scene : (N, 3) array
        Scene in the camera frame; NaN rows (invalid pixels) are skipped, and every object's
        `indices` are rows of this array.
    config : SegmentationConfig
    background : (M, 3) array or None
        Snapshot of the empty workspace; when given it replaces the plane removal.
    colors : (N, 3) array of 0..255 or None
        One colour per scene row; guides the supervoxels of ClusterMethod.Lccp.

Returns
-------
    SegmentationResult with objects (largest first), per-step counts and timings, the plane found.)doc");
}

}  // namespace graspxfer::bindings
