// The shortlist descriptor (shortlist.hpp).
#include "recognition/shortlist.hpp"

#include "core/detail/point_search.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

namespace graspxfer {
namespace recognition_detail {
namespace {

// The shortlist descriptor: what a cloud looks like as a whole, free of pose, cheap to compare.
// Chosen by measurement (a catalogue of 102 templates, the 6 demo categories with 16 generated
// instances each, against 480 demo objects of seeds 0-3, full and one-view clouds; the measure:
// how far down the descriptor's ranking the first template of the object's own category comes):
//  - extents: the principal spreads s1 >= s2 >= s3 of the cloud as s2 / s1, s3 / s1. Alone: the
//    own category within the 8 nearest templates for 99.6 % of full and 98.8 % of one-view clouds.
//  - d2: the shape distribution D2 (Osada et al. 2002), quantiles of the distances between the
//    points of a 64-point farthest-point subsample, divided by their mean (scale-free).
//  - form extents: the extents of the canonical form (canonical_form.hpp), which bending and
//    articulation do not change: the one term that tells an arm at an odd joint angle from a
//    humanoid figure (the misses of the other terms were such arms).
//  - size: |log| of the ratio of the diameters, weighted 0.1 (instances differ in size).
// The local shape signature (shape_signature.hpp) ranks full clouds best of all (99.6 % within 8)
// but fails on one-view clouds (68 %: one side of a surface looks like a plate), so it is not used.
// All four with these weights: the own category within the 8 nearest for every full and every
// one-view cloud of the measurement (with 6 nearest: 100 % and 99.6 %).
constexpr int kD2Points = 64;
constexpr double kSizeWeight = 0.1;

Eigen::Vector2d extent_ratios(const CloudRef& p) {
  const Eigen::Vector3d s = detail::principal_axes(p).variances.cwiseMax(0.0).cwiseSqrt();  // ascending
  if (!(s[2] > 0.0)) return Eigen::Vector2d::Zero();
  return Eigen::Vector2d(s[1] / s[2], s[0] / s[2]);
}

}  // namespace

ShortlistDescriptor shortlist_descriptor(const CloudRef& cloud, const CloudRef& form, double diameter) {
  ShortlistDescriptor d;
  d.extents = extent_ratios(cloud);
  d.form_extents = extent_ratios(form);
  d.log_diameter = std::log(std::max(diameter, 1e-12));
  const Cloud P = detail::farthest_point_subsample(cloud, kD2Points);
  std::vector<double> dist;
  dist.reserve(static_cast<std::size_t>(P.rows() * (P.rows() - 1) / 2));
  for (Eigen::Index i = 0; i < P.rows(); ++i)
    for (Eigen::Index j = i + 1; j < P.rows(); ++j) dist.push_back((P.row(i) - P.row(j)).norm());
  if (dist.empty()) return d;
  const double mean = std::accumulate(dist.begin(), dist.end(), 0.0) / static_cast<double>(dist.size());
  if (!(mean > 0.0)) return d;
  std::sort(dist.begin(), dist.end());
  for (int l = 0; l < kD2Levels; ++l) {
    const double pos = (l + 0.5) / kD2Levels * static_cast<double>(dist.size() - 1);
    const auto i = static_cast<std::size_t>(pos);
    const double f = pos - static_cast<double>(i);
    const double v = i + 1 < dist.size() ? dist[i] + f * (dist[i + 1] - dist[i]) : dist.back();
    d.d2[l] = v / mean;
  }
  return d;
}

double descriptor_distance(const ShortlistDescriptor& a, const ShortlistDescriptor& b) {
  return (a.extents - b.extents).cwiseAbs().sum() + (a.form_extents - b.form_extents).cwiseAbs().sum() +
         (a.d2 - b.d2).cwiseAbs().mean() + kSizeWeight * std::abs(a.log_diameter - b.log_diameter);
}

}  // namespace recognition_detail
}  // namespace graspxfer
