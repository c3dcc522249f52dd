// Comparison of a metric across groups of repeated runs, as `dynid stats anova` and
// `dynid stats summary` report it: per-group summaries, the one-way ANOVA, Tukey's HSD and
// the compact letter display, with their text tables.
#ifndef DYNID_STATS_GROUP_COMPARISON_H_
#define DYNID_STATS_GROUP_COMPARISON_H_

#include <string>
#include <vector>

#include "dynid/stats/anova.h"
#include "dynid/stats/group.h"
#include "dynid/stats/letters.h"
#include "dynid/stats/summary.h"
#include "dynid/stats/tukey.h"

namespace dynid::stats {

struct GroupComparisonOptions {
  TukeyOptions tukey;  // alpha and the studentized range integration
  LetterOrder letter_order = LetterOrder::kDecreasingMean;
  bool IsValid(std::string* error) const { return tukey.IsValid(error); }
};

struct GroupComparison {
  std::vector<Group> groups;
  std::vector<SampleSummary> summaries;  // per group
  AnovaTable anova;
  TukeyResult tukey;
  std::vector<std::string> letters;  // per group
  LetterOrder letter_order = LetterOrder::kDecreasingMean;
};

// Summaries of every group (throws dynid::Error on an empty group).
std::vector<SampleSummary> SummarizeGroups(const std::vector<Group>& groups);

// ANOVA, Tukey HSD and letters of >= 2 groups (throws as OneWayAnova and TukeyHsd).
GroupComparison CompareGroups(const std::vector<Group>& groups,
                              const GroupComparisonOptions& options = {});

// Text tables (6 significant digits): the ANOVA table, every Tukey pair with its CI and p, and
// n, mean, std and letters per group. `metric` and `group_column` name the columns in titles.
std::string FormatGroupComparison(const GroupComparison& comparison, const std::string& metric,
                                  const std::string& group_column);

// Text table of n, mean ± std and the five-number summary per group.
std::string FormatGroupSummaries(const std::vector<Group>& groups,
                                 const std::vector<SampleSummary>& summaries,
                                 const std::string& metric, const std::string& group_column);

}  // namespace dynid::stats

#endif  // DYNID_STATS_GROUP_COMPARISON_H_
