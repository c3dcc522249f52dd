#include "dynid/data/sampling.h"

#include <gtest/gtest.h>

#include <cmath>

#include "dynid/core/error.h"

namespace dynid::data {
namespace {

TEST(SamplingTest, Median) {
  std::vector<double> v = {5, 1, 3};
  EXPECT_EQ(MedianInPlace(&v), 3.0);
  v = {4, 1, 3, 2};
  EXPECT_EQ(MedianInPlace(&v), 2.5);
  v.clear();
  EXPECT_THROW(MedianInPlace(&v), Error);
}

TEST(SamplingTest, FromTimeColumn) {
  Trajectory t;
  t.source = "f.csv";
  t.AddColumn("time", (Eigen::VectorXd(5) << 0.0, 0.01, 0.02, 0.031, 0.04).finished());
  EXPECT_NEAR(EstimateDtFromTime(t, "time"), 0.01, 1e-15);
  try {
    EstimateDtFromTime(t, "t");
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "f.csv: no time column named 't'");
  }
  t.values(3, 0) = 0.02;
  try {
    EstimateDtFromTime(t, "time");
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "f.csv: time column 'time' does not increase at row 4 (0.02 after 0.02)");
  }
}

TEST(SamplingTest, Pairs) {
  const std::vector<std::string> c = {"ang_a", "ang_b", "vel_b", "vel_a", "torq_a"};
  auto p = FindPositionVelocityPairs(c, {{"q_*", "qd_*"}, {"ang_*", "vel_*"}});
  ASSERT_EQ(p.size(), 2u);
  EXPECT_EQ(p[0], (std::pair<Eigen::Index, Eigen::Index>{0, 3}));
  EXPECT_EQ(p[1], (std::pair<Eigen::Index, Eigen::Index>{1, 2}));
  EXPECT_TRUE(FindPositionVelocityPairs(c, {{"q_*", "qd_*"}}).empty());
}

TEST(SamplingTest, RatiosOfSampledSine) {
  // q = sin(w t), qd = w cos(w t) sampled at dt: the central difference gives
  // dt * sin(w dt)/(w dt) exactly, so the median is within (w dt)^2/6 of dt.
  const double dt = 0.01, w = 2.0;
  const int n = 1000;
  Eigen::VectorXd q(n), qd(n);
  for (int k = 0; k < n; ++k) {
    q[k] = std::sin(w * k * dt);
    qd[k] = w * std::cos(w * k * dt);
  }
  std::vector<double> r;
  AppendDtRatios(q, qd, 0.1, &r);
  // Samples with |cos| < 0.1 are left out: about 2*asin(0.1)/pi of them.
  EXPECT_GT(r.size(), 900u);
  EXPECT_LT(r.size(), 998u);
  const double expected = std::sin(w * dt) / w;
  for (double x : r) EXPECT_NEAR(x, expected, 1e-12);
  EXPECT_NEAR(MedianInPlace(&r), dt, dt * (w * dt) * (w * dt) / 6 * 1.01);
  std::vector<double> none;
  AppendDtRatios(q, Eigen::VectorXd::Zero(n), 0.1, &none);
  EXPECT_TRUE(none.empty());
}

}  // namespace
}  // namespace dynid::data
