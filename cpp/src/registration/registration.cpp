// Coherent Point Drift. Notation follows docs/design.md: source X (M points) moves onto target Y
// (N points). EM runs in "EM units" (normalised clouds unless options.normalize is false).
#include "graspxfer/registration/registration.hpp"

#include "registration/cpd_kernels.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <sstream>
#include <stdexcept>


namespace graspxfer {
namespace cpd {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

struct Normalization {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  double scale = 1.0;
};

Normalization normalization_of(const CloudRef& p) {
  Normalization n;
  n.mean = p.colwise().mean().transpose();
  n.scale = std::sqrt((p.rowwise() - n.mean.transpose()).rowwise().squaredNorm().mean());
  return n;
}

Cloud apply(const CloudRef& p, const Normalization& n) {
  return (p.rowwise() - n.mean.transpose()) / n.scale;
}

void validate(const CloudRef& source, const CloudRef& target, const Options& o, Index min_points) {
  check_cloud(source, "source", min_points);
  check_cloud(target, "target", min_points);
  for (const auto& [cloud, name] : {std::pair<const CloudRef*, const char*>{&source, "source"}, {&target, "target"}}) {
    const Normalization n = normalization_of(*cloud);
    if (!(n.scale > 1e-12 * (1.0 + n.mean.norm()))) {
      std::ostringstream msg;
      msg << name << ": all " << cloud->rows() << " points are identical; registration needs spread-out points";
      throw std::invalid_argument(msg.str());
    }
  }
  auto fail = [](const char* what, double v) {
    std::ostringstream msg;
    msg << what << " (got " << v << ")";
    throw std::invalid_argument(msg.str());
  };
  if (!(o.w >= 0.0 && o.w < 1.0)) fail("w: the outlier weight must be in [0, 1)", o.w);
  if (!(o.tol > 0.0) || !std::isfinite(o.tol)) fail("tol: must be positive and finite", o.tol);
  if (o.max_iterations < 1) fail("max_iterations: must be at least 1", o.max_iterations);
  if (!(o.sigma2 >= 0.0) || !std::isfinite(o.sigma2)) fail("sigma2: must be >= 0 (0 = from the data)", o.sigma2);
  if (o.num_threads < 0) fail("num_threads: must be >= 0 (0 = default)", o.num_threads);
  if (!(o.truncation > 0.0 && o.truncation < 1.0)) fail("truncation: must be in (0, 1)", o.truncation);
}

double initial_sigma2(const Cloud& X, const Cloud& Y) {
  // sum_mn |y_n - x_m|^2 / (D M N), in O(M + N).
  const double M = static_cast<double>(X.rows()), N = static_cast<double>(Y.rows());
  const double sxx = X.rowwise().squaredNorm().sum(), syy = Y.rowwise().squaredNorm().sum();
  const double cross = X.colwise().sum().dot(Y.colwise().sum());
  return (N * sxx + M * syy - 2.0 * cross) / (3.0 * M * N);
}

struct EStepOutput {
  VectorXd P1, Pt1;
  Cloud PX;  // P Y
  double Np = 0.0;
  double sum_log_den = 0.0;
  bool truncated = false;
};

// Streams over the target: never stores P. Work is split into chunks of the target that do not
// depend on the thread count; each chunk has its own accumulators, reduced in chunk order.
class EStepEngine {
 public:
  EStepEngine(const Cloud& target, Index M, const Options& o)
      : N_(target.rows()),
        M_(M),
        mode_(o.estep),
        single_(o.precision == Precision::Single),
        group_(single_ ? 16 : 4),
        tau_(-std::log(o.truncation)) {
    threads_ = o.num_threads > 0 ? o.num_threads : omp_get_max_threads();
    ty_[0] = target.col(0);
    ty_[1] = target.col(1);
    ty_[2] = target.col(2);
    chunks_ = static_cast<int>(std::clamp<Index>(N_ / 256, 1, 32));
    acc_.resize(static_cast<std::size_t>(chunks_) * 4 * static_cast<std::size_t>(M_));
    sumlog_.resize(static_cast<std::size_t>(chunks_));
    span_.resize(static_cast<std::size_t>(2 * chunks_));
    buf_.resize(static_cast<std::size_t>(threads_));
  }

