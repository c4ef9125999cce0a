// Coarse-to-fine alignment of templates to an object and recognition by the residual D.
//
// Why the coarse stage looks like this: CPD (rigid or not) only finds the nearest basin, and an
// object may lie at any yaw and upside down. A rigid pose is fixed up to the symmetry of its
// principal axes once one axis is matched, so the hypotheses turn the template's most distinct
// axis (the one whose spread differs most from the others) onto an object axis, both ways up,
// at yaw_steps turns about it. Each hypothesis gets a short rigid CPD that starts from a small
// sigma^2, so it settles in its own basin instead of being pulled to one shared optimum by the
// broad first E-steps of a default start; it is scored by D on small subsamples, the few best
// distinct ones are refined on more points, and the winner seeds the non-rigid CPD.
//
// The recognition that uses it, and why "unknown" is decided as it is: recognizer.cpp.
#include "graspxfer/recognition/recognition.hpp"

#include "core/detail/point_search.hpp"
#include "graspxfer/core/visibility.hpp"
#include "graspxfer/registration/registration.hpp"
#include "recognition/alignment.hpp"
#include "recognition/fields.hpp"

#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>

namespace graspxfer {
namespace recognition_detail {
namespace {

double rms_radius(const CloudRef& p) {
  const Eigen::RowVector3d c = p.colwise().mean();
  return std::sqrt((p.rowwise() - c).rowwise().squaredNorm().mean());
}

// The residual of one alignment on the full clouds: D and the coverage in both directions.
struct ViewFit {
  double distance = 0.0;           // D (eq. 17-18), the template term over its visible part on one view
  double object_coverage = 0.0;    // fraction of object points within `radius` of the warped template
  double template_coverage = 0.0;  // fraction of (visible) warped template points within `radius` of the object
};

// d(visible part of W, Y) + d(Y, W) on one view (what the camera could have seen of the warped
// template must be in the object, and all of the object in the warped template), the plain
// symmetric D otherwise; with the coverages at `radius`.
// `normals` gives W's normals (called only on one view: a canonical form has none).
template <class Normals>
ViewFit view_fit(const Cloud& W, Normals&& normals, const detail::KdTree& treeW, const ObjectData& obj, double radius) {
  Mask v = Mask::Constant(W.rows(), true);
  if (obj.single_view) {
    VisibilityOptions vo;
    vo.viewpoint = obj.viewpoint;
    const Cloud Wn = normals();
    v = visible_points(W, &Wn, vo);
    if (!v.any()) v.setConstant(true);
  }
  const double r2 = radius * radius;
  ViewFit f;
  double sum = 0.0;
  Eigen::Index count = 0, near = 0;
  for (Eigen::Index i = 0; i < W.rows(); ++i)
    if (v[i]) {
      const double d2 = obj.tree_full->nearest_squared(W.row(i));
      sum += std::sqrt(d2);
      near += d2 <= r2;
      ++count;
    }
  Eigen::Index explained = 0;
  double back = 0.0;
  for (Eigen::Index i = 0; i < obj.full.rows(); ++i) {
    const double d2 = treeW.nearest_squared(obj.full.row(i));
    back += std::sqrt(d2);
    explained += d2 <= r2;
  }
  const auto rows = static_cast<double>(std::max<Eigen::Index>(1, obj.full.rows()));
  f.distance = sum / static_cast<double>(std::max<Eigen::Index>(1, count)) + back / rows;
  f.object_coverage = static_cast<double>(explained) / rows;
  f.template_coverage = static_cast<double>(near) / static_cast<double>(std::max<Eigen::Index>(1, count));
  return f;
}

// Normals carried by a warp: n' = normalise(dT^-T n); a singular point keeps n.
Cloud warp_normals(const Warp& warp, const Template& tmpl) {
  const Matrix3dList J = warp.jacobian(tmpl.cloud);
  Cloud out(tmpl.cloud.rows(), 3);
  for (Eigen::Index i = 0; i < tmpl.cloud.rows(); ++i) {
    const Eigen::Matrix3d& j = J[static_cast<std::size_t>(i)];
    Eigen::Vector3d n = tmpl.normals.row(i).transpose();
    if (std::abs(j.determinant()) > 1e-12) {
      const Eigen::Vector3d m = j.inverse().transpose() * n;
      if (m.allFinite() && m.norm() > 0.0) n = m.normalized();
    }
    out.row(i) = n.transpose();
  }
  return out;
}

// A similarity z -> s R z + t, composed exactly (no chain of warps for the rigid stage).
struct Similarity {
  double s = 1.0;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Cloud apply(const Cloud& p) const { return ((p * (s * R).transpose()).rowwise() + t.transpose()).eval(); }
  // this followed by `next`.
  Similarity then(double s2, const Eigen::Matrix3d& R2, const Eigen::Vector3d& t2) const {
    return {s2 * s, R2 * R, s2 * R2 * t + t2};
  }
};

Eigen::Matrix3d axis_angle(const Eigen::Vector3d& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

// Index of the axis whose spread is most isolated from the other two (0 or 2 of an ascending list).
int distinct_axis(const Eigen::Vector3d& variances) {
  const Eigen::Vector3d s = variances.cwiseMax(1e-18).cwiseSqrt();
  return s[1] / s[0] > s[2] / s[1] ? 0 : 2;
}

std::vector<Similarity> hypotheses(const detail::PrincipalAxes& tx, double rms_x, const detail::PrincipalAxes& ty,
                                   double rms_y, const AlignOptions& o) {
  const int i = distinct_axis(tx.variances);
  const int j0 = distinct_axis(ty.variances);
  const Eigen::Vector3d u = tx.axes.col(i), v = tx.axes.col((i + 1) % 3);
  Eigen::Matrix3d A;
  A << u, v, u.cross(v);
  std::vector<int> targets{j0};
  if (o.match_all_axes)
    for (int j = 0; j < 3; ++j)
      if (j != j0) targets.push_back(j);
  std::vector<Similarity> out;
  const double s = rms_y / rms_x;
  for (int j : targets) {
    const Eigen::Vector3d up = ty.axes.col(j), vp = ty.axes.col((j + 1) % 3);
    Eigen::Matrix3d B;
    B << up, vp, up.cross(vp);
    const Eigen::Matrix3d R0 = B * A.transpose();
    for (int f = 0; f < (o.flips ? 2 : 1); ++f) {
      const Eigen::Matrix3d F = f ? axis_angle(vp, M_PI) : Eigen::Matrix3d::Identity();
      for (int k = 0; k < o.yaw_steps; ++k) {
        Similarity h;
        h.s = s;
        h.R = axis_angle(up, 2.0 * M_PI * k / o.yaw_steps) * F * R0;
        h.t = ty.mean - s * h.R * tx.mean;
        out.push_back(h);
      }
    }
  }
  return out;
}

struct Candidate {
  Similarity pose;  // template frame -> object frame
  double score = 0.0;
  double sigma2 = 0.0;  // caller units
  int iterations = 0;
  int hypothesis = -1;
};

// Runs rigid CPD from `start` (template points `X` in template frame) onto `Y` and scores it.
Candidate refine(const Cloud& X, const Similarity& start, const Cloud& Y, const detail::KdTree& treeY, int iterations,
                 double sigma2_em, const AlignOptions& o) {
  const Cloud X0 = start.apply(X);
  cpd::RigidOptions ro;
  ro.scale = o.scale;
  ro.w = o.w;
  ro.tol = o.tol;
  ro.max_iterations = iterations;
  ro.num_threads = o.num_threads;
  // EM units: the target normalised to unit RMS radius, so sigma^2 scales with rmsY^2.
  ro.sigma2 = sigma2_em;
  const cpd::RigidResult r = cpd::rigid(X0, Y, ro);
  Candidate c;
  c.pose = start.then(r.scale, r.rotation, r.translation);
  const detail::KdTree treeX(r.warped);
  c.score = detail::symmetric_distance(r.warped, treeX, Y, treeY);
  c.sigma2 = r.sigma2;
  c.iterations = r.iterations;
  return c;
}

// sqrt(mean of (log s)^2) over the principal stretches s of each Jacobian: the RMS logarithmic
// (Hencky) strain, 0 for any rotation. A fold (s -> 0) counts as a 1000-fold squeeze.
double rms_hencky_strain(const Matrix3dList& J) {
  if (J.empty()) return 0.0;
  double sum = 0.0;
  for (const Eigen::Matrix3d& j : J) {
    const Eigen::Vector3d s = Eigen::JacobiSVD<Eigen::Matrix3d>(j).singularValues();
    for (int k = 0; k < 3; ++k) {
      const double l = std::log(std::max(s[k], 1e-3));
      sum += l * l;
    }
  }
  return std::sqrt(sum / (3.0 * static_cast<double>(J.size())));
}

double rotation_angle(const Eigen::Matrix3d& R) { return std::acos(std::clamp((R.trace() - 1.0) / 2.0, -1.0, 1.0)); }

}  // namespace

std::unique_ptr<ObjectData> prepare_object(const CloudRef& cloud, const AlignOptions& o) {
  auto d = std::make_unique<ObjectData>();
  d->full = cloud;
  d->coarse = detail::farthest_point_subsample(cloud, o.coarse_points);
  d->fine = detail::farthest_point_subsample(cloud, o.fine_points);
  d->nonrigid_target = detail::farthest_point_subsample(cloud, o.nonrigid_target_points);
  d->axes = detail::principal_axes(d->coarse);
  d->rms = rms_radius(cloud);
  d->rms_coarse = rms_radius(d->coarse);
  d->rms_fine = rms_radius(d->fine);
  d->tree_full = std::make_unique<detail::KdTree>(d->full);
  d->spacing = d->tree_full->mean_spacing();
  d->tree_coarse = std::make_unique<detail::KdTree>(d->coarse);
  d->tree_fine = std::make_unique<detail::KdTree>(d->fine);
  d->tree_nonrigid = std::make_unique<detail::KdTree>(d->nonrigid_target);
  return d;
}

void check_options(const AlignOptions& o) { fields::check_fields(o, "options."); }

TemplateData prepare_template(const Template& tmpl, const AlignOptions& o) {
  TemplateData d;
  d.tmpl = &tmpl;
  d.coarse = detail::farthest_point_subsample(tmpl.cloud, o.coarse_points);
  d.axes = detail::principal_axes(d.coarse);
  d.rms_coarse = rms_radius(d.coarse);
  if (o.fine_iterations > 0) d.fine = detail::farthest_point_subsample(tmpl.cloud, o.fine_points);
  if (o.nonrigid) d.nonrigid = detail::farthest_point_subsample(tmpl.cloud, o.nonrigid_points);
  return d;
}

namespace {

// The coarse stage: every hypothesis refined briefly (rigid CPD on the coarse subsamples) and
// scored; the `keep` best distinct ones in `kept`, up to extra_starts more distinct ones in `spare`.
void coarse_fits(const TemplateData& td, const ObjectData& obj, const AlignOptions& o, AlignResult& res,
                 std::vector<Candidate>& kept, std::vector<Candidate>& spare) {
  const Cloud& Xc = td.coarse;
  const std::vector<Similarity> hs = hypotheses(td.axes, td.rms_coarse, obj.axes, obj.rms_coarse, o);
  res.hypotheses = static_cast<int>(hs.size());

  std::vector<Candidate> coarse;
  coarse.reserve(hs.size());
  for (std::size_t h = 0; h < hs.size(); ++h) {
    Candidate c = refine(Xc, hs[h], obj.coarse, *obj.tree_coarse, o.coarse_iterations, o.coarse_sigma2, o);
    c.hypothesis = static_cast<int>(h);
    coarse.push_back(c);
  }
  // Best first; ties keep the generation order, so the result is deterministic.
  std::stable_sort(coarse.begin(), coarse.end(),
                   [](const Candidate& a, const Candidate& b) { return a.score < b.score; });
  // Hypotheses that converged to the same pose are one: keep `keep` distinct ones, and up to
  // extra_starts more distinct ones in reserve for a bent instance.
  const double same_t = 0.1 * obj.rms_coarse, same_R = 10.0 * M_PI / 180.0;
  const int reserve = o.nonrigid ? o.extra_starts : 0;
  for (const Candidate& c : coarse) {
    bool dup = false;
    for (const std::vector<Candidate>* list : {&kept, &spare})
      for (const Candidate& k : *list)
        dup =
            dup || (rotation_angle(k.pose.R.transpose() * c.pose.R) < same_R && (k.pose.t - c.pose.t).norm() < same_t);
    if (dup) continue;
    (static_cast<int>(kept.size()) < o.keep ? kept : spare).push_back(c);
    if (static_cast<int>(spare.size()) >= reserve && static_cast<int>(kept.size()) >= o.keep) break;
  }
}

// Rigid refinement of a group of fits on the fine subsamples, best first within the group.
void refine_fits(std::vector<Candidate>& group, const TemplateData& td, const ObjectData& obj, const AlignOptions& o) {
  if (o.fine_iterations <= 0) return;
  const Cloud& Xf = td.fine;
  for (Candidate& k : group) {
    const double s2 = std::max(k.sigma2 / (obj.rms_fine * obj.rms_fine), 1e-6);
    const int h = k.hypothesis;
    k = refine(Xf, k.pose, obj.fine, *obj.tree_fine, o.fine_iterations, s2, o);
    k.hypothesis = h;
  }
  std::stable_sort(group.begin(), group.end(),
                   [](const Candidate& a, const Candidate& b) { return a.score < b.score; });
}

// One non-rigid start.
struct Stage {
  int start = 0;
  WarpPtr nonrigid;
  double sigma2 = 0.0, strain = 0.0, score = 0.0;  // score on the subsamples
  int iterations = 0;
};

// The non-rigid CPD from rigid fit `i`, scored on the clouds the field was fitted to.
Stage nonrigid_start(const Candidate& c, int i, const TemplateData& td, const ObjectData& obj, const AlignOptions& o,
                     double rms_t, AlignResult& res) {
  const auto t2 = Clock::now();
  const Cloud Xn = c.pose.apply(td.nonrigid);
  cpd::NonrigidOptions no;
  no.beta = o.beta;
  no.lambda = o.lambda;
  no.w = o.w;
  no.tol = o.tol;
  no.max_iterations = o.nonrigid_iterations;
  no.num_threads = o.num_threads;
  // Start where the rigid fit ended: the clouds are aligned, so a broad start would only waste
  // iterations re-shrinking sigma^2 (EM units: the target at unit RMS radius).
  no.sigma2 = std::max(c.sigma2 / (rms_t * rms_t), 1e-6);
  const cpd::NonrigidResult nr = cpd::nonrigid(Xn, obj.nonrigid_target, no);
  res.seconds_nonrigid += since(t2);

  const auto t3 = Clock::now();
  Stage st;
  st.start = i;
  st.nonrigid = nr.warp;
  st.sigma2 = nr.sigma2;
  st.iterations = nr.iterations;
  st.strain = rms_hencky_strain(nr.warp->jacobian(Xn));
  // Starts compete on the clouds the field was fitted to; the full clouds score the winner.
  const detail::KdTree tree_w(nr.warped);
  const double d = detail::symmetric_distance(nr.warped, tree_w, obj.nonrigid_target, *obj.tree_nonrigid);
  st.score = d + o.strain_weight * st.strain * rms_t;
  res.seconds_score += since(t3);
  return st;
}

// The winner on the full clouds: the rigid and the composed warp, D, the coverages.
void score_winner(const TemplateData& td, const ObjectData& obj, const AlignOptions& o, const Candidate& won,
                  const Stage& best, AlignResult& res) {
  const Template& tmpl = *td.tmpl;
  res.hypothesis = won.hypothesis;
  res.rigid_iterations = won.iterations;
  res.rigid_sigma2 = won.sigma2;
  res.rigid = std::make_shared<RigidWarp>(won.pose.s, won.pose.R, won.pose.t);
  const Cloud Tr = res.rigid->transform(tmpl.cloud);
  const detail::KdTree tree_r(Tr);
  res.sampling_dissimilarity = tree_r.mean_spacing() + obj.spacing;
  // Coverage radius: twice the mean spacing of the two samplings (a point of one surface lies
  // within it of the other sampling of the same surface almost always).
  res.coverage_radius = res.sampling_dissimilarity;
  const ViewFit rigid_fit =
      view_fit(Tr, [&] { return warp_normals(*res.rigid, tmpl); }, tree_r, obj, res.coverage_radius);
  res.rigid_dissimilarity = rigid_fit.distance;
  ViewFit fit = rigid_fit;
  if (o.nonrigid) {
    res.nonrigid = best.nonrigid;
    res.warp = compose(res.rigid, best.nonrigid);
    const Cloud Tn = best.nonrigid->transform(Tr);
    const detail::KdTree tree_n(Tn);
    fit = view_fit(Tn, [&] { return warp_normals(*res.warp, tmpl); }, tree_n, obj, res.coverage_radius);
    res.dissimilarity = fit.distance;
    res.nonrigid_sigma2 = best.sigma2;
    res.nonrigid_iterations = best.iterations;
    res.strain = best.strain;
    res.nonrigid_start = best.start;
  } else {
    res.warp = res.rigid;
    res.dissimilarity = res.rigid_dissimilarity;
  }
  res.object_coverage = fit.object_coverage;
  res.template_coverage = fit.template_coverage;
  res.rigid_object_coverage = rigid_fit.object_coverage;
  res.rigid_template_coverage = rigid_fit.template_coverage;
}

}  // namespace

AlignResult align_prepared(const TemplateData& td, const ObjectData& obj, const AlignOptions& o) {
  const auto t0 = Clock::now();
  AlignResult res;
  std::vector<Candidate> kept, spare;
  coarse_fits(td, obj, o, res, kept, spare);
  res.seconds_coarse = since(t0);

  const auto t1 = Clock::now();
  std::vector<Candidate> fits = kept;  // refined rigid fits, best first
  refine_fits(fits, td, obj, o);
  const int starts = std::min<int>(o.nonrigid_starts, static_cast<int>(fits.size()));
  res.seconds_fine = since(t1);

  // The non-rigid stage from each start; the lowest D + strain penalty wins.
  Stage best;
  if (o.nonrigid) {
    const double rms_t = rms_radius(obj.nonrigid_target);
    const auto run_start = [&](int i) {
      Stage st = nonrigid_start(fits[static_cast<std::size_t>(i)], i, td, obj, o, rms_t, res);
      if (i == 0 || st.score < best.score) best = std::move(st);
    };
    for (int i = 0; i < starts; ++i) run_start(i);
    // A winner that had to bend a lot: try the fits not started yet, then those in reserve.
    if (o.extra_starts > 0 && best.strain > o.extra_start_strain) {
      const int end = starts + o.extra_starts;
      if (static_cast<int>(fits.size()) < end && !spare.empty()) {
        const auto t4 = Clock::now();
        refine_fits(spare, td, obj, o);
        fits.insert(fits.end(), spare.begin(), spare.end());
        res.seconds_fine += since(t4);
      }
      for (int i = starts; i < std::min<int>(end, static_cast<int>(fits.size())); ++i) run_start(i);
    }
  }

  const auto t3 = Clock::now();
  score_winner(td, obj, o, fits[static_cast<std::size_t>(best.start)], best, res);
  res.seconds_score += since(t3);
  res.seconds = since(t0);
  return res;
}

}  // namespace recognition_detail

using namespace recognition_detail;

double cloud_diameter(const CloudRef& p) {
  if (p.rows() < 2) return 0.0;
  const Eigen::RowVector3d c = p.colwise().mean();
  Eigen::Index a, b;
  (p.rowwise() - c).rowwise().squaredNorm().maxCoeff(&a);
  const double d1 = std::sqrt((p.rowwise() - p.row(a)).rowwise().squaredNorm().maxCoeff(&b));
  const double d2 = std::sqrt((p.rowwise() - p.row(b)).rowwise().squaredNorm().maxCoeff());
  return std::max(d1, d2);
}

void check_metres(const CloudRef& points, const char* name, double max_extent, double min_extent) {
  const double d = cloud_diameter(points);
  if (d > max_extent) {
    std::ostringstream m;
    m << name << ": spans " << d << " m, wider than " << max_extent
      << " m; graspxfer works in metres (is the cloud in millimetres? scale it by 0.001)";
    throw std::invalid_argument(m.str());
  }
  if (points.rows() >= 20 && d == 0.0) {
    std::ostringstream m;
    m << name << ": all " << points.rows() << " points are the same point: no shape to register";
    throw std::invalid_argument(m.str());
  }
  if (points.rows() >= 20 && d < min_extent) {
    std::ostringstream m;
    m << name << ": " << points.rows() << " points span only " << d << " m (< " << min_extent
      << " m); graspxfer works in metres (is the cloud in kilometres? scale it by 1000)";
    throw std::invalid_argument(m.str());
  }
}

double dissimilarity(const CloudRef& A, const CloudRef& B) {
  check_cloud(A, "A");
  check_cloud(B, "B");
  const Cloud a = A, b = B;
  const detail::KdTree ta(a), tb(b);
  return detail::symmetric_distance(a, ta, b, tb);
}

AlignResult align(const Template& tmpl, const CloudRef& object, const AlignOptions& options) {
  check_template(tmpl, "template");
  check_cloud(object, "object", kMinObjectPoints);
  check_options(options);
  const auto obj = prepare_object(object, options);
  if (!(obj->rms > 1e-9)) throw std::invalid_argument("object: all points coincide");
  return align_prepared(prepare_template(tmpl, options), *obj, options);
}

}  // namespace graspxfer
