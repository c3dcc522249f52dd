// Tukey's honestly significant difference test for all pairs of group means, in the
// Tukey–Kramer form for unequal group sizes (as R's TukeyHSD).
#ifndef DYNID_STATS_TUKEY_H_
#define DYNID_STATS_TUKEY_H_

#include <cstddef>
#include <string>
#include <vector>

#include "dynid/stats/distributions.h"
#include "dynid/stats/group.h"

namespace dynid::stats {

struct TukeyOptions {
  double alpha = 0.05;  // family-wise error rate: CI level 1 − alpha, significant when p < alpha
  StudentizedRangeOptions distribution;
  bool IsValid(std::string* error) const;
};

// One comparison "a − b" (R's "B-A" row is a = B, b = A).
struct TukeyPair {
  std::size_t a = 0, b = 0;  // group indices, a > b
  std::string name_a, name_b;
  double diff = 0.0;                // mean_a − mean_b
  double lower = 0.0, upper = 0.0;  // simultaneous 1 − alpha confidence interval of diff
  double q = 0.0;                   // |diff| / sqrt(MSE/2 · (1/n_a + 1/n_b))
  double p = 0.0;                   // adjusted p-value: 1 − P(q; k, df)
  bool significant = false;         // p < alpha
};

struct TukeyResult {
  double mse = 0.0;  // within-group mean square of the one-way ANOVA
  int df = 0;        // its degrees of freedom, N − k
  double alpha = 0.05;
  double q_critical = 0.0;  // studentized range quantile at 1 − alpha (k, df)
  std::vector<double> means;
  std::vector<std::size_t> n;
  // Pairs in R's order: for b = 0..k−2, a = b+1..k−1 (B−A, C−A, …, C−B, …).
  std::vector<TukeyPair> pairs;
};

// All-pairs comparison of k >= 2 groups (N > k values): MSE and df from the one-way ANOVA,
// p_ab = 1 − P(q_ab; k, df), CI diff ± q_crit/√2 · sqrt(MSE (1/n_a + 1/n_b)).
// Throws dynid::Error on invalid options or groups (as OneWayAnova).
TukeyResult TukeyHsd(const std::vector<Group>& groups, const TukeyOptions& options = {});

}  // namespace dynid::stats

#endif  // DYNID_STATS_TUKEY_H_
