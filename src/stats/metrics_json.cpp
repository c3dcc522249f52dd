#include "dynid/stats/metrics_json.h"

#include <cmath>

namespace dynid::stats {
namespace {

nlohmann::json Vector(const std::vector<double>& v) {
  nlohmann::json a = nlohmann::json::array();
  for (double x : v) a.push_back(FiniteOrNull(x));
  return a;
}

}  // namespace

nlohmann::json FiniteOrNull(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
}

nlohmann::json RegressionMetricsJson(const RegressionMetrics& m) {
  nlohmann::json j;
  j["mae"] = Vector(m.mae);
  j["mae_mean"] = FiniteOrNull(m.mae_mean);
  j["rmse"] = Vector(m.rmse);
  j["rmse_mean"] = FiniteOrNull(m.rmse_mean);
  j["r2"] = Vector(m.r2);
  j["r2_mean"] = FiniteOrNull(m.r2_mean);
  j["r2_global"] = FiniteOrNull(m.r2_global);
  j["mae_cumulative"] = FiniteOrNull(m.mae_cumulative);
  // What System Identification Toolbox users compare (stats/metrics.h has the definitions).
  j["nmse"] = Vector(m.nmse);
  j["nmse_mean"] = FiniteOrNull(m.nmse_mean);
  j["nrmse"] = Vector(m.nrmse);
  j["nrmse_mean"] = FiniteOrNull(m.nrmse_mean);
  j["fit_percent"] = Vector(m.fit_percent);
  j["fit_percent_mean"] = FiniteOrNull(m.fit_percent_mean);
  return j;
}

}  // namespace dynid::stats
