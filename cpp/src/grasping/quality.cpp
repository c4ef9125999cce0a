// Grasp quality: contacts by a line search along the closing axis, the soft-finger grasp map and
// its isotropy (eq. 20), the Ferrari-Canny L1 epsilon and an antipodal score.
#include "graspxfer/grasping/quality.hpp"
#include "core/detail/parallel.hpp"
#include "grasping/enum_names.hpp"
#include "grasping/fields.hpp"

#include <omp.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>
#include <Eigen/QR>
#include <Eigen/SVD>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace graspxfer {
namespace {

using Wrenches = Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor>;

void check_options(const QualityOptions& o) { fields::check_fields(o, "options."); }

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

// A unit vector perpendicular to n, as close as possible to `hint`.
Eigen::Vector3d perpendicular(const Eigen::Vector3d& n, const Eigen::Vector3d& hint) {
  Eigen::Vector3d t = hint - hint.dot(n) * n;
  if (t.norm() < 1e-6) {
    Eigen::Index i;
    n.cwiseAbs().minCoeff(&i);
    t = Eigen::Vector3d::Unit(i) - n(i) * n;
  }
  return t.normalized();
}

// Vertex (j, s) of prism c in the primitive wrench list: polygon vertex j, torsion sign s.
inline int vertex(int c, int j, int s, int k) { return c * 2 * k + 2 * (j % k) + s; }

using Vec6 = Eigen::Matrix<double, 6, 1>;

// Orthonormal basis of the orthogonal complement of the columns of D (assumed independent).
template <int Cols>
Eigen::Matrix<double, 6, 6 - Cols> complement(const Eigen::Matrix<double, 6, Cols>& D) {
  const Eigen::HouseholderQR<Eigen::Matrix<double, 6, Cols>> qr(D);
  const Eigen::Matrix<double, 6, 6> Q = qr.householderQ();
  return Q.template rightCols<6 - Cols>();
}

// The vector of R^4 orthogonal to a, b and c (generalised cross product, cofactor expansion).
Eigen::Vector4d cross4(const Eigen::Vector4d& a, const Eigen::Vector4d& b, const Eigen::Vector4d& c) {
  auto det3 = [&](int i, int j, int l) {
    return a(i) * (b(j) * c(l) - b(l) * c(j)) - a(j) * (b(i) * c(l) - b(l) * c(i)) + a(l) * (b(i) * c(j) - b(j) * c(i));
  };
  return Eigen::Vector4d(det3(1, 2, 3), -det3(0, 2, 3), det3(0, 1, 3), -det3(0, 1, 2));
}

// Exact facet enumeration of conv(prism_0 U prism_1) in R^6, where prism c (a k-gon of tangential
// forces times the torsion interval) is 3-dimensional. A facet is 5-dimensional and meets each
// prism in a face, so the two faces' dimensions sum to at least 4: (edge, prism), (prism, edge) or
// (2-face, 2-face). (A facet holding a 2-face and a whole prism also holds one of that 2-face's
// edges and the prism, with the same span; one holding both prisms means a flat hull.) Each pair
// that spans 5 dimensions defines a hyperplane, which is a facet when every wrench lies on one side.
double epsilon_of(const Wrenches& W, int k) {
  const double scale = std::max(1.0, W.cwiseAbs().maxCoeff());
  const double rank_tol = 1e-9;
  const double side_tol = 1e-9 * scale;
  {
    Eigen::Matrix<double, 6, Eigen::Dynamic> D = (W.bottomRows(W.rows() - 1).rowwise() - W.row(0)).transpose();
    Eigen::ColPivHouseholderQR<Eigen::Matrix<double, 6, Eigen::Dynamic>> qr(D);
    qr.setThreshold(1e-10);
    if (qr.rank() < 6) return 0.0;  // a flat hull has no interior
  }
  auto w = [&](int idx) -> Vec6 { return W.row(idx).transpose(); };

  double best = std::numeric_limits<double>::infinity();
  bool found = false;
  auto consider = [&](const Vec6& u_raw, const Vec6& on_plane) {
    const double len = u_raw.norm();
    const Vec6 u = u_raw / len;
    const double c = on_plane.dot(u);
    const Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 256, 1> d = W * u;
    if (d.maxCoeff() - c <= side_tol) {
      best = std::min(best, c);  // every wrench on the u <= c side: outward normal u
      found = true;
    } else if (d.minCoeff() - c >= -side_tol) {
      best = std::min(best, -c);
      found = true;
    }
  };

  // Per prism: its directions and their complement; per 2-face: directions and complement.
  struct Face2 {
    Vec6 p, e1, e2;
    Eigen::Matrix<double, 6, 4> B;
  };
  std::array<Eigen::Matrix<double, 6, 3>, 2> prism_complement;
  std::array<Vec6, 2> prism_point;
  std::array<std::vector<Face2>, 2> faces;
  for (int c = 0; c < 2; ++c) {
    const Vec6 o = w(vertex(c, 0, 0, k));
    Eigen::Matrix<double, 6, 3> P;
    P << w(vertex(c, 1, 0, k)) - o, w(vertex(c, 2, 0, k)) - o, w(vertex(c, 0, 1, k)) - o;
    prism_complement[static_cast<std::size_t>(c)] = complement<3>(P);
    prism_point[static_cast<std::size_t>(c)] = o;
    auto add = [&](int a, int b, int d) {
      Face2 f;
      f.p = w(a);
      f.e1 = w(b) - f.p;
      f.e2 = w(d) - f.p;
      Eigen::Matrix<double, 6, 2> E;
      E << f.e1, f.e2;
      f.B = complement<2>(E);
      faces[static_cast<std::size_t>(c)].push_back(f);
    };
    for (int j = 0; j < k; ++j) add(vertex(c, j, 0, k), vertex(c, j + 1, 0, k), vertex(c, j, 1, k));  // sides
    for (int s = 0; s < 2; ++s) add(vertex(c, 0, s, k), vertex(c, 1, s, k), vertex(c, 2, s, k));      // caps
  }

  // (edge of one prism, the other prism): u = B z with z in R^3 orthogonal to the projected edge
  // direction and to the projected vector joining the two.
  for (int c = 0; c < 2; ++c) {
    const auto& B = prism_complement[static_cast<std::size_t>(1 - c)];
    const Vec6& o = prism_point[static_cast<std::size_t>(1 - c)];
    auto edge = [&](int a, int b) {
      const Eigen::Vector3d d = B.transpose() * (w(b) - w(a));
      const Eigen::Vector3d g = B.transpose() * (o - w(a));
      const Eigen::Vector3d z = d.cross(g);
      if (z.norm() <= rank_tol * d.norm() * g.norm() || z.norm() == 0.0) return;
      consider(B * z, w(a));
    };
    for (int j = 0; j < k; ++j) {
      edge(vertex(c, j, 0, k), vertex(c, j + 1, 0, k));
      edge(vertex(c, j, 1, k), vertex(c, j + 1, 1, k));
      edge(vertex(c, j, 0, k), vertex(c, j, 1, k));
    }
  }
  // (2-face, 2-face): u = B_f0 z with z in R^4 orthogonal to the projected directions of f1 and
  // the projected vector joining the faces.
  for (const Face2& f0 : faces[0]) {
    for (const Face2& f1 : faces[1]) {
      const Eigen::Vector4d a = f0.B.transpose() * f1.e1, b = f0.B.transpose() * f1.e2,
                            g = f0.B.transpose() * (f1.p - f0.p);
      const Eigen::Vector4d z = cross4(a, b, g);
      const double zn = z.norm();
      if (zn <= rank_tol * a.norm() * b.norm() * g.norm() || zn == 0.0) continue;
      consider(f0.B * z, f0.p);
    }
  }
  if (!found || !(best > side_tol)) return 0.0;
  return best;
}

}  // namespace

