#include "core/io/io_detail.hpp"

#include <cmath>

namespace graspxfer {
namespace io {
namespace detail {

void check_mesh(const Mesh& mesh, const char* name) {
  const Eigen::Index nv = mesh.vertices.rows();
  for (Eigen::Index i = 0; i < mesh.triangles.rows(); ++i)
    for (int k = 0; k < 3; ++k)
      if (mesh.triangles(i, k) < 0 || mesh.triangles(i, k) >= nv)
        throw std::invalid_argument(std::string(name) + ": triangle " + std::to_string(i) + " refers to vertex " +
                                    std::to_string(mesh.triangles(i, k)) + " of " + std::to_string(nv));
  check_cloud(mesh.vertices, name, 0);
}

}  // namespace detail

namespace {

// The triangle's edge cross product (b - a) x (c - a), written out so that every product and
// difference is rounded as numpy's np.cross rounds it (the simulator's meshes were built that way).
Eigen::Vector3d edge_cross(const Mesh& mesh, Eigen::Index i) {
  const auto a = mesh.vertices.row(mesh.triangles(i, 0)), b = mesh.vertices.row(mesh.triangles(i, 1)),
             c = mesh.vertices.row(mesh.triangles(i, 2));
  const double ux = b(0) - a(0), uy = b(1) - a(1), uz = b(2) - a(2);
  const double vx = c(0) - a(0), vy = c(1) - a(1), vz = c(2) - a(2);
  return {uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx};
}

double length(const Eigen::Vector3d& v) { return std::sqrt(v(0) * v(0) + v(1) * v(1) + v(2) * v(2)); }

}  // namespace

Mesh transformed(const Mesh& mesh, const Eigen::Isometry3d& T) {
  Mesh out;
  out.vertices = (mesh.vertices * T.linear().transpose()).rowwise() + T.translation().transpose();
  out.triangles = mesh.triangles;
  return out;
}

Cloud face_normals(const Mesh& mesh) {
  detail::check_mesh(mesh, "mesh");
  Cloud out(mesh.triangles.rows(), 3);
  for (Eigen::Index i = 0; i < mesh.triangles.rows(); ++i) {
    const Eigen::Vector3d cr = edge_cross(mesh, i);
    const double n = length(cr);
    out.row(i) = n > 0 ? Eigen::RowVector3d(cr(0) / n, cr(1) / n, cr(2) / n) : Eigen::RowVector3d::Zero();
  }
  return out;
}

Eigen::VectorXd face_areas(const Mesh& mesh) {
  detail::check_mesh(mesh, "mesh");
  Eigen::VectorXd out(mesh.triangles.rows());
  for (Eigen::Index i = 0; i < mesh.triangles.rows(); ++i) out(i) = 0.5 * length(edge_cross(mesh, i));
  return out;
}

double signed_volume(const Mesh& mesh) {
  detail::check_mesh(mesh, "mesh");
  if (mesh.triangles.rows() == 0) return 0.0;
  const Eigen::RowVector3d centre = mesh.vertices.colwise().mean();
  double six_v = 0.0;
  for (Eigen::Index i = 0; i < mesh.triangles.rows(); ++i) {
    const Eigen::Vector3d a = (mesh.vertices.row(mesh.triangles(i, 0)) - centre).transpose(),
                          b = (mesh.vertices.row(mesh.triangles(i, 1)) - centre).transpose(),
                          c = (mesh.vertices.row(mesh.triangles(i, 2)) - centre).transpose();
    six_v += a.dot(b.cross(c));
  }
  return six_v / 6.0;
}
}  // namespace io
}  // namespace graspxfer
