#include "dynid/stats/metrics.h"

#include <fmt/format.h>

#include <cmath>
#include <limits>

#include "dynid/core/error.h"
#include "stats/compensated_sum.h"

namespace dynid::stats {
namespace {

void CheckShapes(const Eigen::MatrixXd& y_true, const Eigen::MatrixXd& y_pred) {
  if (y_true.rows() != y_pred.rows() || y_true.cols() != y_pred.cols()) {
    throw Error(fmt::format("regression metrics: y_true is {}x{} but y_pred is {}x{}",
                            y_true.rows(), y_true.cols(), y_pred.rows(), y_pred.cols()));
  }
}

// Chan, Golub & LeVeque's pairwise combination of (n, mean, M2) summaries.
void MergeMoments(double n_a, double& mean_a, double& m2_a, double n_b, double mean_b,
                  double m2_b) {
  const double n = n_a + n_b;
  const double delta = mean_b - mean_a;
  mean_a += delta * (n_b / n);
  m2_a += m2_b + delta * delta * (n_a * n_b / n);
}

}  // namespace

void MetricsAccumulator::Add(const Eigen::MatrixXd& y_true, const Eigen::MatrixXd& y_pred) {
  CheckShapes(y_true, y_pred);
  if (y_true.rows() == 0) return;
  const Eigen::Index m = y_true.cols();
  if (n_ == 0 && sse_.empty()) {
    if (m == 0) throw Error("regression metrics: the batch has no outputs (0 columns)");
    sse_.assign(m, {});
    sae_.assign(m, {});
    mean_.assign(m, 0.0);
    m2_.assign(m, 0.0);
    shift_.resize(m);
    for (Eigen::Index j = 0; j < m; ++j) shift_[j] = y_true(0, j);
    global_shift_ = y_true(0, 0);
  } else if (static_cast<std::size_t>(m) != sse_.size()) {
    throw Error(fmt::format("regression metrics: batch has {} outputs, earlier batches had {}", m,
                            sse_.size()));
  }
  const auto rows = static_cast<std::size_t>(y_true.rows());
  const auto n_b = static_cast<double>(rows);
  const auto n_a = static_cast<double>(n_);
  for (Eigen::Index j = 0; j < m; ++j) {
    // Two-pass moments of the batch on data shifted by a sample of the first batch, then
    // merged. The shift keeps the batch means small: unshifted, a mean's rounding error
    // (half an ulp of the offset) is multiplied by n_a n_b / n in the merge.
    const double shift = shift_[j];
    const auto get = [&](std::size_t i) { return y_true(static_cast<Eigen::Index>(i), j) - shift; };
    const auto batch_mean = internal::TwoPassMean<double>(rows, get);
    const auto batch_m2 = internal::CentredSumOfSquares<double>(rows, batch_mean, get);
    for (Eigen::Index i = 0; i < y_true.rows(); ++i) {
      const double e = y_true(i, j) - y_pred(i, j);
      sse_[j].Add(e * e);
      sae_[j].Add(std::abs(e));
    }
    if (n_ == 0) {
      mean_[j] = batch_mean;
      m2_[j] = batch_m2;
    } else {
      MergeMoments(n_a, mean_[j], m2_[j], n_b, batch_mean, batch_m2);
    }
  }
  // Moments of all outputs together (column-major storage: element i of the flat array).
  const std::size_t count = rows * static_cast<std::size_t>(m);
  const double* data = y_true.data();
  const double global_shift = global_shift_;
  const auto get_all = [data, global_shift](std::size_t i) { return data[i] - global_shift; };
  const auto batch_global_mean = internal::TwoPassMean<double>(count, get_all);
  const auto batch_global_m2 =
      internal::CentredSumOfSquares<double>(count, batch_global_mean, get_all);
  if (n_ == 0) {
    global_mean_ = batch_global_mean;
    global_m2_ = batch_global_m2;
  } else {
    MergeMoments(n_a * static_cast<double>(m), global_mean_, global_m2_, static_cast<double>(count),
                 batch_global_mean, batch_global_m2);
  }
  n_ += y_true.rows();
}

RegressionMetrics MetricsAccumulator::Result() const {
  if (n_ == 0) throw Error("regression metrics: no samples (empty input)");
  const std::size_t m = sse_.size();
  const auto n = static_cast<double>(n_);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  RegressionMetrics r;
  r.mse.resize(m);
  r.rmse.resize(m);
  r.mae.resize(m);
  r.r2.resize(m);
  r.nmse.resize(m);
  r.nrmse.resize(m);
  r.fit_percent.resize(m);
  double sse_all = 0.0;
  r.mse_mean = r.rmse_mean = r.mae_mean = r.r2_mean = 0.0;
  r.nmse_mean = r.nrmse_mean = r.fit_percent_mean = 0.0;
  for (std::size_t j = 0; j < m; ++j) {
    const double sse = sse_[j].value();
    sse_all += sse;
    r.mse[j] = sse / n;
    r.rmse[j] = std::sqrt(r.mse[j]);
    r.mae[j] = sae_[j].value() / n;
    r.r2[j] = m2_[j] > 0.0 ? 1.0 - sse / m2_[j] : nan;
    r.nmse[j] = m2_[j] > 0.0 ? r.mse[j] / (m2_[j] / n) : nan;
    r.nrmse[j] = std::sqrt(r.nmse[j]);
    r.fit_percent[j] = 100.0 * (1.0 - r.nrmse[j]);
    r.nmse_mean += r.nmse[j];
    r.nrmse_mean += r.nrmse[j];
    r.fit_percent_mean += r.fit_percent[j];
    r.mse_mean += r.mse[j];
    r.rmse_mean += r.rmse[j];
    r.mae_mean += r.mae[j];
    r.r2_mean += r.r2[j];
  }
  r.mae_cumulative = r.mae_mean;
  const auto dm = static_cast<double>(m);
  r.mse_mean /= dm;
  r.rmse_mean /= dm;
  r.mae_mean /= dm;
  r.r2_mean /= dm;
  r.nmse_mean /= dm;
  r.nrmse_mean /= dm;
  r.fit_percent_mean /= dm;
  r.r2_global = global_m2_ > 0.0 ? 1.0 - sse_all / global_m2_ : nan;
  return r;
}

RegressionMetrics ComputeRegressionMetrics(const Eigen::MatrixXd& y_true,
                                           const Eigen::MatrixXd& y_pred) {
  CheckShapes(y_true, y_pred);
  if (y_true.size() == 0) {
    throw Error(
        fmt::format("regression metrics: empty input ({}x{})", y_true.rows(), y_true.cols()));
  }
  MetricsAccumulator accumulator;
  accumulator.Add(y_true, y_pred);
  return accumulator.Result();
}

}  // namespace dynid::stats
