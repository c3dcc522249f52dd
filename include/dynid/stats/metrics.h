// Regression metrics of predicted against measured signals (torques, in this project), per
// output and averaged, in the forms the reproduced studies report them.
//
// Definitions (n samples, output j, e = y_true − y_pred):
//   mse_j  = Σ e² / n,  rmse_j = sqrt(mse_j),  mae_j = Σ |e| / n
//   r2_j   = 1 − Σ e² / Σ (y_true − mean_j)²          (coefficient of determination per output)
//   nmse_j = mse_j / var_j, var_j = Σ (y_true − mean_j)² / n (population variance of the target),
//            so nmse_j = 1 − r2_j: 0 is perfect, 1 is no better than predicting the mean.
//   nrmse_j = sqrt(nmse_j) = ||e_j|| / ||y_true_j − mean_j|| (MATLAB goodnessOfFit's 'NRMSE'
//            cost), fit_percent_j = 100 (1 − nrmse_j) (the "fit %" of MATLAB's `compare`).
//   *_mean = arithmetic mean over outputs of the per-output values (rmse_mean is the mean of the
//            per-output RMSEs, not the square root of mse_mean).
//   r2_global = 1 − Σ_all e² / Σ_all (y_true − mean of all y_true)²: ONE mean over every output
//            and sample, as the Baxter study's code computes it (algorithms.md §9).
//   mae_cumulative = Σ_j mae_j: the hexapod study's "cumulative MAE" (MAE summed over joints).
// r2, nmse, nrmse and fit_percent are NaN for an output whose target is constant (zero variance).
#ifndef DYNID_STATS_METRICS_H_
#define DYNID_STATS_METRICS_H_

#include <Eigen/Core>

#include <cmath>
#include <cstdint>
#include <vector>

namespace dynid::stats {

struct RegressionMetrics {
  std::vector<double> mse, rmse, mae, r2, nmse, nrmse, fit_percent;  // one entry per output
  double mse_mean, rmse_mean, mae_mean, r2_mean, r2_global, mae_cumulative;
  double nmse_mean, nrmse_mean, fit_percent_mean;
};

// Metrics of `y_pred` against `y_true` (rows = samples, cols = outputs). Throws dynid::Error on
// a shape mismatch or an empty input.
RegressionMetrics ComputeRegressionMetrics(const Eigen::MatrixXd& y_true,
                                           const Eigen::MatrixXd& y_pred);

// The same metrics fed batch by batch (e.g. one file at a time), holding only O(outputs) state.
// Target means and centred sums of squares are merged with Chan et al.'s pairwise update of
// Welford's recurrence on data shifted by its first sample; error sums are Neumaier-compensated.
// The result equals ComputeRegressionMetrics on the stacked batches to rounding (~1e-15 relative).
class MetricsAccumulator {
 public:
  // Adds a batch (rows = samples). The first batch fixes the number of outputs; later batches
  // with another column count, or a y_pred of another shape, throw dynid::Error. Batches with
  // zero rows are ignored.
  void Add(const Eigen::MatrixXd& y_true, const Eigen::MatrixXd& y_pred);
  // Metrics over every batch added so far; throws dynid::Error if no sample was added.
  RegressionMetrics Result() const;
  std::int64_t samples() const { return n_; }
  void Reset() { *this = MetricsAccumulator(); }

 private:
  // Neumaier (improved Kahan) compensated sum.
  struct CompensatedSum {
    double sum = 0.0, compensation = 0.0;
    void Add(double x) {
      const double t = sum + x;
      compensation += std::abs(sum) >= std::abs(x) ? (sum - t) + x : (x - t) + sum;
      sum = t;
    }
    double value() const { return sum + compensation; }
  };
  std::int64_t n_ = 0;  // samples per output
  std::vector<CompensatedSum> sse_, sae_;
  // Per output: mean of (y_true − shift) and centred sum of squares of y_true.
  std::vector<double> shift_, mean_, m2_;
  double global_shift_ = 0.0, global_mean_ = 0.0, global_m2_ = 0.0;  // all outputs and samples
};

}  // namespace dynid::stats

#endif  // DYNID_STATS_METRICS_H_
