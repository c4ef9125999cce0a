#pragma once
// Private: the one bridge between graspxfer's Eigen clouds and PCL. Only the layers that link PCL
// include it (core's io, perception, recognition's templates, grasping's quality).

#include "graspxfer/core/types.hpp"

#include <pcl/console/print.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cstddef>
#include <cstdint>
#include <mutex>
#include <vector>

namespace graspxfer {
namespace detail {

// PCL prints its own diagnostics to stderr; ours go into the exception instead.
inline void quiet_pcl() {
  static std::once_flag once;
  std::call_once(once, [] { pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS); });
}

// Rows `rows` of `points` (all rows when rows is null) as a PCL cloud of floats.
inline pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl(const CloudRef& points, const std::vector<int>* rows = nullptr) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr c(new pcl::PointCloud<pcl::PointXYZ>);
  const std::size_t n = rows ? rows->size() : static_cast<std::size_t>(points.rows());
  c->resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const Eigen::Index i = rows ? (*rows)[k] : static_cast<Eigen::Index>(k);
    (*c)[k].x = static_cast<float>(points(i, 0));
    (*c)[k].y = static_cast<float>(points(i, 1));
    (*c)[k].z = static_cast<float>(points(i, 2));
  }
  c->width = static_cast<std::uint32_t>(n);
  c->height = 1;
  c->is_dense = true;
  return c;
}

}  // namespace detail
}  // namespace graspxfer
