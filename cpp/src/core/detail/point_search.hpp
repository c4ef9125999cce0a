#pragma once
// Private helpers of recognition: an exact nearest-neighbour kd-tree on a Cloud (no copy into a
// PCL type, deterministic), farthest-point subsampling and principal axes.
#include <graspxfer/core/types.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <numeric>
#include <vector>

namespace graspxfer {
namespace detail {

// Static kd-tree over the rows of a cloud (which must outlive it); exact nearest neighbour.
class KdTree {
 public:
  explicit KdTree(const Cloud& points) : pts_(points) {
    const auto n = static_cast<std::uint32_t>(points.rows());
    idx_.resize(n);
    std::iota(idx_.begin(), idx_.end(), 0u);
    nodes_.reserve(2 * (n / kLeaf + 1));
    if (n > 0) build(0, n);
  }

  // Squared distance to the nearest point of the tree other than row `skip` (-1: none skipped).
  double nearest_squared(const Eigen::RowVector3d& q, std::int64_t skip = -1) const {
    double best = std::numeric_limits<double>::infinity();
    if (!nodes_.empty()) search(0, q, best, skip);
    return best;
  }

  // Row of the nearest point of the tree to q (-1 when the tree is empty); its squared distance in *d2.
  Eigen::Index nearest_index(const Eigen::RowVector3d& q, double* d2 = nullptr) const {
    double best = std::numeric_limits<double>::infinity();
    Eigen::Index at = -1;
    if (!nodes_.empty()) search_index(0, q, best, at);
    if (d2) *d2 = best;
    return at;
  }

  // Mean distance from each point of the tree to its nearest other point: the sampling spacing.
  double mean_spacing() const {
    if (pts_.rows() < 2) return 0.0;
    double s = 0.0;
    for (Eigen::Index i = 0; i < pts_.rows(); ++i) s += std::sqrt(nearest_squared(pts_.row(i), i));
    return s / static_cast<double>(pts_.rows());
  }

  // Calls f(row) for every point of the tree within distance sqrt(r2) of q (q itself included).
  template <class F>
  void for_each_within(const Eigen::RowVector3d& q, double r2, F&& f) const {
    if (!nodes_.empty()) within(0, q, r2, f);
  }

  // Mean distance from every row of `queries` to its nearest point in the tree.
  double mean_distance(const Cloud& queries) const {
    double s = 0.0;
    for (Eigen::Index i = 0; i < queries.rows(); ++i) s += std::sqrt(nearest_squared(queries.row(i)));
    return queries.rows() ? s / static_cast<double>(queries.rows()) : 0.0;
  }

 private:
  static constexpr std::uint32_t kLeaf = 8;
  struct Node {
    std::uint32_t begin, end;  // leaf: range of idx_
    std::int32_t left = -1, right = -1;
    int dim = 0;
    double split = 0.0;
  };

  std::int32_t build(std::uint32_t b, std::uint32_t e) {
    const auto id = static_cast<std::int32_t>(nodes_.size());
    nodes_.push_back(Node{b, e});
    if (e - b <= kLeaf) return id;
    Eigen::RowVector3d lo = pts_.row(idx_[b]), hi = lo;
    for (std::uint32_t i = b + 1; i < e; ++i) {
      lo = lo.cwiseMin(pts_.row(idx_[i]));
      hi = hi.cwiseMax(pts_.row(idx_[i]));
    }
    int dim;
    (hi - lo).maxCoeff(&dim);
    const std::uint32_t mid = b + (e - b) / 2;
    std::nth_element(idx_.begin() + b, idx_.begin() + mid, idx_.begin() + e,
                     [&](std::uint32_t a, std::uint32_t c) { return pts_(a, dim) < pts_(c, dim); });
    const double split = pts_(idx_[mid], dim);
    const std::int32_t l = build(b, mid);
    const std::int32_t r = build(mid, e);
    Node& n = nodes_[static_cast<std::size_t>(id)];
    n.left = l;
    n.right = r;
    n.dim = dim;
    n.split = split;
    return id;
  }

