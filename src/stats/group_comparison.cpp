#include "dynid/stats/group_comparison.h"

#include <fmt/format.h>

#include <algorithm>

#include "dynid/core/error.h"

namespace dynid::stats {
namespace {

std::string Num(double x) { return fmt::format("{:.6g}", x); }

std::size_t NameWidth(const std::vector<Group>& groups, std::size_t minimum) {
  std::size_t width = minimum;
  for (const Group& g : groups) width = std::max(width, g.name.size());
  return width;
}

}  // namespace

std::vector<SampleSummary> SummarizeGroups(const std::vector<Group>& groups) {
  std::vector<SampleSummary> summaries;
  summaries.reserve(groups.size());
  for (const Group& g : groups) {
    if (g.values.empty()) throw Error(fmt::format("summary: group '{}' is empty", g.name));
    summaries.push_back(Summarize(g.values));
  }
  return summaries;
}

GroupComparison CompareGroups(const std::vector<Group>& groups,
                              const GroupComparisonOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw Error("group comparison: " + error);
  GroupComparison c;
  c.groups = groups;
  c.summaries = SummarizeGroups(groups);
  c.anova = OneWayAnova(groups);
  c.tukey = TukeyHsd(groups, options.tukey);
  c.letters = CompactLetterDisplay(c.tukey, options.letter_order);
  c.letter_order = options.letter_order;
  return c;
}

std::string FormatGroupComparison(const GroupComparison& c, const std::string& metric,
                                  const std::string& group_column) {
  const AnovaTable& a = c.anova;
  std::size_t total = 0;
  for (std::size_t n : a.n) total += n;
  std::string out = fmt::format("One-way ANOVA of '{}' by '{}' ({} groups, {} values)\n", metric,
                                group_column, c.groups.size(), total);
  out += fmt::format("{:<8} {:>6} {:>14} {:>14} {:>12} {:>12}\n", "source", "df", "sum of squares",
                     "mean square", "F", "p");
  out += fmt::format("{:<8} {:>6} {:>14} {:>14} {:>12} {:>12}\n", "between", a.df_between,
                     Num(a.ss_between), Num(a.ms_between), Num(a.f), Num(a.p));
  out += fmt::format("{:<8} {:>6} {:>14} {:>14}\n", "within", a.df_within, Num(a.ss_within),
                     Num(a.ms_within));
  out += fmt::format("R² {}, residual SD {}\n\n", Num(a.r2), Num(a.residual_sd));

  const TukeyResult& t = c.tukey;
  out +=
      fmt::format("Tukey HSD (Tukey–Kramer), {:g}% family-wise confidence, q_crit({}, {}) = {}\n",
                  100.0 * (1.0 - t.alpha), c.groups.size(), t.df, Num(t.q_critical));
  std::size_t pair_width = 4;
  for (const TukeyPair& p : t.pairs) {
    pair_width = std::max(pair_width, p.name_a.size() + p.name_b.size() + 3);
  }
  out += fmt::format("{:<{}} {:>12} {:>12} {:>12} {:>12}\n", "pair", pair_width, "diff", "lower",
                     "upper", "p");
  for (const TukeyPair& p : t.pairs) {
    out += fmt::format("{:<{}} {:>12} {:>12} {:>12} {:>12}{}\n", p.name_a + " - " + p.name_b,
                       pair_width, Num(p.diff), Num(p.lower), Num(p.upper), Num(p.p),
                       p.significant ? " *" : "");
  }
  out += fmt::format("(* p < {:g})\n\n", t.alpha);

  const std::size_t width = NameWidth(c.groups, 5);
  out += fmt::format("{:<{}} {:>6} {:>12} {:>12}  letters\n", "group", width, "n", "mean", "std");
  for (std::size_t i = 0; i < c.groups.size(); ++i) {
    const SampleSummary& s = c.summaries[i];
    out += fmt::format("{:<{}} {:>6} {:>12} {:>12}  {}\n", c.groups[i].name, width, s.n,
                       Num(s.mean), Num(s.std), c.letters[i]);
  }
  out += fmt::format("(groups sharing a letter do not differ at alpha {:g}; {})\n", t.alpha,
                     c.letter_order == LetterOrder::kDecreasingMean
                         ? "'a' marks the highest mean"
                         : "letters follow the groups' order");
  return out;
}

std::string FormatGroupSummaries(const std::vector<Group>& groups,
                                 const std::vector<SampleSummary>& summaries,
                                 const std::string& metric, const std::string& group_column) {
  std::string out = fmt::format(
      "Summary of '{}' by '{}' (std: sample, n − 1; quartiles: R type 7)\n", metric, group_column);
  const std::size_t width = NameWidth(groups, 5);
  out += fmt::format("{:<{}} {:>6} {:>25} {:>12} {:>12} {:>12} {:>12} {:>12}\n", "group", width,
                     "n", "mean ± std", "min", "Q1", "median", "Q3", "max");
  for (std::size_t i = 0; i < groups.size(); ++i) {
    const SampleSummary& s = summaries[i];
    out += fmt::format("{:<{}} {:>6} {:>25} {:>12} {:>12} {:>12} {:>12} {:>12}\n", groups[i].name,
                       width, s.n, Num(s.mean) + " ± " + Num(s.std), Num(s.min), Num(s.q1),
                       Num(s.median), Num(s.q3), Num(s.max));
  }
  return out;
}

}  // namespace dynid::stats
