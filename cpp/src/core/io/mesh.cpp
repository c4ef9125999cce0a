#include "core/io/io_detail.hpp"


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
}  // namespace io
}  // namespace graspxfer
