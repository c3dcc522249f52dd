#include "dynid/ident/least_squares.h"

#include <fmt/format.h>

#include <Eigen/QR>
#include <cmath>

#include "dynid/core/error.h"

namespace dynid::ident {

LinearFit FitLinear(const Eigen::MatrixXd& X, const Eigen::VectorXd& y,
                    const Eigen::VectorXd* weights) {
  const Eigen::Index n = X.rows(), p = X.cols();
  if (y.size() != n) {
    throw Error(fmt::format("least squares: X has {} rows but y has {} entries", n, y.size()));
  }
  if (n <= p) {
    throw Error(
        fmt::format("least squares: {} samples for {} parameters (need more samples "
                    "than parameters)",
                    n, p));
  }
  Eigen::VectorXd sqrt_w = Eigen::VectorXd::Ones(n);
  if (weights != nullptr) {
    if (weights->size() != n) {
      throw Error(fmt::format("least squares: {} weights for {} samples", weights->size(), n));
    }
    for (Eigen::Index i = 0; i < n; ++i) {
      if (!((*weights)(i) > 0.0) || !std::isfinite((*weights)(i))) {
        throw Error(
            fmt::format("least squares: weight {} is {} (must be positive)", i, (*weights)(i)));
      }
    }
    sqrt_w = weights->cwiseSqrt();
  }
  const Eigen::MatrixXd Xw = sqrt_w.asDiagonal() * X;
  const Eigen::VectorXd yw = sqrt_w.cwiseProduct(y);
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(Xw);
  qr.setThreshold(1e-12);
  LinearFit fit;
  fit.rank = qr.rank();
  if (fit.rank < p) {
    throw Error(fmt::format("least squares: regressor is rank deficient (rank {} of {} columns)",
                            fit.rank, p));
  }
  fit.theta = qr.solve(yw);
  fit.residual = y - X * fit.theta;
  fit.rss = (sqrt_w.cwiseProduct(fit.residual)).squaredNorm();
  fit.sigma2 = fit.rss / static_cast<double>(n - p);
  // (XᵀX)⁻¹ = P R⁻¹ R⁻ᵀ Pᵀ with X P = Q R: no normal equations are formed.
  const Eigen::MatrixXd R = qr.matrixR().topLeftCorner(p, p).triangularView<Eigen::Upper>();
  const Eigen::MatrixXd R_inv =
      R.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(p, p));
  const Eigen::MatrixXd P = qr.colsPermutation();
  fit.covariance = fit.sigma2 * P * (R_inv * R_inv.transpose()) * P.transpose();
  fit.std_error = fit.covariance.diagonal().cwiseSqrt();
  return fit;
}

}  // namespace dynid::ident
