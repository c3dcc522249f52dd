#include "dynid/stats/summary.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "dynid/core/error.h"
#include "stats/compensated_sum.h"

namespace dynid::stats {
namespace {

double SortedQuantile(const std::vector<double>& sorted, double p) {
  const double h = static_cast<double>(sorted.size() - 1) * p;
  const double lower = std::floor(h);
  const auto i = static_cast<std::size_t>(lower);
  if (i + 1 >= sorted.size()) return sorted.back();
  return sorted[i] + (h - lower) * (sorted[i + 1] - sorted[i]);
}

}  // namespace

double Quantile(std::span<const double> values, double p) {
  if (values.empty()) throw Error("quantile: empty sample");
  if (!(p >= 0.0 && p <= 1.0)) throw Error(fmt::format("quantile: p = {} is outside [0, 1]", p));
  std::vector<double> sorted(values.begin(), values.end());
  std::sort(sorted.begin(), sorted.end());
  return SortedQuantile(sorted, p);
}

SampleSummary Summarize(std::span<const double> values) {
  if (values.empty()) throw Error("summary: empty sample");
  SampleSummary s;
  s.n = values.size();
  const auto get = [&](std::size_t i) { return static_cast<long double>(values[i]); };
  const auto mean = internal::TwoPassMean<long double>(s.n, get);
  s.mean = static_cast<double>(mean);
  s.std = s.n > 1 ? static_cast<double>(std::sqrt(internal::CentredSumOfSquares(s.n, mean, get) /
                                                  static_cast<long double>(s.n - 1)))
                  : std::numeric_limits<double>::quiet_NaN();
  std::vector<double> sorted(values.begin(), values.end());
  std::sort(sorted.begin(), sorted.end());
  s.min = sorted.front();
  s.max = sorted.back();
  s.q1 = SortedQuantile(sorted, 0.25);
  s.median = SortedQuantile(sorted, 0.5);
  s.q3 = SortedQuantile(sorted, 0.75);
  return s;
}

}  // namespace dynid::stats
