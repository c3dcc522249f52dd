// Regression metrics as JSON: the one form `dynid eval`, `dynid rbd --json`, `dynid identify`
// and metrics.json use. Non-finite values (an r² of a constant target) become null.
#ifndef DYNID_STATS_METRICS_JSON_H_
#define DYNID_STATS_METRICS_JSON_H_

#include <nlohmann/json.hpp>

#include "dynid/stats/metrics.h"

namespace dynid::stats {

// {"mae": [...], "mae_mean", "rmse": [...], "rmse_mean", "r2": [...], "r2_mean", "r2_global",
//  "mae_cumulative", "nmse": [...], "nmse_mean", "nrmse": [...], "nrmse_mean",
//  "fit_percent": [...], "fit_percent_mean"}: per output in the outputs' order.
nlohmann::json RegressionMetricsJson(const RegressionMetrics& m);

// A number, or null when it is not finite.
nlohmann::json FiniteOrNull(double v);

}  // namespace dynid::stats

#endif  // DYNID_STATS_METRICS_JSON_H_
