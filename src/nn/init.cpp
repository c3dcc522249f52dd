#include "dynid/nn/init.h"

#include <Eigen/QR>
#include <cmath>

namespace dynid::nn {

double Rng::Normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  double u1 = 0.0;
  do {
    u1 = Uniform();
  } while (u1 <= 0.0);
  const double u2 = Uniform();
  const double r = std::sqrt(-2.0 * std::log(u1));
  const double theta = 2.0 * M_PI * u2;
  spare_ = r * std::sin(theta);
  has_spare_ = true;
  return r * std::cos(theta);
}

template <typename Scalar>
ad::MatrixX<Scalar> GlorotUniform(int rows, int cols, Rng& rng) {
  const double a = std::sqrt(6.0 / static_cast<double>(rows + cols));
  ad::MatrixX<Scalar> w(rows, cols);
  for (Eigen::Index j = 0; j < w.cols(); ++j) {
    for (Eigen::Index i = 0; i < w.rows(); ++i) w(i, j) = static_cast<Scalar>(rng.Uniform(-a, a));
  }
  return w;
}

template <typename Scalar>
ad::MatrixX<Scalar> Orthogonal(int rows, int cols, Rng& rng) {
  const int big = std::max(rows, cols);
  const int small = std::min(rows, cols);
  Eigen::MatrixXd g(big, small);
  for (Eigen::Index j = 0; j < g.cols(); ++j) {
    for (Eigen::Index i = 0; i < g.rows(); ++i) g(i, j) = rng.Normal();
  }
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(g);
  Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(big, small);
  const Eigen::MatrixXd r = qr.matrixQR().topRows(small).template triangularView<Eigen::Upper>();
  for (int k = 0; k < small; ++k) {
    if (r(k, k) < 0) q.col(k) = -q.col(k);
  }
  if (rows < cols) return q.transpose().template cast<Scalar>();
  return q.template cast<Scalar>();
}

template ad::MatrixX<float> GlorotUniform<float>(int, int, Rng&);
template ad::MatrixX<double> GlorotUniform<double>(int, int, Rng&);
template ad::MatrixX<float> Orthogonal<float>(int, int, Rng&);
template ad::MatrixX<double> Orthogonal<double>(int, int, Rng&);

}  // namespace dynid::nn
