#include "dynid/stats/summary.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "dynid/core/error.h"

namespace dynid::stats {
namespace {

// numpy 1.24 (/usr/bin/python3): x.mean(), x.std(ddof=1), np.quantile(x, [0, .25, .5, .75, 1])
// (numpy's default 'linear' method is R's type 7).
TEST(SummaryTest, FiveNumberSummaryMatchesNumpy) {
  const std::vector<double> x = {3.1, 0.5, 2.2, 9.0, 4.4, 1.7, 5.5};
  const SampleSummary s = Summarize(x);
  EXPECT_EQ(s.n, 7u);
  EXPECT_NEAR(s.mean, 3.771428571428572, 1e-15);
  EXPECT_NEAR(s.std, 2.8470536148295986, 1e-15);
  EXPECT_EQ(s.min, 0.5);
  EXPECT_NEAR(s.q1, 1.95, 1e-15);
  EXPECT_EQ(s.median, 3.1);
  EXPECT_NEAR(s.q3, 4.95, 1e-15);
  EXPECT_EQ(s.max, 9.0);
}

// np.quantile([4.0, 1.0], [.25, .5, .75, .1]) = [1.75, 2.5, 3.25, 1.3].
TEST(SummaryTest, QuantileType7Interpolates) {
  const std::vector<double> y = {4.0, 1.0};
  EXPECT_NEAR(Quantile(y, 0.25), 1.75, 1e-15);
  EXPECT_NEAR(Quantile(y, 0.5), 2.5, 1e-15);
  EXPECT_NEAR(Quantile(y, 0.75), 3.25, 1e-15);
  EXPECT_NEAR(Quantile(y, 0.1), 1.3, 1e-15);
  EXPECT_EQ(Quantile(y, 0.0), 1.0);
  EXPECT_EQ(Quantile(y, 1.0), 4.0);
}

// Large common offset: values 1e9 + {1, 2, 3, 4}/8 are exact in double, so the exact sample
// standard deviation is sqrt(Σ(d − 2.5/8)²/3) = 0.16137430609197570 (numpy on the offsets).
TEST(SummaryTest, StandardDeviationIsStableUnderOffset) {
  const std::vector<double> z = {1e9 + 0.125, 1e9 + 0.25, 1e9 + 0.375, 1e9 + 0.5};
  const SampleSummary s = Summarize(z);
  EXPECT_NEAR(s.std, 0.16137430609197570, 1e-15);
  EXPECT_EQ(s.mean, 1e9 + 0.3125);
}

TEST(SummaryTest, SingleValueHasNanStd) {
  const std::vector<double> one = {2.0};
  const SampleSummary s = Summarize(one);
  EXPECT_TRUE(std::isnan(s.std));
  EXPECT_EQ(s.q1, 2.0);
  EXPECT_EQ(s.q3, 2.0);
}

TEST(SummaryTest, BadInputThrows) {
  const std::vector<double> empty;
  try {
    Summarize(empty);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "summary: empty sample");
  }
  const std::vector<double> x = {1.0};
  try {
    Quantile(x, 1.5);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "quantile: p = 1.5 is outside [0, 1]");
  }
}

}  // namespace
}  // namespace dynid::stats
