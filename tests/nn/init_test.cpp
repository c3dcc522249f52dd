#include "dynid/nn/init.h"

#include <gtest/gtest.h>

#include <cmath>

namespace dynid::nn {
namespace {

TEST(InitTest, RngIsReproducibleAndUniformInRange) {
  Rng a(42), b(42);
  double sum = 0, sum_sq = 0;
  const int n = 100000;
  for (int i = 0; i < n; ++i) {
    double u = a.Uniform();
    ASSERT_EQ(u, b.Uniform());
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
    sum_sq += u * u;
  }
  EXPECT_NEAR(sum / n, 0.5, 0.005);  // 5 standard errors of 0.5/sqrt(12n)
  EXPECT_NEAR(sum_sq / n - 0.25, 1.0 / 12 - 0.0, 0.005);
  double m = 0, v = 0;
  for (int i = 0; i < n; ++i) {
    double z = a.Normal();
    m += z;
    v += z * z;
  }
  EXPECT_NEAR(m / n, 0.0, 0.016);
  EXPECT_NEAR(v / n, 1.0, 0.02);
}

TEST(InitTest, GlorotUniformBoundAndSpread) {
  Rng rng(7);
  const int rows = 192, cols = 14;
  Eigen::MatrixXd w = GlorotUniform<double>(rows, cols, rng);
  const double a = std::sqrt(6.0 / (rows + cols));
  EXPECT_LE(w.cwiseAbs().maxCoeff(), a);
  EXPECT_GT(w.cwiseAbs().maxCoeff(), 0.95 * a);
  // Variance of U(-a, a) is a²/3.
  EXPECT_NEAR(w.squaredNorm() / w.size(), a * a / 3, 0.1 * a * a / 3);
}

TEST(InitTest, OrthogonalHasOrthonormalRowsOrColumns) {
  Rng rng(3);
  Eigen::MatrixXd q = Orthogonal<double>(64, 64, rng);
  EXPECT_LT((q.transpose() * q - Eigen::MatrixXd::Identity(64, 64)).cwiseAbs().maxCoeff(), 1e-12);
  Eigen::MatrixXd wide = Orthogonal<double>(3, 8, rng);
  EXPECT_LT((wide * wide.transpose() - Eigen::MatrixXd::Identity(3, 3)).cwiseAbs().maxCoeff(),
            1e-12);
  Eigen::MatrixXd tall = Orthogonal<double>(8, 3, rng);
  EXPECT_LT((tall.transpose() * tall - Eigen::MatrixXd::Identity(3, 3)).cwiseAbs().maxCoeff(),
            1e-12);
  Rng r1(5), r2(5);
  EXPECT_EQ(Orthogonal<float>(16, 48, r1), Orthogonal<float>(16, 48, r2));
}

}  // namespace
}  // namespace dynid::nn