const char* to_string(QualityStatus status) { return enums::name_of(status); }

Eigen::Matrix<double, 6, 8> grasp_map(const ContactPair& contacts, const ContactPair& normals,
                                      const Eigen::Vector3d& reference, double characteristic_length) {
  if (!(characteristic_length > 0.0)) throw std::invalid_argument("characteristic_length: must be positive");
  Eigen::Matrix<double, 6, 8> G = Eigen::Matrix<double, 6, 8>::Zero();
  for (int i = 0; i < 2; ++i) {
    const Eigen::Vector3d p = contacts.row(i).transpose() - reference;
    G.block<3, 3>(0, 3 * i).setIdentity();
    G.block<3, 3>(3, 3 * i) = skew(p) / characteristic_length;
    G.block<3, 1>(3, 6 + i) = normals.row(i).transpose().normalized();
  }
  return G;
}

Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor> primitive_wrenches(
    const ContactPair& contacts, const ContactPair& inward_normals, const Eigen::Vector3d& reference,
    double characteristic_length, double friction, double torsional_friction, int edges,
    const Eigen::Vector3d& tangent) {
  if (!(characteristic_length > 0.0)) throw std::invalid_argument("characteristic_length: must be positive");
  if (edges < 3) throw std::invalid_argument("edges: at least 3, got " + std::to_string(edges));
  if (!(friction >= 0.0) || !(torsional_friction >= 0.0))
    throw std::invalid_argument("friction, torsional_friction: must be >= 0");
  Wrenches W(4 * edges, 6);
  for (int c = 0; c < 2; ++c) {
    const Eigen::Vector3d n = inward_normals.row(c).transpose().normalized();
    const Eigen::Vector3d p = contacts.row(c).transpose() - reference;
    const Eigen::Vector3d t1 = perpendicular(n, tangent);
    const Eigen::Vector3d t2 = n.cross(t1);
    for (int j = 0; j < edges; ++j) {
      const double th = 2.0 * M_PI * j / edges;
      const Eigen::Vector3d f = n + friction * (std::cos(th) * t1 + std::sin(th) * t2);
      const Eigen::Vector3d tau = p.cross(f);
      for (int s = 0; s < 2; ++s) {
        const double torsion = (s == 0 ? -1.0 : 1.0) * torsional_friction;
        const Eigen::Index row = vertex(c, j, s, edges);
        W.block<1, 3>(row, 0) = f.transpose();
        W.block<1, 3>(row, 3) = ((tau + torsion * n) / characteristic_length).transpose();
      }
    }
  }
  return W;
}

