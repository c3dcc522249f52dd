#include "dynid/stats/metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "dynid/core/error.h"

namespace dynid::stats {
namespace {

// Reference values: numpy 1.24 (/usr/bin/python3), with e = yt − yp:
//   mse = (e**2).mean(0); mae = abs(e).mean(0); sst = ((yt - yt.mean(0))**2).sum(0)
//   r2 = 1 - (e**2).sum(0)/sst; nmse = mse/(sst/n);
//   nrmse = np.linalg.norm(e, axis=0)/np.linalg.norm(yt - yt.mean(0), axis=0) (MATLAB
//   goodnessOfFit 'NRMSE'); fit_percent = 100*(1 - nrmse) (MATLAB compare's fit). By hand:
//   output 0: ||e||² = 1.75, sst = 5, nrmse = sqrt(0.35); output 1: 3.25 / 14 -> sqrt(13/56).
//   And r2_global = 1 -
//   (e**2).sum()/((yt-yt.mean())**2).sum()
// for yt = [[1,10],[2,12],[4,11],[3,15]], yp = [[1.5,9],[1.5,13],[3,11.5],[3.5,14]].
Eigen::MatrixXd TrueValues() {
  Eigen::MatrixXd y(4, 2);
  y << 1, 10, 2, 12, 4, 11, 3, 15;
  return y;
}
Eigen::MatrixXd Predictions() {
  Eigen::MatrixXd y(4, 2);
  y << 1.5, 9, 1.5, 13, 3, 11.5, 3.5, 14;
  return y;
}

TEST(MetricsTest, SmallExampleMatchesNumpy) {
  const RegressionMetrics m = ComputeRegressionMetrics(TrueValues(), Predictions());
  ASSERT_EQ(m.mse.size(), 2u);
  EXPECT_NEAR(m.mse[0], 0.4375, 1e-15);
  EXPECT_NEAR(m.mse[1], 0.8125, 1e-15);
  EXPECT_NEAR(m.rmse[0], 0.66143782776614768, 1e-15);
  EXPECT_NEAR(m.rmse[1], 0.90138781886599728, 1e-15);
  EXPECT_NEAR(m.mae[0], 0.625, 1e-15);
  EXPECT_NEAR(m.mae[1], 0.875, 1e-15);
  EXPECT_NEAR(m.r2[0], 0.65, 1e-15);
  EXPECT_NEAR(m.r2[1], 0.76785714285714285, 1e-15);
  EXPECT_NEAR(m.nmse[0], 0.35, 1e-15);
  EXPECT_NEAR(m.nmse[1], 0.23214285714285715, 1e-15);
  EXPECT_NEAR(m.nrmse[0], 0.5916079783099616, 1e-15);
  EXPECT_NEAR(m.nrmse[1], 0.48181205582971576, 1e-15);
  EXPECT_NEAR(m.fit_percent[0], 40.83920216900384, 1e-12);
  EXPECT_NEAR(m.fit_percent[1], 51.81879441702842, 1e-12);
  EXPECT_NEAR(m.nmse_mean, (0.35 + 0.23214285714285715) / 2, 1e-15);
  EXPECT_NEAR(m.nrmse_mean, 0.5367100170698387, 1e-15);
  EXPECT_NEAR(m.fit_percent_mean, 46.32899829301613, 1e-12);
  EXPECT_NEAR(m.mse_mean, 0.625, 1e-15);
  EXPECT_NEAR(m.rmse_mean, (0.66143782776614768 + 0.90138781886599728) / 2, 1e-15);
  EXPECT_NEAR(m.mae_mean, 0.75, 1e-15);
  EXPECT_NEAR(m.r2_mean, (0.65 + 0.76785714285714285) / 2, 1e-15);
  EXPECT_NEAR(m.r2_global, 0.974937343358396, 1e-14);
  EXPECT_NEAR(m.mae_cumulative, 1.5, 1e-15);
}

TEST(MetricsTest, ConstantTargetGivesNanR2) {
  Eigen::MatrixXd y = Eigen::MatrixXd::Constant(3, 1, 2.0);
  Eigen::MatrixXd p = y;
  p(0, 0) = 3.0;
  const RegressionMetrics m = ComputeRegressionMetrics(y, p);
  EXPECT_TRUE(std::isnan(m.r2[0]));
  EXPECT_TRUE(std::isnan(m.nmse[0]));
  EXPECT_TRUE(std::isnan(m.nrmse[0]));
  EXPECT_TRUE(std::isnan(m.fit_percent[0]));
  EXPECT_NEAR(m.mse[0], 1.0 / 3.0, 1e-16);
}

TEST(MetricsTest, BadShapesThrow) {
  try {
    ComputeRegressionMetrics(Eigen::MatrixXd::Zero(3, 2), Eigen::MatrixXd::Zero(3, 1));
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "regression metrics: y_true is 3x2 but y_pred is 3x1");
  }
  try {
    ComputeRegressionMetrics(Eigen::MatrixXd(0, 2), Eigen::MatrixXd(0, 2));
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "regression metrics: empty input (0x2)");
  }
  MetricsAccumulator acc;
  try {
    acc.Result();
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "regression metrics: no samples (empty input)");
  }
  acc.Add(Eigen::MatrixXd::Zero(2, 2), Eigen::MatrixXd::Zero(2, 2));
  try {
    acc.Add(Eigen::MatrixXd::Zero(2, 3), Eigen::MatrixXd::Zero(2, 3));
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "regression metrics: batch has 3 outputs, earlier batches had 2");
  }
}

