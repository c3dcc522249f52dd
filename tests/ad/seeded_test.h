// A fixture for the randomised op and cell tests: a generator seeded from TestSeed() and the
// random shapes and matrices drawn from it, plus the weighting that turns a matrix output into
// the scalar the gradient checks differentiate.
#ifndef DYNID_TESTS_AD_SEEDED_TEST_H_
#define DYNID_TESTS_AD_SEEDED_TEST_H_

#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "dynid/ad/ops.h"
#include "test_seed.h"

namespace dynid::ad::testing_util {

using V = Var<double>;
using Inputs = std::vector<V>;

// Reduces a matrix output to a scalar with fixed random weights so that every output entry
// reaches the gradient.
inline V WeightedSum(Tape<double>& tape, const V& y, const Eigen::MatrixXd& weights) {
  return Sum(Mul(y, tape.Constant(weights)));
}

class SeededTest : public ::testing::Test {
 protected:
  void SetUp() override { rng_.seed(TestSeed()); }

  // Uniform in [lo, hi], from rng_.
  Eigen::MatrixXd RandomMatrix(int rows, int cols, double lo = -1.0, double hi = 1.0) {
    return testing_util::RandomMatrix(rng_, rows, cols, lo, hi);
  }
  int RandomInt(int lo, int hi) { return testing_util::RandomInt(rng_, lo, hi); }

  std::mt19937_64 rng_;
};

}  // namespace dynid::ad::testing_util

#endif  // DYNID_TESTS_AD_SEEDED_TEST_H_
