// train/input_support: the nearest-row support of ESID residuals (issue 17). Distances against
// a brute-force loop, ℓ from a held-out trajectory and by leaving one training trajectory out
// (hand-computed), the row cap, the gain, and the shrinkage of a prediction.
#include "dynid/train/input_support.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "common/error_message.h"
#include "dynid/train/evaluate.h"

namespace dynid::train {
namespace {

using ::testing::HasSubstr;

data::Trajectory OneColumn(const std::vector<double>& x) {
  data::Trajectory t;
  t.name = "t.csv";
  t.columns = {"x"};
  t.values = Eigen::Map<const Eigen::VectorXd>(x.data(), static_cast<Eigen::Index>(x.size()));
  return t;
}

std::vector<data::RowRef> AllRows(int trajectory, Eigen::Index n) {
  std::vector<data::RowRef> rows;
  for (Eigen::Index r = 0; r < n; ++r) rows.push_back({trajectory, r});
  return rows;
}

// Training rows x = 0, 2, 4, 6, 8, held-out rows 1 and 5: the support holds all seven, whose
// population standard deviation is sqrt(146/7 − (26/7)²) = 2.65730 (the unit of distance);
// each held-out row is 1 from its nearest training row, so ℓ = 1/2.65730 = 0.376322.
TEST(InputSupportTest, LengthIsMeasuredOnTheHeldOutRows) {
  data::Dataset d;
  d.trajectories = {OneColumn({0, 2, 4, 6, 8}), OneColumn({1, 5})};
  const InputSupport s = FitSupport(d, {"x"}, AllRows(0, 5), AllRows(1, 2));
  const double sd = std::sqrt(146.0 / 7.0 - (26.0 / 7.0) * (26.0 / 7.0));
  ASSERT_EQ(s.rows.rows(), 7);
  EXPECT_EQ(s.stride, 1);
  EXPECT_NEAR(s.scale(0), sd, 1e-12);
  EXPECT_NEAR(s.length, 1.0 / sd, 1e-12);
  // Distances in units of sd: 3.5 is 0.5 from 4, 20 is 12 beyond 8.
  const Eigen::VectorXd dist = NearestSupportDistances(s, Eigen::Vector3d(3.5, 20.0, 5.0));
  EXPECT_NEAR(dist(0), 0.5 / sd, 1e-12);
  EXPECT_NEAR(dist(1), 12.0 / sd, 1e-12);
  EXPECT_NEAR(dist(2), 0.0, 1e-7);  // a held-out row is in the support
  // The gain: 1 within ℓ, 1/2 at 2ℓ, 1/5 at 3ℓ.
  EXPECT_DOUBLE_EQ(SupportGain(s, 0.9 * s.length), 1.0);
  EXPECT_DOUBLE_EQ(SupportGain(s, 2.0 * s.length), 0.5);
  EXPECT_NEAR(SupportGain(s, 3.0 * s.length), 0.2, 1e-15);
}

// Without held-out rows: each training trajectory against the others. Trajectory 0 holds
// 0, 1, 2 and trajectory 1 holds 10, 11: nearest distances 10, 9, 8 and 8, 9; their 95%
// quantile (R's type 7 on 8, 8, 9, 9, 10: 9 + 0.8 · 1) is 9.8, in units of the population
// standard deviation sqrt(45.2 − 4.8²) = 4.70744.
TEST(InputSupportTest, WithoutHeldOutRowsEachTrajectoryIsLeftOut) {
  data::Dataset d;
  d.trajectories = {OneColumn({0, 1, 2}), OneColumn({10, 11})};
  std::vector<data::RowRef> rows = AllRows(0, 3);
  for (const data::RowRef& r : AllRows(1, 2)) rows.push_back(r);
  const InputSupport s = FitSupport(d, {"x"}, rows, {});
  const double sd = std::sqrt(45.2 - 4.8 * 4.8);
  EXPECT_NEAR(s.scale(0), sd, 1e-12);
  EXPECT_NEAR(s.length, 9.8 / sd, 1e-12);
  // One trajectory and nothing held out: no scale to measure a new motion by.
  const InputSupport one = FitSupport(d, {"x"}, AllRows(0, 3), {});
  EXPECT_EQ(one.length, 0.0);
  EXPECT_FALSE(one.empty());
  EXPECT_THAT(test_support::ErrorMessage([&] { SupportGain(one, 1.0); }),
              HasSubstr("trained on one trajectory without a held-out one"));
}

// Random rows in 3 columns of different scales: the blocked GEMM distances equal a plain loop
// over every support row; more than kMaxSupportRows training rows keep every stride-th.
TEST(InputSupportTest, DistancesEqualABruteForceSearchAndLargeDataAreSubsampled) {
  std::mt19937 rng(7);
  std::normal_distribution<double> n01;
  const Eigen::Index n = 2 * kMaxSupportRows + 10;
  data::Trajectory t;
  t.name = "big.csv";
  t.columns = {"a", "b", "c"};
  t.values.resize(n, 3);
  for (Eigen::Index r = 0; r < n; ++r) t.values.row(r) << n01(rng), 10.0 * n01(rng), 0.1 * n01(rng);
  data::Dataset d;
  d.trajectories = {t, t};
  const InputSupport s = FitSupport(d, {"a", "b", "c"}, AllRows(0, n), AllRows(1, 100));
  EXPECT_EQ(s.stride, 3);                      // ceil((2·16384 + 110) / 16384)
  EXPECT_EQ(s.rows.rows(), (n + 2) / 3 + 34);  // every third of each part
  EXPECT_EQ(s.rows.row(1), t.values.row(3));
  Eigen::MatrixXd x(300, 3);
  for (Eigen::Index r = 0; r < x.rows(); ++r) x.row(r) << n01(rng), 10.0 * n01(rng), n01(rng);
  const Eigen::VectorXd fast = NearestSupportDistances(s, x);
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    double best = INFINITY;
    for (Eigen::Index k = 0; k < s.rows.rows(); ++k) {
      best = std::min(best, ((x.row(r) - s.rows.row(k)).transpose().cwiseQuotient(s.scale)).norm());
    }
    ASSERT_NEAR(fast(r), best, 1e-9) << r;
  }
  EXPECT_THAT(test_support::ErrorMessage([&] { NearestSupportDistances(s, x.leftCols(2)); }),
              HasSubstr("queried with 2 columns"));
}

// A prediction of τ_RBD 10 plus a residual 4 at x = 3.9 (0.1 from the support row 4, within ℓ)
// and at 3ℓ beyond the last row 8: the first keeps 14, the second 10 + 4 · 1/(1 + 2²) = 10.8.
TEST(InputSupportTest, ShrinkFarFromSupportKeepsNearResidualsAndShrinksFarOnes) {
  data::Dataset d;
  d.trajectories = {OneColumn({0, 2, 4, 6, 8}), OneColumn({1, 5})};
  const InputSupport s = FitSupport(d, {"x"}, AllRows(0, 5), AllRows(1, 2));
  const data::Trajectory test = OneColumn({3.9, 8.0 + 3.0 * s.length * s.scale(0)});
  FilePrediction p;
  p.name = "test.csv";
  p.rows = {0, 1};
  p.predicted = Eigen::Vector2d(14.0, 14.0);
  p.measured = Eigen::Vector2d(12.0, 12.0);
  p.baseline = Eigen::Vector2d(10.0, 10.0);
  ShrinkFarFromSupport(s, test, &p);
  EXPECT_DOUBLE_EQ(p.gain(0), 1.0);
  EXPECT_NEAR(p.gain(1), 0.2, 1e-12);  // 3ℓ from the nearest row
  EXPECT_DOUBLE_EQ(p.predicted(0, 0), 14.0);
  EXPECT_NEAR(p.predicted(1, 0), 10.8, 1e-12);
  EXPECT_THAT(PredictionCsv(p, {"tau"}),
              HasSubstr("row,tau_pred,tau,shrink_gain,support_distance\n0,14,12,1,"));
  FilePrediction nid = p;
  nid.baseline.resize(0, 0);
  EXPECT_THAT(test_support::ErrorMessage([&] { ShrinkFarFromSupport(s, test, &nid); }),
              HasSubstr("needs an ESID model"));
  EXPECT_THAT(test_support::ErrorMessage([&] { ShrinkFarFromSupport({}, test, &p); }),
              HasSubstr("has no input support"));
}

}  // namespace
}  // namespace dynid::train