double ferrari_canny_l1(const ContactPair& contacts, const ContactPair& inward_normals,
                        const Eigen::Vector3d& reference, double characteristic_length, double friction,
                        double torsional_friction, int edges, const Eigen::Vector3d& tangent) {
  const Wrenches W = primitive_wrenches(contacts, inward_normals, reference, characteristic_length, friction,
                                        torsional_friction, edges, tangent);
  return epsilon_of(W, edges);
}

struct GraspEvaluator::Impl {
  Cloud cloud;
  Cloud normals;  // unit length
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  QualityOptions options;
  Eigen::Vector3d reference = Eigen::Vector3d::Zero();
  double length = 1.0;

  GraspQuality evaluate(const Grasp& grasp) const;

  using AxisPoints = std::vector<std::pair<double, int>>;  // (s along the closing axis, point index)
  // The points within search_radius of the segment [centre - h y, centre + h y].
  AxisPoints near_axis(const Eigen::Vector3d& centre, const Eigen::Vector3d& y, double h) const;
  // Each jaw's contact patch (the points within contact_depth of the first one it meets, s in
  // [s_min, s_max]) into q: centroid, mean normal, offset from the axis; axis_point: each patch's
  // point nearest the axis. True when a patch's normals cancel out.
  bool contact_patches(const AxisPoints& near, double s_min, double s_max, const Eigen::Vector3d& centre,
                       const Eigen::Vector3d& y, GraspQuality& q, std::array<int, 2>& axis_point) const;
  // q.axis_tolerances: axis_tolerance grown to the cloud's spacing at each patch's axis point, up to
  // search_radius.
  void spacing_tolerances(GraspQuality& q, const std::array<int, 2>& axis_point) const;
};

GraspEvaluator::GraspEvaluator(const CloudRef& cloud, const CloudRef& normals, const QualityOptions& options) {
  check_cloud(cloud, "cloud");
  check_options(options);
  if (normals.rows() != cloud.rows()) {
    std::ostringstream msg;
    msg << "normals: expected one per point (" << cloud.rows() << "), got " << normals.rows();
    throw std::invalid_argument(msg.str());
  }
  check_normals(normals, "normals");
  auto impl = std::make_shared<Impl>();
  impl->cloud = cloud;
  impl->normals = normals;
  for (Eigen::Index i = 0; i < normals.rows(); ++i) {
    const double len = normals.row(i).norm();
    if (!(len > 0.0)) throw std::invalid_argument("normals: row " + std::to_string(i) + " has zero length");
    impl->normals.row(i) /= len;
  }
  impl->options = options;
  impl->reference = options.centre_of_mass ? *options.centre_of_mass : Eigen::Vector3d(cloud.colwise().mean());
  if (options.characteristic_length > 0.0) {
    impl->length = options.characteristic_length;
  } else {
    impl->length = std::sqrt((cloud.rowwise() - impl->reference.transpose()).rowwise().squaredNorm().mean());
    if (!(impl->length > 0.0))
      throw std::invalid_argument("cloud: RMS radius is zero (all points at the reference); set characteristic_length");
  }
  pcl::PointCloud<pcl::PointXYZ>::Ptr pc(new pcl::PointCloud<pcl::PointXYZ>);
  pc->resize(static_cast<std::size_t>(cloud.rows()));
  for (Eigen::Index i = 0; i < cloud.rows(); ++i)
    (*pc)[static_cast<std::size_t>(i)] = pcl::PointXYZ(static_cast<float>(cloud(i, 0)), static_cast<float>(cloud(i, 1)),
                                                       static_cast<float>(cloud(i, 2)));
  impl->tree.setSortedResults(false);
  impl->tree.setInputCloud(pc);
  impl_ = std::move(impl);
}