  void run(const Cloud& TX, double sigma2, double w, EStepOutput& out) {
    const double inv2s2 = 0.5 / sigma2;
    const double c = std::pow(2.0 * M_PI * sigma2, 1.5) * w / (1.0 - w) * static_cast<double>(M_) / static_cast<double>(N_);
    const double r = std::sqrt(2.0 * sigma2 * tau_);
    const Eigen::RowVector3d lo = TX.colwise().minCoeff(), hi = TX.colwise().maxCoeff();
    const double extent = (hi - lo).maxCoeff();
    const bool truncate = mode_ == EStep::Truncated || (mode_ == EStep::Auto && 3.0 * r < extent);
    if (truncate) {
      build_grid(TX, lo, r);
    } else {
      order_.resize(0);
      for (int d = 0; d < 3; ++d) sx_[d] = TX.col(d);
      if (single_) {
        // float32 coordinates relative to the cloud's centre keep their rounding relative to its size.
        origin_ = TX.colwise().mean();
        const double scale = std::sqrt(inv2s2 * detail::kLog2eForKernels);
        for (int d = 0; d < 3; ++d) {
          sf_[d].resize(static_cast<std::size_t>(M_));
          for (Index i = 0; i < M_; ++i)
            sf_[d][static_cast<std::size_t>(i)] = static_cast<float>((TX(i, d) - origin_[d]) * scale);
        }
      }
    }
    group_targets(truncate);
    out.truncated = truncate;
    out.Pt1.resize(N_);
    const detail::Kernels& kern = detail::kernels();

#pragma omp parallel for schedule(dynamic, 1) num_threads(threads_) if (threads_ > 1)
    for (int ch = 0; ch < chunks_; ++ch) {
      Buffers& b = buf_[static_cast<std::size_t>(omp_get_thread_num())];
      if (single_) chunk_single(ch, truncate, inv2s2, c, kern, b, out);
      else chunk_double(ch, truncate, inv2s2, c, kern, b, out);
    }

    const Index M = M_;
    out.P1.resize(M);
    out.PX.resize(M, 3);
    const bool permuted = truncate;
#pragma omp parallel for schedule(static) num_threads(threads_) if (threads_ > 1)
    for (Index i = 0; i < M; ++i) {
      double v[4] = {0.0, 0.0, 0.0, 0.0};
      for (int ch = 0; ch < chunks_; ++ch) {
        if (i < span_[static_cast<std::size_t>(2 * ch)] || i >= span_[static_cast<std::size_t>(2 * ch + 1)]) continue;
        const double* a = acc_.data() + static_cast<std::size_t>(ch) * 4 * static_cast<std::size_t>(M);
        for (int d = 0; d < 4; ++d) v[d] += a[d * M + i];
      }
      const Index m = permuted ? order_[static_cast<std::size_t>(i)] : i;
      out.P1[m] = v[0];
      out.PX(m, 0) = v[1];
      out.PX(m, 1) = v[2];
      out.PX(m, 2) = v[3];
    }
    out.Np = out.P1.sum();
    out.sum_log_den = 0.0;
    for (double s : sumlog_) out.sum_log_den += s;
  }

 private:
  struct Buffers {
    std::vector<double> kd;  // double kernel rows, group_ x M
    std::vector<float> kf;   // float32 kernel rows, group_ x M
    std::vector<float> g;    // gathered float32 sources, 3 x M
  };

  // The chunk's accumulators P1, PX (x, y, z). Only the span of sources its targets reach is
  // zeroed and later reduced: in truncated mode that is a slab of the grid, not all of M.
  double* chunk_accumulators(int ch, bool truncate) {
    Index b = 0, e = M_;
    if (truncate) {
      b = M_;
      e = 0;
      Index ranges[9][2];
      for (Index g = chunk_groups_[static_cast<std::size_t>(ch)]; g < chunk_groups_[static_cast<std::size_t>(ch + 1)]; ++g) {
        const Index n = torder_[static_cast<std::size_t>(group_start_[static_cast<std::size_t>(g)])];
        const int nr = neighbour_ranges(ty_[0][n], ty_[1][n], ty_[2][n], ranges);
        if (nr == 0) continue;
        b = std::min(b, ranges[0][0]);  // ranges come in grid order
        e = std::max(e, ranges[nr - 1][1]);
      }
      if (e < b) b = e = 0;
    }
    span_[static_cast<std::size_t>(2 * ch)] = b;
    span_[static_cast<std::size_t>(2 * ch + 1)] = e;
    double* a = acc_.data() + static_cast<std::size_t>(ch) * 4 * static_cast<std::size_t>(M_);
    for (int d = 0; d < 4; ++d) std::fill(a + d * M_ + b, a + d * M_ + e, 0.0);
    return a;
  }

