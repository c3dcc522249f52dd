#include "dynid/stats/metrics_json.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace dynid::stats {
namespace {

// Hand-set metrics: the JSON carries every field by name, per output in order, with the
// non-finite entries as null.
RegressionMetrics TwoOutputs() {
  RegressionMetrics m;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  m.mse = {0.25, 4.0};
  m.rmse = {0.5, 2.0};
  m.mae = {0.375, 1.5};
  m.r2 = {0.9, nan};  // a constant target
  m.nmse = {0.1, inf};
  m.nrmse = {0.3162, inf};
  m.fit_percent = {68.38, -inf};
  m.mse_mean = 2.125;
  m.rmse_mean = 1.25;
  m.mae_mean = 0.9375;
  m.r2_mean = nan;
  m.r2_global = 0.75;
  m.mae_cumulative = 1.875;
  m.nmse_mean = inf;
  m.nrmse_mean = inf;
  m.fit_percent_mean = -inf;
  return m;
}

TEST(MetricsJsonTest, WritesEveryFieldPerOutput) {
  const nlohmann::json j = RegressionMetricsJson(TwoOutputs());
  EXPECT_EQ(j.size(), 14u);
  EXPECT_EQ(j["mae"], nlohmann::json({0.375, 1.5}));
  EXPECT_EQ(j["rmse"], nlohmann::json({0.5, 2.0}));
  EXPECT_EQ(j["mae_mean"].get<double>(), 0.9375);
  EXPECT_EQ(j["rmse_mean"].get<double>(), 1.25);
  EXPECT_EQ(j["r2_global"].get<double>(), 0.75);
  EXPECT_EQ(j["mae_cumulative"].get<double>(), 1.875);
  EXPECT_EQ(j["nmse"][0].get<double>(), 0.1);
  EXPECT_EQ(j["nrmse"][0].get<double>(), 0.3162);
  EXPECT_EQ(j["fit_percent"][0].get<double>(), 68.38);
  // mse is not part of the form (rmse is).
  EXPECT_FALSE(j.contains("mse"));
  EXPECT_FALSE(j.contains("mse_mean"));
}

TEST(MetricsJsonTest, NonFiniteValuesBecomeNull) {
  const nlohmann::json j = RegressionMetricsJson(TwoOutputs());
  EXPECT_EQ(j["r2"][0].get<double>(), 0.9);
  EXPECT_TRUE(j["r2"][1].is_null());
  EXPECT_TRUE(j["r2_mean"].is_null());
  EXPECT_TRUE(j["nmse"][1].is_null());
  EXPECT_TRUE(j["nmse_mean"].is_null());
  EXPECT_TRUE(j["nrmse_mean"].is_null());
  EXPECT_TRUE(j["fit_percent"][1].is_null());
  EXPECT_TRUE(j["fit_percent_mean"].is_null());
  // The text stays valid JSON (no NaN or Infinity tokens).
  EXPECT_EQ(j["r2"].dump(), "[0.9,null]");
}

TEST(MetricsJsonTest, FiniteOrNull) {
  EXPECT_EQ(FiniteOrNull(-2.5).get<double>(), -2.5);
  EXPECT_EQ(FiniteOrNull(0.0).get<double>(), 0.0);
  EXPECT_TRUE(FiniteOrNull(std::numeric_limits<double>::quiet_NaN()).is_null());
  EXPECT_TRUE(FiniteOrNull(std::numeric_limits<double>::infinity()).is_null());
  EXPECT_TRUE(FiniteOrNull(-std::numeric_limits<double>::infinity()).is_null());
}

TEST(MetricsJsonTest, NoOutputsGiveEmptyArrays) {
  RegressionMetrics m = TwoOutputs();
  m.mae.clear();
  const nlohmann::json j = RegressionMetricsJson(m);
  EXPECT_TRUE(j["mae"].is_array());
  EXPECT_TRUE(j["mae"].empty());
}

}  // namespace
}  // namespace dynid::stats
