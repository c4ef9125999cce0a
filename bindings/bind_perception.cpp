#include <graspxfer/perception/perception.hpp>

#include "bind_fields.hpp"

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

namespace {

void bind_result_types(py::module_& m) {
  using namespace perception;
  bind_enum<Frame>(m, "Frame", "The frame a workspace box is given in.");
  bind_enum<ClusterMethod>(m, "ClusterMethod", "How segment() splits the foreground into objects.");
  bind_str_enum<SegmentationStatus>(m, "SegmentationStatus", "Outcome of segment().");

  py::class_<OrientedBox> box(m, "OrientedBox",
                              "An oriented box: centre, axes (columns of rotation), full side lengths.");
  bind_fields(box);
  box.def("contains", &OrientedBox::contains, py::arg("point"), "True when the point lies inside or on the box.")
      .def_property_readonly("pose", &OrientedBox::pose, "T_frame_box as a 4x4 matrix.")
      .def("__repr__", [](const OrientedBox& b) {
        std::ostringstream s;
        s << "<OrientedBox center=(" << b.center.transpose() << ") extents=(" << b.extents.transpose() << ")>";
        return s.str();
      });

  py::class_<SegmentationConfig> cfg(m, "SegmentationConfig",
                                     "Settings of segment(); metres and radians. Keyword arguments set fields.");
  bind_fields(cfg);
  cfg.def(
         "check", [](const SegmentationConfig& c) { check_config(c); },
         "Raises ValueError naming the first unusable field.")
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
      .def_property_readonly(
          "status", [](const SegmentationResult& r) { return str_enum_value(r.status); },
          "SegmentationStatus (a str: 'ok', 'no_points', 'no_objects').")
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
}

void bind_crop_and_planes(py::module_& m) {
  using namespace perception;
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
  py::class_<PlaneOptions> plo(m, "PlaneOptions", "Parameters of remove_plane(); keyword arguments set fields.");
  bind_fields(plo);
  m.def(
      "remove_plane",
      [](const py::object& points, const PlaneOptions& options) {
        const CloudArray a = cloud_array(points, "points");
        py::gil_scoped_release nogil;
        return remove_plane(view(a), options);
      },
      py::arg("points"), py::arg("options"),
      "remove_plane(points, PlaneOptions(...)): the same with the parameters in one object.");
  m.def(
      "voxel_grid",
      [](const py::object& points, double voxel_size) {
        const CloudArray a = cloud_array(points, "points");
        py::gil_scoped_release nogil;
        return voxel_grid(view(a), voxel_size);
      },
      py::arg("points"), py::arg("voxel_size") = 0.005, "Centroid of the points in each voxel of side voxel_size (m).");
}

void bind_voxels_and_clusters(py::module_& m) {
  using namespace perception;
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
        const Cloud n = optional_cloud(normals, "normals");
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
  py::class_<DbscanOptions> dbo(m, "DbscanOptions", "Parameters of dbscan(); keyword arguments set fields.");
  bind_fields(dbo);
  m.def(
      "dbscan",
      [](const py::object& points, const DbscanOptions& options, const py::object& normals) {
        const CloudArray a = cloud_array(points, "points");
        const bool has_normals = !normals.is_none();
        const Cloud n = optional_cloud(normals, "normals");
        py::gil_scoped_release nogil;
        return dbscan(view(a), options, has_normals ? &n : nullptr);
      },
      py::arg("points"), py::arg("options"), py::arg("normals") = py::none(),
      "dbscan(points, DbscanOptions(...), normals=None): the same with the parameters in one object.");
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
}

void bind_segment(py::module_& m) {
  using namespace perception;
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

}  // namespace

void bind_perception(py::module_& root) {
  using namespace perception;
  py::module_ m = root.def_submodule("perception", "From a scene cloud to one clean cloud per object.");
  bind_result_types(m);
  bind_crop_and_planes(m);
  bind_voxels_and_clusters(m);
  bind_segment(m);
}

}  // namespace graspxfer::bindings
