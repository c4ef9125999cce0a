#include "graspxfer/grasping/transfer.hpp"

#include <Eigen/SVD>

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace graspxfer {

std::vector<TransferredGrasp> transfer_grasps(const std::vector<Grasp>& grasps, const Warp& warp) {
  const auto n = static_cast<Eigen::Index>(grasps.size());
  Cloud centres(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Grasp& g = grasps[static_cast<std::size_t>(i)];
    check_grasp(g, ("grasps[" + std::to_string(i) + "]").c_str());
    centres.row(i) = g.pose.translation().transpose();
  }
  std::vector<TransferredGrasp> out;
  if (n == 0) return out;
  // One batched call each: the non-rigid field costs the same per point either way.
  const Cloud moved = warp.transform(centres);
  const Matrix3dList J = warp.jacobian(centres);
  out.reserve(grasps.size());
  for (Eigen::Index i = 0; i < n; ++i) {
    const Grasp& g = grasps[static_cast<std::size_t>(i)];
    const Eigen::Matrix3d& Ji = J[static_cast<std::size_t>(i)];
    if (!Ji.allFinite() || !moved.row(i).allFinite()) {
      std::ostringstream m;
      m << "warp: not finite at the centre of grasps[" << i << "] '" << g.name << "'";
      throw std::invalid_argument(m.str());
    }
    TransferredGrasp t;
    t.source_index = static_cast<int>(i);
    t.source_name = g.name;
    t.jacobian = Ji;
    const Eigen::Matrix3d R = g.pose.linear();
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(Ji * R, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d U = svd.matrixU();
    const Eigen::Matrix3d V = svd.matrixV();
    // Negating U's column of the smallest singular value is the smallest change that makes
    // the frame right-handed (the nearest proper rotation to dT R).
    if ((U * V.transpose()).determinant() < 0.0) U.col(2) = -U.col(2);
    const Eigen::Vector3d s = svd.singularValues();
    // Rank-deficient to round-off counts as singular, so a collapsed axis reads as infinity.
    t.distortion = s[2] > 1e-12 * s[0] ? s[0] / s[2] : std::numeric_limits<double>::infinity();
    t.reflected = !(Ji.determinant() > 0.0);
    // A warp that collapses the closing axis gives no usable width; keep the taught one there
    // (distortion is infinite, which flags the grasp).
    t.width_scale = (Ji * R.col(1)).norm();
    if (!(t.width_scale > 0.0)) t.width_scale = 1.0;
    t.grasp = g;
    t.grasp.pose.linear() = U * V.transpose();
    t.grasp.pose.translation() = moved.row(i).transpose();
    t.grasp.width = g.width * t.width_scale;
    out.push_back(std::move(t));
  }
  return out;
}

std::vector<TransferredGrasp> transfer_grasps(const std::vector<Grasp>& grasps, const WarpPtr& warp) {
  if (!warp) throw std::invalid_argument("warp: is null (no alignment to transfer through)");
  return transfer_grasps(grasps, *warp);
}

}  // namespace graspxfer
