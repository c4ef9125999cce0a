#include <gtest/gtest.h>
#include <graspxfer/registration/registration.hpp>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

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

// A mug registered onto a bent mug with the exact and with the truncated E-step, at `precision`.
std::pair<cpd::NonrigidResult, cpd::NonrigidResult> exact_and_truncated(cpd::Precision precision) {
  const Cloud X = mug(800, 8);
  const Cloud Y = bend(mug(900, 9));
  cpd::NonrigidOptions o;
  o.precision = precision;
  o.estep = cpd::EStep::Exact;
  auto exact = cpd::nonrigid(X, Y, o);
  o.estep = cpd::EStep::Truncated;
  return {std::move(exact), cpd::nonrigid(X, Y, o)};
}

TEST(Nonrigid, TruncatedMatchesExactEStep) {
  const auto [exact, trunc] = exact_and_truncated(cpd::Precision::Double);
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

// ---- precision and instruction-set paths --------------------------------------------------------

#include "../../cpp/src/registration/cpd_kernels.hpp"

namespace {
std::vector<const cpd::detail::Kernels*> available_kernels() {
  std::vector<const cpd::detail::Kernels*> out;
  for (const char* isa : {"generic", "avx2", "avx512"})
    if (const auto* k = cpd::detail::kernels_for(isa)) out.push_back(k);
  return out;
}

// Restores the dispatched kernel set when a test that forces one ends.
struct ForcedKernels {
  std::string saved = cpd::kernel_isa();
  explicit ForcedKernels(const char* isa) { ok = cpd::detail::force_kernels(isa); }
  ~ForcedKernels() { cpd::detail::force_kernels(saved.c_str()); }
  bool ok = false;
};
}  // namespace

// The float32 kernel against float64 exp at the same (float32) coordinates: relative error within
// 2e-7 + 6 * 2^-24 * x, x = d^2 / (2 sigma^2) (the bound stated in registration.hpp), on every path.
TEST(CpdKernels, SinglePrecisionKernelWithinStatedBound) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-4.0f, 4.0f);
  const Eigen::Index n = 1003;  // not a multiple of any vector width: tails are exercised
  std::vector<float> x(n), y(n), z(n), k(n);
  for (Eigen::Index i = 0; i < n; ++i) x[i] = u(rng), y[i] = u(rng), z[i] = u(rng);
  const float y0 = 0.3f, y1 = -0.7f, y2 = 1.1f;
  for (const auto* kern : available_kernels()) {
    const double sum = kern->row_f32(x.data(), y.data(), z.data(), n, y0, y1, y2, k.data());
    double ref_sum = 0.0, worst = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double d0 = double(x[i]) - y0, d1 = double(y[i]) - y1, d2 = double(z[i]) - y2;
      const double t = d0 * d0 + d1 * d1 + d2 * d2;           // base-2 exponent
      const double xnat = t / cpd::detail::kLog2eForKernels;  // natural exponent d^2 / (2 sigma^2)
      const double ref = std::exp2(-t);
      ref_sum += ref;
      if (t >= 125.0) {
        EXPECT_EQ(k[i], 0.0f);
        continue;
      }
      const double rel = std::abs(double(k[i]) - ref) / ref;
      worst = std::max(worst, rel / (2e-7 + 6.0 * std::ldexp(1.0, -24) * xnat));
    }
    EXPECT_LE(worst, 1.0) << kern->isa;
    EXPECT_NEAR(sum, ref_sum, 1e-6 * ref_sum) << kern->isa;
  }
}

// The float64 kernel rows, the float32 accumulation and the M-step products agree across the
// instruction sets: float64 paths to 1e-13 relative, the float32 group sums to 2e-6.
TEST(CpdKernels, InstructionSetsAgree) {
  const auto all = available_kernels();
  const auto* g = all.front();
  ASSERT_STREQ(g->isa, "generic");
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Index M = 517, r = 13;
  std::vector<double> sx(M), sy(M), sz(M), kg(M), kk(M);
  for (Eigen::Index i = 0; i < M; ++i) sx[i] = u(rng), sy[i] = u(rng), sz[i] = u(rng);
  std::vector<float> kf(16 * M);
  for (auto& v : kf) v = static_cast<float>(0.5 + 0.5 * u(rng));
  float w[64];
  for (int i = 0; i < 64; ++i) w[i] = static_cast<float>(u(rng));
  Eigen::MatrixXd Q = Eigen::MatrixXd::Random(M, r), F = Eigen::MatrixXd::Random(M, 3),
                  C3 = Eigen::MatrixXd::Random(r, 3);
  Eigen::VectorXd wt = Eigen::VectorXd::Random(M).cwiseAbs();
  const Eigen::MatrixXd Kref = Q.transpose() * wt.asDiagonal() * Q, Bref = Q.transpose() * F, Yref = Q * C3;
  for (const auto* k : all) {
    const double sg = g->row(sx.data(), sy.data(), sz.data(), 3, M, 0.1, 0.2, -0.3, 1.7, kg.data());
    const double sk = k->row(sx.data(), sy.data(), sz.data(), 3, M, 0.1, 0.2, -0.3, 1.7, kk.data());
    EXPECT_NEAR(sk, sg, 1e-13 * sg) << k->isa;
    for (Eigen::Index i = 0; i < M - 3; ++i) EXPECT_NEAR(kk[i], kg[i], 1e-13 * kg[i] + 1e-300) << k->isa;
    for (int nt : {1, 5, 16}) {
      const float* kr[16];
      for (int j = 0; j < nt; ++j) kr[j] = kf.data() + j * M;
      std::vector<double> ag(4 * M, 0.0), ak(4 * M, 0.0);
      g->accumulate_f32(nt, kr, M, w, ag.data(), ag.data() + M, ag.data() + 2 * M, ag.data() + 3 * M);
      k->accumulate_f32(nt, kr, M, w, ak.data(), ak.data() + M, ak.data() + 2 * M, ak.data() + 3 * M);
      for (Eigen::Index i = 0; i < 4 * M; ++i) EXPECT_NEAR(ak[i], ag[i], 2e-6 * (1.0 + std::abs(ag[i]))) << k->isa;
    }
    Eigen::MatrixXd K = Eigen::MatrixXd::Zero(r, r), B(r, 3), Y(M, 3);
    k->atb(Q.data(), wt.data(), r, Q.data(), r, M, true, K.data());
    k->atb(Q.data(), nullptr, r, F.data(), 3, M, false, B.data());
    k->ab3(Q.data(), M, r, C3.data(), Y.data());
    for (Eigen::Index j = 0; j < r; ++j)
      for (Eigen::Index i = j; i < r; ++i) EXPECT_NEAR(K(i, j), Kref(i, j), 1e-12) << k->isa;
    EXPECT_LT((B - Bref).cwiseAbs().maxCoeff(), 1e-12) << k->isa;
    EXPECT_LT((Y - Yref).cwiseAbs().maxCoeff(), 1e-12) << k->isa;
  }
}

