// Private helpers of the stats module: compensated summation and two-pass moments.
// Written as plain loops: GCC 12 with -march=native (AVX-512) reports false
// maybe-uninitialized warnings inside Eigen's vectorised reductions.
#ifndef DYNID_SRC_STATS_COMPENSATED_SUM_H_
#define DYNID_SRC_STATS_COMPENSATED_SUM_H_

#include <cmath>
#include <cstddef>

namespace dynid::stats::internal {

// Neumaier's improvement of Kahan summation: the error of each addition is carried along,
// so the result is as if summed in twice the working precision.
template <typename Scalar>
class CompensatedSum {
 public:
  void Add(Scalar x) {
    const Scalar t = sum_ + x;
    if (std::abs(sum_) >= std::abs(x)) {
      compensation_ += (sum_ - t) + x;
    } else {
      compensation_ += (x - t) + sum_;
    }
    sum_ = t;
  }
  Scalar value() const { return sum_ + compensation_; }

 private:
  Scalar sum_ = 0, compensation_ = 0;
};

// Mean of x[0..n) with stride: compensated sum / n, then refined by the mean of the residuals
// (second pass), which removes the rounding error of the first pass.
template <typename Scalar, typename Get>
Scalar TwoPassMean(std::size_t n, Get get) {
  CompensatedSum<Scalar> s;
  for (std::size_t i = 0; i < n; ++i) s.Add(get(i));
  Scalar mean = s.value() / static_cast<Scalar>(n);
  CompensatedSum<Scalar> r;
  for (std::size_t i = 0; i < n; ++i) r.Add(get(i) - mean);
  return mean + r.value() / static_cast<Scalar>(n);
}

// Σ (x_i − mean)², compensated.
template <typename Scalar, typename Get>
Scalar CentredSumOfSquares(std::size_t n, Scalar mean, Get get) {
  CompensatedSum<Scalar> s;
  for (std::size_t i = 0; i < n; ++i) {
    const Scalar d = get(i) - mean;
    s.Add(d * d);
  }
  return s.value();
}

}  // namespace dynid::stats::internal

#endif  // DYNID_SRC_STATS_COMPENSATED_SUM_H_
