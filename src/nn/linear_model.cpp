#include "dynid/nn/linear_model.h"

#include <fmt/format.h>

#include <Eigen/QR>
#include <cmath>
#include <limits>

#include "dynid/core/error.h"

namespace dynid::nn {
namespace {

// |r_11| / |r_kk| (k = rank) of a column-pivoted QR: its diagonal falls in magnitude.
double LinearConditionEstimate(const Eigen::ColPivHouseholderQR<Eigen::MatrixXd>& qr) {
  const Eigen::Index k = qr.rank();
  if (k == 0) return std::numeric_limits<double>::infinity();
  const auto& r = qr.matrixR();
  return std::abs(r(0, 0)) / std::abs(r(k - 1, k - 1));
}

}  // namespace

int NumPolynomialFeatures(int n) { return n + n * (n + 1) / 2; }

Eigen::MatrixXd PolynomialFeatures(const Eigen::MatrixXd& X) {
  const int n = static_cast<int>(X.cols());
  Eigen::MatrixXd F(X.rows(), NumPolynomialFeatures(n));
  F.leftCols(n) = X;
  int k = n;
  for (int i = 0; i < n; ++i) {
    for (int j = i; j < n; ++j) F.col(k++) = X.col(i).cwiseProduct(X.col(j));
  }
  return F;
}

bool LinearModelOptions::IsValid(std::string* error) const {
  if (!(ridge >= 0.0) || !std::isfinite(ridge)) {
    if (error != nullptr) *error = "ridge must be a finite number >= 0";
    return false;
  }
  return true;
}

LinearModelSummary LinearModel::Fit(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y,
                                    const LinearModelOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw Error("linear model: " + error);
  if (X.rows() != Y.rows()) {
    throw Error(fmt::format("linear model: {} input rows but {} target rows", X.rows(), Y.rows()));
  }
  if (X.rows() == 0 || X.cols() == 0 || Y.cols() == 0) {
    throw Error("linear model: no samples, inputs or targets to fit");
  }
  if (!X.allFinite() || !Y.allFinite())
    throw Error("linear model: inputs or targets are not finite");
  const Eigen::MatrixXd F = options.polynomial ? PolynomialFeatures(X) : X;
  const Eigen::Index p = F.cols();
  // Centring removes the intercept from the least-squares system, so ridge never shrinks it
  // and the QR works on a better-conditioned matrix.
  const Eigen::RowVectorXd f_mean = F.colwise().mean();
  const Eigen::RowVectorXd y_mean = Y.colwise().mean();
  Eigen::MatrixXd A(F.rows() + (options.ridge > 0 ? p : 0), p);
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(A.rows(), Y.cols());
  A.topRows(F.rows()) = F.rowwise() - f_mean;
  B.topRows(Y.rows()) = Y.rowwise() - y_mean;
  if (options.ridge > 0) {
    A.bottomRows(p) = std::sqrt(options.ridge) * Eigen::MatrixXd::Identity(p, p);
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A);
  const Eigen::MatrixXd w = qr.solve(B);  // p × m
  num_inputs_ = static_cast<int>(X.cols());
  polynomial_ = options.polynomial;
  W_ = w.transpose();
  b_ = (y_mean - f_mean * w).transpose();

  LinearModelSummary s;
  s.num_samples = static_cast<int>(X.rows());
  s.num_features = static_cast<int>(p);
  s.rank = static_cast<int>(qr.rank());
  s.condition = LinearConditionEstimate(qr);
  s.train_mse = (Predict(X) - Y).squaredNorm() / static_cast<double>(Y.size());
  return s;
}

Eigen::MatrixXd LinearModel::Predict(const Eigen::MatrixXd& X) const {
  if (X.cols() != num_inputs_) {
    throw Error(fmt::format("linear model: input has {} columns, the model takes {}", X.cols(),
                            num_inputs_));
  }
  Eigen::MatrixXd out = (polynomial_ ? PolynomialFeatures(X) : X) * W_.transpose();
  out.rowwise() += b_.transpose();
  return out;
}

void LinearModel::Set(int num_inputs, bool polynomial, Eigen::MatrixXd W, Eigen::VectorXd b) {
  const int features = polynomial ? NumPolynomialFeatures(num_inputs) : num_inputs;
  if (W.cols() != features || W.rows() != b.size()) {
    throw Error(
        fmt::format("linear model: W is {}x{} and b has {} entries; expected ?x{} and "
                    "as many entries as W rows",
                    W.rows(), W.cols(), b.size(), features));
  }
  num_inputs_ = num_inputs;
  polynomial_ = polynomial;
  W_ = std::move(W);
  b_ = std::move(b);
}

}  // namespace dynid::nn
