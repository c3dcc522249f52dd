// Synthetic joint signals shared by the ident tests: a sum of sines with analytic derivatives,
// so q̇ and q̈ are exact and identification from noiseless torques is exact up to rounding.
#ifndef DYNID_TESTS_IDENT_TEST_SIGNALS_H_
#define DYNID_TESTS_IDENT_TEST_SIGNALS_H_

#include <Eigen/Core>

#include <cmath>
#include <random>

namespace dynid::ident::testing {

struct JointSignal {
  Eigen::VectorXd t, q, qd, qdd;
};

// q̇(t) = Σ_k A_k sin(2π f_k t + φ_k) sampled at `rate` Hz for `duration` s.
inline JointSignal SumOfSines(double duration, double rate, double phase_shift = 0.0) {
  const double A[3] = {0.8, 0.5, 0.3}, f[3] = {0.13, 0.41, 1.1}, phi[3] = {0.1, 1.3, 2.2};
  const Eigen::Index n = static_cast<Eigen::Index>(duration * rate);
  JointSignal s;
  s.t.resize(n);
  s.q.resize(n);
  s.qd.resize(n);
  s.qdd.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / rate;
    s.t(i) = t;
    s.q(i) = s.qd(i) = s.qdd(i) = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double w = 2.0 * M_PI * f[k], a = w * t + phi[k] + phase_shift;
      s.q(i) += -A[k] / w * std::cos(a);
      s.qd(i) += A[k] * std::sin(a);
      s.qdd(i) += A[k] * w * std::cos(a);
    }
  }
  return s;
}

inline Eigen::VectorXd GaussianNoise(Eigen::Index n, double sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0.0, sigma);
  Eigen::VectorXd e(n);
  for (Eigen::Index i = 0; i < n; ++i) e(i) = normal(rng);
  return e;
}

}  // namespace dynid::ident::testing

#endif  // DYNID_TESTS_IDENT_TEST_SIGNALS_H_