// End to end on a 10 cm object: the portable and the SIMD paths give the same registration (float64
// to 1e-9 m, float32 to 1e-8 m; measured 6e-15 and 2e-9), and single precision stays within 1e-8 m
// of double (measured 1.6e-9 m).
TEST(Nonrigid, PrecisionAndInstructionSetPathsAgree) {
  const Cloud X = mug(700, 20);
  const Cloud Y = bend(mug(800, 21));
  cpd::NonrigidOptions o;
  o.w = 0.1;
  auto run = [&](cpd::Precision p, const char* isa) {
    ForcedKernels forced(isa);
    if (!forced.ok) return cpd::NonrigidResult{};
    cpd::NonrigidOptions q = o;
    q.precision = p;
    return cpd::nonrigid(X, Y, q);
  };
  const auto dg = run(cpd::Precision::Double, "generic");
  const auto sg = run(cpd::Precision::Single, "generic");
  const std::string best = cpd::kernel_isa();
  const auto db = run(cpd::Precision::Double, best.c_str());
  const auto sb = run(cpd::Precision::Single, best.c_str());
  ASSERT_GT(dg.iterations, 0);
  EXPECT_EQ(dg.iterations, db.iterations);
  EXPECT_EQ(sg.iterations, sb.iterations);
  EXPECT_LE((dg.warped - db.warped).cwiseAbs().maxCoeff(), 1e-9) << best;
  EXPECT_LE((sg.warped - sb.warped).cwiseAbs().maxCoeff(), 1e-8) << best;
  EXPECT_LE((sb.warped - db.warped).cwiseAbs().maxCoeff(), 1e-8)
      << "iterations " << sb.iterations << " / " << db.iterations;
  std::printf("[ numbers  ] generic vs %s: double %.2e m, single %.2e m; single vs double %.2e m (%d / %d its)\n",
              best.c_str(), (dg.warped - db.warped).cwiseAbs().maxCoeff(),
              (sg.warped - sb.warped).cwiseAbs().maxCoeff(), (sb.warped - db.warped).cwiseAbs().maxCoeff(),
              sb.iterations, db.iterations);
}

// Single precision: the truncated E-step (its own float32 origin per grid cell) stays within 1e-8 m
// of the exact one (measured 2.6e-9 m; float64 agrees to 1e-9, above).
TEST(Nonrigid, SinglePrecisionTruncatedMatchesExact) {
  const auto [exact, trunc] = exact_and_truncated(cpd::Precision::Single);
  EXPECT_EQ(exact.iterations, trunc.iterations);
  EXPECT_LT((exact.warped - trunc.warped).cwiseAbs().maxCoeff(), 1e-8);
  std::printf("[ numbers  ] single precision, truncated vs exact E-step: %.2e m\n",
              (exact.warped - trunc.warped).cwiseAbs().maxCoeff());
}

// Rigid in single precision still recovers a similarity to 1e-8 (1e-9 needs float64, tested above).
TEST(Rigid, SinglePrecisionRecoversSimilarity) {
  const Cloud X = mug(400, 1);
  const Eigen::Matrix3d R = rotation(0.3, -0.2, 0.5);
  const Cloud Y = ((X * (1.3 * R).transpose()).rowwise() + Eigen::RowVector3d(0.1, -0.05, 0.2)).eval();
  cpd::RigidOptions o;
  o.tol = 1e-12;
  o.max_iterations = 500;
  o.precision = cpd::Precision::Single;
  const auto res = cpd::rigid(X, Y, o);
  EXPECT_NEAR(res.scale, 1.3, 1e-8);
  EXPECT_LT((res.rotation - R).cwiseAbs().maxCoeff(), 1e-8);
}
