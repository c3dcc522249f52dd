#include "dynid/ident/least_squares.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "dynid/core/error.h"

namespace dynid::ident {
namespace {

// NIST StRD Norris (shared/reference/nist/linear/Norris.dat): data lines 61..96, certified
// B0, B1, their standard deviations and the residual standard deviation are in the file header.
TEST(FitLinear, MatchesNistNorrisCertifiedValues) {
  std::ifstream in(std::string(DYNID_SHARED_DIR) + "/reference/nist/linear/Norris.dat");
  ASSERT_TRUE(in.good());
  std::string line;
  std::vector<double> x, y;
  for (int number = 1; std::getline(in, line); ++number) {
    if (number < 61) continue;
    std::istringstream fields(line);
    double yi, xi;
    if (fields >> yi >> xi) {
      y.push_back(yi);
      x.push_back(xi);
    }
  }
  ASSERT_EQ(x.size(), 36u);
  Eigen::MatrixXd X(36, 2);
  Eigen::VectorXd Y(36);
  for (int i = 0; i < 36; ++i) {
    X(i, 0) = 1.0;
    X(i, 1) = x[i];
    Y(i) = y[i];
  }
  const LinearFit fit = FitLinear(X, Y);
  EXPECT_NEAR(fit.theta(0), -0.262323073774029, 1e-12);
  EXPECT_NEAR(fit.theta(1), 1.00211681802045, 1e-13);
  EXPECT_NEAR(fit.std_error(0), 0.232818234301152, 1e-12);
  EXPECT_NEAR(fit.std_error(1), 0.429796848199937e-03, 1e-15);
  EXPECT_NEAR(std::sqrt(fit.sigma2), 0.884796396144373, 1e-12);
  EXPECT_NEAR(fit.rss, 26.6173985294224, 1e-10);
  EXPECT_EQ(fit.rank, 2);
}

// Weighted LS with integer weights equals OLS on rows repeated that many times.
TEST(FitLinear, WeightsEqualRepeatedRows) {
  Eigen::MatrixXd X(4, 2);
  X << 1, 0, 1, 1, 1, 2, 1, 3;
  Eigen::VectorXd y(4), w(4);
  y << 0.1, 0.9, 2.2, 2.8;
  w << 1, 2, 1, 3;
  Eigen::MatrixXd Xr(7, 2);
  Eigen::VectorXd yr(7);
  Xr << 1, 0, 1, 1, 1, 1, 1, 2, 1, 3, 1, 3, 1, 3;
  yr << 0.1, 0.9, 0.9, 2.2, 2.8, 2.8, 2.8;
  const LinearFit weighted = FitLinear(X, y, &w);
  const LinearFit repeated = FitLinear(Xr, yr);
  EXPECT_NEAR((weighted.theta - repeated.theta).norm(), 0.0, 1e-14);
  EXPECT_NEAR(weighted.rss, repeated.rss, 1e-14);
}

TEST(FitLinear, RejectsBadInput) {
  Eigen::MatrixXd X(3, 2);
  X << 1, 2, 2, 4, 3, 6;  // second column = 2 × first
  Eigen::VectorXd y(3);
  y << 1, 2, 3;
  try {
    FitLinear(X, y);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "least squares: regressor is rank deficient (rank 1 of 2 columns)");
  }
  try {
    FitLinear(X.topRows(2), y.head(2));
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "least squares: 2 samples for 2 parameters (need more samples than parameters)");
  }
  try {
    FitLinear(X, y.head(2));
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "least squares: X has 3 rows but y has 2 entries");
  }
  Eigen::VectorXd w(3);
  w << 1, 0, 1;
  X(0, 1) = 0.0;
  try {
    FitLinear(X, y, &w);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "least squares: weight 1 is 0 (must be positive)");
  }
}

}  // namespace
}  // namespace dynid::ident
