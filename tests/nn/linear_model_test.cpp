#include "dynid/nn/linear_model.h"

#include <gtest/gtest.h>

#include <Eigen/SVD>

#include <cmath>

#include "dynid/core/error.h"

namespace dynid::nn {
namespace {

// X_ij = sin(1.3 i (j + 1)) + 0.05 j i; Y = [1.5 x0 − 2 x1 + 0.25 x2 + 0.1 cos(i), 0.3 + x0 x1].
void MakeData(Eigen::MatrixXd* X, Eigen::MatrixXd* Y) {
  const int N = 12, n = 3;
  X->resize(N, n);
  Y->resize(N, 2);
  for (int i = 0; i < N; ++i) {
    for (int j = 0; j < n; ++j) (*X)(i, j) = std::sin(1.3 * i * (j + 1)) + 0.05 * j * i;
    (*Y)(i, 0) = 1.5 * (*X)(i, 0) - 2 * (*X)(i, 1) + 0.25 * (*X)(i, 2) + 0.1 * std::cos(i);
    (*Y)(i, 1) = 0.3 + (*X)(i, 0) * (*X)(i, 1);
  }
}

TEST(LinearModelTest, PolynomialFeatureOrder) {
  Eigen::MatrixXd X(1, 3);
  X << 2, 3, 5;
  Eigen::MatrixXd F = PolynomialFeatures(X);
  ASSERT_EQ(F.cols(), NumPolynomialFeatures(3));
  Eigen::RowVectorXd expected(9);
  expected << 2, 3, 5, 4, 6, 10, 9, 15, 25;
  EXPECT_EQ(F.row(0), expected);
}

// Reference: numpy 1.24 (Debian) np.linalg.lstsq on [X, 1] with the data of MakeData.
TEST(LinearModelTest, OrdinaryLeastSquaresMatchesNumpy) {
  Eigen::MatrixXd X, Y;
  MakeData(&X, &Y);
  LinearModel m;
  LinearModelSummary s = m.Fit(X, Y, {});
  EXPECT_EQ(s.rank, 3);
  const double W[2][3] = {
      {1.5564762692330909, -2.0083714814502800, 2.3009932575231318e-01},
      {3.0654901867676931e-01, -2.4070226287796420e-01, 5.1962177540948885e-04}};
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(m.W()(r, c), W[r][c], 1e-12);
  }
  EXPECT_NEAR(m.b()(0), 0.00305577126810674, 1e-12);
  EXPECT_NEAR(m.b()(1), 0.3728789184653821, 1e-12);
}

// Reference: numpy, centred normal equations (Fc'Fc + 0.5 I) w = Fc'Yc on the polynomial
// features (combinations_with_replacement order), b = mean(Y) − mean(F) w.
TEST(LinearModelTest, PolynomialRidgeMatchesNumpy) {
  Eigen::MatrixXd X, Y;
  MakeData(&X, &Y);
  LinearModel m;
  m.Fit(X, Y, {.polynomial = true, .ridge = 0.5});
  const double w1[9] = {0.01028679351932365, -0.13429339303326857, -0.12303959062070481,
                        0.09722497746231137, 0.652384638323264,    -0.06260527215270066,
                        -0.1609321089220794, 0.15324891793808176,  0.09992447238571639};
  for (int c = 0; c < 9; ++c) EXPECT_NEAR(m.W()(1, c), w1[c], 1e-11);
  EXPECT_NEAR(m.b()(0), -0.06244454504861188, 1e-11);
  EXPECT_NEAR(m.b()(1), 0.3590496991850527, 1e-11);
  // The polynomial model represents y1 = 0.3 + x0 x1 exactly without ridge.
  LinearModel exact;
  LinearModelSummary s = exact.Fit(X, Y.col(1), {.polynomial = true});
  EXPECT_LT(s.train_mse, 1e-24);
  EXPECT_NEAR(exact.W()(0, 4), 1.0, 1e-10);  // coefficient of x0 x1
}

// A duplicated input column is detected (rank 2 of 3) and still gives the exact fit.
TEST(LinearModelTest, CollinearInputsAreRankDeficientNotHuge) {
  Eigen::MatrixXd X, Y;
  MakeData(&X, &Y);
  X.col(2) = 2.0 * X.col(0);
  LinearModel m;
  LinearModelSummary s = m.Fit(X, Y.col(0), {});
  EXPECT_EQ(s.rank, 2);
  EXPECT_LT(m.W().cwiseAbs().maxCoeff(), 10.0);
  LinearModel reference;  // same targets from the independent columns only
  reference.Fit(X.leftCols(2), Y.col(0), {});
  EXPECT_NEAR(s.train_mse, (reference.Predict(X.leftCols(2)) - Y.col(0)).squaredNorm() / 12, 1e-12);
}

// The condition estimate |r_11| / |r_kk| is a lower bound of the 2-norm condition number
// (here from Eigen's JacobiSVD of the centred design): near 1 for independent inputs, huge for
// a column that is another plus 1e-9 noise, and ridge rows bring it down.
TEST(LinearModelTest, ConditionEstimateFlagsNearCollinearInputs) {
  Eigen::MatrixXd X, Y;
  MakeData(&X, &Y);
  const auto svd_condition = [](const Eigen::MatrixXd& x) {
    const Eigen::MatrixXd c = x.rowwise() - x.colwise().mean();
    const Eigen::VectorXd sv = Eigen::JacobiSVD<Eigen::MatrixXd>(c).singularValues();
    return sv(0) / sv(sv.size() - 1);
  };
  LinearModel m;
  const LinearModelSummary good = m.Fit(X, Y, {});
  EXPECT_LE(good.condition, svd_condition(X) * (1 + 1e-12));
  EXPECT_GE(good.condition, 1.0);
  EXPECT_LT(good.condition, 100.0);
  Eigen::MatrixXd near = X;
  for (Eigen::Index i = 0; i < near.rows(); ++i) {
    near(i, 2) = near(i, 0) + 1e-9 * std::sin(3.0 * static_cast<double>(i));
  }
  const LinearModelSummary bad = m.Fit(near, Y, {});
  EXPECT_EQ(bad.rank, 3);
  EXPECT_GT(bad.condition, 1e8);
  EXPECT_LE(bad.condition, svd_condition(near) * (1 + 1e-3));
  EXPECT_LT(m.Fit(near, Y, {.ridge = 1e-3}).condition, 1e4);
}

TEST(LinearModelTest, BadInputIsNamed) {
  LinearModel m;
  try {
    m.Fit(Eigen::MatrixXd::Ones(3, 2), Eigen::MatrixXd::Ones(4, 1), {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "linear model: 3 input rows but 4 target rows");
  }
  Eigen::MatrixXd X, Y;
  MakeData(&X, &Y);
  m.Fit(X, Y, {});
  try {
    m.Predict(Eigen::MatrixXd::Ones(2, 5));
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "linear model: input has 5 columns, the model takes 3");
  }
  EXPECT_THROW(m.Fit(X, Y, {.ridge = -1}), Error);
}

}  // namespace
}  // namespace dynid::nn