  void chunk_double(int ch, bool truncate, double inv2s2, double c, const detail::Kernels& kern, Buffers& buf,
                    EStepOutput& out) {
    const Index M = M_;
    const double eps = std::numeric_limits<double>::epsilon();
    std::vector<double>& kb = buf.kd;
    if (kb.size() < static_cast<std::size_t>(4 * M)) kb.resize(static_cast<std::size_t>(4 * M));
    double* a = chunk_accumulators(ch, truncate);
    double* p1 = a;
    double* px = a + M;
    double* py = a + 2 * M;
    double* pz = a + 3 * M;
    double sumlog = 0.0;
    Index ranges[9][2];
    const Index g0 = chunk_groups_[static_cast<std::size_t>(ch)], g1 = chunk_groups_[static_cast<std::size_t>(ch + 1)];
    for (Index g = g0; g < g1; ++g) {
      // Up to four targets of one grid cell: they share the neighbour ranges.
      const Index t0 = group_start_[static_cast<std::size_t>(g)], t1 = group_start_[static_cast<std::size_t>(g + 1)];
      int nr = 1;
      if (truncate) {
        const Index n = torder_[static_cast<std::size_t>(t0)];
        nr = neighbour_ranges(ty_[0][n], ty_[1][n], ty_[2][n], ranges);
      } else {
        ranges[0][0] = 0;
        ranges[0][1] = M;
      }
      double inv[4] = {0, 0, 0, 0}, a0[4] = {0, 0, 0, 0}, a1[4] = {0, 0, 0, 0}, a2[4] = {0, 0, 0, 0};
      const double* krow[4];
      for (Index q = 0; q < 4; ++q) krow[q] = kb.data();
      for (Index t = t0; t < t1; ++t) {
        const Index q = t - t0;
        const Index n = torder_[static_cast<std::size_t>(t)];
        const double y0 = ty_[0][n], y1 = ty_[1][n], y2 = ty_[2][n];
        double* kq = kb.data() + q * M;
        double s = 0.0;
        Index off = 0;
        for (int j = 0; j < nr; ++j) {
          s += kern.row(sx_[0].data(), sx_[1].data(), sx_[2].data(), ranges[j][0], ranges[j][1], y0, y1, y2, inv2s2,
                        kq + off);
          off += ranges[j][1] - ranges[j][0];
        }
        const double den = (s == 0.0 ? eps : s) + c;
        inv[q] = 1.0 / den;
        a0[q] = y0 * inv[q];
        a1[q] = y1 * inv[q];
        a2[q] = y2 * inv[q];
        out.Pt1[n] = s * inv[q];
        sumlog += std::log(den);
        krow[q] = kq;
      }
      Index off = 0;
      for (int j = 0; j < nr; ++j) {
        kern.accumulate4(krow, off, ranges[j][0], ranges[j][1], inv, a0, a1, a2, p1, px, py, pz);
        off += ranges[j][1] - ranges[j][0];
      }
    }
    sumlog_[static_cast<std::size_t>(ch)] = sumlog;
  }

