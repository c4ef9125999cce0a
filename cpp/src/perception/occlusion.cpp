// Pieces of one object seen around an occluder (SegmentationConfig::join_occluded).
#include "core/detail/point_search.hpp"
#include "perception/internal.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <numeric>
#include <string>
#include <unordered_map>
#include <vector>

namespace graspxfer {
namespace perception {
namespace {

// The scene as its camera saw it: the nearest range in each cell of a grid over the image plane
// (tangent-plane coordinates about the scene's mean viewing direction), cells of about one voxel
// at the scene's median range.
class RangeImage {
 public:
  RangeImage(const CloudRef& scene, const Eigen::Vector3d& eye, double voxel) : eye_(eye) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    std::vector<double> ranges;
    for (Eigen::Index i = 0; i < scene.rows(); ++i) {
      const Eigen::Vector3d d = scene.row(i).transpose() - eye;
      const double r = d.norm();
      if (!(r > 0.0) || !std::isfinite(r)) continue;
      mean += d / r;
      ranges.push_back(r);
    }
    if (ranges.empty() || !(mean.norm() > 0.0)) return;
    axis_ = mean.normalized();
    e1_ = axis_.unitOrthogonal();
    e2_ = axis_.cross(e1_);
    std::nth_element(ranges.begin(), ranges.begin() + static_cast<std::ptrdiff_t>(ranges.size() / 2), ranges.end());
    cell_ = voxel / ranges[ranges.size() / 2];
    for (Eigen::Index i = 0; i < scene.rows(); ++i) {
      const Eigen::Vector3d p = scene.row(i).transpose();
      std::int64_t key = 0;
      double r = 0.0;
      if (!locate(p, key, r)) continue;
      const auto it = nearest_.find(key);
      if (it == nearest_.end() || r < it->second) nearest_[key] = r;
    }
  }

  // The nearest range seen in the 3 x 3 cells around the ray through p (infinity: no return there),
  // and p's own range in *range.
  double nearest_around(const Eigen::Vector3d& p, double* range) const {
    std::int64_t key = 0;
    double best = std::numeric_limits<double>::infinity();
    if (!locate(p, key, *range)) return best;
    const std::int64_t u = key >> 32, v = static_cast<std::int32_t>(key & 0xffffffff);
    for (std::int64_t du = -1; du <= 1; ++du)
      for (std::int64_t dv = -1; dv <= 1; ++dv) {
        const auto it = nearest_.find(pack(u + du, v + dv));
        if (it != nearest_.end()) best = std::min(best, it->second);
      }
    return best;
  }

 private:
  static std::int64_t pack(std::int64_t u, std::int64_t v) {
    return (u << 32) | static_cast<std::int64_t>(static_cast<std::uint32_t>(static_cast<std::int32_t>(v)));
  }
  bool locate(const Eigen::Vector3d& p, std::int64_t& key, double& range) const {
    if (!(cell_ > 0.0)) return false;
    const Eigen::Vector3d d = p - eye_;
    range = d.norm();
    const double w = d.dot(axis_);
    if (!(w > 0.1 * range)) return false;  // behind or beside the camera: not in its image
    const double u = std::floor(d.dot(e1_) / w / cell_), v = std::floor(d.dot(e2_) / w / cell_);
    if (!(std::abs(u) < 1e9 && std::abs(v) < 1e9)) return false;
    key = pack(static_cast<std::int64_t>(u), static_cast<std::int64_t>(v));
    return true;
  }

