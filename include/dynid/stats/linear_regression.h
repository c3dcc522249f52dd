// Ordinary least squares y ≈ [1 X] β by Householder QR in double, with the coefficients'
// standard errors and R² (the NIST StRD linear-regression statistics).
#ifndef DYNID_STATS_LINEAR_REGRESSION_H_
#define DYNID_STATS_LINEAR_REGRESSION_H_

#include <Eigen/Core>

#include <string>

namespace dynid::stats {

struct LinearRegressionOptions {
  // Prepend a column of ones (β_0 is then the intercept). Without it R² is uncentred
  // (1 − SS_res / Σ y²), as R's lm reports for models through the origin.
  bool fit_intercept = true;
  // Columns whose |R_ii| < rank_tolerance · max_j |R_jj| make the design rank deficient.
  double rank_tolerance = 1e-12;
  bool IsValid(std::string* error) const;
};

class LinearRegression {
 public:
  explicit LinearRegression(const LinearRegressionOptions& options = {});

  // Fits y (n) on X (n × m). QR of the design A = QR, β = R⁻¹ Qᵀ y (never the normal
  // equations, which square the condition number); σ² = ‖y − Aβ‖²/(n − p);
  // se(β_i) = σ ‖row i of R⁻¹‖ (the square root of diag σ² (AᵀA)⁻¹). Throws dynid::Error on
  // mismatched sizes, n <= p, or a rank-deficient design.
  void Fit(const Eigen::MatrixXd& X, const Eigen::VectorXd& y);
  // Predictions for new rows of X (n × m, the same columns as in Fit).
  Eigen::VectorXd Predict(const Eigen::MatrixXd& X) const;

  bool fitted() const { return fitted_; }
  const Eigen::VectorXd& coefficients() const { return beta_; }  // intercept first
  const Eigen::VectorXd& standard_errors() const { return standard_errors_; }
  double r2() const { return r2_; }
  double residual_sd() const { return residual_sd_; }  // σ
  double ss_residual() const { return ss_residual_; }
  double ss_regression() const { return ss_regression_; }  // SS_total − SS_residual
  int df_residual() const { return df_residual_; }

 private:
  LinearRegressionOptions options_;
  bool fitted_ = false;
  Eigen::VectorXd beta_, standard_errors_;
  double r2_ = 0.0, residual_sd_ = 0.0, ss_residual_ = 0.0, ss_regression_ = 0.0;
  int df_residual_ = 0;
};

}  // namespace dynid::stats

#endif  // DYNID_STATS_LINEAR_REGRESSION_H_
