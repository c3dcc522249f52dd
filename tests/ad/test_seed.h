// Seed for randomised ad tests: fixed by default so runs are reproducible, overridable with
// the environment variable DYNID_TEST_SEED; printed and recorded as a test property.
#ifndef DYNID_TESTS_AD_TEST_SEED_H_
#define DYNID_TESTS_AD_TEST_SEED_H_

#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <random>

#include <gtest/gtest.h>

namespace dynid::ad::testing_util {

inline std::uint64_t TestSeed() {
  std::uint64_t seed = 20261214;
  if (const char* env = std::getenv("DYNID_TEST_SEED")) seed = std::strtoull(env, nullptr, 10);
  ::testing::Test::RecordProperty("seed", std::to_string(seed));
  std::cout << "[ seed     ] DYNID_TEST_SEED=" << seed << "\n";
  return seed;
}

// Uniform random matrix in [lo, hi].
inline Eigen::MatrixXd RandomMatrix(std::mt19937_64& rng, int rows, int cols, double lo = -1.0,
                                    double hi = 1.0) {
  std::uniform_real_distribution<double> u(lo, hi);
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = u(rng);
  return m;
}

inline int RandomInt(std::mt19937_64& rng, int lo, int hi) {
  return std::uniform_int_distribution<int>(lo, hi)(rng);
}

}  // namespace dynid::ad::testing_util

#endif  // DYNID_TESTS_AD_TEST_SEED_H_