GraspEvaluator::Impl::AxisPoints GraspEvaluator::Impl::near_axis(const Eigen::Vector3d& centre,
                                                                 const Eigen::Vector3d& y, double h) const {
  const double r = options.search_radius;
  // A chain of balls that covers the cylinder of radius r around the segment (ball radius
  // r sqrt(2), centres 2r apart), then exact tests.
  std::vector<int> found;
  const int balls = std::max(1, static_cast<int>(std::ceil(h / r)));
  const double step = (balls > 1) ? 2.0 * h / (balls - 1) : 0.0;
  const double ball = std::sqrt(r * r + 0.25 * step * step) * (1.0 + 1e-6) + 1e-9;
  std::vector<int> idx;
  std::vector<float> d2;
  for (int b = 0; b < balls; ++b) {
    const Eigen::Vector3d q0 = balls > 1 ? Eigen::Vector3d(centre - h * y + b * step * y) : centre;
    const pcl::PointXYZ query(static_cast<float>(q0.x()), static_cast<float>(q0.y()), static_cast<float>(q0.z()));
    if (tree.radiusSearch(query, ball, idx, d2) > 0) found.insert(found.end(), idx.begin(), idx.end());
  }
  std::sort(found.begin(), found.end());
  found.erase(std::unique(found.begin(), found.end()), found.end());
  AxisPoints near;
  for (int i : found) {
    const Eigen::Vector3d d = cloud.row(i).transpose() - centre;
    const double s = d.dot(y);
    const double rho2 = std::max(0.0, d.squaredNorm() - s * s);
    if (rho2 > r * r || std::abs(s) > h) continue;
    near.emplace_back(s, i);
  }
  return near;
}

bool GraspEvaluator::Impl::contact_patches(const AxisPoints& near, double s_min, double s_max,
                                           const Eigen::Vector3d& centre, const Eigen::Vector3d& y, GraspQuality& q,
                                           std::array<int, 2>& axis_point) const {
  const QualityOptions& o = options;
  bool normals_cancel = false;
  for (int k = 0; k < 2; ++k) {
    const Eigen::Vector3d jaw = (k == 0 ? -1.0 : 1.0) * y;  // from the centre towards this jaw
    Eigen::Vector3d c = Eigen::Vector3d::Zero(), n = Eigen::Vector3d::Zero();
    int count = 0;
    double nearest_rho2 = std::numeric_limits<double>::infinity();
    for (const auto& [s, i] : near) {
      if (k == 0 ? s > s_min + o.contact_depth : s < s_max - o.contact_depth) continue;
      const Eigen::Vector3d d = cloud.row(i).transpose() - centre;
      const double rho2 = d.squaredNorm() - s * s;
      if (rho2 < nearest_rho2) {
        nearest_rho2 = rho2;
        axis_point[static_cast<std::size_t>(k)] = i;
      }
      c += cloud.row(i).transpose();
      Eigen::Vector3d ni = normals.row(i).transpose();
      if (!o.oriented_normals && ni.dot(jaw) < 0.0) ni = -ni;
      n += ni;
      ++count;
    }
    c /= count;
    if (n.norm() < 1e-9 * count) normals_cancel = true;
    q.contacts.row(k) = c.transpose();
    q.normals.row(k) = n.normalized().transpose();
    const Eigen::Vector3d d = c - centre;
    q.axis_offsets(k) = std::sqrt(std::max(0.0, d.squaredNorm() - std::pow(d.dot(y), 2)));
  }
  return normals_cancel;
}

