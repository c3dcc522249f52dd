// Helpers shared by the rbd tests: the Baxter model, random states with a printed seed.
#ifndef DYNID_TESTS_RBD_RBD_TEST_UTIL_H_
#define DYNID_TESTS_RBD_RBD_TEST_UTIL_H_

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "dynid/rbd/model.h"
#include "dynid/rbd/urdf.h"

namespace dynid::rbd::testing {

// The shared folder: $DYNID_SHARED_DIR (set by ctest) or the configured DYNID_SHARED_DIR.
inline std::string SharedDir() {
  const char* env = std::getenv("DYNID_SHARED_DIR");
  return env != nullptr ? std::string(env) : std::string(DYNID_SHARED_DIR);
}

inline std::string BaxterUrdfPath() { return SharedDir() + "/robots/baxter/baxter.urdf"; }

// The left arm from its mount to the hand (hand and gripper merged into the wrist body).
inline const Model& BaxterLeftArm() {
  static const Model model = LoadUrdfChain(BaxterUrdfPath(), "left_arm_mount", "left_hand");
  return model;
}

// Uniform random states: q within the joint limits (±π where unbounded), q̇ and q̈ in ±2.
class RandomStates {
 public:
  explicit RandomStates(std::uint64_t seed) : rng_(seed) {
    std::printf("[ rbd ] random seed %llu\n", static_cast<unsigned long long>(seed));
  }
  Eigen::VectorXd Position(const Model& model) {
    Eigen::VectorXd q(model.nq());
    for (int j = 0; j < model.nq(); ++j) {
      const auto& l = model.body(j).limits;
      const bool bounded = std::isfinite(l.lower) && std::isfinite(l.upper);
      const double lo = bounded ? l.lower : -M_PI, hi = bounded ? l.upper : M_PI;
      q[j] = lo + (hi - lo) * unit_(rng_);
    }
    return q;
  }
  Eigen::VectorXd Uniform(int n, double half_range) {
    Eigen::VectorXd x(n);
    for (int j = 0; j < n; ++j) x[j] = half_range * (2.0 * unit_(rng_) - 1.0);
    return x;
  }

 private:
  std::mt19937_64 rng_;
  std::uniform_real_distribution<double> unit_{0.0, 1.0};
};

}  // namespace dynid::rbd::testing

#endif  // DYNID_TESTS_RBD_RBD_TEST_UTIL_H_
