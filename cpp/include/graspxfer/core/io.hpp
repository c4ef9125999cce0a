#pragma once
/// Point cloud and mesh files: PCD (ascii, binary, binary_compressed) and PLY (ascii, binary) through
/// PCL's readers and writers, OBJ meshes, and area-weighted surface sampling.
///
/// Every reader checks the file's header and body size itself before PCL sees it, so a malformed,
/// truncated or lying file raises graspxfer::IOError("<path>: <what is wrong>") instead of crashing
/// or printing. PCL's console output is switched off by this library.

#include <graspxfer/core/types.hpp>

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace graspxfer {
namespace io {

using graspxfer::Colors;
/// Triangles as rows of three vertex indices.
using Triangles = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;

/// Everything a cloud file holds that graspxfer uses.
struct CloudData {
  Cloud points;                       ///< (N, 3) metres (file units); NaN rows only with keep_invalid
  Cloud normals;                      ///< (N, 3), or 0 rows when the file has no normal_x/y/z
  Colors colors;                      ///< (N, 3), or 0 rows when the file has no rgb/rgba/red-green-blue
  std::vector<std::uint32_t> labels;  ///< one per point when the file has the label field, else empty
  int width = 0;                      ///< points per row in the file (organised clouds: image width)
  int height = 1;                     ///< rows in the file (1 = unorganised)
  std::vector<int> indices;           ///< for each row of `points`, its index in the file (row-major pixel)
  Eigen::Isometry3d sensor_pose = Eigen::Isometry3d::Identity();  ///< PCD VIEWPOINT (identity for PLY)

  /// True when the file is an image-shaped (width x height, height > 1) cloud.
  bool organized() const { return height > 1; }
};

/// A triangle mesh.
struct Mesh {
  Cloud vertices;       ///< (V, 3)
  Triangles triangles;  ///< (F, 3) zero-based vertex indices
};

/// The finite xyz points of a .pcd or .ply file (points with a non-finite coordinate are dropped).
Cloud read_cloud(const std::string& path);

/// Points, normals, colours and labels of a .pcd or .ply file. Without keep_invalid, points with a
/// non-finite coordinate are dropped and `indices` says where each kept point was in the file; with
/// it every point is kept (an organised cloud stays width x height rows). `label_field` names the
/// per-point label field ("label" in PCL's types and the mOSD scenes).
CloudData read_cloud_data(const std::string& path, bool keep_invalid = false, const std::string& label_field = "label");

/// Writes points (and normals when given, same row count) to .pcd or .ply, chosen by extension.
/// Coordinates are stored as float32. `binary` picks binary over ascii; `compressed` picks PCD's
/// binary_compressed (ignored for PLY).
void write_cloud(const std::string& path, const CloudRef& points, const Cloud* normals = nullptr, bool binary = true,
                 bool compressed = false);

/// Writes a CloudData: points (NaN rows allowed), normals, colours, labels (as field "label"), the
/// width x height organisation (when width * height equals the row count) and the PCD viewpoint.
void write_cloud_data(const std::string& path, const CloudData& data, bool binary = true, bool compressed = false);

/// Reads a .ply, .obj or .stl (binary or ASCII) triangle mesh; vertices are multiplied by `scale` (e.g. 0.001 for mm
/// files). Polygons with more than three corners are split into a triangle fan.
Mesh read_mesh(const std::string& path, double scale = 1.0);

/// A binary or ASCII STL mesh from its bytes (`name` in errors). Corners with equal coordinates
/// become one vertex.
Mesh parse_stl(std::string_view bytes, const std::string& name = "<stl>");

/// Writes a mesh to .ply (binary or ascii) or .obj, chosen by extension.
void write_mesh(const std::string& path, const Mesh& mesh, bool binary = true);

/// Writes `bytes` as the whole content of `path`, as every writer here does: through a temporary
/// beside it (created exclusively, no link followed), every write checked, fsync, rename over
/// `path`. On failure `path` keeps what it held and IOError says why (errno's text). A `path` that
/// is a symbolic link is refused, not written through.
void write_file_atomically(const std::string& path, std::string_view bytes);

/// `n` points drawn uniformly over the mesh surface (triangles picked with probability proportional
/// to their area), deterministic for a given seed. When `normals` is given it receives each point's
/// triangle normal (right-hand rule over the triangle's corner order).
Cloud sample_surface(const Mesh& mesh, int n, std::uint32_t seed = 0, Cloud* normals = nullptr);

/// The mesh with every vertex mapped by `T` (same triangles).
Mesh transformed(const Mesh& mesh, const Eigen::Isometry3d& T);

/// (F, 3) unit normals of the triangles by the right-hand rule over their corner order (outward for a
/// mesh wound counter-clockwise seen from outside); zero rows for triangles of zero area.
Cloud face_normals(const Mesh& mesh);

/// (F,) triangle areas, m^2.
Eigen::VectorXd face_areas(const Mesh& mesh);

/// The signed volume enclosed by the triangles, m^3 (positive for outward winding; meaningful for a
/// closed mesh), summed about the vertices' centroid.
double signed_volume(const Mesh& mesh);

}  // namespace io
}  // namespace graspxfer