void GraspEvaluator::Impl::spacing_tolerances(GraspQuality& q, const std::array<int, 2>& axis_point) const {
  // Where the surface is sampled every 5 mm, the only point near the axis can lie a spacing away from it.
  for (int k = 0; k < 2; ++k) {
    double tolerance = options.axis_tolerance;
    const int i = axis_point[static_cast<std::size_t>(k)];
    if (i >= 0 && options.search_radius > tolerance) {
      std::vector<int> idx(2);
      std::vector<float> d2(2);
      const pcl::PointXYZ query(static_cast<float>(cloud(i, 0)), static_cast<float>(cloud(i, 1)),
                                static_cast<float>(cloud(i, 2)));
      const int found_k = tree.nearestKSearch(query, 2, idx, d2);
      double spacing = 0.0;
      for (int m = 0; m < found_k; ++m)
        if (idx[static_cast<std::size_t>(m)] != i)
          spacing = std::max(spacing, std::sqrt(static_cast<double>(d2[static_cast<std::size_t>(m)])));
      tolerance = std::min(options.search_radius, std::max(tolerance, spacing));
    }
    q.axis_tolerances(k) = tolerance;
  }
}

GraspQuality GraspEvaluator::Impl::evaluate(const Grasp& grasp) const {
  const auto t0 = std::chrono::steady_clock::now();
  check_grasp(grasp, "grasp");
  const QualityOptions& o = options;
  GraspQuality q;
  const Eigen::Vector3d centre = grasp.pose.translation();
  const Eigen::Vector3d y = grasp.pose.linear().col(1);
  const double h = 0.5 * grasp.width;
  const double r = o.search_radius;

  // Each jaw closes from its end of the opening and stops at the first object point it meets: the
  // -y jaw at the least s, the +y jaw at the greatest. The centre need not lie between them (a
  // part thinner than the cloud's spacing, or off the grasp centre), but they must be two
  // surfaces: points all within contact_depth of each other are one seen face whose far side is
  // unseen (a partial view, a hole), and no jaw would have anything to press against.
  const AxisPoints near = near_axis(centre, y, h);
  for (const auto& [s, i] : near) q.points_near_axis(s > 0.0 ? 1 : 0) += 1;
  auto finish = [&](QualityStatus st, std::string why) {
    q.status = st;
    q.reason = std::move(why);
    q.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return q;
  };
  if (near.empty()) {
    std::ostringstream msg;
    msg << "no object point within " << r << " of the grasp axis inside the opening (" << grasp.width << ")";
    return finish(QualityStatus::NoContact, msg.str());
  }
  double s_min = near.front().first, s_max = s_min;
  for (const auto& [s, i] : near) {
    s_min = std::min(s_min, s);
    s_max = std::max(s_max, s);
  }
  if (s_max - s_min <= o.contact_depth) {
    const bool seen_minus = q.points_near_axis(0) >= q.points_near_axis(1);
    std::ostringstream msg;
    msg << "one surface near the grasp axis (its " << near.size() << " points span " << s_max - s_min
        << " <= contact_depth " << o.contact_depth << "), nothing seen for the " << (seen_minus ? "+y" : "-y")
        << " side's jaw to press against";
    return finish(QualityStatus::NoContact, msg.str());
  }

  std::array<int, 2> axis_point{-1, -1};
  const bool normals_cancel = contact_patches(near, s_min, s_max, centre, y, q, axis_point);
  const Eigen::Vector3d c0 = q.contacts.row(0).transpose(), c1 = q.contacts.row(1).transpose();
  q.width = (c1 - c0).norm();
  // Flat parallel pads push along the closing axis (jaw 0 along +y, jaw 1 along -y), so the cone
  // test is against y rather than the line through the patch centroids: on thin parts (a rim, a
  // handle) that line tilts with any lateral offset of the patches that is comparable to the
  // thickness, while the pads still squeeze squarely.
  const Eigen::Vector3d in0 = -q.normals.row(0).transpose(), in1 = -q.normals.row(1).transpose();
  // With ignore_approach_tilt the normals' components along the approach axis z are dropped
  // first: a pad, long along z, rests on the widest section of a flank that slopes along z (a
  // rounded edge, a voxel that mixes a top face with a side wall) instead of pushing the part along
  // the approach, so only the tilt about z (across the pad) can make it slip.
  const Eigen::Vector3d z = grasp.pose.linear().col(2);
  auto cone_angle = [&](const Eigen::Vector3d& inward, const Eigen::Vector3d& push) {
    Eigen::Vector3d v = inward;
    if (o.ignore_approach_tilt) {
      v -= v.dot(z) * z;
      if (v.norm() < 1e-9) return M_PI / 2;  // a face normal to the approach: nothing to squeeze
      v.normalize();
    }
    return std::acos(std::clamp(v.dot(push), -1.0, 1.0));
  };
  q.cone_angles << cone_angle(in0, y), cone_angle(in1, -y);

  if (q.width > o.max_opening) {
    std::ostringstream msg;
    msg << "contacts " << q.width << " apart, wider than the gripper's maximum opening " << o.max_opening;
    return finish(QualityStatus::TooWide, msg.str());
  }
  // The tolerance grows with the cloud's spacing at the contact (the distance from the patch's
  // point nearest the axis to its nearest neighbour), up to search_radius.
  spacing_tolerances(q, axis_point);
  const int worst_offset = q.axis_offsets(0) - q.axis_tolerances(0) >= q.axis_offsets(1) - q.axis_tolerances(1) ? 0 : 1;
  if (q.axis_offsets(worst_offset) > q.axis_tolerances(worst_offset)) {
    std::ostringstream msg;
    msg << "the " << (worst_offset == 0 ? "-y" : "+y") << " contact is " << q.axis_offsets(worst_offset)
        << " from the grasp axis (tolerance " << q.axis_tolerances(worst_offset) << " where the cloud's spacing is "
        << "considered, axis_tolerance " << o.axis_tolerance << ")";
    return finish(QualityStatus::OffAxis, msg.str());
  }
  const double cone = std::atan(o.friction);
  const int worst_angle = q.cone_angles(0) >= q.cone_angles(1) ? 0 : 1;
  if (normals_cancel || q.cone_angles(worst_angle) > cone) {
    std::ostringstream msg;
    if (normals_cancel)
      msg << "the normals of a contact patch cancel out";
    else
      msg << "the closing axis is " << q.cone_angles(worst_angle) * 180.0 / M_PI << " deg from the "
          << (worst_angle == 0 ? "-y" : "+y") << " contact's inward normal, outside the friction cone ("
          << cone * 180.0 / M_PI << " deg for mu = " << o.friction << ")";
    return finish(QualityStatus::OutsideFrictionCone, msg.str());
  }

  const Eigen::JacobiSVD<Eigen::Matrix<double, 6, 8>> svd(grasp_map(q.contacts, q.normals, reference, length));
  const auto& sv = svd.singularValues();
  q.isotropy = sv(5) / sv(0);
  ContactPair inward;
  inward.row(0) = in0.transpose();
  inward.row(1) = in1.transpose();
  q.epsilon = ferrari_canny_l1(q.contacts, inward, reference, length, o.friction, o.torsional_friction,
                               o.friction_cone_edges, grasp.pose.linear().col(0));
  q.antipodal_score = 1.0 - q.cone_angles.maxCoeff() / cone;
  return finish(QualityStatus::Ok, "");
}

