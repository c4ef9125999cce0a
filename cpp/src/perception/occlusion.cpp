// Colour in the segmentation after LCCP: segments of two colours whose colour boundary is a crease
// or a step split (SegmentationConfig::split_colours), and the pieces of one object seen around an
// occluder join (SegmentationConfig::join_occluded).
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
      std::int64_t u = 0, v = 0;
      double r = 0.0;
      if (!locate(p, u, v, r)) continue;
      const std::uint64_t key = pack(u, v);
      const auto it = nearest_.find(key);
      if (it == nearest_.end() || r < it->second) nearest_[key] = r;
    }
  }

  // The nearest range seen in the 3 x 3 cells around the ray through p (infinity: no return there),
  // and p's own range in *range.
  double nearest_around(const Eigen::Vector3d& p, double* range) const {
    std::int64_t u = 0, v = 0;
    double best = std::numeric_limits<double>::infinity();
    if (!locate(p, u, v, *range)) return best;
    for (std::int64_t du = -1; du <= 1; ++du)
      for (std::int64_t dv = -1; dv <= 1; ++dv) {
        const auto it = nearest_.find(pack(u + du, v + dv));
        if (it != nearest_.end()) best = std::min(best, it->second);
      }
    return best;
  }

 private:
  // Two signed cell coordinates in one key, without shifting a negative value.
  static std::uint64_t pack(std::int64_t u, std::int64_t v) {
    return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(u)) << 32) | static_cast<std::uint32_t>(v);
  }
  bool locate(const Eigen::Vector3d& p, std::int64_t& iu, std::int64_t& iv, double& range) const {
    if (!(cell_ > 0.0)) return false;
    const Eigen::Vector3d d = p - eye_;
    range = d.norm();
    const double w = d.dot(axis_);
    if (!(w > 0.1 * range)) return false;  // behind or beside the camera: not in its image
    const double u = std::floor(d.dot(e1_) / w / cell_), v = std::floor(d.dot(e2_) / w / cell_);
    if (!(std::abs(u) < 1e9 && std::abs(v) < 1e9)) return false;
    iu = static_cast<std::int64_t>(u);
    iv = static_cast<std::int64_t>(v);
    return true;
  }

  Eigen::Vector3d eye_, axis_ = Eigen::Vector3d::UnitZ(), e1_ = Eigen::Vector3d::UnitX(),
                        e2_ = Eigen::Vector3d::UnitY();
  double cell_ = 0.0;
  std::unordered_map<std::uint64_t, double> nearest_;
};

// Chromaticity of a colour; NaN for black.
Eigen::Vector3d chromaticity(const Colors& colors, Eigen::Index row) {
  const Eigen::Vector3d c = colors.row(row).transpose().cast<double>();
  const double total = c.sum();
  return total > 0.0 ? Eigen::Vector3d(c / total) : Eigen::Vector3d::Constant(std::nan(""));
}

// Per segment the median distance of its points' chromaticities from its mean `chroma` (NaN where
// that is NaN: too dark).
std::vector<double> colour_deviation(const std::vector<int>& labels, const Colors& colors,
                                     const std::vector<Eigen::Vector3d>& chroma) {
  std::vector<std::vector<double>> d(chroma.size());
  for (std::size_t i = 0; i < labels.size(); ++i) {
    const int a = labels[i];
    if (a < 0 || !chroma[static_cast<std::size_t>(a)].allFinite()) continue;
    const Eigen::Vector3d c = chromaticity(colors, static_cast<Eigen::Index>(i));
    if (c.allFinite()) d[static_cast<std::size_t>(a)].push_back((c - chroma[static_cast<std::size_t>(a)]).norm());
  }
  std::vector<double> out(chroma.size(), std::nan(""));
  for (std::size_t a = 0; a < d.size(); ++a) {
    if (d[a].empty()) continue;
    std::nth_element(d[a].begin(), d[a].begin() + static_cast<std::ptrdiff_t>(d[a].size() / 2), d[a].end());
    out[a] = d[a][d[a].size() / 2];
  }
  return out;
}

// Two colours in `c` (chromaticities; NaN = black): 2-means from the one farthest from `mean` and the
// one farthest from that; in_b says which points take the second. Returns the distance between the
// two means.
double two_colours(const std::vector<Eigen::Vector3d>& c, const Eigen::Vector3d& mean, std::vector<char>& in_b) {
  const auto farthest = [&](const Eigen::Vector3d& from) {
    std::size_t best = 0;
    double d = -1.0;
    for (std::size_t r = 0; r < c.size(); ++r)
      if (c[r].allFinite() && (c[r] - from).norm() > d) {
        d = (c[r] - from).norm();
        best = r;
      }
    return c[best];
  };
  Eigen::Vector3d ca = farthest(mean);
  Eigen::Vector3d cb = farthest(ca);
  in_b.assign(c.size(), 0);
  for (int it = 0; it < 10; ++it) {
    Eigen::Vector3d sa = Eigen::Vector3d::Zero(), sb = Eigen::Vector3d::Zero();
    int na = 0, nb = 0;
    for (std::size_t r = 0; r < c.size(); ++r) {
      if (!c[r].allFinite()) continue;  // black: stays with the first colour
      in_b[r] = (c[r] - cb).norm() < (c[r] - ca).norm();
      if (in_b[r]) {
        sb += c[r];
        ++nb;
      } else {
        sa += c[r];
        ++na;
      }
    }
    if (na == 0 || nb == 0) return 0.0;
    ca = sa / na;
    cb = sb / nb;
  }
  return (ca - cb).norm();
}

