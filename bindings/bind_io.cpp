#include <graspxfer/io.hpp>

#include "common.hpp"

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

Cloud optional_cloud(const py::object& obj, const char* name) {
  if (obj.is_none()) return Cloud(0, 3);
  const CloudArray a = cloud_array(obj, name);
  return view(a);
}

io::Colors colors_of(const py::object& obj) {
  if (obj.is_none()) return io::Colors(0, 3);
  py::array arr = py::array::ensure(obj);
  if (!arr || arr.ndim() != 2 || arr.shape(1) != 3)
    throw std::invalid_argument("colors: expected an (N, 3) array of 0..255 values");
  auto a = py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>::ensure(arr);
  return Eigen::Map<const io::Colors>(a.data(), a.shape(0), 3);
}

io::Triangles triangles_of(const py::object& obj) {
  py::array arr = py::array::ensure(obj);
  if (!arr || arr.ndim() != 2 || arr.shape(1) != 3)
    throw std::invalid_argument("triangles: expected an (F, 3) integer array");
  auto a = py::array_t<int, py::array::c_style | py::array::forcecast>::ensure(arr);
  return Eigen::Map<const io::Triangles>(a.data(), a.shape(0), 3);
}

}  // namespace

void bind_io(py::module_& root) {
  py::module_ m = root.def_submodule("io", "Point cloud (PCD, PLY) and mesh (PLY, OBJ) files.");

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

  py::class_<io::Mesh>(m, "Mesh", "A triangle mesh: vertices (V, 3) and triangles (F, 3).")
      .def(py::init([](const py::object& vertices, const py::object& triangles) {
             io::Mesh mesh;
             const CloudArray v = cloud_array(vertices, "vertices");
             mesh.vertices = view(v);
             mesh.triangles = triangles_of(triangles);
             return mesh;
           }),
           py::arg("vertices"), py::arg("triangles"))
      .def_readonly("vertices", &io::Mesh::vertices, "(V, 3) float64.")
      .def_readonly("triangles", &io::Mesh::triangles, "(F, 3) int32, zero-based.")
      .def("__repr__", [](const io::Mesh& mesh) {
        return "<Mesh " + std::to_string(mesh.vertices.rows()) + " vertices, " + std::to_string(mesh.triangles.rows()) +
               " triangles>";
      });

  m.def(
      "read_cloud",
      [](const py::object& path) {
        const std::string p = fspath(path);
        py::gil_scoped_release nogil;
        return io::read_cloud(p);
      },
      py::arg("path"), R"doc(The finite xyz points of a .pcd or .ply file as an (N, 3) float64 array.

Raises graspxfer.IOError naming the file when it is missing, malformed or truncated.)doc");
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

}  // namespace graspxfer::bindings