GraspQuality GraspEvaluator::evaluate(const Grasp& grasp) const { return impl_->evaluate(grasp); }

std::vector<GraspQuality> GraspEvaluator::evaluate(const std::vector<Grasp>& grasps) const {
  for (std::size_t i = 0; i < grasps.size(); ++i) check_grasp(grasps[i], ("grasps[" + std::to_string(i) + "]").c_str());
  std::vector<GraspQuality> out(grasps.size());
  const int threads = impl_->options.num_threads > 0 ? impl_->options.num_threads : omp_get_max_threads();
  const auto n = static_cast<std::ptrdiff_t>(grasps.size());
  detail::parallel_for(
      n, threads,
      [&](std::ptrdiff_t i) {
        out[static_cast<std::size_t>(i)] = impl_->evaluate(grasps[static_cast<std::size_t>(i)]);
      },
      /*chunk=*/8, /*min_n=*/16);
  return out;
}

const Eigen::Vector3d& GraspEvaluator::reference_point() const { return impl_->reference; }
double GraspEvaluator::characteristic_length() const { return impl_->length; }
const QualityOptions& GraspEvaluator::options() const { return impl_->options; }
Eigen::Index GraspEvaluator::size() const { return impl_->cloud.rows(); }

GraspQuality evaluate_grasp(const CloudRef& cloud, const CloudRef& normals, const Grasp& grasp,
                            const QualityOptions& options) {
  return GraspEvaluator(cloud, normals, options).evaluate(grasp);
}

std::vector<GraspQuality> evaluate_grasps(const CloudRef& cloud, const CloudRef& normals,
                                          const std::vector<Grasp>& grasps, const QualityOptions& options) {
  return GraspEvaluator(cloud, normals, options).evaluate(grasps);
}

}  // namespace graspxfer