  // float32 kernel values, double sums. Truncated mode gathers the neighbour sources of a group
  // once, relative to the centre of the group's cell, so every target needs one long kernel row
  // and the float32 coordinates are rounded relative to the cell size, not the cloud's.
  void chunk_single(int ch, bool truncate, double inv2s2, double c, const detail::Kernels& kern, Buffers& buf,
                    EStepOutput& out) {
    const Index M = M_;
    const double eps = std::numeric_limits<double>::epsilon();
    if (buf.kf.size() < static_cast<std::size_t>(group_ * M)) buf.kf.resize(static_cast<std::size_t>(group_ * M));
    if (truncate && buf.g.size() < static_cast<std::size_t>(3 * M)) buf.g.resize(static_cast<std::size_t>(3 * M));
    double* a = chunk_accumulators(ch, truncate);
    double* p1 = a;
    double* px = a + M;
    double* py = a + 2 * M;
    double* pz = a + 3 * M;
    // float32 coordinates in units of sqrt(2 ln 2) sigma: the kernel is 2^-|s - y|^2 there
    const double scale = std::sqrt(inv2s2 * detail::kLog2eForKernels);
    double sumlog = 0.0;
    Index ranges[9][2];
    const Index g0 = chunk_groups_[static_cast<std::size_t>(ch)], g1 = chunk_groups_[static_cast<std::size_t>(ch + 1)];
    for (Index g = g0; g < g1; ++g) {
      const Index t0 = group_start_[static_cast<std::size_t>(g)], t1 = group_start_[static_cast<std::size_t>(g + 1)];
      int nr = 1;
      Index L = M;
      const float *gx = nullptr, *gy = nullptr, *gz = nullptr;
      double o[3];
      if (truncate) {
        const Index n = torder_[static_cast<std::size_t>(t0)];
        const double y[3] = {ty_[0][n], ty_[1][n], ty_[2][n]};
        nr = neighbour_ranges(y[0], y[1], y[2], ranges);
        for (int d = 0; d < 3; ++d) o[d] = lo_[d] + (std::floor((y[d] - lo_[d]) / h_) + 0.5) * h_;
        float* g = buf.g.data();
        L = 0;
        for (int j = 0; j < nr; ++j) {
          kern.gather_f32(sx_[0].data(), sx_[1].data(), sx_[2].data(), ranges[j][0], ranges[j][1], o[0], o[1], o[2],
                          scale, g + L, g + M + L, g + 2 * M + L);
          L += ranges[j][1] - ranges[j][0];
        }
        gx = g;
        gy = g + M;
        gz = g + 2 * M;
      } else {
        ranges[0][0] = 0;
        ranges[0][1] = M;
        for (int d = 0; d < 3; ++d) o[d] = origin_[d];
        gx = sf_[0].data();
        gy = sf_[1].data();
        gz = sf_[2].data();
      }
      float wts[64] = {};
      const float* krow[16];
      for (Index t = t0; t < t1; ++t) {
        const Index q = t - t0;
        const Index n = torder_[static_cast<std::size_t>(t)];
        const double y0 = ty_[0][n], y1 = ty_[1][n], y2 = ty_[2][n];
        float* kq = buf.kf.data() + q * M;
        const double s = L > 0 ? kern.row_f32(gx, gy, gz, L, static_cast<float>((y0 - o[0]) * scale),
                                              static_cast<float>((y1 - o[1]) * scale),
                                              static_cast<float>((y2 - o[2]) * scale), kq)
                               : 0.0;
        const double den = (s == 0.0 ? eps : s) + c;
        const double inv = 1.0 / den;
        wts[q] = static_cast<float>(inv);
        wts[16 + q] = static_cast<float>(y0 * inv);
        wts[32 + q] = static_cast<float>(y1 * inv);
        wts[48 + q] = static_cast<float>(y2 * inv);
        out.Pt1[n] = s * inv;
        sumlog += std::log(den);
        krow[q] = kq;
      }
      const int nt = static_cast<int>(t1 - t0);
      Index off = 0;
      for (int j = 0; j < nr; ++j) {
        const Index b = ranges[j][0], len = ranges[j][1] - ranges[j][0];
        const float* kr[16];
        for (int q = 0; q < nt; ++q) kr[q] = krow[q] + off;
        kern.accumulate_f32(nt, kr, len, wts, p1 + b, px + b, py + b, pz + b);
        off += len;
      }
    }
    sumlog_[static_cast<std::size_t>(ch)] = sumlog;
  }

  void build_grid(const Cloud& TX, const Eigen::RowVector3d& lo, double r) {
    const Eigen::RowVector3d ext = TX.colwise().maxCoeff() - lo;
    double h = std::max(r, 1e-300);
    const double cap = 4.0 * static_cast<double>(M_) + 1024.0;
    for (;;) {
      double cells = 1.0;
      for (int d = 0; d < 3; ++d) cells *= std::floor(ext[d] / h) + 1.0;
      if (cells <= cap) break;
      h *= std::max(1.01, std::cbrt(cells / cap));
    }
    h_ = h;
    lo_ = lo;
    for (int d = 0; d < 3; ++d) dims_[d] = static_cast<Index>(std::floor(ext[d] / h)) + 1;
    const Index ncell = dims_[0] * dims_[1] * dims_[2];
    std::vector<Index> cell(static_cast<std::size_t>(M_));
    start_.assign(static_cast<std::size_t>(ncell + 1), 0);
    for (Index m = 0; m < M_; ++m) {
      Index id = 0;
      for (int d = 2; d >= 0; --d) {
        const Index c = std::min<Index>(dims_[d] - 1, static_cast<Index>((TX(m, d) - lo[d]) / h));
        id = id * dims_[d] + c;
      }
      cell[static_cast<std::size_t>(m)] = id;
      ++start_[static_cast<std::size_t>(id + 1)];
    }
    for (Index i = 0; i < ncell; ++i) start_[static_cast<std::size_t>(i + 1)] += start_[static_cast<std::size_t>(i)];
    order_.resize(static_cast<std::size_t>(M_));
    std::vector<Index> fill(start_.begin(), start_.end() - 1);
    for (Index m = 0; m < M_; ++m) order_[static_cast<std::size_t>(fill[static_cast<std::size_t>(cell[static_cast<std::size_t>(m)])]++)] = m;
    for (int d = 0; d < 3; ++d) {
      sx_[d].resize(M_);
      for (Index i = 0; i < M_; ++i) sx_[d][i] = TX(order_[static_cast<std::size_t>(i)], d);
    }
  }

