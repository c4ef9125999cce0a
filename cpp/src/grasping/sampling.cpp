// Model-free grasp sampling (sampling.hpp): support completion and antipodal candidates.
#include "graspxfer/grasping/sampling.hpp"

#include "core/detail/point_search.hpp"
#include "core/detail/timer.hpp"
#include "grasping/fields.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <string>
#include <unordered_map>

namespace graspxfer {
namespace {

// More swept points than this is no object on a table (a 1 m tall 1 m wide box at 4 mm is ~4e5).
constexpr double kMaxCompletionPoints = 4e6;

// A seen surface whose normals make more than about 70 degrees with the camera's rays, on
// average, turns away from the camera: a limb, not an edge (support_completion()).
constexpr double kLimbCos = 0.35;

// A gap in the part along the closing axis narrower than this admits no finger (5 mm: half the
// thickness of the default gripper's fingers).
constexpr double kFingerGap = 0.005;

// Indices of a farthest-point subsample of at most k rows (starts from the point farthest from
// the centroid: the result depends only on the points).
std::vector<Eigen::Index> farthest_indices(const Cloud& p, Eigen::Index k) {
  const Eigen::Index n = p.rows();
  std::vector<Eigen::Index> out;
  if (n == 0 || k <= 0) return out;
  if (k >= n) {
    out.resize(static_cast<std::size_t>(n));
    std::iota(out.begin(), out.end(), Eigen::Index{0});
    return out;
  }
  const Eigen::RowVector3d c = p.colwise().mean();
  Eigen::Index cur;
  (p.rowwise() - c).rowwise().squaredNorm().maxCoeff(&cur);
  Eigen::VectorXd d = Eigen::VectorXd::Constant(n, std::numeric_limits<double>::infinity());
  out.reserve(static_cast<std::size_t>(k));
  for (Eigen::Index j = 0; j < k; ++j) {
    out.push_back(cur);
    const Eigen::RowVector3d q = p.row(cur);
    for (Eigen::Index i = 0; i < n; ++i) d[i] = std::min(d[i], (p.row(i) - q).squaredNorm());
    d.maxCoeff(&cur);
  }
  return out;
}

// Two unit vectors spanning the plane perpendicular to unit n.
void plane_basis(const Eigen::Vector3d& n, Eigen::Vector3d& u, Eigen::Vector3d& v) {
  const Eigen::Vector3d a = std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  u = n.cross(a).normalized();
  v = n.cross(u);
}

// Along the closing direction y from the seed p: the distance to the nearest model point within
// [min_width, reach] that lies within `radius` of the axis and whose normal is within the friction
// cone (|n . y| >= cos_cone); -1 when there is none. Balls of the search radius along the axis
// (at most 200 of them, whatever the options).
double far_contact(const detail::KdTree& tree, const Cloud& P, const Cloud& N, const Eigen::Vector3d& p,
                   const Eigen::Vector3d& y, double min_width, double reach, double radius, double cos_cone) {
  double t_far = -1.0;
  const double r2 = radius * radius;
  const double step = std::max(radius, reach / 200.0);
  for (double t = std::max(min_width, radius); t <= reach + step && t_far < 0.0; t += step) {
    const Eigen::RowVector3d c = (p + t * y).transpose();
    double best_t = std::numeric_limits<double>::infinity();
    tree.for_each_within(c, std::max(r2, 0.25 * step * step), [&](Eigen::Index r) {
      const Eigen::Vector3d x = P.row(r).transpose();
      const double tt = (x - p).dot(y);
      if (tt < min_width || tt > reach) return;
      if (((x - p) - tt * y).norm() > radius) return;
      if (std::abs(N.row(r).dot(y.transpose())) < cos_cone) return;
      best_t = std::min(best_t, tt);
    });
    if (std::isfinite(best_t)) t_far = best_t;
  }
  return t_far;
}

}  // namespace

void check_sampling_options(const SamplingOptions& o, const char* name) {
  fields::check_fields(o, std::string(name) + ".");
}

SupportModel support_completion(const CloudRef& cloud, const CloudRef& normals,
                                const std::optional<Eigen::Vector4d>& table_plane, const SamplingOptions& o,
                                const std::optional<Eigen::Vector3d>& viewpoint) {
  check_cloud(cloud, "cloud");
  if (viewpoint && !viewpoint->allFinite()) throw std::invalid_argument("viewpoint: must be finite");
  if (normals.rows() != cloud.rows())
    throw std::invalid_argument("normals: " + std::to_string(normals.rows()) + " rows for " +
                                std::to_string(cloud.rows()) + " points");
  if (!normals.allFinite()) throw std::invalid_argument("normals: must be finite");
  check_sampling_options(o, "options");
  SupportModel m;
  m.points = cloud;
  m.normals = normals;
  m.observed_count = cloud.rows();
  for (Eigen::Index i = 0; i < m.normals.rows(); ++i) {
    const double len = m.normals.row(i).norm();
    m.normals.row(i) = len > 0.0 ? Eigen::RowVector3d(m.normals.row(i) / len) : Eigen::RowVector3d(0.0, 0.0, 1.0);
  }
  if (!table_plane || !o.support_completion) return m;
  if (!table_plane->allFinite() || table_plane->head<3>().norm() < 1e-9)
    throw std::invalid_argument("table_plane: (a, b, c, d) needs a finite, non-zero normal (a, b, c)");
  const double scale = table_plane->head<3>().norm();
  const Eigen::Vector3d up = table_plane->head<3>() / scale;
  const double d0 = (*table_plane)[3] / scale;
  Eigen::Vector3d ex, ey;
  plane_basis(up, ex, ey);
  const double step = o.completion_step;

  // The footprint on a grid: per cell the highest point seen over it.
  struct Cell {
    double top = -std::numeric_limits<double>::infinity();
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();
    int count = 0;
    double grazing = 0.0;  // sum over its points of |cos| between the normal and the camera ray
  };
  // (i, j) as one 64-bit key, i in the high half (both within +-2^30, two's complement 32 bits).
  auto key = [](long i, long j) {
    return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(i)) << 32) | static_cast<std::uint32_t>(j);
  };
  std::unordered_map<std::uint64_t, Cell> grid;
  grid.reserve(static_cast<std::size_t>(cloud.rows()));
  long imin = std::numeric_limits<long>::max(), imax = std::numeric_limits<long>::min();
  for (Eigen::Index r = 0; r < cloud.rows(); ++r) {
    const Eigen::Vector3d p = cloud.row(r).transpose();
    const double h = up.dot(p) + d0;
    if (!(h > 0.0)) continue;  // on or under the table: no column
    const Eigen::Vector2d q(ex.dot(p), ey.dot(p));
    const long i = static_cast<long>(std::floor(q.x() / step)), j = static_cast<long>(std::floor(q.y() / step));
    if (std::abs(i) > (1L << 30) || std::abs(j) > (1L << 30)) continue;
    imin = std::min(imin, i);
    imax = std::max(imax, i);
    Cell& c = grid[key(i, j)];
    c.top = std::max(c.top, h);
    c.centre += q;
    ++c.count;
    if (viewpoint) {
      const Eigen::Vector3d ray = p - *viewpoint;
      const double len = ray.norm() * m.normals.row(r).norm();
      c.grazing += len > 0.0 ? std::abs(m.normals.row(r).dot(ray.transpose())) / len : 1.0;
    }
  }
  // Close one-cell holes of the sampling (a sparse view leaves gaps between points): a cell with
  // occupied cells on both sides along a grid axis counts as occupied for the outline test.
  auto occupied = [&](long i, long j) { return grid.count(key(i, j)) != 0; };
  auto inside = [&](long i, long j) {
    return occupied(i, j) || (occupied(i - 1, j) && occupied(i + 1, j)) || (occupied(i, j - 1) && occupied(i, j + 1));
  };
  // Bound the work before doing it: a cloud that is not in metres (or a plane far from it) would
  // sweep columns of millions of points.
  double column_points = 0.0;
  for (const auto& kv : grid) column_points += std::max(0.0, kv.second.top / step);
  if (column_points > kMaxCompletionPoints) {
    std::ostringstream m;
    m << "cloud: its support completion would sweep about " << column_points << " points (the cloud reaches "
      << std::max_element(grid.begin(), grid.end(),
                          [](const auto& a, const auto& b) { return a.second.top < b.second.top; })
             ->second.top
      << " m above the table plane); clouds are in metres and the plane must be the one the object rests on";
    throw std::invalid_argument(m.str());
  }
  // The outline: per boundary cell its outward direction; with a viewpoint, whether it is a limb.
  struct Edge {
    long i, j;
    Eigen::Vector2d out, q;
    double top;
    bool hidden = false;   // faces away from the camera, with the table beyond it unseen
    double grazing = 1.0;  // mean |cos| of the ray and the seen normals over its 3 x 3 cells
    bool limb = false;
    Eigen::Vector2d away = Eigen::Vector2d::Zero();  // the ray's direction across the table
    double depth = 0.0;                              // how far a round part goes on behind it
  };
  std::vector<Edge> edges;
  for (const auto& [k, c] : grid) {
    const long i = static_cast<long>(static_cast<std::int32_t>(static_cast<std::uint32_t>(k >> 32)));
    const long j = static_cast<long>(static_cast<std::int32_t>(static_cast<std::uint32_t>(k & 0xffffffffu)));
    // Outward direction: away from the occupied cells within two cells.
    Eigen::Vector2d out = Eigen::Vector2d::Zero();
    bool boundary = false;
    for (long di = -2; di <= 2; ++di)
      for (long dj = -2; dj <= 2; ++dj) {
        if (di == 0 && dj == 0) continue;
        if (!inside(i + di, j + dj)) {
          out += Eigen::Vector2d(static_cast<double>(di), static_cast<double>(dj)).normalized();
          if (std::abs(di) + std::abs(dj) == 1) boundary = true;
        }
      }
    if (!boundary || out.norm() < 1e-9) continue;
    Edge e{i, j, out.normalized(), c.centre / c.count, c.top};
    if (viewpoint) {
      // The camera ray to the cell's top: a boundary that faces away from it (within 60 degrees)
      // hides the table beyond it for top / tan(elevation); more than two cells of that is unseen.
      const Eigen::Vector3d top_point = e.q.x() * ex + e.q.y() * ey + (e.top - d0) * up;
      const Eigen::Vector3d ray = top_point - *viewpoint;
      const double down = -ray.dot(up);
      const Eigen::Vector3d across = ray + down * up;
      const Eigen::Vector2d v(across.dot(ex), across.dot(ey));
      if (v.norm() > 1e-9 && e.out.dot(v.normalized()) > 0.5) {
        e.hidden = !(down > 0.0) || e.top * v.norm() > 2.0 * step * down;
        e.away = v.normalized();
        // A ball of radius R on the table seen at elevation el has its limb at R (1 + cos el) and
        // its far side R (1 - sin el) beyond it (a can lying across the view the same).
        const double sin_e = std::max(0.0, down) / ray.norm(), cos_e = v.norm() / ray.norm();
        e.depth = e.top * (1.0 - sin_e) / (1.0 + cos_e);
      }
      double sum = 0.0;
      int n = 0;
      for (long di = -1; di <= 1; ++di)
        for (long dj = -1; dj <= 1; ++dj) {
          const auto it = grid.find(key(i + di, j + dj));
          if (it == grid.end()) continue;
          sum += it->second.grazing;
          n += it->second.count;
        }
      e.grazing = n > 0 ? sum / n : 1.0;
    }
    edges.push_back(e);
  }
  if (viewpoint) {
    // A hidden boundary where the seen surface turns away from the camera (the median over the
    // hidden boundary cells within two cells of the mean |cos| under kLimbCos) is a limb: the
    // part goes on behind it, unseen, and a wall swept down from it would lie inside the part.
    std::unordered_map<std::uint64_t, std::size_t> hidden_at;
    for (std::size_t e = 0; e < edges.size(); ++e)
      if (edges[e].hidden) hidden_at.emplace(key(edges[e].i, edges[e].j), e);
    std::vector<double> near;
    for (Edge& e : edges) {
      if (!e.hidden) continue;
      near.clear();
      for (long di = -2; di <= 2; ++di)
        for (long dj = -2; dj <= 2; ++dj) {
          const auto it = hidden_at.find(key(e.i + di, e.j + dj));
          if (it != hidden_at.end()) near.push_back(edges[it->second].grazing);
        }
      std::nth_element(near.begin(), near.begin() + static_cast<std::ptrdiff_t>(near.size() / 2), near.end());
      e.limb = near[near.size() / 2] < kLimbCos;
    }
  }
  std::vector<Eigen::RowVector3d> pts, nrm;
  for (const Edge& e : edges) {
    // A limb's wall goes where a round part (a ball, a can lying down) resting on the table would
    // have its far side: `depth` further along the ray.
    const Eigen::Vector2d q = e.limb ? Eigen::Vector2d(e.q + e.depth * e.away) : e.q;
    const Eigen::Vector3d n = e.out.x() * ex + e.out.y() * ey;
    const Eigen::Vector3d base = q.x() * ex + q.y() * ey - d0 * up;  // on the table plane
    // The column from just above the table up to below the top seen point (that one is observed).
    for (double h = 0.5 * step; h < e.top - 0.5 * step; h += step) {
      pts.emplace_back((base + h * up).transpose());
      nrm.emplace_back(n.transpose());
    }
  }
  (void)imin;
  (void)imax;
  // Deterministic order whatever the hash map's: sort the added rows lexicographically.
  std::vector<std::size_t> order(pts.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const auto& p = pts[a];
    const auto& q = pts[b];
    if (p.x() != q.x()) return p.x() < q.x();
    if (p.y() != q.y()) return p.y() < q.y();
    return p.z() < q.z();
  });
  m.completed_count = static_cast<Eigen::Index>(pts.size());
  m.points.conservativeResize(m.observed_count + m.completed_count, 3);
  m.normals.conservativeResize(m.observed_count + m.completed_count, 3);
  for (std::size_t k = 0; k < order.size(); ++k) {
    m.points.row(m.observed_count + static_cast<Eigen::Index>(k)) = pts[order[k]];
    m.normals.row(m.observed_count + static_cast<Eigen::Index>(k)) = nrm[order[k]];
  }
  return m;
}

