#include "dynid/ident/fourier_trajectory.h"

#include <fmt/format.h>

#include <cmath>

#include "dynid/core/error.h"

namespace dynid::ident {

FourierTrajectory::FourierTrajectory(double period, const Eigen::MatrixXd& a,
                                     const Eigen::MatrixXd& b, const Eigen::VectorXd& q_start)
    : period_(period), a_(a), b_(b) {
  if (!(period > 0.0) || !std::isfinite(period)) {
    throw Error(fmt::format("Fourier trajectory: period must be positive, got {}", period));
  }
  if (a.rows() != b.rows() || a.cols() != b.cols() || q_start.size() != a.rows() || a.cols() < 1) {
    throw Error(
        fmt::format("Fourier trajectory: a is {}×{}, b {}×{}, q_start has {} entries "
                    "(need joints × N, joints × N, joints)",
                    a.rows(), a.cols(), b.rows(), b.cols(), q_start.size()));
  }
  const double w = omega();
  q0_ = q_start;
  for (Eigen::Index i = 0; i < a.rows(); ++i) {
    for (Eigen::Index l = 1; l <= a.cols(); ++l) q0_(i) += b(i, l - 1) / (w * l);
  }
}

double FourierTrajectory::omega() const { return 2.0 * M_PI / period_; }

Eigen::VectorXd FourierTrajectory::StartPosition() const {
  const double w = omega();
  Eigen::VectorXd q_start = q0_;
  for (Eigen::Index i = 0; i < a_.rows(); ++i) {
    for (Eigen::Index l = 1; l <= a_.cols(); ++l) q_start(i) -= b_(i, l - 1) / (w * l);
  }
  return q_start;
}

FourierTrajectory FourierTrajectory::FromFreeCoefficients(double period, int harmonics,
                                                          const Eigen::VectorXd& q_start,
                                                          const Eigen::VectorXd& x) {
  const int n = static_cast<int>(q_start.size());
  if (harmonics < 2) {
    throw Error(
        fmt::format("Fourier trajectory: need at least 2 harmonics to meet the boundary "
                    "conditions, got {}",
                    harmonics));
  }
  if (x.size() != NumFreeCoefficients(n, harmonics)) {
    throw Error(
        fmt::format("Fourier trajectory: {} free coefficients given, {} joints and {} "
                    "harmonics need {}",
                    x.size(), n, harmonics, NumFreeCoefficients(n, harmonics)));
  }
  Eigen::MatrixXd a(n, harmonics), b(n, harmonics);
  const int m = harmonics - 1;
  for (int i = 0; i < n; ++i) {
    double sum_a = 0.0, sum_lb = 0.0;
    for (int l = 2; l <= harmonics; ++l) {
      a(i, l - 1) = x(2 * m * i + (l - 2));
      b(i, l - 1) = x(2 * m * i + m + (l - 2));
      sum_a += a(i, l - 1);
      sum_lb += l * b(i, l - 1);
    }
    a(i, 0) = -sum_a;
    b(i, 0) = -sum_lb;
  }
  return {period, a, b, q_start};
}

Eigen::VectorXd FourierTrajectory::FreeCoefficients() const {
  const int n = dof(), m = harmonics() - 1;
  Eigen::VectorXd x(2 * m * n);
  for (int i = 0; i < n; ++i) {
    for (int l = 2; l <= harmonics(); ++l) {
      x(2 * m * i + (l - 2)) = a_(i, l - 1);
      x(2 * m * i + m + (l - 2)) = b_(i, l - 1);
    }
  }
  return x;
}

void FourierTrajectory::Evaluate(double t, Eigen::VectorXd* q, Eigen::VectorXd* qd,
                                 Eigen::VectorXd* qdd) const {
  const int n = dof();
  const double w = omega();
  q->resize(n);
  qd->resize(n);
  qdd->resize(n);
  for (int i = 0; i < n; ++i) {
    double p = q0_(i), v = 0.0, acc = 0.0;
    for (int l = 1; l <= harmonics(); ++l) {
      const double wl = w * l, s = std::sin(wl * t), c = std::cos(wl * t);
      const double ai = a_(i, l - 1), bi = b_(i, l - 1);
      p += ai / wl * s - bi / wl * c;
      v += ai * c + bi * s;
      acc += wl * (-ai * s + bi * c);
    }
    (*q)(i) = p;
    (*qd)(i) = v;
    (*qdd)(i) = acc;
  }
}

TrajectorySamples FourierTrajectory::SampleTimes(const Eigen::VectorXd& t) const {
  TrajectorySamples s;
  s.t = t;
  s.q.resize(t.size(), dof());
  s.qd.resize(t.size(), dof());
  s.qdd.resize(t.size(), dof());
  Eigen::VectorXd q, qd, qdd;
  for (Eigen::Index k = 0; k < t.size(); ++k) {
    Evaluate(t(k), &q, &qd, &qdd);
    s.q.row(k) = q.transpose();
    s.qd.row(k) = qd.transpose();
    s.qdd.row(k) = qdd.transpose();
  }
  return s;
}

TrajectorySamples FourierTrajectory::Sample(int count, double duration) const {
  if (duration <= 0.0) duration = period_;
  Eigen::VectorXd t(count);
  for (int k = 0; k < count; ++k) t(k) = duration * k / count;
  return SampleTimes(t);
}

TrajectorySamples FourierTrajectory::SampleAtRate(double rate, double duration) const {
  if (!(rate > 0.0) || !std::isfinite(rate)) {
    throw Error(fmt::format("Fourier trajectory: rate must be positive, got {}", rate));
  }
  if (duration <= 0.0) duration = period_;
  // Both ends included: the trajectory rests at t = 0 and at t = duration (a period multiple).
  const int count = static_cast<int>(std::floor(duration * rate + 1e-9)) + 1;
  Eigen::VectorXd t(count);
  for (int k = 0; k < count; ++k) t(k) = k / rate;
  return SampleTimes(t);
}

}  // namespace dynid::ident