  // Orders the targets so that those of one grid cell are adjacent (truncated mode), and splits
  // them into groups of at most group_ that share neighbour ranges, then into the fixed chunks.
  void group_targets(bool truncate) {
    torder_.resize(static_cast<std::size_t>(N_));
    std::vector<Index> key(static_cast<std::size_t>(N_), 0);
    for (Index n = 0; n < N_; ++n) torder_[static_cast<std::size_t>(n)] = n;
    if (truncate) {
      for (Index n = 0; n < N_; ++n) key[static_cast<std::size_t>(n)] = cell_key(ty_[0][n], ty_[1][n], ty_[2][n]);
      std::stable_sort(torder_.begin(), torder_.end(),
                       [&](Index a, Index b) { return key[static_cast<std::size_t>(a)] < key[static_cast<std::size_t>(b)]; });
    }
    group_start_.clear();
    chunk_groups_.assign(static_cast<std::size_t>(chunks_ + 1), 0);
    for (int ch = 0; ch < chunks_; ++ch) {
      chunk_groups_[static_cast<std::size_t>(ch)] = static_cast<Index>(group_start_.size());
      const Index t0 = N_ * ch / chunks_, t1 = N_ * (ch + 1) / chunks_;
      for (Index t = t0; t < t1;) {
        group_start_.push_back(t);
        const Index k = key[static_cast<std::size_t>(torder_[static_cast<std::size_t>(t)])];
        Index u = t + 1;
        while (u < t1 && u - t < group_ && key[static_cast<std::size_t>(torder_[static_cast<std::size_t>(u)])] == k) ++u;
        t = u;
      }
    }
    chunk_groups_[static_cast<std::size_t>(chunks_)] = static_cast<Index>(group_start_.size());
    group_start_.push_back(N_);
  }

  // The grid cell of a point, or -1 outside the grid's 1-cell margin (no neighbours there).
  Index cell_key(double y0, double y1, double y2) const {
    const double y[3] = {y0, y1, y2};
    Index id = 0;
    for (int d = 2; d >= 0; --d) {
      const double f = std::floor((y[d] - lo_[d]) / h_);
      if (f < -1.0 || f > static_cast<double>(dims_[d])) return -1;
      id = id * (dims_[d] + 2) + static_cast<Index>(f) + 1;
    }
    return id;
  }

  // The source ranges (in grid order) of the 3x3x3 cells around y; x-neighbours are contiguous.
  int neighbour_ranges(double y0, double y1, double y2, Index ranges[9][2]) const {
    Index c[3];
    const double y[3] = {y0, y1, y2};
    for (int d = 0; d < 3; ++d) {
      const double f = std::floor((y[d] - lo_[d]) / h_);
      if (f < -1.0 || f > static_cast<double>(dims_[d])) return 0;
      c[d] = static_cast<Index>(f);
    }
    const Index x0 = std::max<Index>(c[0] - 1, 0), x1 = std::min<Index>(c[0] + 1, dims_[0] - 1);
    if (x0 > x1) return 0;
    int nr = 0;
    for (Index z = std::max<Index>(c[2] - 1, 0); z <= std::min<Index>(c[2] + 1, dims_[2] - 1); ++z)
      for (Index yy = std::max<Index>(c[1] - 1, 0); yy <= std::min<Index>(c[1] + 1, dims_[1] - 1); ++yy) {
        const Index row = (z * dims_[1] + yy) * dims_[0];
        const Index b = start_[static_cast<std::size_t>(row + x0)], e = start_[static_cast<std::size_t>(row + x1 + 1)];
        if (e > b) {
          ranges[nr][0] = b;
          ranges[nr][1] = e;
          ++nr;
        }
      }
    return nr;
  }

