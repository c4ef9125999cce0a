#pragma once
// Private: points indexed by their direction from a viewpoint, to find what lies on a ray.
#include "core/detail/point_search.hpp"

#include <graspxfer/core/types.hpp>

#include <cmath>
#include <memory>

namespace graspxfer {
namespace detail {

struct RayIndex {
  RayIndex(const CloudRef& points, const Eigen::Vector3d& viewpoint);
  RayIndex(const RayIndex&) = delete;  // the tree refers to `directions`
  RayIndex& operator=(const RayIndex&) = delete;
  // The smallest range of the indexed points (other than row `skip`) whose direction lies within
  // `angle` of p's; infinity when none does.
  double nearest_range(const Eigen::Vector3d& p, double angle, Eigen::Index skip = -1) const;
  // Calls f(j) for every indexed point whose direction lies within `angle` of p's.
  template <class F>
  void for_each_on_ray(const Eigen::Vector3d& p, double angle, F&& f) const {
    const Eigen::Vector3d d = p - origin;
    const double r = d.norm();
    if (!(r > 0.0)) return;
    const double chord = 2.0 * std::sin(0.5 * angle);
    tree->for_each_within(d.transpose() / r, chord * chord, f);
  }
  double median_range() const;

  Eigen::Vector3d origin;
  Cloud directions;        // unit vectors from the viewpoint
  Eigen::VectorXd ranges;  // distances from the viewpoint
  std::unique_ptr<KdTree> tree;
};

// Mean nearest-neighbour spacing of a cloud.
double mean_spacing(const CloudRef& points);

}  // namespace detail
}  // namespace graspxfer
