#include <graspxfer/registration.hpp>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace graspxfer;

namespace {

// A mug-like surface: wall, bottom and a handle (metres).
Cloud mug(int n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Cloud p(n, 3);
  for (int i = 0; i < n; ++i) {
    const double pick = u(rng);
    const double a = 2.0 * M_PI * u(rng);
    if (pick < 0.65) {
      p.row(i) << 0.04 * std::cos(a), 0.04 * std::sin(a), 0.1 * u(rng);
    } else if (pick < 0.85) {
      const double r = 0.04 * std::sqrt(u(rng));
      p.row(i) << r * std::cos(a), r * std::sin(a), 0.0;
    } else {
      const double b = M_PI * (u(rng) - 0.5);
      p.row(i) << 0.04 + 0.025 * std::cos(b) + 0.005 * std::cos(a), 0.005 * std::sin(a), 0.05 + 0.03 * std::sin(b);
    }
  }
  return p;
}

Eigen::Matrix3d rotation(double rx, double ry, double rz) {
  return (Eigen::AngleAxisd(rz, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(ry, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rx, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Cloud bend(const Cloud& p) {
  Cloud q = p;
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    q(i, 0) += 0.2 * p(i, 2) * p(i, 2) * 10.0;
    q(i, 1) += 0.01 * std::sin(20.0 * p(i, 2));
  }
  return q;
}

}  // namespace

TEST(Rigid, RecoversSimilarityToMachinePrecision) {
  const Cloud X = mug(400, 1);
  const Eigen::Matrix3d R = rotation(0.3, -0.2, 0.5);
  const double s = 1.3;
  const Eigen::Vector3d t(0.1, -0.05, 0.2);
  const Cloud Y = ((X * (s * R).transpose()).rowwise() + t.transpose()).eval();
  cpd::RigidOptions o;
  o.tol = 1e-12;
  o.max_iterations = 500;
  o.precision = cpd::Precision::Double;  // machine precision needs float64 kernel values
  const auto res = cpd::rigid(X, Y, o);
  EXPECT_NEAR(res.scale, s, 1e-9);
  EXPECT_LT((res.rotation - R).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((res.translation - t).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((res.warped - Y).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((res.transform(X) - Y).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_TRUE(res.converged);
}

TEST(Rigid, WithoutScaleKeepsUnitScale) {
  const Cloud X = mug(300, 2);
  const Eigen::Matrix3d R = rotation(0.1, 0.2, -0.4);
  const Cloud Y = ((X * R.transpose()).rowwise() + Eigen::RowVector3d(0.3, 0.1, 0.0)).eval();
  cpd::RigidOptions o;
  o.scale = false;
  o.tol = 1e-12;
  o.max_iterations = 500;
  o.precision = cpd::Precision::Double;
  const auto res = cpd::rigid(X, Y, o);
  EXPECT_DOUBLE_EQ(res.scale, 1.0);
  EXPECT_LT((res.rotation - R).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Affine, RecoversKnownAffine) {
  const Cloud X = mug(400, 3);
  Eigen::Matrix3d B;
  B << 1.2, 0.1, 0.0, -0.05, 0.9, 0.1, 0.02, 0.0, 1.1;
  const Eigen::Vector3d t(0.02, 0.03, -0.01);
  const Cloud Y = ((X * B.transpose()).rowwise() + t.transpose()).eval();
  cpd::AffineOptions o;
  o.tol = 1e-12;
  o.max_iterations = 1000;
  const auto res = cpd::affine(X, Y, o);
  EXPECT_LT((res.B - B).cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_LT((res.translation - t).cwiseAbs().maxCoeff(), 1e-8);
  const auto J = res.jacobian(X.topRows(2));
  EXPECT_LT((J[0] - res.B).norm(), 1e-15);
}

TEST(Nonrigid, FitsABendAndJacobianMatchesFiniteDifferences) {
  const Cloud X = mug(500, 4);
  const Cloud Y = bend(mug(600, 5));
  cpd::NonrigidOptions o;
  o.w = 0.05;
  const auto res = cpd::nonrigid(X, Y, o);
  // The warped source lies on the target surface: mean distance to the truth well below 2 mm.
  const Cloud truth = bend(X);
  const double err = (res.warped - truth).rowwise().norm().mean();
  EXPECT_LT(err, 0.003) << "iterations " << res.iterations;
  // transform() of the source reproduces the EM state up to the low-rank tolerance.
  EXPECT_LT((res.transform(X) - res.warped).cwiseAbs().maxCoeff(), 1e-6);
  // Analytic Jacobian against central differences.
  Cloud z(3, 3);
  z << 0.0, 0.0, 0.05, 0.04, 0.0, 0.02, 0.07, 0.0, 0.05;
  const auto J = res.jacobian(z);
  const double h = 1e-5;
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < 3; ++j) {
      Cloud a = z.row(k), b = z.row(k);
      a(0, j) += h;
      b(0, j) -= h;
      const Eigen::RowVector3d fd = (res.transform(a) - res.transform(b)) / (2 * h);
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(J[k](i, j), fd[i], 1e-6);
    }
}

TEST(Nonrigid, LowRankMatchesDenseKernel) {
  const Cloud X = mug(300, 6);
  const Cloud Y = bend(mug(300, 7));
  cpd::NonrigidOptions o;
  o.estep = cpd::EStep::Exact;
  o.max_iterations = 40;
  const auto lr = cpd::nonrigid(X, Y, o);
  o.low_rank = false;
  const auto dense = cpd::nonrigid(X, Y, o);
  EXPECT_EQ(lr.iterations, dense.iterations);
  EXPECT_LT((lr.warped - dense.warped).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT(lr.rank, 300);
}

TEST(Nonrigid, TruncatedMatchesExactEStep) {
  const Cloud X = mug(800, 8);
  const Cloud Y = bend(mug(900, 9));
  cpd::NonrigidOptions o;
  o.precision = cpd::Precision::Double;
  o.estep = cpd::EStep::Exact;
  const auto exact = cpd::nonrigid(X, Y, o);
  o.estep = cpd::EStep::Truncated;
  const auto trunc = cpd::nonrigid(X, Y, o);
  EXPECT_EQ(exact.iterations, trunc.iterations);
  EXPECT_LT((exact.warped - trunc.warped).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Cpd, DeterministicAcrossRunsAndThreads) {
  const Cloud X = mug(700, 10);
  const Cloud Y = bend(mug(800, 11));
  cpd::NonrigidOptions o;
  o.w = 0.1;
  o.num_threads = 1;
  const auto a = cpd::nonrigid(X, Y, o);
  const auto b = cpd::nonrigid(X, Y, o);
  o.num_threads = 2;
  const auto c = cpd::nonrigid(X, Y, o);
  o.num_threads = 3;
  const auto d = cpd::nonrigid(X, Y, o);
  EXPECT_EQ((a.warped - b.warped).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_LE((a.warped - c.warped).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LE((a.warped - d.warped).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(a.iterations, c.iterations);
}

TEST(Cpd, RejectsBadInput) {
  const Cloud X = mug(50, 12);
  Cloud bad = X;
  bad(3, 1) = std::nan("");
  EXPECT_THROW(cpd::nonrigid(bad, X), std::invalid_argument);
  EXPECT_THROW(cpd::nonrigid(X, bad), std::invalid_argument);
  bad(3, 1) = INFINITY;
  EXPECT_THROW(cpd::rigid(X, bad), std::invalid_argument);
  EXPECT_THROW(cpd::rigid(X.topRows(2), X), std::invalid_argument);
  EXPECT_THROW(cpd::affine(X, X.topRows(3)), std::invalid_argument);
  const Cloud same = Cloud::Constant(20, 3, 0.5);
  try {
    cpd::nonrigid(same, X);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("identical"), std::string::npos);
  }
  cpd::NonrigidOptions o;
  o.beta = 0.0;
  EXPECT_THROW(cpd::nonrigid(X, X, o), std::invalid_argument);
  o.beta = 2.0;
  o.lambda = -1.0;
  EXPECT_THROW(cpd::nonrigid(X, X, o), std::invalid_argument);
  o.lambda = 50.0;
  o.w = 1.0;
  EXPECT_THROW(cpd::nonrigid(X, X, o), std::invalid_argument);
  o.w = -0.1;
  EXPECT_THROW(cpd::nonrigid(X, X, o), std::invalid_argument);
}