SampledGrasps sample_grasps(const SupportModel& model, const GraspEvaluator& evaluator,
                            const std::optional<Eigen::Vector4d>& table_plane, const Eigen::Vector3d& viewpoint,
                            const SamplingOptions& o) {
  const auto t0 = detail::Clock::now();
  check_sampling_options(o, "options");
  check_cloud(model.points, "model.points");
  if (model.normals.rows() != model.points.rows() || !model.normals.allFinite())
    throw std::invalid_argument("model.normals: one finite normal per point is needed");
  if (!viewpoint.allFinite()) throw std::invalid_argument("viewpoint: must be finite");
  std::optional<Eigen::Vector3d> up;
  double d0 = 0.0;
  if (table_plane) {
    if (!table_plane->allFinite() || table_plane->head<3>().norm() < 1e-9)
      throw std::invalid_argument("table_plane: (a, b, c, d) needs a finite, non-zero normal (a, b, c)");
    const double s = table_plane->head<3>().norm();
    up = table_plane->head<3>() / s;
    d0 = (*table_plane)[3] / s;
  }
  const QualityOptions& q = evaluator.options();
  const double cos_cone = std::cos(std::atan(q.friction));
  const double max_tilt_sin = std::sin(o.max_axis_tilt);
  const double reach = q.max_opening;
  const double radius = q.search_radius;
  const Cloud& P = model.points;
  const Cloud& N = model.normals;
  const detail::KdTree tree(P);
  const Eigen::Vector3d centroid = P.colwise().mean().transpose();
  const double rms = std::max(1e-9, std::sqrt((P.rowwise() - centroid.transpose()).rowwise().squaredNorm().mean()));

  SampledGrasps out;
  const std::vector<Eigen::Index> seeds = farthest_indices(P, o.num_seeds);
  out.seeds = static_cast<int>(seeds.size());
  struct Cand {
    Grasp grasp;
    GraspQuality quality;
    double score;
  };
  std::vector<Cand> cands;
  std::vector<double> along;
  for (const Eigen::Index s : seeds) {
    const Eigen::Vector3d p = P.row(s).transpose();
    Eigen::Vector3d n = N.row(s).transpose();
    // Outward: a seen surface faces the camera; a completion normal is outward already.
    if (s < model.observed_count && n.dot(viewpoint - p) < 0.0) n = -n;
    if (up && std::abs(n.dot(*up)) > max_tilt_sin) continue;
    const Eigen::Vector3d y = -n;
    // The far contact: the nearest model point along +y, within the opening, facing +y.
    const double t_far = far_contact(tree, P, N, p, y, o.min_width, reach, radius, cos_cone);
    if (t_far < 0.0) continue;
    Eigen::Vector3d centre = p + 0.5 * t_far * y;
    // Approach: perpendicular to y, nearest straight down (or away from the camera).
    Eigen::Vector3d z = up ? Eigen::Vector3d(-*up) : Eigen::Vector3d(centre - viewpoint);
    z -= z.dot(y) * y;
    if (z.norm() < 1e-6) continue;
    z.normalize();
    if (up) {
      const double h = up->dot(centre) + d0;
      const double low = o.finger_tip + o.tip_clearance;
      if (h < low) centre += (low - h) * *up;
    }
    Grasp g;
    g.name = "sampled";
    g.width = t_far;
    g.tags = {"source: sampled"};
    Eigen::Matrix3d R;
    R.col(0) = y.cross(z);
    R.col(1) = y;
    R.col(2) = z;
    g.pose.linear() = R;
    g.pose.translation() = centre;
    ++out.candidates;
    GraspQuality gq = evaluator.evaluate(g);
    if (!gq.ok()) continue;
    // Centre the jaws on the contacts the evaluator found, so that both touch at once (a jaw that
    // touches first pushes the part), and re-evaluate there.
    const double mid = 0.5 * (gq.contacts.row(0).transpose() - centre + gq.contacts.row(1).transpose() - centre).dot(y);
    if (std::abs(mid) > 1e-4) {
      Grasp moved = g;
      moved.pose.translation() = centre + mid * y;
      GraspQuality mq = evaluator.evaluate(moved);
      if (mq.ok()) {
        g = std::move(moved);
        gq = std::move(mq);
        centre = g.pose.translation();
      }
    }
    // The jaws pass the part where it is widest: the model's extent along the axis, within the
    // pads' width and above the fingertips, that joins the contacts without a gap a finger fits.
    {
      const Eigen::Vector3d x = g.pose.linear().col(0);
      const double half = 0.5 * g.width;
      along.clear();
      tree.for_each_within(centre.transpose(), (reach + o.finger_tip) * (reach + o.finger_tip), [&](Eigen::Index r) {
        const Eigen::Vector3d d = P.row(r).transpose() - centre;
        const double t = d.dot(y);
        if (std::abs(d.dot(x)) <= 0.5 * o.finger_width && d.dot(z) <= o.finger_tip && std::abs(t) <= reach)
          along.push_back(t);
      });
      std::sort(along.begin(), along.end());
      double lo = -half, hi = half;
      for (double t : along)  // outwards from the contacts, until a gap a finger fits
        if (t > hi) {
          if (t - hi > kFingerGap) break;
          hi = t;
        }
      for (auto it = along.rbegin(); it != along.rend(); ++it)
        if (*it < lo) {
          if (lo - *it > kFingerGap) break;
          lo = *it;
        }
      if (hi - lo > g.width + 1e-3) {
        if (hi - lo > reach) continue;
        Grasp wide = g;
        wide.width = hi - lo;
        wide.pose.translation() = centre + 0.5 * (lo + hi) * y;
        GraspQuality wq = evaluator.evaluate(wide);
        if (!wq.ok()) continue;
        g = std::move(wide);
        gq = std::move(wq);
        centre = g.pose.translation();
      }
    }
    ++out.valid;
    const double score = gq.antipodal_score - o.com_weight * (centre - centroid).norm() / rms;
    cands.push_back({std::move(g), std::move(gq), score});
  }
  std::stable_sort(cands.begin(), cands.end(), [](const Cand& a, const Cand& b) { return a.score > b.score; });
  const double cos_sep = std::cos(20.0 * M_PI / 180.0);
  for (Cand& c : cands) {
    if (static_cast<int>(out.grasps.size()) >= o.max_grasps) break;
    bool near = false;
    for (const Grasp& g : out.grasps)
      near = near || ((g.pose.translation() - c.grasp.pose.translation()).norm() < o.min_separation &&
                      std::abs(g.pose.linear().col(1).dot(c.grasp.pose.linear().col(1))) > cos_sep);
    if (near) continue;
    c.grasp.name = "sampled" + std::to_string(out.grasps.size());
    out.grasps.push_back(std::move(c.grasp));
    out.qualities.push_back(std::move(c.quality));
    out.scores.push_back(c.score);
  }
  out.seconds = detail::seconds_since(t0);
  return out;
}

}  // namespace graspxfer
