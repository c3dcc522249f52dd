// Descriptive statistics of repeated runs: mean ± sample standard deviation and the
// five-number summary.
#ifndef DYNID_STATS_SUMMARY_H_
#define DYNID_STATS_SUMMARY_H_

#include <cstddef>
#include <span>

namespace dynid::stats {

// Quantile of `values` at probability p in [0, 1] by R's default definition (type 7,
// Hyndman & Fan 1996): with the sorted values x_1..x_n and h = (n − 1) p,
// Q(p) = x_{⌊h⌋+1} + (h − ⌊h⌋)(x_{⌊h⌋+2} − x_{⌊h⌋+1}). Same as numpy's default ('linear').
// Throws dynid::Error for an empty input or p outside [0, 1].
double Quantile(std::span<const double> values, double p);

struct SampleSummary {
  std::size_t n = 0;
  double mean = 0.0;
  double std = 0.0;  // sample standard deviation (divisor n − 1); NaN when n = 1
  double min = 0.0, q1 = 0.0, median = 0.0, q3 = 0.0, max = 0.0;  // quartiles of type 7
};

// Summary of one sample (the mean by a compensated two-pass sum, the standard deviation from
// centred squares). Throws dynid::Error for an empty input.
SampleSummary Summarize(std::span<const double> values);

}  // namespace dynid::stats

#endif  // DYNID_STATS_SUMMARY_H_
