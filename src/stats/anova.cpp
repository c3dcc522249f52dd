#include "dynid/stats/anova.h"

#include <fmt/format.h>

#include <cmath>

#include "dynid/core/error.h"
#include "dynid/stats/distributions.h"
#include "stats/compensated_sum.h"

namespace dynid::stats {
namespace {

template <typename Scalar>
AnovaTable OneWayAnovaImpl(const std::vector<std::vector<Scalar>>& groups) {
  using Acc = long double;
  const std::size_t k = groups.size();
  if (k < 2) throw Error(fmt::format("ANOVA: needs at least 2 groups, got {}", k));
  std::size_t total = 0;
  for (std::size_t i = 0; i < k; ++i) {
    if (groups[i].empty()) throw Error(fmt::format("ANOVA: group {} is empty", i + 1));
    total += groups[i].size();
  }
  if (total <= k) {
    throw Error(
        fmt::format("ANOVA: needs more values ({}) than groups ({}) for a within-group "
                    "variance",
                    total, k));
  }
  AnovaTable t;
  t.means.resize(k);
  t.n.resize(k);
  std::vector<Acc> means(k);
  internal::CompensatedSum<Acc> ss_within;
  for (std::size_t i = 0; i < k; ++i) {
    const auto& g = groups[i];
    const auto get = [&g](std::size_t j) { return static_cast<Acc>(g[j]); };
    means[i] = internal::TwoPassMean<Acc>(g.size(), get);
    ss_within.Add(internal::CentredSumOfSquares<Acc>(g.size(), means[i], get));
    t.means[i] = static_cast<double>(means[i]);
    t.n[i] = g.size();
  }
  // Grand mean over all values (two-pass), then the between-group sum of squares.
  internal::CompensatedSum<Acc> sum;
  for (const auto& g : groups) {
    for (const Scalar y : g) sum.Add(static_cast<Acc>(y));
  }
  Acc grand = sum.value() / static_cast<Acc>(total);
  internal::CompensatedSum<Acc> residual;
  for (const auto& g : groups) {
    for (const Scalar y : g) residual.Add(static_cast<Acc>(y) - grand);
  }
  grand += residual.value() / static_cast<Acc>(total);
  internal::CompensatedSum<Acc> ss_between;
  for (std::size_t i = 0; i < k; ++i) {
    const Acc d = means[i] - grand;
    ss_between.Add(static_cast<Acc>(groups[i].size()) * d * d);
  }

  t.df_between = static_cast<int>(k - 1);
  t.df_within = static_cast<int>(total - k);
  const Acc ssb = ss_between.value(), ssw = ss_within.value();
  const Acc msb = ssb / t.df_between, msw = ssw / t.df_within;
  t.ss_between = static_cast<double>(ssb);
  t.ss_within = static_cast<double>(ssw);
  t.ms_between = static_cast<double>(msb);
  t.ms_within = static_cast<double>(msw);
  t.f = static_cast<double>(msb / msw);  // +inf when every group is constant
  t.p = FDistributionSf(t.f, t.df_between, t.df_within);
  t.r2 = static_cast<double>(ssb / (ssb + ssw));
  t.residual_sd = static_cast<double>(std::sqrt(msw));
  t.grand_mean = static_cast<double>(grand);
  return t;
}

}  // namespace

AnovaTable OneWayAnova(const std::vector<std::vector<double>>& groups) {
  return OneWayAnovaImpl(groups);
}

AnovaTable OneWayAnova(const std::vector<std::vector<long double>>& groups) {
  return OneWayAnovaImpl(groups);
}

AnovaTable OneWayAnova(const std::vector<Group>& groups) {
  std::vector<std::vector<double>> values;
  values.reserve(groups.size());
  for (const Group& g : groups) {
    if (g.values.empty()) throw Error(fmt::format("ANOVA: group '{}' is empty", g.name));
    values.push_back(g.values);
  }
  return OneWayAnovaImpl(values);
}

}  // namespace dynid::stats
