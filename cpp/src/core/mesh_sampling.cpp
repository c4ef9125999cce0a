#include "graspxfer/core/io.hpp"

#include "core/io/io_detail.hpp"

#include <algorithm>
#include <cmath>
#include <random>

namespace graspxfer {
namespace io {
namespace {

// Uniform double in [0, 1) with 53 random bits, the same on every standard library.
double uniform01(std::mt19937& rng) {
  const std::uint64_t a = rng() >> 5, b = rng() >> 6;
  return (static_cast<double>(a) * 67108864.0 + static_cast<double>(b)) * (1.0 / 9007199254740992.0);
}

}  // namespace

using detail::check_mesh;

Cloud sample_surface(const Mesh& mesh, int n, std::uint32_t seed, Cloud* normals) {
  if (n < 0) throw std::invalid_argument("n: must be non-negative, got " + std::to_string(n));
  check_mesh(mesh, "mesh");
  const Eigen::Index nt = mesh.triangles.rows();
  std::vector<double> cumulative(static_cast<std::size_t>(nt));
  Cloud face_normal(nt, 3);
  double total = 0.0;
  for (Eigen::Index i = 0; i < nt; ++i) {
    const Eigen::Vector3d a = mesh.vertices.row(mesh.triangles(i, 0)), b = mesh.vertices.row(mesh.triangles(i, 1)),
                          c = mesh.vertices.row(mesh.triangles(i, 2));
    const Eigen::Vector3d cr = (b - a).cross(c - a);
    const double area = 0.5 * cr.norm();
    total += area;
    cumulative[static_cast<std::size_t>(i)] = total;
    face_normal.row(i) = area > 0 ? Eigen::RowVector3d((cr / (2.0 * area)).transpose()) : Eigen::RowVector3d::Zero();
  }
  if (!(total > 0.0)) throw std::invalid_argument("mesh: has no triangle of positive area to sample");
  std::mt19937 rng(seed);
  Cloud out(n, 3);
  if (normals) normals->resize(n, 3);
  for (int k = 0; k < n; ++k) {
    const double pick = uniform01(rng) * total;
    auto it = std::upper_bound(cumulative.begin(), cumulative.end(), pick);
    if (it == cumulative.end()) --it;
    const Eigen::Index i = it - cumulative.begin();
    const double r1 = std::sqrt(uniform01(rng)), r2 = uniform01(rng);
    const Eigen::RowVector3d a = mesh.vertices.row(mesh.triangles(i, 0)), b = mesh.vertices.row(mesh.triangles(i, 1)),
                             c = mesh.vertices.row(mesh.triangles(i, 2));
    out.row(k) = (1.0 - r1) * a + r1 * (1.0 - r2) * b + r1 * r2 * c;
    if (normals) normals->row(k) = face_normal.row(i);
  }
  return out;
}

}  // namespace io
}  // namespace graspxfer
