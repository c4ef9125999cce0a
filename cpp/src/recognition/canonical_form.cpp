#include "graspxfer/recognition/canonical_form.hpp"

#include "core/detail/point_search.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numeric>
#include <queue>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

namespace graspxfer {
namespace {

struct Edge {
  Eigen::Index to;
  double length;
};

// Adjacency lists of the k-NN graph plus the Euclidean minimum spanning tree (Prim, O(M^2)).
std::vector<std::vector<Edge>> neighbour_graph(const Eigen::MatrixXd& d, int k) {
  const Eigen::Index m = d.rows();
  std::vector<std::vector<Edge>> adj(static_cast<std::size_t>(m));
  auto link = [&](Eigen::Index a, Eigen::Index b) {
    adj[static_cast<std::size_t>(a)].push_back({b, d(a, b)});
    adj[static_cast<std::size_t>(b)].push_back({a, d(a, b)});
  };
  const Eigen::Index kk = std::min<Eigen::Index>(k, m - 1);
  std::vector<Eigen::Index> order(static_cast<std::size_t>(m));
  for (Eigen::Index i = 0; i < m; ++i) {
    std::iota(order.begin(), order.end(), Eigen::Index{0});
    // Ties broken by index, so the graph does not depend on the sort's internals.
    std::partial_sort(order.begin(), order.begin() + kk + 1, order.end(), [&](Eigen::Index a, Eigen::Index b) {
      return d(i, a) < d(i, b) || (d(i, a) == d(i, b) && a < b);
    });
    for (Eigen::Index n = 0, taken = 0; n <= kk && taken < kk; ++n) {
      const Eigen::Index j = order[static_cast<std::size_t>(n)];
      if (j == i) continue;
      link(i, j);
      ++taken;
    }
  }
  std::vector<double> best(static_cast<std::size_t>(m), std::numeric_limits<double>::infinity());
  std::vector<Eigen::Index> from(static_cast<std::size_t>(m), -1);
  std::vector<char> in(static_cast<std::size_t>(m), 0);
  Eigen::Index cur = 0;
  for (Eigen::Index step = 1; step < m; ++step) {
    in[static_cast<std::size_t>(cur)] = 1;
    Eigen::Index next = -1;
    for (Eigen::Index j = 0; j < m; ++j) {
      if (in[static_cast<std::size_t>(j)]) continue;
      if (d(cur, j) < best[static_cast<std::size_t>(j)])
        best[static_cast<std::size_t>(j)] = d(cur, j), from[static_cast<std::size_t>(j)] = cur;
      if (next < 0 || best[static_cast<std::size_t>(j)] < best[static_cast<std::size_t>(next)]) next = j;
    }
    link(from[static_cast<std::size_t>(next)], next);
    cur = next;
  }
  return adj;
}

}  // namespace

Eigen::MatrixXd geodesic_distances(const CloudRef& points, int neighbours) {
  check_cloud(points, "points", 2);
  if (neighbours < 1) {
    std::ostringstream m;
    m << "neighbours: must be at least 1 (got " << neighbours << ")";
    throw std::invalid_argument(m.str());
  }
  const Eigen::Index m = points.rows();
  Eigen::MatrixXd d(m, m);
  for (Eigen::Index i = 0; i < m; ++i)
    for (Eigen::Index j = 0; j < m; ++j) d(i, j) = (points.row(i) - points.row(j)).norm();
  const auto adj = neighbour_graph(d, neighbours);

  // Dijkstra from every point (binary heap, lazy deletion).
  Eigen::MatrixXd g = Eigen::MatrixXd::Constant(m, m, std::numeric_limits<double>::infinity());
  using Item = std::pair<double, Eigen::Index>;
  for (Eigen::Index s = 0; s < m; ++s) {
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> heap;
    auto dist = g.col(s);
    dist(s) = 0.0;
    heap.push({0.0, s});
    while (!heap.empty()) {
      const auto [du, u] = heap.top();
      heap.pop();
      if (du > dist(u)) continue;
      for (const Edge& e : adj[static_cast<std::size_t>(u)]) {
        const double nd = du + e.length;
        if (nd < dist(e.to)) {
          dist(e.to) = nd;
          heap.push({nd, e.to});
        }
      }
    }
  }
  // Exact arithmetic gives a symmetric matrix; rounding along different paths may not.
  return 0.5 * (g + g.transpose());
}

Cloud canonical_form(const CloudRef& cloud, int points, int neighbours) {
  check_cloud(cloud, "cloud", 10);
  if (points < 10) {
    std::ostringstream m;
    m << "points: must be at least 10 (got " << points << ")";
    throw std::invalid_argument(m.str());
  }
  const Cloud p = detail::farthest_point_subsample(cloud, points);
  const Eigen::MatrixXd g = geodesic_distances(p, neighbours);
  const Eigen::Index m = g.rows();
  // B = -1/2 J D^2 J with J = I - 11^T / m.
  const Eigen::MatrixXd d2 = g.array().square().matrix();
  const Eigen::VectorXd row = d2.rowwise().mean();
  const double all = row.mean();
  Eigen::MatrixXd b = -0.5 * ((d2.colwise() - row).rowwise() - row.transpose()).array() - 0.5 * all;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(b);
  if (es.info() != Eigen::Success) throw std::runtime_error("canonical_form: the MDS eigenproblem did not converge");
  Cloud out(m, 3);
  for (int k = 0; k < 3; ++k) {
    const Eigen::Index c = m - 1 - k;  // eigenvalues ascending
    Eigen::VectorXd v = es.eigenvectors().col(c);
    Eigen::Index at = 0;
    v.cwiseAbs().maxCoeff(&at);
    if (v(at) < 0.0) v = -v;
    out.col(k) = v * std::sqrt(std::max(es.eigenvalues()(c), 0.0));
  }
  return out.rowwise() - out.colwise().mean();
}

}  // namespace graspxfer