  Index N_, M_;
  EStep mode_;
  bool single_;
  Index group_;
  double tau_;
  int threads_ = 1;
  int chunks_ = 1;
  VectorXd ty_[3], sx_[3];
  std::vector<float> sf_[3];  // single precision, untruncated: sources relative to origin_
  Eigen::RowVector3d origin_ = Eigen::RowVector3d::Zero();
  std::vector<double> acc_, sumlog_;
  std::vector<Index> span_;  // per chunk: [begin, end) of the sources its accumulators hold
  std::vector<Buffers> buf_;
  // grid
  double h_ = 1.0;
  Eigen::RowVector3d lo_;
  Index dims_[3] = {1, 1, 1};
  std::vector<Index> start_, order_;
  // target grouping
  std::vector<Index> torder_, group_start_, chunk_groups_;
};

// sigma^2 = sum_mn P_mn |y_n - TX_m|^2 / (Np D), from the E-step sums (centred to limit cancellation).
double update_sigma2(const Cloud& Y, const Cloud& TX, const EStepOutput& e) {
  const Eigen::RowVector3d c = Y.colwise().mean();
  const double yPy = e.Pt1.dot((Y.rowwise() - c).rowwise().squaredNorm());
  const Cloud T = TX.rowwise() - c;
  const Cloud PXc = e.PX - e.P1 * c;
  const double cross = (PXc.array() * T.array()).sum();
  const double xPx = e.P1.dot(T.rowwise().squaredNorm());
  return (yPy - 2.0 * cross + xPx) / (e.Np * 3.0);
}

// The EM loop shared by all three models. Model provides mstep(e, sigma2, TX) and penalty().
template <class Model>
void run_em(const Cloud& X, const Cloud& Y, const Options& o, Model& model, Cloud& TX, Result& res,
            double& sigma2) {
  EStepEngine engine(Y, X.rows(), o);
  EStepOutput e;
  TX = X;
  sigma2 = o.sigma2 > 0.0 ? o.sigma2 : initial_sigma2(X, Y);
  const double N = static_cast<double>(Y.rows());
  // sigma^2 this small means the clouds coincide (an exact fit): EM has converged.
  const double sigma2_floor = 1e-10 * (Y.rowwise() - Y.colwise().mean()).rowwise().squaredNorm().mean();
  double prev = std::numeric_limits<double>::quiet_NaN();
  res.iterations = 0;
  res.converged = false;
  res.objective.clear();
  while (res.iterations < o.max_iterations) {
    engine.run(TX, sigma2, o.w, e);
    const double objective = -e.sum_log_den + 1.5 * N * std::log(sigma2) + model.penalty();
    res.objective.push_back(objective);
    if (!(e.Np > 0.0)) break;  // every target is an outlier: nothing to fit
    model.mstep(e, sigma2, TX);
    double s2 = update_sigma2(Y, TX, e);
    ++res.iterations;
    bool floor_hit = false;
    if (!(s2 > 0.0) || !std::isfinite(s2)) {
      s2 = o.stop == Stop::Sigma2 ? o.tol / 10.0 : sigma2_floor;  // pycpd's rule for its mode
      floor_hit = o.stop != Stop::Sigma2;
    } else if (o.stop != Stop::Sigma2 && s2 < sigma2_floor) {
      floor_hit = true;
    }
    if (o.stop == Stop::Sigma2) {
      const double diff = std::abs(s2 - sigma2);
      sigma2 = s2;
      if (diff <= o.tol) {
        res.converged = true;
        break;
      }
    } else {
      sigma2 = s2;
      if (floor_hit || (std::isfinite(prev) && std::abs(objective - prev) <= o.tol * std::abs(objective))) {
        res.converged = true;
        break;
      }
      prev = objective;
    }
  }
}

struct RigidModel {
  const Cloud& X;
  const Cloud& Y;
  bool with_scale;
  double s = 1.0;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  double penalty() const { return 0.0; }
  void mstep(const EStepOutput& e, double, Cloud& TX) {
    const Eigen::Vector3d mu_y = (Y.transpose() * e.Pt1) / e.Np;
    const Eigen::Vector3d mu_x = (X.transpose() * e.P1) / e.Np;
    const Eigen::Matrix3d A = e.PX.transpose() * X - e.Np * mu_y * mu_x.transpose();
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(A, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d C = Eigen::Matrix3d::Identity();
    C(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
    R = svd.matrixU() * C * svd.matrixV().transpose();
    if (with_scale) {
      const double den = e.P1.dot(X.rowwise().squaredNorm()) - e.Np * mu_x.squaredNorm();
      s = (A.transpose() * R).trace() / den;
    }
    t = mu_y - s * R * mu_x;
    TX = (X * (s * R).transpose()).rowwise() + t.transpose();
  }
};

struct AffineModel {
  const Cloud& X;
  const Cloud& Y;
  Eigen::Matrix3d B = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  double penalty() const { return 0.0; }
  void mstep(const EStepOutput& e, double, Cloud& TX) {
    const Eigen::Vector3d mu_y = (Y.transpose() * e.Pt1) / e.Np;
    const Eigen::Vector3d mu_x = (X.transpose() * e.P1) / e.Np;
    const Eigen::Matrix3d A = e.PX.transpose() * X - e.Np * mu_y * mu_x.transpose();
    const Eigen::Matrix3d S =
        X.transpose() * (X.array().colwise() * e.P1.array()).matrix() - e.Np * mu_x * mu_x.transpose();
    B = S.transpose().colPivHouseholderQr().solve(A.transpose()).transpose();  // B S = A
    t = mu_y - B * mu_x;
    TX = (X * B.transpose()).rowwise() + t.transpose();
  }
};

// Rank-k factor G ~ Q diag(lambda) Q^T by pivoted Cholesky (only k columns of G are ever formed).
void lowrank_kernel(const Cloud& X, double beta, double tol, int max_rank, MatrixXd& Q, VectorXd& lambda,
                    VectorXd& spectrum) {
  const Index M = X.rows();
  const Index cap = std::min<Index>(M, max_rank);
  const double k = -0.5 / (beta * beta);
  MatrixXd L(M, cap);
  const VectorXd x[3] = {X.col(0), X.col(1), X.col(2)};
  VectorXd d = VectorXd::Ones(M);
  Index r = 0;
  while (r < cap) {
    Index p;
    const double dmax = d.maxCoeff(&p);
    if (d.sum() <= tol * static_cast<double>(M) || dmax <= 0.0) break;
    VectorXd g(M);
    detail::kernels().row(x[0].data(), x[1].data(), x[2].data(), 0, M, X(p, 0), X(p, 1), X(p, 2), -k, g.data());
    if (r > 0) g.noalias() -= L.leftCols(r) * L.row(p).head(r).transpose();
    L.col(r) = g / std::sqrt(dmax);
    d -= L.col(r).cwiseAbs2();
    d = d.cwiseMax(0.0);
    d[p] = 0.0;
    ++r;
  }
  // G ~ L L^T is all the Woodbury solve needs (it holds for any factor, orthonormal or not), so
  // Q = L with unit weights; the eigenvalues of the approximation (those of L^T L, r x r) are
  // only reported.
  Q = L.leftCols(r);
  lambda = VectorXd::Ones(r);
  Eigen::SelfAdjointEigenSolver<MatrixXd> es(Q.transpose() * Q, Eigen::EigenvaluesOnly);
  spectrum = es.eigenvalues().reverse();  // largest first
}

struct NonrigidModel {
  const Cloud& X;
  const NonrigidOptions& o;
  bool dense;
  MatrixXd G;        // dense mode
  MatrixXd Q;        // low-rank mode
  VectorXd lambda;    // weights of the factor's columns (ones: Q is the Cholesky factor)
  VectorXd spectrum;  // eigenvalues of Q diag(lambda) Q^T, largest first (reported)
  Cloud W, GW;
  // low-rank M-step work space, column-major for the kernels
  MatrixXd K;
  Eigen::MatrixX3d Fc, Wc, T, QtF;
  NonrigidModel(const Cloud& X_, const NonrigidOptions& o_) : X(X_), o(o_), dense(!o_.low_rank) {
    const Index M = X.rows();
    W = Cloud::Zero(M, 3);
    GW = Cloud::Zero(M, 3);
    if (dense) {
      const double k = -0.5 / (o.beta * o.beta);
      G.resize(M, M);
      for (Index j = 0; j < M; ++j)
        for (Index i = 0; i < M; ++i) G(i, j) = std::exp(k * (X.row(i) - X.row(j)).squaredNorm());
    } else {
      lowrank_kernel(X, o.beta, o.low_rank_tol, o.max_rank, Q, lambda, spectrum);
    }
  }
  double penalty() const { return 0.5 * o.lambda * (W.array() * GW.array()).sum(); }
  void mstep(const EStepOutput& e, double sigma2, Cloud& TX) {
    const double a = o.lambda * sigma2;
    Fc = e.PX - (X.array().colwise() * e.P1.array()).matrix();
    const Eigen::MatrixX3d& F = Fc;
    if (dense) {
      MatrixXd A = e.P1.asDiagonal() * G;
      A.diagonal().array() += a;
      W = A.partialPivLu().solve(F);
      GW = G * W;
    } else {
      // (dP G + a I)^{-1} F with G = Q L Q^T (Woodbury):
      //   W = (F - dP Q (a L^{-1} + Q^T dP Q)^{-1} Q^T F) / a
      // The O(M rank^2) and O(M rank) products run in the ISA-specific kernels (raw pointers,
      // column-major), the rank x rank solve in Eigen.
      const detail::Kernels& kern = detail::kernels();
      const Index M = X.rows(), r = Q.cols();
      K.setZero(r, r);
      kern.atb(Q.data(), e.P1.data(), r, Q.data(), r, M, true, K.data());  // lower triangle of Q^T dP Q
      K.diagonal().array() += a / lambda.array();
      QtF.resize(r, 3);
      kern.atb(Q.data(), nullptr, r, Fc.data(), 3, M, false, QtF.data());
      const Eigen::MatrixX3d inner = K.ldlt().solve(QtF);  // ldlt() reads the lower triangle
      T.resize(M, 3);
      kern.ab3(Q.data(), M, r, inner.data(), T.data());
      Wc = (Fc - (T.array().colwise() * e.P1.array()).matrix()) / a;
      kern.atb(Q.data(), nullptr, r, Wc.data(), 3, M, false, QtF.data());
      QtF = lambda.asDiagonal() * QtF;
      kern.ab3(Q.data(), M, r, QtF.data(), T.data());
      W = Wc;
      GW = T;
    }
    TX = X + GW;
  }
};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The EM state back in the caller's units (target normalisation undone) and the wall time.
void report_in_caller_units(Result& res, const Cloud& TX, double sigma2, const Normalization& nt,
                            std::chrono::steady_clock::time_point t0) {
  res.warped = (TX * nt.scale).rowwise() + nt.mean.transpose();
  res.sigma2 = sigma2 * nt.scale * nt.scale;
  res.seconds = seconds_since(t0);
}

}  // namespace

const char* kernel_isa() { return detail::kernels().isa; }

Eigen::Matrix4d RigidResult::matrix() const {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = scale * rotation;
  T.topRightCorner<3, 1>() = translation;
  return T;
}

RigidResult rigid(const CloudRef& source, const CloudRef& target, const RigidOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  validate(source, target, options, 3);
  Normalization ns, nt;
  if (options.normalize) {
    ns = normalization_of(source);
    nt = normalization_of(target);
    // Without scale estimation both clouds share one scale, or the normalisation would inject one.
    if (!options.scale) ns.scale = nt.scale;
  }
  const Cloud X = apply(source, ns), Y = apply(target, nt);
  RigidModel model{X, Y, options.scale};
  RigidResult res;
  Cloud TX;
  double sigma2 = 0.0;
  run_em(X, Y, options, model, TX, res, sigma2);
  res.scale = model.s * nt.scale / ns.scale;
  res.rotation = model.R;
  res.translation = nt.mean + nt.scale * model.t - res.scale * model.R * ns.mean;
  res.warp = std::make_shared<RigidWarp>(res.scale, res.rotation, res.translation);
  report_in_caller_units(res, TX, sigma2, nt, t0);
  return res;
}

AffineResult affine(const CloudRef& source, const CloudRef& target, const AffineOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  validate(source, target, options, 4);
  Normalization ns, nt;
  if (options.normalize) {
    ns = normalization_of(source);
    nt = normalization_of(target);
  }
  const Cloud X = apply(source, ns), Y = apply(target, nt);
  AffineModel model{X, Y};
  AffineResult res;
  Cloud TX;
  double sigma2 = 0.0;
  run_em(X, Y, options, model, TX, res, sigma2);
  res.B = model.B * (nt.scale / ns.scale);
  res.translation = nt.mean + nt.scale * model.t - res.B * ns.mean;
  res.warp = std::make_shared<AffineWarp>(res.B, res.translation);
  report_in_caller_units(res, TX, sigma2, nt, t0);
  return res;
}

NonrigidResult nonrigid(const CloudRef& source, const CloudRef& target, const NonrigidOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  validate(source, target, options, 3);
  auto fail = [](const char* what, double v) {
    std::ostringstream msg;
    msg << what << " (got " << v << ")";
    throw std::invalid_argument(msg.str());
  };
  if (!(options.beta > 0.0) || !std::isfinite(options.beta)) fail("beta: the kernel width must be positive", options.beta);
  if (!(options.lambda > 0.0) || !std::isfinite(options.lambda)) fail("lambda: the smoothness weight must be positive", options.lambda);
  if (options.low_rank && !(options.low_rank_tol > 0.0 && options.low_rank_tol < 1.0))
    fail("low_rank_tol: must be in (0, 1)", options.low_rank_tol);
  if (options.low_rank && options.max_rank < 1) fail("max_rank: must be at least 1", options.max_rank);
  if (!options.low_rank && source.rows() > 15000)
    fail("low_rank=false forms the dense M x M kernel; source has too many points for it (limit 15000)",
         static_cast<double>(source.rows()));
  Normalization ns, nt;
  if (options.normalize) {
    ns = normalization_of(source);
    nt = normalization_of(target);
  }
  const Cloud X = apply(source, ns), Y = apply(target, nt);
  NonrigidModel model(X, options);
  NonrigidResult res;
  Cloud TX;
  double sigma2 = 0.0;
  run_em(X, Y, options, model, TX, res, sigma2);
  res.coefficients = model.W;
  res.rank = model.dense ? static_cast<int>(X.rows()) : static_cast<int>(model.lambda.size());
  if (!model.dense) res.eigenvalues.assign(model.spectrum.data(), model.spectrum.data() + model.spectrum.size());
  res.warp = std::make_shared<NonrigidWarp>(X, model.W, options.beta, ns.mean, ns.scale, nt.mean, nt.scale);
  report_in_caller_units(res, TX, sigma2, nt, t0);
  return res;
}

}  // namespace cpd
}  // namespace graspxfer
