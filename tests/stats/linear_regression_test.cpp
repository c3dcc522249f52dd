#include "dynid/stats/linear_regression.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "dynid/core/error.h"
#include "stats/test_paths.h"

namespace dynid::stats {
namespace {

double Digits(double value, double certified) {
  const double error = std::abs(value - certified);
  return error == 0.0 ? 15.0 : std::min(15.0, -std::log10(error / std::abs(certified)));
}

// NIST StRD Norris (nist/linear/Norris.dat): certified values copied from the file's header
// (lines 31–46: B0, B1 with standard deviations, residual SD, R², regression/residual SS);
// data (lines 61–96, "y x") read at run time.
TEST(LinearRegressionTest, NorrisCertifiedValues) {
  const std::string path = testing::SharedDir() + "/reference/nist/linear/Norris.dat";
  std::ifstream in(path);
  ASSERT_TRUE(in) << "cannot open " << path;
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  ASSERT_GE(lines.size(), 96u);
  std::vector<double> xs, ys;
  for (int i = 61; i <= 96; ++i) {
    std::istringstream row(lines[i - 1]);
    double yv = 0.0, xv = 0.0;
    ASSERT_TRUE(row >> yv >> xv) << "line " << i;
    ys.push_back(yv);
    xs.push_back(xv);
  }
  ASSERT_EQ(xs.size(), 36u);
  const Eigen::MatrixXd X = Eigen::Map<const Eigen::VectorXd>(xs.data(), 36);
  const Eigen::VectorXd y = Eigen::Map<const Eigen::VectorXd>(ys.data(), 36);
  LinearRegression model;
  model.Fit(X, y);
  const double d_b0 = Digits(model.coefficients()(0), -0.262323073774029);
  const double d_b1 = Digits(model.coefficients()(1), 1.00211681802045);
  const double d_s0 = Digits(model.standard_errors()(0), 0.232818234301152);
  const double d_s1 = Digits(model.standard_errors()(1), 0.429796848199937E-03);
  const double d_sd = Digits(model.residual_sd(), 0.884796396144373);
  const double d_r2 = Digits(model.r2(), 0.999993745883712);
  const double d_ssr = Digits(model.ss_regression(), 4255954.13232369);
  const double d_sse = Digits(model.ss_residual(), 26.6173985294224);
  std::printf(
      "Norris digits: B0 %.1f B1 %.1f sd(B0) %.1f sd(B1) %.1f residual SD %.1f R2 %.1f "
      "SS_reg %.1f SS_res %.1f\n",
      d_b0, d_b1, d_s0, d_s1, d_sd, d_r2, d_ssr, d_sse);
  // Measured: B0 14.1, B1 14.4, sd(B0) 13.9, sd(B1) 14.0, residual SD 14.0, R² 15, SS_reg 15,
  // SS_res 13.7 (12.3 on B0 without the refinement step). Required: 12; asserted: 13.
  for (double d : {d_b0, d_b1, d_s0, d_s1, d_sd, d_r2, d_ssr, d_sse}) EXPECT_GE(d, 13.0);
  EXPECT_EQ(model.df_residual(), 34);
  // Predict reproduces the fitted line.
  EXPECT_NEAR(model.Predict(Eigen::MatrixXd::Constant(1, 1, 100.0))(0),
              -0.262323073774029 + 100.0 * 1.00211681802045, 1e-10);
}

// y = 2 − x0 + 3 x1 exactly: zero residual, R² = 1 (a hand-made check of the column order).
TEST(LinearRegressionTest, ExactLinearData) {
  Eigen::MatrixXd X(5, 2);
  X << 0, 1, 1, 0, 2, 2, 3, 1, 4, 5;
  Eigen::VectorXd y(5);
  for (int i = 0; i < 5; ++i) y(i) = 2.0 - X(i, 0) + 3.0 * X(i, 1);
  LinearRegression model;
  model.Fit(X, y);
  EXPECT_NEAR(model.coefficients()(0), 2.0, 1e-13);
  EXPECT_NEAR(model.coefficients()(1), -1.0, 1e-13);
  EXPECT_NEAR(model.coefficients()(2), 3.0, 1e-13);
  EXPECT_NEAR(model.r2(), 1.0, 1e-15);
}

TEST(LinearRegressionTest, BadInputThrows) {
  LinearRegression model;
  const auto expect_message = [&](const Eigen::MatrixXd& X, const Eigen::VectorXd& y,
                                  const char* message) {
    try {
      model.Fit(X, y);
      FAIL() << "expected an error";
    } catch (const Error& e) {
      EXPECT_STREQ(e.what(), message);
    }
  };
  expect_message(Eigen::MatrixXd::Zero(4, 1), Eigen::VectorXd::Zero(3),
                 "linear regression: X has 4 rows but y has 3 values");
  expect_message(Eigen::MatrixXd::Zero(2, 1), Eigen::VectorXd::Zero(2),
                 "linear regression: needs more samples (2) than coefficients (2)");
  Eigen::MatrixXd collinear(4, 2);
  collinear << 1, 2, 2, 4, 3, 6, 4, 8;
  expect_message(collinear, Eigen::VectorXd::LinSpaced(4, 0, 1),
                 "linear regression: the design is rank deficient (column 2 is a combination "
                 "of the previous ones)");
  try {
    model.Predict(Eigen::MatrixXd::Zero(1, 1));
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "linear regression: Predict before Fit");
  }
}

}  // namespace
}  // namespace dynid::stats
