#include "dynid/stats/tukey.h"

#include <fmt/format.h>

#include <cmath>
#include <numbers>

#include "dynid/core/error.h"
#include "dynid/stats/anova.h"

namespace dynid::stats {

bool TukeyOptions::IsValid(std::string* error) const {
  if (!(alpha > 0.0 && alpha < 1.0)) {
    if (error != nullptr) *error = fmt::format("alpha must be in (0, 1), got {}", alpha);
    return false;
  }
  return distribution.IsValid(error);
}

TukeyResult TukeyHsd(const std::vector<Group>& groups, const TukeyOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw Error("Tukey HSD: " + error);
  const AnovaTable anova = OneWayAnova(groups);
  const std::size_t k = groups.size();
  TukeyResult r;
  r.mse = anova.ms_within;
  r.df = anova.df_within;
  r.alpha = options.alpha;
  r.means = anova.means;
  r.n = anova.n;
  const auto kk = static_cast<double>(k);
  r.q_critical = StudentizedRangeQuantile(1.0 - options.alpha, kk, r.df, options.distribution);
  for (std::size_t b = 0; b + 1 < k; ++b) {
    for (std::size_t a = b + 1; a < k; ++a) {
      TukeyPair pair;
      pair.a = a;
      pair.b = b;
      pair.name_a = groups[a].name;
      pair.name_b = groups[b].name;
      pair.diff = r.means[a] - r.means[b];
      const double inverse_n =
          1.0 / static_cast<double>(r.n[a]) + 1.0 / static_cast<double>(r.n[b]);
      const double se = std::sqrt(0.5 * r.mse * inverse_n);  // standard error in q units
      const double half_width = r.q_critical * se;  // = q_crit/√2 · sqrt(MSE (1/n_a + 1/n_b))
      pair.lower = pair.diff - half_width;
      pair.upper = pair.diff + half_width;
      pair.q = std::abs(pair.diff) / se;
      pair.p = StudentizedRangeSf(pair.q, kk, r.df, options.distribution);
      pair.significant = pair.p < options.alpha;
      r.pairs.push_back(pair);
    }
  }
  return r;
}

}  // namespace dynid::stats
