#include "graspxfer/recognition/shape_signature.hpp"

#include "core/detail/point_search.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace graspxfer {
namespace {

constexpr Eigen::Index kMaxPoints = 1000;
constexpr double kMinSpacings = 3.0;
constexpr int kMinNeighbours = 5;

// Linear-interpolated quantile of sorted values v at level q in [0, 1].
double quantile(const std::vector<double>& v, double q) {
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto i = static_cast<std::size_t>(pos);
  if (i + 1 >= v.size()) return v.back();
  const double f = pos - static_cast<double>(i);
  return v[i] + f * (v[i + 1] - v[i]);
}

}  // namespace

ShapeSignature shape_signature(const CloudRef& cloud, double radius) {
  check_cloud(cloud, "cloud", 10);
  if (!(radius > 0.0) || !std::isfinite(radius)) {
    std::ostringstream m;
    m << "radius: must be a positive number of metres (got " << radius << ")";
    throw std::invalid_argument(m.str());
  }
  const Cloud P = detail::farthest_point_subsample(cloud, kMaxPoints);
  const detail::KdTree tree(P);
  ShapeSignature sig;
  sig.radius = std::max(radius, kMinSpacings * tree.mean_spacing());
  const double r2 = sig.radius * sig.radius;

  std::vector<double> feat[3];
  for (auto& f : feat) f.reserve(static_cast<std::size_t>(P.rows()));
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    const Eigen::RowVector3d q = P.row(i);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
    int count = 0;
    tree.for_each_within(q, r2, [&](Eigen::Index j) {
      const Eigen::Vector3d d = (P.row(j) - q).transpose();  // about q: no cancellation
      sum += d;
      outer.noalias() += d * d.transpose();
      ++count;
    });
    if (count < kMinNeighbours) continue;
    const Eigen::Vector3d mean = sum / count;
    const Eigen::Matrix3d cov = outer / count - mean * mean.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
    es.computeDirect(cov, Eigen::EigenvaluesOnly);
    const Eigen::Vector3d ev = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();  // ascending
    const double s1 = ev[2], s2 = ev[1], s3 = ev[0];
    if (!(s1 > 0.0)) continue;
    feat[0].push_back((s1 - s2) / s1);
    feat[1].push_back((s2 - s3) / s1);
    feat[2].push_back(s3 / s1);
  }
  sig.points = static_cast<int>(feat[0].size());
  if (sig.points == 0) return sig;
  for (int c = 0; c < 3; ++c) {
    std::sort(feat[c].begin(), feat[c].end());
    for (int l = 0; l < ShapeSignature::kLevels; ++l)
      sig.quantiles(l, c) = quantile(feat[c], (l + 0.5) / ShapeSignature::kLevels);
  }
  return sig;
}

double shape_distance(const ShapeSignature& a, const ShapeSignature& b) {
  if (a.points == 0 || b.points == 0) return 0.0;
  return (a.quantiles - b.quantiles).cwiseAbs().mean();
}

}  // namespace graspxfer