  Eigen::Vector3d eye_, axis_ = Eigen::Vector3d::UnitZ(), e1_ = Eigen::Vector3d::UnitX(),
                        e2_ = Eigen::Vector3d::UnitY();
  double cell_ = 0.0;
  std::unordered_map<std::int64_t, double> nearest_;
};

}  // namespace

int join_occluded(const CloudRef& points, std::vector<int>& labels, const CloudRef& scene,
                  const SegmentationConfig& config, const Colors* colors) {
  check_cloud_in_range(points, "points");
  check_cloud_in_range(scene, "scene");
  if (labels.size() != static_cast<std::size_t>(points.rows()))
    throw std::invalid_argument("labels: expected one per point (" + std::to_string(points.rows()) + "), got " +
                                std::to_string(labels.size()));
  if (colors && colors->rows() != points.rows())
    throw std::invalid_argument("colors: expected one row per point (" + std::to_string(points.rows()) + "), got " +
                                std::to_string(colors->rows()));
  int k = 0;
  for (std::size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] >= 0 && !internal::finite_row(points, static_cast<Eigen::Index>(i))) labels[i] = -1;
    k = std::max(k, labels[i] + 1);
  }
  // Without colours there is no evidence that two pieces apart are one object.
  if (k < 2 || !colors || !(config.occluded_gap > 0.0)) return internal::compact_labels(labels);
  std::vector<Eigen::Vector3d> chroma = internal::segment_chromaticity(labels, *colors, k);
  // A piece of many colours (two objects LCCP did not part, a printed box) has no one colour to
  // match: its mean could be anyone's. Pieces whose points' chromaticities lie farther than twice
  // occluded_color_distance from their mean (the median over the piece) take no part.
  {
    std::vector<std::vector<double>> deviation(static_cast<std::size_t>(k));
    for (std::size_t i = 0; i < labels.size(); ++i) {
      const int a = labels[i];
      if (a < 0 || !chroma[static_cast<std::size_t>(a)].allFinite()) continue;
      const Eigen::Vector3d c = colors->row(static_cast<Eigen::Index>(i)).transpose().cast<double>();
      const double total = c.sum();
      if (total > 0.0)
        deviation[static_cast<std::size_t>(a)].push_back((c / total - chroma[static_cast<std::size_t>(a)]).norm());
    }
    for (int a = 0; a < k; ++a) {
      auto& d = deviation[static_cast<std::size_t>(a)];
      if (d.empty()) continue;
      std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
      if (d[d.size() / 2] > 2.0 * config.occluded_color_distance)
        chroma[static_cast<std::size_t>(a)].setConstant(std::nan(""));
    }
  }
  std::vector<Cloud> piece(static_cast<std::size_t>(k));
  {
    std::vector<std::vector<int>> members(static_cast<std::size_t>(k));
    for (std::size_t i = 0; i < labels.size(); ++i)
      if (labels[i] >= 0) members[static_cast<std::size_t>(labels[i])].push_back(static_cast<int>(i));
    for (int a = 0; a < k; ++a) {
      const auto& m = members[static_cast<std::size_t>(a)];
      Cloud& c = piece[static_cast<std::size_t>(a)];
      c.resize(static_cast<Eigen::Index>(m.size()), 3);
      for (std::size_t r = 0; r < m.size(); ++r) c.row(static_cast<Eigen::Index>(r)) = points.row(m[r]);
    }
  }
  std::vector<Eigen::Vector3d> lo(static_cast<std::size_t>(k)), hi(static_cast<std::size_t>(k));
  for (int a = 0; a < k; ++a) {
    const Cloud& c = piece[static_cast<std::size_t>(a)];
    if (c.rows() == 0) continue;
    lo[static_cast<std::size_t>(a)] = c.colwise().minCoeff().transpose();
    hi[static_cast<std::size_t>(a)] = c.colwise().maxCoeff().transpose();
  }
  const RangeImage image(scene, config.viewpoint,
                         config.voxel_size > 0 ? config.voxel_size : internal::kSupervoxelVoxel);
  std::vector<std::unique_ptr<detail::KdTree>> tree(static_cast<std::size_t>(k));
  std::vector<int> parent(static_cast<std::size_t>(k));
  std::iota(parent.begin(), parent.end(), 0);
  const auto find = [&](int a) {
    while (parent[static_cast<std::size_t>(a)] != a) a = parent[static_cast<std::size_t>(a)];
    return a;
  };
  const double gap = config.occluded_gap, margin = config.cluster_eps;
  constexpr int kSamples = 7;  // along the gap, its ends excluded
  for (int a = 0; a < k; ++a) {
    const auto ua = static_cast<std::size_t>(a);
    // Pieces too small to be kept as objects (min_cluster_points) are noise, not evidence.
    if (piece[ua].rows() < config.min_cluster_points || !chroma[ua].allFinite()) continue;
    for (int b = a + 1; b < k; ++b) {
      const auto ub = static_cast<std::size_t>(b);
      if (piece[ub].rows() < config.min_cluster_points || !chroma[ub].allFinite()) continue;
      if (!((chroma[ua] - chroma[ub]).norm() <= config.occluded_color_distance)) continue;
      const Eigen::Vector3d box_gap = (lo[ua] - hi[ub]).cwiseMax(lo[ub] - hi[ua]).cwiseMax(0.0);
      if (box_gap.norm() > gap) continue;
      // The nearest points of the two pieces (the smaller one queried against the larger).
      const bool a_small = piece[ua].rows() <= piece[ub].rows();
      const std::size_t small = a_small ? ua : ub, large = a_small ? ub : ua;
      if (!tree[large]) tree[large] = std::make_unique<detail::KdTree>(piece[large]);
      double best = std::numeric_limits<double>::infinity();
      Eigen::Vector3d pa = Eigen::Vector3d::Zero(), pb = Eigen::Vector3d::Zero();
      for (Eigen::Index r = 0; r < piece[small].rows(); ++r) {
        double d2 = 0.0;
        const Eigen::Index n = tree[large]->nearest_index(piece[small].row(r), &d2);
        if (n >= 0 && d2 < best) {
          best = d2;
          pa = piece[small].row(r).transpose();
          pb = piece[large].row(n).transpose();
        }
      }
      const double g = std::sqrt(best);
      // Pieces that touch are LCCP's and the seam joins' to decide; farther than the gap, apart.
      if (!(g > config.cluster_eps && g <= gap)) continue;
      int hidden = 0, seen_through = 0;
      for (int s = 1; s <= kSamples; ++s) {
        const Eigen::Vector3d x = pa + (static_cast<double>(s) / (kSamples + 1)) * (pb - pa);
        double range = 0.0;
        const double nearest = image.nearest_around(x, &range);
        if (!std::isfinite(nearest)) continue;  // no return there: no evidence either way
        if (nearest < range - margin)
          ++hidden;
        else if (nearest > range + margin)
          ++seen_through;
      }
      if (hidden == 0 || seen_through > 0) continue;
      const int ra = find(a), rb = find(b);
      if (ra != rb) parent[static_cast<std::size_t>(std::max(ra, rb))] = std::min(ra, rb);
    }
  }
  for (int& l : labels)
    if (l >= 0) l = find(l);
  return internal::compact_labels(labels);
}

}  // namespace perception
}  // namespace graspxfer
