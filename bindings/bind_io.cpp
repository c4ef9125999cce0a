#include <graspxfer/core/depth.hpp>
#include <graspxfer/core/io.hpp>

#include "common.hpp"

#include <cmath>
#include <cstring>

namespace graspxfer::bindings {
namespace {

// str or os.PathLike -> std::string.
std::string fspath(const py::object& path) { return path_arg(path, "path"); }

template <typename T>
py::array_t<T> to_numpy(const std::vector<T>& v) {
  py::array_t<T> out(static_cast<py::ssize_t>(v.size()));
  if (!v.empty()) std::memcpy(out.mutable_data(), v.data(), v.size() * sizeof(T));
  return out;
}

template <typename T>
std::vector<T> from_numpy(const py::object& obj, const char* name) {
  if (obj.is_none()) return {};
  py::array arr;
  try {
    arr = py::array::ensure(obj);
  } catch (const py::error_already_set&) {
  }
  if (!arr || arr.ndim() != 1) throw std::invalid_argument(std::string(name) + ": expected a 1-D array");
  auto a = py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(arr);
  if (!a) throw std::invalid_argument(std::string(name) + ": could not convert");
  return std::vector<T>(a.data(), a.data() + a.size());
}

io::Colors colors_of(const py::object& obj) {
  if (obj.is_none()) return io::Colors(0, 3);
  py::array arr = py::array::ensure(obj);
  if (!arr || arr.ndim() != 2 || arr.shape(1) != 3)
    throw std::invalid_argument("colors: expected an (N, 3) array of 0..255 values");
  auto a = py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>::ensure(arr);
  return Eigen::Map<const io::Colors>(a.data(), a.shape(0), 3);
}

// An (F, 3) integer array of indices into `n_vertices` vertices (checked before the cast to int32,
// so a huge index cannot wrap into range).
io::Triangles triangles_of(const py::object& obj, Eigen::Index n_vertices) {
  py::array arr = py::array::ensure(obj);
  if (!arr || arr.ndim() != 2 || arr.shape(1) != 3)
    throw std::invalid_argument("triangles: expected an (F, 3) integer array");
  const char kind = arr.dtype().kind();
  if (arr.shape(0) > 0 && kind != 'i' && kind != 'u')
    throw std::invalid_argument(std::string("triangles: expected integer vertex indices, got dtype kind '") + kind +
                                "'");
  auto wide = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(arr);
  if (!wide) throw std::invalid_argument("triangles: expected an (F, 3) integer array");
  const std::int64_t* d = wide.data();
  io::Triangles out(wide.shape(0), 3);
  for (py::ssize_t i = 0; i < wide.shape(0) * 3; ++i) {
    if (d[i] < 0 || d[i] >= static_cast<std::int64_t>(n_vertices))
      throw std::invalid_argument("triangles: triangle " + std::to_string(i / 3) + " refers to vertex " +
                                  std::to_string(d[i]) + " of " + std::to_string(n_vertices));
    out.data()[i] = static_cast<int>(d[i]);
  }
  return out;
}

// A 2-D numeric array -> a float64 depth image (shape checked before any copy).
io::DepthImage depth_of(const py::object& obj) {
  py::array arr;
  try {
    arr = py::array::ensure(obj);
  } catch (const py::error_already_set&) {
  }
  if (!arr) throw std::invalid_argument("depth: expected an (H, W) array of numbers");
  const char kind = arr.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u')
    throw std::invalid_argument(std::string("depth: expected an (H, W) array of numbers, got dtype kind '") + kind +
                                "'");
  if (arr.ndim() == 3 && arr.shape(2) == 1) arr = py::array::ensure(arr.attr("reshape")(arr.shape(0), arr.shape(1)));
  if (arr.ndim() != 2) throw std::invalid_argument("depth: expected shape (H, W), got " + shape_of(arr));
  const std::int64_t n = static_cast<std::int64_t>(arr.shape(0)) * static_cast<std::int64_t>(arr.shape(1));
  if (n > io::kMaxDepthPixels)
    throw std::invalid_argument("depth: " + std::to_string(arr.shape(1)) + " x " + std::to_string(arr.shape(0)) +
                                " pixels exceeds the " + std::to_string(io::kMaxDepthPixels) +
                                "-pixel limit (a wrong shape?)");
  if (n == 0) throw std::invalid_argument("depth: empty image " + shape_of(arr));
  auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(arr);
  if (!a) throw std::invalid_argument("depth: could not convert to float64");
  return Eigen::Map<const io::DepthImage>(a.data(), a.shape(0), a.shape(1));
}

Eigen::Matrix3d intrinsics_of(const py::object& obj) {
  py::array arr;
  try {
    arr = py::array::ensure(obj);
  } catch (const py::error_already_set&) {
  }
  if (!arr) throw std::invalid_argument("K: expected a 3x3 camera matrix");
  const char kind = arr.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u')
    throw std::invalid_argument(std::string("K: expected a 3x3 matrix of numbers, got dtype kind '") + kind + "'");
  if (arr.size() == 9 && (arr.ndim() == 1 || arr.ndim() == 2)) arr = py::array::ensure(arr.attr("reshape")(3, 3));
  if (arr.ndim() != 2 || arr.shape(0) != 3 || arr.shape(1) != 3)
    throw std::invalid_argument("K: expected shape (3, 3), got " + shape_of(arr));
  auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(arr);
  Eigen::Matrix3d K;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) K(i, j) = a.at(i, j);
  return K;
}

// rgb: (H, W, 3) or (H * W, 3) of 0..255 (an alpha channel (H, W, 4) is dropped).
io::Colors rgb_of(const py::object& obj, py::ssize_t h, py::ssize_t w) {
  py::array arr;
  try {
    arr = py::array::ensure(obj);
  } catch (const py::error_already_set&) {
  }
  if (!arr) throw std::invalid_argument("rgb: expected an (H, W, 3) array of 0..255 values");
  const char kind = arr.dtype().kind();
  if (kind != 'i' && kind != 'u')
    throw std::invalid_argument(std::string("rgb: expected integer 0..255 values (uint8), got dtype kind '") + kind +
                                "'");
  if (arr.ndim() == 3 && arr.shape(2) == 4)
    arr = py::array::ensure(arr[py::make_tuple(py::ellipsis(), py::slice(0, 3, 1))]);
  if (arr.ndim() == 3) {
    if (arr.shape(0) != h || arr.shape(1) != w || arr.shape(2) != 3)
      throw std::invalid_argument("rgb: expected shape (" + std::to_string(h) + ", " + std::to_string(w) +
                                  ", 3) to match the depth image, got " + shape_of(arr));
    arr = py::array::ensure(arr.attr("reshape")(h * w, 3));
  }
  if (arr.ndim() != 2 || arr.shape(1) != 3 || arr.shape(0) != h * w)
    throw std::invalid_argument("rgb: expected shape (" + std::to_string(h) + ", " + std::to_string(w) +
                                ", 3) to match the depth image, got " + shape_of(arr));
  auto wide = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(arr);
  io::Colors c(h * w, 3);
  const std::int64_t* p = wide.data();
  for (py::ssize_t i = 0; i < h * w * 3; ++i) {
    if (p[i] < 0 || p[i] > 255)
      throw std::invalid_argument("rgb: values must lie in 0..255, got " + std::to_string(p[i]));
    c.data()[i] = static_cast<std::uint8_t>(p[i]);
  }
  return c;
}

}  // namespace

