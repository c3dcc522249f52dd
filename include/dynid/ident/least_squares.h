// Ordinary and weighted linear least squares by Householder QR with column pivoting, with the
// classical standard errors σ²(XᵀWX)⁻¹, σ² = RSS_w/(N − p). Used by the identification code as
// the closed-form solution of the linear models and as a cross-check of the Ceres solutions.
#ifndef DYNID_IDENT_LEAST_SQUARES_H_
#define DYNID_IDENT_LEAST_SQUARES_H_

#include <Eigen/Core>

namespace dynid::ident {

struct LinearFit {
  Eigen::VectorXd theta;       // p estimates
  Eigen::VectorXd std_error;   // p standard errors, sqrt(diag(covariance))
  Eigen::MatrixXd covariance;  // p × p, σ²(XᵀWX)⁻¹
  Eigen::VectorXd residual;    // N residuals y − Xθ (unweighted)
  double rss = 0.0;            // Σ w_i r_i² (Σ r_i² without weights)
  double sigma2 = 0.0;         // rss / (N − p)
  Eigen::Index rank = 0;
};

// Solves min Σ w_i (y_i − x_iᵀθ)². `weights` (N, positive) may be null for OLS.
// Throws dynid::Error when N ≤ p, the sizes differ, a weight is not positive, or X is rank
// deficient (relative tolerance 1e-12 on |R_ii|).
LinearFit FitLinear(const Eigen::MatrixXd& X, const Eigen::VectorXd& y,
                    const Eigen::VectorXd* weights = nullptr);

}  // namespace dynid::ident

#endif  // DYNID_IDENT_LEAST_SQUARES_H_