// The inputs of the steps checked (labels and colours one per point); labels of non-finite points
// set to -1. Returns the number of labels (the largest + 1).
int checked_segments(const CloudRef& points, std::vector<int>& labels, const Colors* colors) {
  check_cloud_in_range(points, "points");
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
  return k;
}

}  // namespace

int split_colours(const CloudRef& points, std::vector<int>& labels, const SegmentationConfig& config,
                  const Colors* colors) {
  const int k = checked_segments(points, labels, colors);
  if (k < 1 || !colors || !(config.seam_color_distance > 0.0) || !(config.crease_angle > 0.0))
    return internal::compact_labels(labels);
  const std::vector<Eigen::Vector3d> chroma = internal::segment_chromaticity(labels, *colors, k);
  const std::vector<double> deviation = colour_deviation(labels, *colors, chroma);
  const Cloud P = points;
  Cloud N;  // crease normals, computed once some segment is of two colours
  std::unique_ptr<pcl::KdTreeFLANN<pcl::PointXYZ>> tree;
  internal::XYZ::Ptr cloud;
  std::vector<std::vector<int>> members(static_cast<std::size_t>(k));
  for (std::size_t i = 0; i < labels.size(); ++i)
    if (labels[i] >= 0) members[static_cast<std::size_t>(labels[i])].push_back(static_cast<int>(i));
  const double sin_crease = std::sin(config.crease_angle), cos_crease = std::cos(config.crease_angle);
  int next = k;
  for (int a = 0; a < k; ++a) {
    const auto ua = static_cast<std::size_t>(a);
    const std::vector<int>& m = members[ua];
    if (static_cast<int>(m.size()) < 2 * config.min_cluster_points || !(deviation[ua] > config.color_uniformity))
      continue;
    std::vector<Eigen::Vector3d> c(m.size());
    for (std::size_t r = 0; r < m.size(); ++r) c[r] = chromaticity(*colors, m[r]);
    std::vector<char> in_b;
    if (!(two_colours(c, chroma[ua], in_b) > config.seam_color_distance)) continue;
    int nb = 0;
    for (const char b : in_b) nb += b;
    const int na = static_cast<int>(m.size()) - nb;
    if (na < config.min_cluster_points || nb < config.min_cluster_points) continue;
    // The colour boundary must be a crease or a step too (touching objects), not a print on one
    // smooth surface: of the point pairs within cluster_eps across it, at least crease_fraction
    // leave both points' tangent planes by more than crease_angle or meet in a sharp concave crease.
    if (!tree) {
      N = internal::crease_normals(P, config);
      cloud = internal::to_pcl(P);
      tree = std::make_unique<pcl::KdTreeFLANN<pcl::PointXYZ>>(false);
      tree->setInputCloud(cloud);
    }
    std::vector<int> part(labels.size(), -1);  // 0 / 1 within this segment
    for (std::size_t r = 0; r < m.size(); ++r) part[static_cast<std::size_t>(m[r])] = in_b[r];
    long pairs = 0, sharp = 0;
    pcl::Indices nbr;
    std::vector<float> d2;
    for (std::size_t r = 0; r < m.size(); ++r) {
      if (in_b[r]) continue;
      tree->radiusSearch((*cloud)[static_cast<std::size_t>(m[r])], config.cluster_eps, nbr, d2);
      const Eigen::RowVector3d np = N.row(m[r]), xp = P.row(m[r]);
      for (const auto q : nbr) {
        if (part[static_cast<std::size_t>(q)] != 1) continue;
        ++pairs;
        const Eigen::RowVector3d nq = N.row(q), d = P.row(q) - xp;
        if (np.squaredNorm() == 0 || nq.squaredNorm() == 0 || d.squaredNorm() == 0) continue;
        const Eigen::RowVector3d u = d.normalized();
        const bool step = std::abs(np.dot(u)) > sin_crease && std::abs(nq.dot(u)) > sin_crease;
        const bool crease = (np - nq).dot(-d) < 0 && np.dot(nq) < cos_crease;
        if (step || crease) ++sharp;
      }
    }
    if (pairs == 0 || static_cast<double>(sharp) < config.crease_fraction * static_cast<double>(pairs)) continue;
    for (std::size_t r = 0; r < m.size(); ++r)
      if (in_b[r]) labels[static_cast<std::size_t>(m[r])] = next;
    ++next;
  }
  return internal::compact_labels(labels);
}

int join_occluded(const CloudRef& points, std::vector<int>& labels, const CloudRef& scene,
                  const SegmentationConfig& config, const Colors* colors) {
  check_cloud_in_range(scene, "scene");
  const int k = checked_segments(points, labels, colors);
  // Without colours there is no evidence that two pieces apart are one object.
  if (k < 2 || !colors || !(config.occluded_gap > 0.0)) return internal::compact_labels(labels);
  std::vector<Eigen::Vector3d> chroma = internal::segment_chromaticity(labels, *colors, k);
  // A piece of many colours (two objects LCCP did not part, a printed box) has no one colour to
  // match: its mean could be anyone's. Such pieces (color_uniformity) take no part.
  {
    const std::vector<double> deviation = colour_deviation(labels, *colors, chroma);
    for (int a = 0; a < k; ++a)
      if (!(deviation[static_cast<std::size_t>(a)] <= config.color_uniformity))
        chroma[static_cast<std::size_t>(a)].setConstant(std::nan(""));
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
