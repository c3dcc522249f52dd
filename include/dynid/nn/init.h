// Weight initialisers, deterministic across compilers and standard libraries: numbers come
// from std::mt19937_64 (fully specified by the standard) through dynid's own uniform and
// normal transforms, never through std::*_distribution (implementation-defined).
#ifndef DYNID_NN_INIT_H_
#define DYNID_NN_INIT_H_

#include <cstdint>
#include <random>

#include "dynid/ad/tape.h"

namespace dynid::nn {

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}
  // Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Standard normal (Box–Muller, both values used).
  double Normal();
  std::uint64_t Next() { return engine_(); }

 private:
  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

// Glorot (Xavier) uniform: U(−a, a), a = √(6 / (fan_in + fan_out)), fan_in = cols,
// fan_out = rows (Glorot & Bengio 2010; Keras's default kernel initializer).
template <typename Scalar>
ad::MatrixX<Scalar> GlorotUniform(int rows, int cols, Rng& rng);

// Orthogonal: Q of the QR decomposition of a Gaussian matrix, signs fixed by diag(R)
// (Saxe et al. 2014; Keras's default recurrent initializer). For non-square shapes the rows
// (or columns) are orthonormal.
template <typename Scalar>
ad::MatrixX<Scalar> Orthogonal(int rows, int cols, Rng& rng);

}  // namespace dynid::nn

#endif  // DYNID_NN_INIT_H_
