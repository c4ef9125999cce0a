// The object's own cut of the scene for planning (PlannerConfig::local_cut).
//
// segment() decides everything on the whole scene: the support plane's RANSAC sample and its noise
// band, the outlier filter's statistics, the voxel lattice (anchored at the scene's corner) and the
// supervoxel seeds. Points added anywhere else (a box 30 cm away) therefore move an object's voxel
// centroids and its boundary, and with them its plan. Here the object is segmented again from the
// raw scene points inside a box about it alone: the box is the object's extent grown by a margin,
// rounded outwards to a fixed lattice in the scene frame, and re-derived from the new cut until it
// no longer changes. What lies outside that box cannot change the object's cloud, normals or
// support plane, so its plan is the same bit for bit.
#include "stages.hpp"

#include "graspxfer/perception/perception.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>

namespace graspxfer {
namespace detail {
namespace {

constexpr double kLattice = 0.02;       // m, the box corners lie on this lattice of the scene frame
constexpr double kMinMargin = 0.06;     // m, table kept around the object: enough for its plane
constexpr double kMarginOfSize = 0.25;  // of the object's largest extent, when that is more
constexpr double kMaxPlaneTilt = 0.17;  // rad (about 10 degrees) between the local and the scene's support
constexpr int kMaxRounds = 4;
constexpr double kMaxForeign = 0.1;  // of the cut's object's rows that the scene gave other objects

struct Box {
  Eigen::Vector3d lo, hi;
  bool operator==(const Box& o) const { return lo == o.lo && hi == o.hi; }
};

// The lattice box holding `rows` of `scene`, grown by the margin; empty extent when no row is finite.
Box box_of(const CloudRef& scene, const std::vector<int>& rows) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const int i : rows) {
    const Eigen::Vector3d p = scene.row(i).transpose();
    if (!p.allFinite()) continue;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double margin = std::max(kMinMargin, kMarginOfSize * (hi - lo).maxCoeff());
  Box b;
  for (int a = 0; a < 3; ++a) {
    b.lo[a] = std::floor((lo[a] - margin) / kLattice) * kLattice;
    b.hi[a] = std::ceil((hi[a] + margin) / kLattice) * kLattice;
  }
  return b;
}

std::vector<int> rows_in(const CloudRef& scene, const Box& b) {
  std::vector<int> rows;
  for (Eigen::Index i = 0; i < scene.rows(); ++i) {
    const Eigen::Vector3d p = scene.row(i).transpose();
    if (p.allFinite() && (p.array() >= b.lo.array()).all() && (p.array() <= b.hi.array()).all())
      rows.push_back(static_cast<int>(i));
  }
  return rows;
}

std::size_t overlap(const std::vector<int>& a, const std::vector<int>& b) {
  std::size_t n = 0;
  for (auto i = a.begin(), j = b.begin(); i != a.end() && j != b.end();) {
    if (*i < *j) {
      ++i;
    } else if (*j < *i) {
      ++j;
    } else {
      ++n, ++i, ++j;
    }
  }
  return n;
}

// How many of `rows` the scene's segmentation gave an object other than `self`.
std::size_t foreign(const std::vector<int>& rows, const std::vector<int>& owners, int self) {
  std::size_t n = 0;
  for (const int i : rows) {
    const int o = i >= 0 && static_cast<std::size_t>(i) < owners.size() ? owners[static_cast<std::size_t>(i)] : -1;
    n += o >= 0 && o != self;
  }
  return n;
}

}  // namespace

std::vector<int> scene_owners(Eigen::Index rows, const std::vector<perception::SegmentedObject>& objects) {
  std::vector<int> owner(static_cast<std::size_t>(std::max<Eigen::Index>(rows, 0)), -1);
  for (std::size_t k = 0; k < objects.size(); ++k)
    for (const int i : objects[k].indices)
      if (i >= 0 && static_cast<std::size_t>(i) < owner.size())
        owner[static_cast<std::size_t>(i)] = static_cast<int>(k);
  return owner;
}

std::optional<LocalCut> local_cut(const CloudRef& scene, const perception::SegmentedObject& object,
                                  const std::optional<Eigen::Vector4d>& scene_plane,
                                  const perception::SegmentationConfig& config, const Cloud* background,
                                  const Colors* colors, const std::vector<int>* owners, int self) {
  if (object.indices.empty()) return std::nullopt;
  perception::SegmentationConfig local = config;
  local.max_planes = std::min(config.max_planes, 1);  // only the support: a flat side of the object is no table
  std::vector<int> target = object.indices;
  Box box = box_of(scene, target);
  std::optional<LocalCut> cut;
  for (int round = 0; round < kMaxRounds; ++round) {
    const std::vector<int> rows = rows_in(scene, box);
    Cloud sub(static_cast<Eigen::Index>(rows.size()), 3);
    Colors sub_colors;
    if (colors) sub_colors.resize(static_cast<Eigen::Index>(rows.size()), 3);
    for (std::size_t k = 0; k < rows.size(); ++k) {
      sub.row(static_cast<Eigen::Index>(k)) = scene.row(rows[k]);
      if (colors) sub_colors.row(static_cast<Eigen::Index>(k)) = colors->row(rows[k]);
    }
    perception::SegmentationResult r;
    try {
      r = perception::segment(sub, local, background, colors ? &sub_colors : nullptr);
    } catch (const std::invalid_argument&) {
      return cut;  // too few points in the box for the configured steps: keep what we have
    }
    // The cut's object: the one sharing the most scene rows with the object being followed.
    int best = -1;
    std::size_t best_overlap = 0;
    std::vector<int> best_rows;
    for (std::size_t j = 0; j < r.objects.size(); ++j) {
      std::vector<int> scene_rows;
      scene_rows.reserve(r.objects[j].indices.size());
      for (const int k : r.objects[j].indices) scene_rows.push_back(rows[static_cast<std::size_t>(k)]);
      const std::size_t n = overlap(scene_rows, target);
      if (n > best_overlap) {
        best = static_cast<int>(j);
        best_overlap = n;
        best_rows = std::move(scene_rows);
      }
    }
    // Half of the followed object at least, else the cut found something else: keep the last.
    if (best < 0 || 2 * best_overlap < target.size()) return cut;
    // Nor may it take in what the scene's segmentation gave another object (its context, the
    // occluders outside the box, kept them apart): the plan would be of both, reported as this one.
    if (owners && foreign(best_rows, *owners, self) > kMaxForeign * static_cast<double>(best_rows.size())) return cut;
    LocalCut c;
    c.object = std::move(r.objects[static_cast<std::size_t>(best)]);
    c.object.indices = best_rows;
    c.plane = scene_plane;
    if (!r.planes.empty() && scene_plane) {
      const double cosine = r.planes.front().head<3>().dot(scene_plane->head<3>());
      if (cosine >= std::cos(kMaxPlaneTilt)) c.plane = r.planes.front();
    }
    c.rounds = round + 1;
    cut = std::move(c);
    const Box next = box_of(scene, best_rows);
    if (next == box) break;
    box = next;
    target = std::move(best_rows);
  }
  return cut;
}

}  // namespace detail
}  // namespace graspxfer
