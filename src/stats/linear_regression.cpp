// GCC 12 with -march=native (AVX-512) reports false -W(maybe-)uninitialized warnings inside
// Eigen's vectorised reductions (avx512fintrin.h, inlined from HouseholderQR; -Wuninitialized
// at -O2 in the sanitizer build); they must be silenced before Eigen is first included.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif

#include "dynid/stats/linear_regression.h"

#include <fmt/format.h>

#include <Eigen/Householder>
#include <Eigen/QR>
#include <cmath>

#include "dynid/core/error.h"
#include "stats/compensated_sum.h"

namespace dynid::stats {

bool LinearRegressionOptions::IsValid(std::string* error) const {
  if (!(rank_tolerance >= 0.0 && rank_tolerance < 1.0)) {
    if (error != nullptr)
      *error = fmt::format("rank_tolerance must be in [0, 1), got {}", rank_tolerance);
    return false;
  }
  return true;
}

LinearRegression::LinearRegression(const LinearRegressionOptions& options) : options_(options) {
  std::string error;
  if (!options_.IsValid(&error)) throw Error("linear regression: " + error);
}

void LinearRegression::Fit(const Eigen::MatrixXd& X, const Eigen::VectorXd& y) {
  fitted_ = false;
  const Eigen::Index n = X.rows();
  if (y.size() != n) {
    throw Error(fmt::format("linear regression: X has {} rows but y has {} values", n, y.size()));
  }
  const Eigen::Index offset = options_.fit_intercept ? 1 : 0;
  const Eigen::Index p = X.cols() + offset;
  if (p == 0) throw Error("linear regression: no regressors");
  if (n <= p) {
    throw Error(
        fmt::format("linear regression: needs more samples ({}) than coefficients ({})", n, p));
  }
  Eigen::MatrixXd A(n, p);
  if (options_.fit_intercept) A.col(0).setOnes();
  A.rightCols(X.cols()) = X;

  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(A);
  const Eigen::MatrixXd R = qr.matrixQR().topRows(p).triangularView<Eigen::Upper>();
  double max_diagonal = 0.0;
  for (Eigen::Index i = 0; i < p; ++i) max_diagonal = std::max(max_diagonal, std::abs(R(i, i)));
  for (Eigen::Index i = 0; i < p; ++i) {
    if (!(std::abs(R(i, i)) > options_.rank_tolerance * max_diagonal)) {
      throw Error(
          fmt::format("linear regression: the design is rank deficient (column {} is a "
                      "combination of the previous ones)",
                      i));
    }
  }
  Eigen::VectorXd qty = y;
  qty.applyOnTheLeft(qr.householderQ().transpose());
  beta_ = R.triangularView<Eigen::Upper>().solve(qty.head(p));

  // Residuals with long double accumulation, recomputed from the data (not from Qᵀy's tail).
  const auto residuals = [&]() {
    Eigen::VectorXd r(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      long double fit = 0.0L;
      for (Eigen::Index j = 0; j < p; ++j) fit += static_cast<long double>(A(i, j)) * beta_(j);
      r(i) = static_cast<double>(static_cast<long double>(y(i)) - fit);
    }
    return r;
  };
  // One step of iterative refinement (Björck 1996, §2.9): β += R⁻¹ Qᵀ r. On Norris it lifts the
  // intercept (−0.26 beside y up to 1000) from 12.3 to 14.1 digits.
  Eigen::VectorXd correction = residuals();
  correction.applyOnTheLeft(qr.householderQ().transpose());
  beta_ += R.triangularView<Eigen::Upper>().solve(correction.head(p));
  const Eigen::VectorXd residual = residuals();
  internal::CompensatedSum<double> ss_res;
  for (Eigen::Index i = 0; i < n; ++i) ss_res.Add(residual(i) * residual(i));
  ss_residual_ = ss_res.value();
  df_residual_ = static_cast<int>(n - p);
  residual_sd_ = std::sqrt(ss_residual_ / df_residual_);

  const Eigen::MatrixXd R_inverse =
      R.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(p, p));
  standard_errors_.resize(p);
  for (Eigen::Index i = 0; i < p; ++i) {
    double s = 0.0;
    for (Eigen::Index j = 0; j < p; ++j) s += R_inverse(i, j) * R_inverse(i, j);
    standard_errors_(i) = residual_sd_ * std::sqrt(s);
  }

  const auto get = [&y](std::size_t i) { return y(static_cast<Eigen::Index>(i)); };
  const auto count = static_cast<std::size_t>(n);
  const double center = options_.fit_intercept ? internal::TwoPassMean<double>(count, get) : 0.0;
  const auto ss_total = internal::CentredSumOfSquares<double>(count, center, get);
  ss_regression_ = ss_total - ss_residual_;
  r2_ = 1.0 - ss_residual_ / ss_total;
  fitted_ = true;
}

Eigen::VectorXd LinearRegression::Predict(const Eigen::MatrixXd& X) const {
  if (!fitted_) throw Error("linear regression: Predict before Fit");
  const Eigen::Index offset = options_.fit_intercept ? 1 : 0;
  if (X.cols() + offset != beta_.size()) {
    throw Error(fmt::format("linear regression: X has {} columns, the model was fitted on {}",
                            X.cols(), beta_.size() - offset));
  }
  Eigen::VectorXd prediction = X * beta_.tail(X.cols());
  if (options_.fit_intercept) prediction.array() += beta_(0);
  return prediction;
}

}  // namespace dynid::stats