  void search(std::int32_t id, const Eigen::RowVector3d& q, double& best, std::int64_t skip) const {
    const Node& n = nodes_[static_cast<std::size_t>(id)];
    if (n.left < 0) {
      for (std::uint32_t i = n.begin; i < n.end; ++i)
        if (static_cast<std::int64_t>(idx_[i]) != skip) best = std::min(best, (pts_.row(idx_[i]) - q).squaredNorm());
      return;
    }
    const double d = q[n.dim] - n.split;
    const std::int32_t near = d < 0.0 ? n.left : n.right, far = d < 0.0 ? n.right : n.left;
    search(near, q, best, skip);
    if (d * d < best) search(far, q, best, skip);
  }

  void search_index(std::int32_t id, const Eigen::RowVector3d& q, double& best, Eigen::Index& at) const {
    const Node& n = nodes_[static_cast<std::size_t>(id)];
    if (n.left < 0) {
      for (std::uint32_t i = n.begin; i < n.end; ++i) {
        const double d2 = (pts_.row(idx_[i]) - q).squaredNorm();
        if (d2 < best || (d2 == best && static_cast<Eigen::Index>(idx_[i]) < at)) {
          best = d2;
          at = static_cast<Eigen::Index>(idx_[i]);
        }
      }
      return;
    }
    const double d = q[n.dim] - n.split;
    const std::int32_t near = d < 0.0 ? n.left : n.right, far = d < 0.0 ? n.right : n.left;
    search_index(near, q, best, at);
    if (d * d <= best) search_index(far, q, best, at);
  }

  template <class F>
  void within(std::int32_t id, const Eigen::RowVector3d& q, double r2, F& f) const {
    const Node& n = nodes_[static_cast<std::size_t>(id)];
    if (n.left < 0) {
      for (std::uint32_t i = n.begin; i < n.end; ++i)
        if ((pts_.row(idx_[i]) - q).squaredNorm() <= r2) f(static_cast<Eigen::Index>(idx_[i]));
      return;
    }
    const double d = q[n.dim] - n.split;
    within(d < 0.0 ? n.left : n.right, q, r2, f);
    if (d * d <= r2) within(d < 0.0 ? n.right : n.left, q, r2, f);
  }

  const Cloud& pts_;
  std::vector<std::uint32_t> idx_;
  std::vector<Node> nodes_;
};

// d(A, B) + d(B, A) with d the mean nearest-neighbour distance (eq. 17-18).
inline double symmetric_distance(const Cloud& A, const KdTree& treeA, const Cloud& B, const KdTree& treeB) {
  return treeB.mean_distance(A) + treeA.mean_distance(B);
}

// Farthest-point subsample of at most k rows: even coverage whatever the sampling density.
// Starts from the point farthest from the centroid, so the result depends only on the points.
inline Cloud farthest_point_subsample(const CloudRef& p, Eigen::Index k) {
  const Eigen::Index n = p.rows();
  if (k >= n) return p;
  Cloud out(k, 3);
  if (k <= 0) return out;
  const Eigen::RowVector3d c = p.colwise().mean();
  Eigen::Index cur;
  (p.rowwise() - c).rowwise().squaredNorm().maxCoeff(&cur);
  Eigen::VectorXd d = Eigen::VectorXd::Constant(n, std::numeric_limits<double>::infinity());
  for (Eigen::Index j = 0; j < k; ++j) {
    out.row(j) = p.row(cur);
    const Eigen::RowVector3d q = p.row(cur);
    for (Eigen::Index i = 0; i < n; ++i) d[i] = std::min(d[i], (p.row(i) - q).squaredNorm());
    d.maxCoeff(&cur);
  }
  return out;
}

struct PrincipalAxes {
  Eigen::Vector3d mean;
  Eigen::Matrix3d axes;       // columns, right-handed, eigenvalues ascending
  Eigen::Vector3d variances;  // ascending
};

inline PrincipalAxes principal_axes(const CloudRef& p) {
  PrincipalAxes a;
  a.mean = p.colwise().mean().transpose();
  const Cloud c = p.rowwise() - a.mean.transpose();
  const Eigen::Matrix3d C = c.transpose() * c / static_cast<double>(std::max<Eigen::Index>(1, p.rows()));
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
  a.axes = es.eigenvectors();
  a.variances = es.eigenvalues();
  if (a.axes.determinant() < 0.0) a.axes.col(2) = -a.axes.col(2);
  return a;
}

}  // namespace detail
}  // namespace graspxfer
