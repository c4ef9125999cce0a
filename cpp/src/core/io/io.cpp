#include "graspxfer/core/io.hpp"

#include "core/detail/pcl_bridge.hpp"
#include "core/io/io_detail.hpp"

#include <pcl/PolygonMesh.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>

#include <cmath>
#include <fstream>
#include <sstream>

namespace graspxfer {
namespace io {

using ::graspxfer::detail::quiet_pcl;

using namespace detail;

// ------------------------------------------------------------------ public API

CloudData read_cloud_data(const std::string& path, bool keep_invalid, const std::string& label_field) {
  quiet_pcl();
  const std::string ext = extension(path);
  if (ext != ".pcd" && ext != ".ply") fail(path, "unknown extension '" + ext + "' (expected .pcd or .ply)");
  const std::string s = read_all(path);
  pcl::PCLPointCloud2 blob;
  Eigen::Vector4f origin = Eigen::Vector4f::Zero();
  Eigen::Quaternionf orientation = Eigen::Quaternionf::Identity();
  int version = 0, rc = 0;
  if (ext == ".pcd") {
    const PcdHeader h = check_pcd(path, s);
    if (h.points == 0) {
      CloudData d;
      d.width = static_cast<int>(h.width);
      d.height = static_cast<int>(h.height);
      return d;
    }
    try {
      const PrivateCopy copy(path, s);
      pcl::PCDReader r;
      rc = r.read(copy.path(), blob, origin, orientation, version);
    } catch (const std::exception& e) {
      fail(path, std::string("PCL could not read the body: ") + e.what());
    }
  } else {
    const PlyHeader h = check_ply(path, s);
    const PlyElement* v = h.find("vertex");
    if (!v) fail(path, "PLY file has no vertex element");
    for (const char* a : {"x", "y", "z"}) {
      const PlyProperty* p = v->find(a);
      if (!p || p->list) fail(path, std::string("PLY vertex element has no scalar '") + a + "' property");
    }
    if (v->count == 0) return CloudData{};
    try {
      const PrivateCopy copy(path, s);
      pcl::PLYReader r;
      rc = r.read(copy.path(), blob, origin, orientation, version);
    } catch (const std::exception& e) {
      fail(path, std::string("PCL could not read the body: ") + e.what());
    }
    origin.setZero();
    orientation.setIdentity();
  }
  if (rc < 0) fail(path, "PCL could not parse the body (corrupt data)");
  CloudData d = from_blob(path, blob, keep_invalid, label_field);
  if (origin.allFinite() && orientation.coeffs().allFinite() && orientation.norm() > 0.5) {
    d.sensor_pose.linear() = orientation.normalized().toRotationMatrix().cast<double>();
    d.sensor_pose.translation() = origin.head<3>().cast<double>();
  }
  return d;
}

Cloud read_cloud(const std::string& path) { return read_cloud_data(path, false, "").points; }

void write_cloud_data(const std::string& path, const CloudData& data, bool binary, bool compressed) {
  write_blob(path, to_blob(data), data.sensor_pose, binary, compressed);
}

void write_cloud(const std::string& path, const CloudRef& points, const Cloud* normals, bool binary, bool compressed) {
  CloudData d;
  d.points = points;
  if (normals) {
    if (normals->rows() != points.rows())
      throw std::invalid_argument("normals: expected " + std::to_string(points.rows()) + " rows, got " +
                                  std::to_string(normals->rows()));
    d.normals = *normals;
  }
  d.width = static_cast<int>(points.rows());
  write_cloud_data(path, d, binary, compressed);
}

Mesh read_mesh(const std::string& path, double scale) {
  quiet_pcl();
  if (!(scale > 0.0) || !std::isfinite(scale))
    throw std::invalid_argument("scale: must be positive and finite, got " + std::to_string(scale));
  const std::string ext = extension(path);
  if (ext != ".ply" && ext != ".obj" && ext != ".stl")
    fail(path, "unknown mesh extension '" + ext + "' (expected .ply, .obj or .stl)");
  const std::string s = read_all(path);
  Mesh m;
  if (ext == ".stl") {
    m = parse_stl(s, path);
  } else if (ext == ".obj") {
    m = read_obj(path, s);
  } else {
    const PlyHeader h = check_ply(path, s);
    const PlyElement* v = h.find("vertex");
    if (!v || v->count == 0) fail(path, "PLY mesh has no vertices");
    for (const char* a : {"x", "y", "z"}) {
      const PlyProperty* p = v->find(a);
      if (!p || p->list) fail(path, std::string("PLY vertex element has no scalar '") + a + "' property");
    }
    if (const PlyElement* f = h.find("face")) {
      const PlyProperty* idx = f->find("vertex_indices");
      if (!idx) idx = f->find("vertex_index");
      if (!idx || !idx->list || idx->is_float) fail(path, "PLY face element has no integer vertex_indices list");
    }
    pcl::PolygonMesh pm;
    int rc = -1;
    try {
      const PrivateCopy copy(path, s);
      pcl::PLYReader r;
      rc = r.read(copy.path(), pm);
    } catch (const std::exception& e) {
      fail(path, std::string("PCL could not read the body: ") + e.what());
    }
    if (rc < 0) fail(path, "PCL could not parse the body (corrupt data)");
    m.vertices = from_blob(path, pm.cloud, true, "").points;
    std::size_t nt = 0;
    for (const auto& p : pm.polygons) {
      if (p.vertices.size() < 3) fail(path, "a face has fewer than 3 vertices");
      nt += p.vertices.size() - 2;
    }
    m.triangles.resize(static_cast<Eigen::Index>(nt), 3);
    Eigen::Index r = 0;
    for (std::size_t k = 0; k < pm.polygons.size(); ++k) {
      const auto& p = pm.polygons[k].vertices;
      for (const auto i : p)
        if (i < 0 || static_cast<std::size_t>(i) >= static_cast<std::size_t>(m.vertices.rows()))
          fail(path, "face " + std::to_string(k) + " refers to vertex " + std::to_string(i) + " of " +
                         std::to_string(m.vertices.rows()));
      for (std::size_t j = 1; j + 1 < p.size(); ++j, ++r)
        m.triangles.row(r) << static_cast<int>(p[0]), static_cast<int>(p[j]), static_cast<int>(p[j + 1]);
    }
  }
  if (!m.vertices.allFinite()) fail(path, "mesh has non-finite vertex coordinates");
  m.vertices *= scale;
  return m;
}

void write_mesh(const std::string& path, const Mesh& mesh, bool binary) {
  quiet_pcl();
  check_mesh(mesh, "mesh");
  const std::string ext = extension(path);
  if (ext != ".ply" && ext != ".obj") fail(path, "unknown mesh extension '" + ext + "' (expected .ply or .obj)");
  AtomicFile out(path);
  if (ext == ".obj") {
    std::ostringstream f;
    f.precision(17);
    f << "# written by graspxfer\n";
    for (Eigen::Index i = 0; i < mesh.vertices.rows(); ++i)
      f << "v " << mesh.vertices(i, 0) << ' ' << mesh.vertices(i, 1) << ' ' << mesh.vertices(i, 2) << '\n';
    for (Eigen::Index i = 0; i < mesh.triangles.rows(); ++i)
      f << "f " << mesh.triangles(i, 0) + 1 << ' ' << mesh.triangles(i, 1) + 1 << ' ' << mesh.triangles(i, 2) + 1
        << '\n';
    out.write(f.str());
    out.commit();
    return;
  }
  CloudData d;
  d.points = mesh.vertices;
  pcl::PolygonMesh pm;
  pm.cloud = to_blob(d);
  pm.polygons.resize(static_cast<std::size_t>(mesh.triangles.rows()));
  for (Eigen::Index i = 0; i < mesh.triangles.rows(); ++i)
    pm.polygons[static_cast<std::size_t>(i)].vertices = {static_cast<pcl::index_t>(mesh.triangles(i, 0)),
                                                         static_cast<pcl::index_t>(mesh.triangles(i, 1)),
                                                         static_cast<pcl::index_t>(mesh.triangles(i, 2))};
  int rc = -1;
  try {
    rc = binary ? pcl::io::savePLYFileBinary(out.temp_path(), pm) : pcl::io::savePLYFile(out.temp_path(), pm, 9);
  } catch (const std::exception& e) {
    fail(path, std::string("could not write: ") + e.what());
  }
  if (rc < 0) fail(path, "could not write the file");
  // PCL's PLY writer does not check its writes: what it wrote must read back whole.
  pcl::PolygonMesh back;
  int read = -1;
  try {
    read = pcl::PLYReader().read(out.temp_path(), back);
  } catch (const std::exception&) {
    read = -1;
  }
  if (read < 0 || back.polygons.size() != pm.polygons.size() ||
      back.cloud.width * back.cloud.height != pm.cloud.width * pm.cloud.height)
    fail(path, short_write_reason(path));
  out.commit();
}

}  // namespace io
}  // namespace graspxfer
