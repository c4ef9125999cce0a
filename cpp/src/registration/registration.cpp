// Coherent Point Drift. Notation follows docs/design.md: source X (M points) moves onto target Y
// (N points). EM runs in "EM units" (normalised clouds unless options.normalize is false).
#include "graspxfer/registration/registration.hpp"

#include "core/detail/timer.hpp"
#include "registration/cpd_kernels.hpp"
#include "registration/estep.hpp"
#include "registration/fields.hpp"

#include <omp.h>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>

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

Cloud apply(const CloudRef& p, const Normalization& n) { return (p.rowwise() - n.mean.transpose()) / n.scale; }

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
  fields::check_fields(o, "");
}

double initial_sigma2(const Cloud& X, const Cloud& Y) {
  // sum_mn |y_n - x_m|^2 / (D M N), in O(M + N).
  const double M = static_cast<double>(X.rows()), N = static_cast<double>(Y.rows());
  const double sxx = X.rowwise().squaredNorm().sum(), syy = Y.rowwise().squaredNorm().sum();
  const double cross = X.colwise().sum().dot(Y.colwise().sum());
  return (N * sxx + M * syy - 2.0 * cross) / (3.0 * M * N);
}

using detail::EStepEngine;
using detail::EStepOutput;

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
void run_em(const Cloud& X, const Cloud& Y, const Options& o, Model& model, Cloud& TX, Result& res, double& sigma2) {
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

// The M-step's weighted means of source and target and their cross-covariance, shared by the
// rigid and the affine M-step (Myronenko & Song 2010, Fig. 2 and 3), from the E-step's sums.
struct WeightedMoments {
  Eigen::Vector3d mu_x, mu_y;
  Eigen::Matrix3d A;
};
WeightedMoments weighted_moments(const Cloud& X, const Cloud& Y, const EStepOutput& e) {
  WeightedMoments m;
  m.mu_y = (Y.transpose() * e.Pt1) / e.Np;
  m.mu_x = (X.transpose() * e.P1) / e.Np;
  m.A = e.PX.transpose() * X - e.Np * m.mu_y * m.mu_x.transpose();
  return m;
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
    const auto [mu_x, mu_y, A] = weighted_moments(X, Y, e);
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
    const auto [mu_x, mu_y, A] = weighted_moments(X, Y, e);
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
  MatrixXd G;         // dense mode
  MatrixXd Q;         // low-rank mode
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

using ::graspxfer::detail::seconds_since;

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

namespace {
// Each cloud's normalisation to zero mean and unit RMS radius (identities when `normalize` is off).
std::pair<Normalization, Normalization> normalizations(const CloudRef& source, const CloudRef& target, bool normalize) {
  if (!normalize) return {};
  return {normalization_of(source), normalization_of(target)};
}
}  // namespace

RigidResult rigid(const CloudRef& source, const CloudRef& target, const RigidOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  validate(source, target, options, 3);
  auto [ns, nt] = normalizations(source, target, options.normalize);
  // Without scale estimation both clouds share one scale, or the normalisation would inject one.
  if (options.normalize && !options.scale) ns.scale = nt.scale;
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
  const auto [ns, nt] = normalizations(source, target, options.normalize);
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
  fields::check_fields(options, "");
  if (!options.low_rank && source.rows() > 15000)
    fail("low_rank=false forms the dense M x M kernel; source has too many points for it (limit 15000)",
         static_cast<double>(source.rows()));
  const auto [ns, nt] = normalizations(source, target, options.normalize);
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
