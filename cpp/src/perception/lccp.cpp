// LCCP on our own supervoxels, the container join, normal estimation.
#include "perception/internal.hpp"

#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/console/print.h>
#include <pcl/features/normal_3d.h>
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <numeric>
#include <queue>
#include <sstream>
#include <tuple>

namespace graspxfer {
namespace perception {
using namespace internal;
namespace {

// Supervoxels and their adjacency, for lccp().
struct SupervoxelGraph {
  std::vector<int> label;  // supervoxel of each point
  std::vector<Eigen::Vector3d> centroid, normal;
  std::vector<std::pair<int, int>> edges;  // adjacent supervoxels (a < b), sorted
};

// The voxel adjacency graph (CSR): for each point, the points within `radius`, ascending.
struct Adjacency {
  std::vector<int> off, adj;
};
Adjacency voxel_adjacency(const Cloud& P, double radius) {
  const auto n = static_cast<std::size_t>(P.rows());
  pcl::KdTreeFLANN<pcl::PointXYZ> tree(true);
  tree.setInputCloud(to_pcl(P));
  Adjacency g;
  g.off.assign(n + 1, 0);
  pcl::Indices idx;
  std::vector<float> d2;
  for (std::size_t i = 0; i < n; ++i) {
    const pcl::PointXYZ q(static_cast<float>(P(static_cast<Eigen::Index>(i), 0)),
                          static_cast<float>(P(static_cast<Eigen::Index>(i), 1)),
                          static_cast<float>(P(static_cast<Eigen::Index>(i), 2)));
    tree.radiusSearch(q, radius, idx, d2);
    std::sort(idx.begin(), idx.end());
    for (const auto j : idx)
      if (static_cast<std::size_t>(j) != i) g.adj.push_back(static_cast<int>(j));
    g.off[i + 1] = static_cast<int>(g.adj.size());
  }
  return g;
}

// The seeds on a grid of the seed spacing: in each cell the point nearest the cell's centroid
// (ties: the lower index).
std::vector<int> grid_seeds(const Cloud& P, double seed) {
  std::vector<int> start;
  const Voxels cells = voxelise(P, seed);
  for (std::size_t id = 0; id < cells.counts.size(); ++id) {
    const Eigen::RowVector3d c = cells.centroids.row(static_cast<Eigen::Index>(id));
    int best = -1;
    double bd = std::numeric_limits<double>::infinity();
    for (int k = cells.offsets[id]; k < cells.offsets[id + 1]; ++k) {
      const int i = cells.members[static_cast<std::size_t>(k)];
      const double d = (P.row(i) - c).squaredNorm();
      if (d < bd || (d == bd && i < best)) bd = d, best = i;
    }
    start.push_back(best);
  }
  return start;
}

// The supervoxels (label of each point, `count` of them) as a graph: centroids, normals (the PCA
// normal towards the viewpoint, else the mean point normal) and the adjacent pairs.
SupervoxelGraph supervoxel_graph(const Cloud& P, const Cloud& N, const std::vector<int>& label, std::size_t count,
                                 const Adjacency& a, const Eigen::Vector3d& viewpoint) {
  const auto n = static_cast<std::size_t>(P.rows());
  std::vector<std::vector<int>> m(count);
  for (std::size_t i = 0; i < n; ++i) m[static_cast<std::size_t>(label[i])].push_back(static_cast<int>(i));
  SupervoxelGraph g;
  std::vector<int> id(m.size(), -1);
  for (std::size_t k = 0; k < m.size(); ++k) {
    if (m[k].empty()) continue;
    id[k] = static_cast<int>(g.centroid.size());
    const Cloud S = gather(P, m[k]);
    const Eigen::Vector3d c = S.colwise().mean().transpose();
    Eigen::Vector3d nk = Eigen::Vector3d::Zero();
    for (const int i : m[k]) nk += N.row(i).transpose();
    if (S.rows() >= 3) {
      const Cloud D = S.rowwise() - c.transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(D.transpose() * D);
      const Eigen::Vector3d pca = es.eigenvectors().col(0);
      if (es.info() == Eigen::Success && pca.allFinite()) nk = pca.dot(viewpoint - c) < 0 ? Eigen::Vector3d(-pca) : pca;
    }
    g.centroid.push_back(c);
    g.normal.push_back(nk.norm() > 0 ? Eigen::Vector3d(nk.normalized()) : Eigen::Vector3d::UnitZ());
  }
  g.label.resize(n);
  for (std::size_t i = 0; i < n; ++i) g.label[i] = id[static_cast<std::size_t>(label[i])];
  for (std::size_t i = 0; i < n; ++i)
    for (int e = a.off[i]; e < a.off[i + 1]; ++e) {
      const int u = g.label[i], v = g.label[static_cast<std::size_t>(a.adj[static_cast<std::size_t>(e)])];
      if (u != v) g.edges.emplace_back(std::min(u, v), std::max(u, v));
    }
  std::sort(g.edges.begin(), g.edges.end());
  g.edges.erase(std::unique(g.edges.begin(), g.edges.end()), g.edges.end());
  return g;
}

// Supervoxels after VCCS (Papon et al. CVPR 2013): seeds on a grid of the seed spacing grow over the
// voxel adjacency graph (voxels within cluster_eps, at least the 26-neighbourhood), every voxel taken by the seed it is
// closest to in
//   normal_importance (1 - |n.n_s|) + color_importance |rgb - rgb_s| / 255 + spatial_importance |p - p_s| / seed,
// and no farther than one seed spacing from it; two rounds, the second from the first's centroids.
// Written here rather than taken from PCL: pcl::SupervoxelClustering orders voxels by their address
// in memory, so its result changes from run to run. This one is a function of its input.
SupervoxelGraph make_supervoxels(const Cloud& P, const Colors* C, double res, const SegmentationConfig& cfg) {
  const auto n = static_cast<std::size_t>(P.rows());
  const double seed = cfg.supervoxel_seed;
  const Adjacency a = voxel_adjacency(P, std::max(1.8 * res, cfg.cluster_eps));
  const Cloud N = normals_of(P, std::max(2.0 * res, 0.5 * seed), cfg.viewpoint);
  const auto rgb = [&](std::size_t i) -> Eigen::Vector3d {
    if (!C) return Eigen::Vector3d::Zero();
    return C->row(static_cast<Eigen::Index>(i)).cast<double>().transpose();
  };
  const double wc = C ? cfg.color_importance : 0.0;
  struct Feature {
    Eigen::Vector3d p, n, c;
  };
  std::vector<int> start = grid_seeds(P, seed);  // seed point of each supervoxel
  std::vector<Feature> feat;
  for (const int i : start)
    feat.push_back({P.row(i).transpose(), N.row(i).transpose(), rgb(static_cast<std::size_t>(i))});
  std::vector<int> label(n, -1);
  using Entry = std::tuple<double, int, int>;  // cost, point, supervoxel: ties resolved by index
  const auto grow = [&]() {
    std::fill(label.begin(), label.end(), -1);
    std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> heap;
    const auto flood = [&]() {
      while (!heap.empty()) {
        const auto [cost, i, k] = heap.top();
        heap.pop();
        if (label[static_cast<std::size_t>(i)] >= 0) continue;
        label[static_cast<std::size_t>(i)] = k;
        const Feature& f = feat[static_cast<std::size_t>(k)];
        for (int e = a.off[static_cast<std::size_t>(i)]; e < a.off[static_cast<std::size_t>(i) + 1]; ++e) {
          const int j = a.adj[static_cast<std::size_t>(e)];
          if (label[static_cast<std::size_t>(j)] >= 0) continue;
          const double ds = (P.row(j).transpose() - f.p).norm() / seed;
          if (ds > 1.0) continue;
          const double dn = 1.0 - std::abs(N.row(j).dot(f.n.transpose()));
          const double dc = wc > 0 ? (rgb(static_cast<std::size_t>(j)) - f.c).norm() / 255.0 : 0.0;
          heap.emplace(cfg.normal_importance * dn + wc * dc + cfg.spatial_importance * ds, j, k);
        }
      }
    };
    for (std::size_t k = 0; k < start.size(); ++k) heap.emplace(0.0, start[k], static_cast<int>(k));
    flood();
    // Points no seed reached (islands, or farther than a spacing) start supervoxels of their own.
    for (std::size_t i = 0; i < n; ++i)
      if (label[i] < 0) {
        start.push_back(static_cast<int>(i));
        feat.push_back(
            {P.row(static_cast<Eigen::Index>(i)).transpose(), N.row(static_cast<Eigen::Index>(i)).transpose(), rgb(i)});
        heap.emplace(0.0, static_cast<int>(i), static_cast<int>(start.size() - 1));
        flood();
      }
  };
  grow();
  {  // second round from the centroids of the first: each seed the member nearest its centroid
    std::vector<std::vector<int>> m(start.size());
    for (std::size_t i = 0; i < n; ++i) m[static_cast<std::size_t>(label[i])].push_back(static_cast<int>(i));
    std::vector<int> s2;
    std::vector<Feature> f2;
    for (const auto& mk : m) {
      if (mk.empty()) continue;
      Feature f{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
      for (const int i : mk) {
        f.p += P.row(i).transpose();
        f.n += N.row(i).transpose();
        f.c += rgb(static_cast<std::size_t>(i));
      }
      f.p /= static_cast<double>(mk.size());
      f.c /= static_cast<double>(mk.size());
      f.n = f.n.norm() > 0 ? Eigen::Vector3d(f.n.normalized()) : Eigen::Vector3d::UnitZ();
      int best = mk.front();
      double bd = std::numeric_limits<double>::infinity();
      for (const int i : mk) {
        const double d = (P.row(i).transpose() - f.p).squaredNorm();
        if (d < bd) bd = d, best = i;
      }
      s2.push_back(best);
      f2.push_back(f);
    }
    start = std::move(s2);
    feat = std::move(f2);
  }
  grow();
  return supervoxel_graph(P, N, label, start.size(), a, cfg.viewpoint);
}

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / M_PI;
}

// LCCP's connection test (Stein et al. CVPR 2014, as in PCL's LCCPSegmentation::connIsConvex without
// the smoothness check): the connection is convex when the normals open away from each other along
// the line between the centroids, or concave by less than the tolerance; it is undefined (not joined)
// when the line runs nearly along the intersection of the two patches' planes (sanity criterion).
bool convex_connection(const Eigen::Vector3d& cs, const Eigen::Vector3d& ns, const Eigen::Vector3d& ct,
                       const Eigen::Vector3d& nt, double tolerance_deg) {
  const double normal_angle = angle_deg(ns, nt);
  const Eigen::Vector3d t_to_s = cs - ct;
  const Eigen::Vector3d cross = ns.cross(nt);
  const double ia = angle_deg(cross, t_to_s);
  const double min_intersect = ia < 90.0 ? ia : 180.0 - ia;
  if (cross.norm() > 0 && min_intersect < 60.0 / (1.0 + std::exp(-0.25 * (normal_angle - 25.0)))) return false;
  if (angle_deg(t_to_s, ns) - angle_deg(t_to_s, nt) <= 0) return true;
  return normal_angle < tolerance_deg;
}

// A container seen from inside: the normals of segment S (rows m; normals NA at normal_row, towards
// the viewpoint) point towards its centroid, on average by more than `score` of its RMS radius.
bool seen_from_inside(const Cloud& S, const std::vector<int>& m, const Cloud& NA,
                      const std::vector<Eigen::Index>& normal_row, double score) {
  Cloud N(S.rows(), 3);
  for (std::size_t r = 0; r < m.size(); ++r)
    N.row(static_cast<Eigen::Index>(r)) = NA.row(normal_row[static_cast<std::size_t>(m[r])]);
  const Eigen::RowVector3d c = S.colwise().mean();
  const Cloud D = (-S).rowwise() + c;
  const double rms = std::sqrt(D.rowwise().squaredNorm().mean());
  return rms > 0 && !(D.cwiseProduct(N).rowwise().sum().mean() / rms <= score);
}

// The smallest distance from rows m of `points` to the points of `tree`.
double nearest_distance(const CloudRef& points, const std::vector<int>& m, pcl::KdTreeFLANN<pcl::PointXYZ>& tree) {
  double dmin = std::numeric_limits<double>::infinity();
  std::vector<int> idx(1);
  std::vector<float> d2(1);
  for (const int r : m) {
    pcl::PointXYZ q(static_cast<float>(points(r, 0)), static_cast<float>(points(r, 1)),
                    static_cast<float>(points(r, 2)));
    if (tree.nearestKSearch(q, 1, idx, d2) > 0) dmin = std::min(dmin, std::sqrt(static_cast<double>(d2[0])));
  }
  return dmin;
}

}  // namespace

LccpResult lccp(const CloudRef& points, double resolution, const SegmentationConfig& config, const Colors* colors) {
  quiet_pcl();
  check_positive(resolution, "resolution");
  if (!(config.supervoxel_seed > resolution) || !std::isfinite(config.supervoxel_seed))
    bad("supervoxel_seed", "must be finite and larger than the voxel resolution", config.supervoxel_seed);
  if (colors && colors->rows() != points.rows())
    throw std::invalid_argument("colors: expected one row per point (" + std::to_string(points.rows()) + "), got " +
                                std::to_string(colors->rows()));
  check_cloud_in_range(points, "points");
  LccpResult out;
  out.labels.assign(static_cast<std::size_t>(points.rows()), -1);
  const std::vector<int> rows = finite_rows(points);
  if (rows.empty()) return out;
  const Cloud P = gather(points, rows);
  if (((P.colwise().maxCoeff() - P.colwise().minCoeff()) / resolution).maxCoeff() >= double(1 << 21) - 2)
    bad("voxel_size", "too small for the extent of the points: supervoxels need at most 2^21 voxels a side",
        resolution);
  if (P.rows() < 3) {
    for (const int i : rows) out.labels[static_cast<std::size_t>(i)] = 0;
    out.num_segments = out.supervoxels = 1;
    return out;
  }
  Colors PC;
  if (colors) {
    PC.resize(P.rows(), 3);
    for (std::size_t k = 0; k < rows.size(); ++k) PC.row(static_cast<Eigen::Index>(k)) = colors->row(rows[k]);
  }
  const SupervoxelGraph g = make_supervoxels(P, colors ? &PC : nullptr, resolution, config);
  const auto K = static_cast<int>(g.centroid.size());
  out.supervoxels = K;
  // Segments: supervoxels joined across convex connections.
  std::vector<int> parent(static_cast<std::size_t>(K));
  std::iota(parent.begin(), parent.end(), 0);
  const auto find = [&](int a) {
    while (parent[static_cast<std::size_t>(a)] != a) a = parent[static_cast<std::size_t>(a)];
    return a;
  };
  const auto join = [&](int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
  };
  const double tol = config.concavity_tolerance * 180.0 / M_PI;
  for (const auto& [a, b] : g.edges)
    if (convex_connection(g.centroid[static_cast<std::size_t>(a)], g.normal[static_cast<std::size_t>(a)],
                          g.centroid[static_cast<std::size_t>(b)], g.normal[static_cast<std::size_t>(b)], tol))
      join(a, b);
  // Small segments join their largest neighbour, smallest first (ties: lowest index).
  if (config.min_segment_supervoxels > 0) {
    std::vector<int> size(static_cast<std::size_t>(K)), best(static_cast<std::size_t>(K));
    for (;;) {
      std::fill(size.begin(), size.end(), 0);
      std::fill(best.begin(), best.end(), -1);
      for (int k = 0; k < K; ++k) ++size[static_cast<std::size_t>(find(k))];
      const auto larger = [&](int u, int v) {  // u ranks above v as a neighbour to join
        return v < 0 || size[static_cast<std::size_t>(u)] > size[static_cast<std::size_t>(v)] ||
               (size[static_cast<std::size_t>(u)] == size[static_cast<std::size_t>(v)] && u < v);
      };
      for (const auto& [a, b] : g.edges) {
        const int ra = find(a), rb = find(b);
        if (ra == rb) continue;
        if (larger(rb, best[static_cast<std::size_t>(ra)])) best[static_cast<std::size_t>(ra)] = rb;
        if (larger(ra, best[static_cast<std::size_t>(rb)])) best[static_cast<std::size_t>(rb)] = ra;
      }
      int small = -1;
      for (int k = 0; k < K; ++k)
        if (find(k) == k && best[static_cast<std::size_t>(k)] >= 0 &&
            size[static_cast<std::size_t>(k)] < config.min_segment_supervoxels &&
            (small < 0 || size[static_cast<std::size_t>(k)] < size[static_cast<std::size_t>(small)]))
          small = k;
      if (small < 0) break;
      parent[static_cast<std::size_t>(small)] = best[static_cast<std::size_t>(small)];
    }
  }
  for (std::size_t k = 0; k < rows.size(); ++k) out.labels[static_cast<std::size_t>(rows[k])] = find(g.label[k]);
  out.num_segments = compact_labels(out.labels);
  return out;
}

int merge_containers(const CloudRef& points, std::vector<int>& labels, const SegmentationConfig& config,
                     const Eigen::Vector3d& up, const Colors* colors) {
  quiet_pcl();
  if (!up.allFinite()) throw std::invalid_argument("up: must be finite");
  check_cloud_in_range(points, "points");
  if (labels.size() != static_cast<std::size_t>(points.rows()))
    throw std::invalid_argument("labels: expected one per point (" + std::to_string(points.rows()) + "), got " +
                                std::to_string(labels.size()));
  int k = 0;
  for (std::size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] >= 0 && !finite_row(points, static_cast<Eigen::Index>(i))) labels[i] = -1;
    k = std::max(k, labels[i] + 1);
  }
  std::vector<std::vector<int>> members(static_cast<std::size_t>(k));
  for (std::size_t i = 0; i < labels.size(); ++i)
    if (labels[i] >= 0) members[static_cast<std::size_t>(labels[i])].push_back(static_cast<int>(i));
  if (colors && colors->rows() != points.rows())
    throw std::invalid_argument("colors: expected one row per point (" + std::to_string(points.rows()) + "), got " +
                                std::to_string(colors->rows()));
  const std::vector<Eigen::Vector3d> chroma = colors && config.seam_color_distance > 0
                                                  ? internal::segment_chromaticity(labels, *colors, k)
                                                  : std::vector<Eigen::Vector3d>();
  std::vector<int> parent(static_cast<std::size_t>(k));
  std::iota(parent.begin(), parent.end(), 0);
  const auto find = [&](int a) {
    while (parent[static_cast<std::size_t>(a)] != a) a = parent[static_cast<std::size_t>(a)];
    return a;
  };
  std::vector<std::unique_ptr<pcl::KdTreeFLANN<pcl::PointXYZ>>> trees(static_cast<std::size_t>(k));
  const auto tree = [&](int j) -> pcl::KdTreeFLANN<pcl::PointXYZ>& {
    auto& t = trees[static_cast<std::size_t>(j)];
    if (!t) {
      t = std::make_unique<pcl::KdTreeFLANN<pcl::PointXYZ>>(false);
      t->setInputCloud(to_pcl(points, &members[static_cast<std::size_t>(j)]));
    }
    return *t;
  };
  // Normals once for all labelled points; boxes to skip segments too far apart to join.
  std::vector<int> all;
  for (int j = 0; j < k; ++j)
    all.insert(all.end(), members[static_cast<std::size_t>(j)].begin(), members[static_cast<std::size_t>(j)].end());
  const Cloud NA = normals_of(gather(points, all), config.normal_radius, config.viewpoint);
  std::vector<Eigen::Index> normal_row(labels.size(), -1);
  for (std::size_t r = 0; r < all.size(); ++r)
    normal_row[static_cast<std::size_t>(all[r])] = static_cast<Eigen::Index>(r);
  std::vector<Eigen::Vector3d> lo(static_cast<std::size_t>(k)), hi(static_cast<std::size_t>(k));
  for (int j = 0; j < k; ++j) {
    const auto& m = members[static_cast<std::size_t>(j)];
    if (m.empty()) continue;
    const Cloud S = gather(points, m);
    lo[static_cast<std::size_t>(j)] = S.colwise().minCoeff().transpose();
    hi[static_cast<std::size_t>(j)] = S.colwise().maxCoeff().transpose();
  }
  const double reach = std::max(config.cluster_eps, config.container_distance);
  // "Up" in the scene: the table's normal when known, else the image's up (a camera frame) or +z (a
  // robot base frame).
  const Eigen::Vector3d scene_up = up.norm() > 0                    ? Eigen::Vector3d(up.normalized())
                                   : config.viewpoint.norm() == 0.0 ? Eigen::Vector3d(0.0, -1.0, 0.0)
                                                                    : Eigen::Vector3d::UnitZ();
  // Lateral extent of segment j as seen from the viewpoint: tangents of the angle along `across`,
  // the direction parallel to the table and perpendicular to the line of sight `sight`.
  const auto lateral = [&](int j, const Eigen::Vector3d& sight, const Eigen::Vector3d& across) {
    double lo_s = std::numeric_limits<double>::infinity(), hi_s = -lo_s;
    for (const int r : members[static_cast<std::size_t>(j)]) {
      const Eigen::Vector3d d = points.row(r).transpose() - config.viewpoint;
      const double depth = d.dot(sight);
      if (!(depth > 0)) continue;
      const double s = d.dot(across) / depth;
      lo_s = std::min(lo_s, s);
      hi_s = std::max(hi_s, s);
    }
    return std::make_pair(lo_s, hi_s);
  };
  for (int i = 0; i < k; ++i) {
    const auto& m = members[static_cast<std::size_t>(i)];
    if (static_cast<int>(m.size()) < std::max(3, config.min_cluster_points)) continue;
    const Cloud S = gather(points, m);
    const Eigen::RowVector3d c = S.colwise().mean();
    if (!seen_from_inside(S, m, NA, normal_row, config.container_score)) continue;
    // It joins what touches it, or else what is nearest within container_distance, among the
    // segments that enclose it across the view: the inside of a cup is seen through its opening,
    // between the left and right ends of its outer wall. (Along the line of sight the far inner wall
    // lies beyond the near outer wall, and across it, along the table's normal, the far rim rises
    // above the outer wall; so only this one direction is tested.)
    const Eigen::Vector3d sight = (c.transpose() - config.viewpoint).normalized();
    Eigen::Vector3d across = scene_up.cross(sight);
    if (across.norm() < 0.2) across = sight.unitOrthogonal();  // seen along "up": any direction across
    across.normalize();
    const auto [lo_i, hi_i] = lateral(i, sight, across);
    const double depth_i = (c.transpose() - config.viewpoint).dot(sight);
    const double slack = depth_i > 0 ? config.cluster_eps / depth_i : 0.0;
    const auto encloses = [&](int j) {
      const auto [lo_j, hi_j] = lateral(j, sight, across);
      return lo_i >= lo_j - slack && hi_i <= hi_j + slack;
    };
    int nearest = -1;
    double nearest_d = std::numeric_limits<double>::infinity();
    for (int j = 0; j < k; ++j) {
      if (j == i || members[static_cast<std::size_t>(j)].empty()) continue;
      const auto ui = static_cast<std::size_t>(i), uj = static_cast<std::size_t>(j);
      if (!chroma.empty() && (chroma[ui] - chroma[uj]).norm() > config.seam_color_distance)
        continue;  // NaN: dark, joins
      if (((lo[uj].array() - hi[ui].array()) > reach).any() || ((lo[ui].array() - hi[uj].array()) > reach).any())
        continue;
      if (!encloses(j)) continue;
      const double dmin = nearest_distance(points, m, tree(j));
      if (dmin <= config.cluster_eps) parent[static_cast<std::size_t>(find(j))] = find(i);
      if (dmin < nearest_d) {
        nearest_d = dmin;
        nearest = j;
      }
    }
    if (nearest >= 0 && nearest_d > config.cluster_eps && nearest_d <= config.container_distance)
      parent[static_cast<std::size_t>(find(nearest))] = find(i);
  }
  for (int& l : labels)
    if (l >= 0) l = find(l);
  return compact_labels(labels);
}

Cloud estimate_normals(const CloudRef& points, double radius, const Eigen::Vector3d& viewpoint) {
  quiet_pcl();
  check_positive(radius, "radius");
  check_cloud(points, "points", 0);
  if (!viewpoint.allFinite()) throw std::invalid_argument("viewpoint: must be finite");
  return normals_of(points, radius, viewpoint);
}

}  // namespace perception
}  // namespace graspxfer
