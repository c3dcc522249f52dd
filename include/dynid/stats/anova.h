// One-way analysis of variance (fixed effects): do the group means differ?
#ifndef DYNID_STATS_ANOVA_H_
#define DYNID_STATS_ANOVA_H_

#include <cstddef>
#include <vector>

#include "dynid/stats/group.h"

namespace dynid::stats {

struct AnovaTable {
  int df_between = 0;                        // k − 1
  int df_within = 0;                         // N − k
  double ss_between = 0.0, ss_within = 0.0;  // Σ n_i (ȳ_i − ȳ)², Σ_i Σ_j (y_ij − ȳ_i)²
  double ms_between = 0.0, ms_within = 0.0;  // SS / df; ms_within is the MSE of Tukey's test
  double f = 0.0;                            // ms_between / ms_within
  double p = 0.0;                            // P(F(df_between, df_within) > f)
  double r2 = 0.0;                           // ss_between / (ss_between + ss_within)
  double residual_sd = 0.0;                  // sqrt(ms_within)
  double grand_mean = 0.0;
  std::vector<double> means;   // per group
  std::vector<std::size_t> n;  // per group
};

// The ANOVA of k >= 2 groups with N > k values in total (each group non-empty).
//
// Sums of squares are centred (two-pass): group means by a compensated sum refined with the
// mean of the residuals, then Σ (y − ȳ_i)² and Σ n_i (ȳ_i − ȳ)², all accumulated in long
// double. The textbook one-pass Σy² − (Σy)²/n loses every digit on NIST's SmLs07–09
// (13 constant leading digits). p = I_x(df_within/2, df_between/2), x = df_within/(df_within +
// df_between F) (Lentz continued fraction). Throws dynid::Error naming the bad group.
AnovaTable OneWayAnova(const std::vector<std::vector<double>>& groups);
// The same on long double data: parsing text into long double keeps ~3 more digits of values
// like 1000000000000.4 than double can (whose spacing there is 1.2e-4).
AnovaTable OneWayAnova(const std::vector<std::vector<long double>>& groups);
AnovaTable OneWayAnova(const std::vector<Group>& groups);

}  // namespace dynid::stats

#endif  // DYNID_STATS_ANOVA_H_