namespace {

void bind_data_types(py::module_& m) {
  py::class_<io::CloudData>(m, "CloudData", "Points, normals, colours, labels and organisation of a cloud file.")
      .def(py::init([](const py::object& points, const py::object& normals, const py::object& colors,
                       const py::object& labels, int width, int height, const Eigen::Matrix4d& sensor_pose) {
             io::CloudData d;
             const CloudArray p = cloud_array(points, "points");
             d.points = view(p);
             d.normals = optional_cloud(normals, "normals");
             d.colors = colors_of(colors);
             d.labels = from_numpy<std::uint32_t>(labels, "labels");
             d.width = width > 0 ? width : static_cast<int>(d.points.rows());
             d.height = height;
             check_pose(sensor_pose, "sensor_pose");
             d.sensor_pose.matrix() = sensor_pose;
             d.indices.resize(static_cast<std::size_t>(d.points.rows()));
             for (std::size_t i = 0; i < d.indices.size(); ++i) d.indices[i] = static_cast<int>(i);
             return d;
           }),
           py::arg("points"), py::arg("normals") = py::none(), py::arg("colors") = py::none(),
           py::arg("labels") = py::none(), py::arg("width") = 0, py::arg("height") = 1,
           py::arg("sensor_pose") = Eigen::Matrix4d::Identity().eval(),
           "Builds a CloudData to write; width 0 means one row of all points.")
      .def_readonly("points", &io::CloudData::points, "(N, 3) float64 points.")
      .def_readonly("normals", &io::CloudData::normals, "(N, 3) normals, or (0, 3) when the file has none.")
      .def_readonly("colors", &io::CloudData::colors, "(N, 3) uint8 colours, or (0, 3).")
      .def_property_readonly(
          "labels", [](const io::CloudData& d) { return to_numpy(d.labels); },
          "(N,) uint32 labels, or empty when the file has no label field.")
      .def_readonly("width", &io::CloudData::width)
      .def_readonly("height", &io::CloudData::height)
      .def_property_readonly(
          "indices", [](const io::CloudData& d) { return to_numpy(d.indices); },
          "(N,) int32: index in the file (row-major pixel) of each row of `points`.")
      .def_property_readonly(
          "sensor_pose", [](const io::CloudData& d) { return Eigen::Matrix4d(d.sensor_pose.matrix()); },
          "4x4 PCD VIEWPOINT (identity for PLY).")
      .def_property_readonly("organized", &io::CloudData::organized, "True for an image-shaped cloud (height > 1).")
      .def("__repr__", [](const io::CloudData& d) {
        return "<CloudData " + std::to_string(d.points.rows()) + " points, " + std::to_string(d.width) + "x" +
               std::to_string(d.height) + (d.normals.rows() ? ", normals" : "") + (d.colors.rows() ? ", colors" : "") +
               (d.labels.empty() ? "" : ", labels") + ">";
      });

  py::class_<io::Mesh>(m, "Mesh",
                       "A triangle mesh: vertices (V, 3) and triangles (F, 3). `faces` is another name of "
                       "`triangles` (trimesh's), so a Mesh goes wherever an object with .vertices and .faces does.")
      .def(py::init([](const py::object& vertices, const py::object& triangles) {
             io::Mesh mesh;
             const CloudArray v = cloud_array(vertices, "vertices");
             mesh.vertices = view(v);
             mesh.triangles = triangles_of(triangles, mesh.vertices.rows());
             return mesh;
           }),
           py::arg("vertices"), py::arg("triangles"))
      .def_readonly("vertices", &io::Mesh::vertices, "(V, 3) float64.")
      .def_readonly("triangles", &io::Mesh::triangles, "(F, 3) int32, zero-based.")
      .def_readonly("faces", &io::Mesh::triangles, "The triangles (F, 3) int32 under trimesh's name.")
      .def(
          "transformed",
          [](const io::Mesh& mesh, const Eigen::Matrix4d& T) {
            check_pose(T, "T");
            return io::transformed(mesh, Eigen::Isometry3d(T));
          },
          py::arg("T"), "The mesh with every vertex mapped by the rigid 4x4 pose T.")
      .def_property_readonly("face_normals", &io::face_normals,
                             "(F, 3) unit normals by the right-hand rule (outward for counter-clockwise winding "
                             "seen from outside); zero rows for triangles of zero area.")
      .def_property_readonly("face_areas", &io::face_areas, "(F,) triangle areas, m^2.")
      .def_property_readonly("volume", &io::signed_volume,
                             "Signed enclosed volume, m^3 (positive for outward winding; meaningful when closed).")
      .def(py::pickle([](const io::Mesh& mesh) { return py::make_tuple(mesh.vertices, mesh.triangles); },
                      [](const py::tuple& t) {
                        if (t.size() != 2) throw std::invalid_argument("Mesh: bad pickled state");
                        io::Mesh mesh;
                        const CloudArray v = cloud_array(t[0], "vertices");
                        mesh.vertices = view(v);
                        mesh.triangles = triangles_of(t[1], mesh.vertices.rows());
                        return mesh;
                      }))
      .def("__repr__", [](const io::Mesh& mesh) {
        return "<Mesh " + std::to_string(mesh.vertices.rows()) + " vertices, " + std::to_string(mesh.triangles.rows()) +
               " triangles>";
      });
}

void bind_readers(py::module_& m) {
  py::class_<io::Intrinsics>(m, "Intrinsics", "A camera's intrinsics as read from a calibration file.")
      .def(py::init([](const py::object& K, int width, int height, double depth_scale) {
             io::Intrinsics in;
             in.K = intrinsics_of(K);
             io::check_intrinsics(in.K, "K");
             if (width < 0 || height < 0) throw std::invalid_argument("width, height: must be >= 0 (0 = unknown)");
             if (!(std::isfinite(depth_scale) && depth_scale >= 0.0))
               throw std::invalid_argument("depth_scale: must be finite and >= 0 (0 = unknown)");
             in.width = width;
             in.height = height;
             in.depth_scale = depth_scale;
             return in;
           }),
           py::arg("K"), py::arg("width") = 0, py::arg("height") = 0, py::arg("depth_scale") = 0.0)
      .def_readonly("K", &io::Intrinsics::K, "(3, 3) camera matrix [[fx, s, cx], [0, fy, cy], [0, 0, 1]], pixels.")
      .def_readonly("width", &io::Intrinsics::width, "Image width in pixels, 0 when the file does not say.")
      .def_readonly("height", &io::Intrinsics::height, "Image height in pixels, 0 when the file does not say.")
      .def_readonly("depth_scale", &io::Intrinsics::depth_scale, "Metres per depth unit, 0 when the file does not say.")
      .def("__repr__", [](const io::Intrinsics& in) {
        return "<Intrinsics fx " + std::to_string(in.K(0, 0)) + " fy " + std::to_string(in.K(1, 1)) + " cx " +
               std::to_string(in.K(0, 2)) + " cy " + std::to_string(in.K(1, 2)) +
               (in.width ? ", " + std::to_string(in.width) + "x" + std::to_string(in.height) : std::string()) + ">";
      });
  m.def(
      "read_intrinsics",
      [](const py::object& path) {
        const std::string p = fspath(path);
        py::gil_scoped_release nogil;
        return io::read_intrinsics(p);
      },
      py::arg("path"), R"doc(Camera intrinsics from a .json or .yaml/.yml file (an Intrinsics).

Accepted (at the top level or under "intrinsics", "camera" or "depth"): fx, fy, cx, cy [, skew]
in pixels; or K / camera_matrix / intrinsics_matrix as a 3x3 list, 9 numbers, or
{rows: 3, cols: 3, data: [...]} (OpenCV, ROS camera_info); optional width, height
(image_width, image_height) and depth_scale (metres per depth unit).

Raises graspxfer.FileFormatError naming the file and key when it is missing or malformed, or when K has a
zero, negative or non-finite focal length.)doc");
  m.def(
      "cloud_from_depth",
      [](const py::object& depth, const py::object& K, double depth_scale, const py::object& rgb) {
        const io::DepthImage d = depth_of(depth);
        const Eigen::Matrix3d k = intrinsics_of(K);
        const bool has_rgb = !rgb.is_none();
        const io::Colors c = has_rgb ? rgb_of(rgb, d.rows(), d.cols()) : io::Colors(0, 3);
        py::gil_scoped_release nogil;
        return io::cloud_from_depth(d, k, depth_scale, has_rgb ? &c : nullptr);
      },
      py::arg("depth"), py::arg("K"), py::arg("depth_scale") = 1.0, py::arg("rgb") = py::none(),
      R"doc(The organised cloud (a CloudData, width x height rows) of a depth image, camera frame.

The pixel in row v, column u (pixel centres at integer coordinates, OpenCV's convention) with
depth z = depth[v, u] * depth_scale > 0 becomes z * K^-1 (u, v, 1): x right, y down, z along the
optical axis, metres. Pixels with depth 0, negative, NaN or inf become NaN rows, so the cloud
keeps its image shape (`width` = W, `height` = H). Pass `data.points` (NaN rows dropped by the
planner's perception, or `points[np.isfinite(points).all(1)]`) on to the planner.

Parameters
----------
    depth : (H, W) array of numbers (float metres, or e.g. uint16 millimetres with depth_scale=0.001)
    K : (3, 3) camera matrix [[fx, s, cx], [0, fy, cy], [0, 0, 1]], fx, fy > 0
    depth_scale : metres per depth unit, > 0
    rgb : optional (H, W, 3) uint8 colour image aligned to the depth image (becomes `colors`)

Raises ValueError naming the argument for a wrong shape, a non-finite or singular K, a scale that
is not > 0, or an image over 2^26 pixels.)doc");
  m.def(
      "read_cloud",
      [](const py::object& path) {
        const std::string p = fspath(path);
        py::gil_scoped_release nogil;
        return io::read_cloud(p);
      },
      py::arg("path"), R"doc(The finite xyz points of a .pcd or .ply file as an (N, 3) float64 array.

Raises graspxfer.FileFormatError naming the file when it is missing, malformed or truncated.)doc");
  m.def(
      "read_cloud_data",
      [](const py::object& path, bool keep_invalid, const std::string& label_field) {
        const std::string p = fspath(path);
        py::gil_scoped_release nogil;
        return io::read_cloud_data(p, keep_invalid, label_field);
      },
      py::arg("path"), py::arg("keep_invalid") = false, py::arg("label_field") = "label",
      R"doc(Points, normals, colours and labels of a .pcd or .ply file.

Parameters
----------
    path : str or os.PathLike
    keep_invalid : bool
        Keep points with non-finite coordinates (an organised cloud stays width x height rows);
        otherwise they are dropped and `indices` maps each row back to its place in the file.
    label_field : str
        Name of the per-point label field ("label" in PCL and the mOSD scenes).)doc");
}

void bind_writers_and_meshes(py::module_& m) {
  m.def(
      "write_cloud",
      [](const py::object& path, const py::object& points, const py::object& normals, bool binary, bool compressed) {
        const std::string p = fspath(path);
        const CloudArray a = cloud_array(points, "points");
        const bool has_normals = !normals.is_none();
        const Cloud n = optional_cloud(normals, "normals");
        py::gil_scoped_release nogil;
        io::write_cloud(p, view(a), has_normals ? &n : nullptr, binary, compressed);
      },
      py::arg("path"), py::arg("points"), py::arg("normals") = py::none(), py::arg("binary") = true,
      py::arg("compressed") = false, R"doc(Writes points (and normals) to .pcd or .ply, by extension.

Parameters
----------
    path : str or os.PathLike
    points : (N, 3) array
    normals : (N, 3) array or None
    binary : bool
        Binary rather than ascii.
    compressed : bool
        PCD binary_compressed (ignored for PLY).)doc");
  m.def(
      "write_cloud_data",
      [](const py::object& path, const io::CloudData& data, bool binary, bool compressed) {
        const std::string p = fspath(path);
        py::gil_scoped_release nogil;
        io::write_cloud_data(p, data, binary, compressed);
      },
      py::arg("path"), py::arg("data"), py::arg("binary") = true, py::arg("compressed") = false,
      "Writes a CloudData (points, normals, colours, labels, organisation, viewpoint) to .pcd or .ply.");
  m.def(
      "read_mesh",
      [](const py::object& path, double scale) {
        const std::string p = fspath(path);
        py::gil_scoped_release nogil;
        return io::read_mesh(p, scale);
      },
      py::arg("path"), py::arg("scale") = 1.0,
      "Reads a .ply or .obj triangle mesh; vertices are multiplied by `scale` (0.001 for millimetre files).");
  m.def(
      "write_mesh",
      [](const py::object& path, const io::Mesh& mesh, bool binary) {
        const std::string p = fspath(path);
        py::gil_scoped_release nogil;
        io::write_mesh(p, mesh, binary);
      },
      py::arg("path"), py::arg("mesh"), py::arg("binary") = true, "Writes a mesh to .ply or .obj, by extension.");
  m.def(
      "sample_surface",
      [](const io::Mesh& mesh, int n, std::uint32_t seed, bool return_normals) -> py::object {
        Cloud normals;
        Cloud points;
        {
          py::gil_scoped_release nogil;
          points = io::sample_surface(mesh, n, seed, return_normals ? &normals : nullptr);
        }
        if (return_normals) return py::make_tuple(points, normals);
        return py::cast(points);
      },
      py::arg("mesh"), py::arg("n"), py::arg("seed") = 0, py::arg("return_normals") = false,
      R"doc(n points uniformly over the mesh surface (area-weighted), deterministic for a seed.

Returns (n, 3) points, or (points, normals) with return_normals=True.)doc");
}

}  // namespace

void bind_io(py::module_& root) {
  py::module_ m = root.def_submodule("io", "Point cloud (PCD, PLY) and mesh (PLY, OBJ) files.");
  bind_data_types(m);
  bind_readers(m);
  bind_writers_and_meshes(m);
}

}  // namespace graspxfer::bindings