// Plain-loop sums (GCC 12 + AVX-512 warns falsely inside Eigen's vectorised reductions).
double Sum(const Eigen::MatrixXd& a) {
  double s = 0.0;
  for (Eigen::Index k = 0; k < a.size(); ++k) s += a.data()[k];
  return s;
}
double SumSquares(const Eigen::MatrixXd& a, double shift) {
  double s = 0.0;
  for (Eigen::Index k = 0; k < a.size(); ++k) s += (a.data()[k] - shift) * (a.data()[k] - shift);
  return s;
}

// Batches of uneven size on targets with a large offset (1e6, std 1): the accumulator must give
// what the one-shot computation gives on the stacked matrix. Seed printed for reproduction.
TEST(MetricsTest, AccumulatorMatchesOneShotOnBatches) {
  const unsigned seed = 20261214;
  SCOPED_TRACE(::testing::Message() << "seed " << seed);
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  const int n = 1000, m = 3;
  Eigen::MatrixXd y(n, m), p(n, m);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < m; ++j) {
      y(i, j) = 1e6 * (j + 1) + normal(rng);
      p(i, j) = y(i, j) + 0.1 * normal(rng);
    }
  }
  const RegressionMetrics full = ComputeRegressionMetrics(y, p);
  MetricsAccumulator acc;
  int start = 0;
  for (int size : {1, 7, 0, 250, 333, 409}) {
    acc.Add(y.middleRows(start, size), p.middleRows(start, size));
    start += size;
  }
  ASSERT_EQ(start, n);
  EXPECT_EQ(acc.samples(), n);
  const RegressionMetrics batched = acc.Result();
  for (int j = 0; j < m; ++j) {
    EXPECT_NEAR(batched.mse[j], full.mse[j], 1e-14 * full.mse[j]);
    EXPECT_NEAR(batched.mae[j], full.mae[j], 1e-14 * full.mae[j]);
    EXPECT_NEAR(batched.r2[j], full.r2[j], 1e-13);
    // Independent check of the centred sum: r2 from a two-pass formula on the column.
    const Eigen::MatrixXd yj = y.col(j);
    const Eigen::MatrixXd ej = y.col(j) - p.col(j);
    const double sst = SumSquares(yj, Sum(yj) / n);
    const double sse = SumSquares(ej, 0.0);
    EXPECT_NEAR(batched.r2[j], 1.0 - sse / sst, 1e-12);
  }
  const double sst_all = SumSquares(y, Sum(y) / (n * m));
  const Eigen::MatrixXd e = y - p;
  EXPECT_NEAR(batched.r2_global, 1.0 - SumSquares(e, 0.0) / sst_all, 1e-12);
  EXPECT_NEAR(batched.r2_global, full.r2_global, 1e-13);
}

}  // namespace
}  // namespace dynid::stats
