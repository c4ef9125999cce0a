#include "graspxfer/grasping/completion.hpp"

#include "core/detail/point_search.hpp"
#include "core/visibility_rays.hpp"
#include "grasping/fields.hpp"

#include <Eigen/LU>
#include <Eigen/SVD>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace graspxfer {

void check_completion_options(const CompletionOptions& o, const char* name) {
  fields::check_fields(o, std::string(name) + ".");
}

CompletedObject complete_object(const CloudRef& observed, const CloudRef& observed_normals, const Template& tmpl,
                                const Warp& warp, const CompletionOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  check_cloud(observed, "observed", 1);
  if (observed_normals.rows() != observed.rows()) {
    std::ostringstream m;
    m << "observed_normals: " << observed_normals.rows() << " rows for " << observed.rows() << " points";
    throw std::invalid_argument(m.str());
  }
  check_cloud(observed_normals, "observed_normals");
  check_template(tmpl, "template");
  check_completion_options(o, "options");

  // The prediction: warped template points and normals, and where the warp can be trusted.
  const Cloud P = warp.transform(tmpl.cloud);
  const Matrix3dList J = warp.jacobian(tmpl.cloud);
  const Eigen::Index m = P.rows();
  Cloud Pn(m, 3);
  std::vector<char> trusted(static_cast<std::size_t>(m), 0);
  for (Eigen::Index i = 0; i < m; ++i) {
    const Eigen::Matrix3d& j = J[static_cast<std::size_t>(i)];
    if (!P.row(i).allFinite() || !j.allFinite()) continue;
    const Eigen::Vector3d s = Eigen::JacobiSVD<Eigen::Matrix3d>(j).singularValues();
    if (!(s(2) > 1e-12 * std::max(1.0, s(0))) || s(0) / s(2) > o.max_distortion) continue;
    const Eigen::Vector3d n = j.inverse().transpose() * tmpl.normals.row(i).transpose();
    if (!(n.norm() > 0.0) || !n.allFinite()) continue;
    Pn.row(i) = n.normalized().transpose();
    trusted[static_cast<std::size_t>(i)] = 1;
  }

  const Cloud Y = observed;
  const detail::KdTree tree_y(Y);
  const double spacing_y = tree_y.mean_spacing();
  std::vector<Eigen::Index> kept_rows;  // trusted predicted rows, before the observation decides
  for (Eigen::Index i = 0; i < m; ++i)
    if (trusted[static_cast<std::size_t>(i)]) kept_rows.push_back(i);
  Cloud T(static_cast<Eigen::Index>(kept_rows.size()), 3);
  for (std::size_t k = 0; k < kept_rows.size(); ++k) T.row(static_cast<Eigen::Index>(k)) = P.row(kept_rows[k]);
  const detail::KdTree tree_t(T);
  const double spacing_t = tree_t.mean_spacing();

  CompletedObject out;
  out.untrusted = m - static_cast<Eigen::Index>(kept_rows.size());
  const double dup = o.duplicate_radius > 0.0 ? o.duplicate_radius : 1.5 * spacing_y;
  const double shell = std::max(4.0 * spacing_y, 2.0 * dup);  // how near an observed surface judges a prediction
  const double nrad = o.normal_radius > 0.0 ? o.normal_radius : 2.0 * std::max(spacing_y, spacing_t);

  // Free-space carving against the observed surface, ray by ray.
  const detail::RayIndex rays(Y, o.viewpoint);
  const double angle = std::min(2.5 * spacing_y / std::max(rays.median_range(), 1e-9), 0.5);
  std::vector<Eigen::Index> predicted;
  for (std::size_t k = 0; k < kept_rows.size(); ++k) {
    const Eigen::RowVector3d p = T.row(static_cast<Eigen::Index>(k));
    double d2 = 0.0;
    const Eigen::Index near = tree_y.nearest_index(p, &d2);
    if (d2 <= dup * dup) {
      ++out.duplicates;
      continue;
    }
    // Free space along an observed surface's normal: a surface is seen from the side its normal
    // faces, so a prediction close to it (a few spacings) and more than the sensor noise out along
    // that normal would have been seen instead (e.g. a template part warped a little too large;
    // on a cloud seen from around, the viewpoint's rays below miss that for the far side).
    if (near >= 0 && d2 <= shell * shell) {
      const Eigen::Vector3d n = observed_normals.row(near).transpose();
      const double len = n.norm();
      if (len > 0.0 && (p - Y.row(near)).dot(n.transpose()) / len > o.sensor_noise) {
        ++out.carved;
        continue;
      }
    }
    // Free space: an observed surface nearer along the ray by more than the sensor noise, or no
    // observed point on the ray at all (the camera saw past where the template puts a surface:
    // a template part beside the observed silhouette, e.g. a limb bent elsewhere on this instance).
    const double front = rays.nearest_range(p.transpose(), angle);
    if (!std::isfinite(front) || (p.transpose() - o.viewpoint).norm() < front - o.sensor_noise) {
      ++out.carved;
      continue;
    }
    predicted.push_back(static_cast<Eigen::Index>(k));
  }

  const Eigen::Index n_obs = Y.rows(), n_pred = static_cast<Eigen::Index>(predicted.size());
  out.observed_count = n_obs;
  out.predicted_count = n_pred;
  out.points.resize(n_obs + n_pred, 3);
  out.normals.resize(n_obs + n_pred, 3);
  out.observed = Mask::Constant(n_obs + n_pred, false);
  out.template_point = Eigen::VectorXi::Constant(n_obs + n_pred, -1);
  for (Eigen::Index i = 0; i < n_obs; ++i) {
    out.points.row(i) = Y.row(i);
    out.observed[i] = true;
    Eigen::Vector3d n_est = observed_normals.row(i).transpose();
    const double len = n_est.norm();
    if (!(len > 0.0)) throw std::invalid_argument("observed_normals: row " + std::to_string(i) + " has zero length");
    n_est /= len;
    double d2 = 0.0;
    const Eigen::Index k = tree_t.nearest_index(Y.row(i), &d2);
    if (k >= 0 && d2 <= nrad * nrad) {
      const Eigen::Index src = kept_rows[static_cast<std::size_t>(k)];
      Eigen::Vector3d n = Pn.row(src).transpose();
      if (n.dot(n_est) < 0.0) n = -n;
      out.normals.row(i) = n.transpose();
      out.template_point[i] = static_cast<int>(src);
      ++out.template_normals;
    } else {
      out.normals.row(i) = n_est.transpose();
    }
  }
  for (Eigen::Index k = 0; k < n_pred; ++k) {
    const Eigen::Index src = kept_rows[static_cast<std::size_t>(predicted[static_cast<std::size_t>(k)])];
    out.points.row(n_obs + k) = P.row(src);
    out.normals.row(n_obs + k) = Pn.row(src);
    out.template_point[n_obs + k] = static_cast<int>(src);
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace graspxfer
