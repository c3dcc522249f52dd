#include "dynid/stats/group_comparison.h"

#include <gtest/gtest.h>

#include <string>

#include "dynid/core/error.h"
#include "stats/temp_file.h"

namespace dynid::stats {
namespace {

using testing::UnequalExample;  // algorithms.md §2

// The comparison bundles what tukey_test / anova_test / letters_test check one by one; here:
// that the pieces are wired to the same groups, and what the text tables show (F, p and the
// significant pairs at 6 digits, letters per group). Reference numbers: algorithms.md §2.
TEST(GroupComparisonTest, TextReportShowsTablesAndLetters) {
  GroupComparisonOptions options;
  options.letter_order = LetterOrder::kGroupOrder;
  const GroupComparison c = CompareGroups(UnequalExample(), options);
  EXPECT_EQ(c.letters, (std::vector<std::string>{"a", "b", "c", "ab"}));
  EXPECT_NEAR(c.anova.f, 35.6783035773545, 1e-12);
  EXPECT_EQ(c.summaries[2].n, 6u);
  const std::string text = FormatGroupComparison(c, "rmse", "model");
  EXPECT_NE(text.find("One-way ANOVA of 'rmse' by 'model' (4 groups, 19 values)"),
            std::string::npos);
  EXPECT_NE(text.find("between       3        5.65858        1.88619      35.6783  4.54879e-07"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("B - A         0.67     0.225457      1.11454   0.00289619 *"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("D - A         0.32    -0.124543     0.764543     0.205834\n"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("D          4          4.5     0.182574  ab\n"), std::string::npos) << text;
}

TEST(GroupComparisonTest, SummaryTable) {
  const auto groups = UnequalExample();
  const std::string text = FormatGroupSummaries(groups, SummarizeGroups(groups), "rmse", "model");
  // numpy 1.24: np.quantile(C, [0, .25, .5, .75, 1]) = [5.2, 5.425, 5.55, 5.675, 5.9],
  // np.std(C, ddof=1) = 0.2428991560298224.
  EXPECT_NE(text.find("C          6           5.55 ± 0.242899          5.2        5.425         "
                      "5.55        5.675          5.9\n"),
            std::string::npos)
      << text;
}

TEST(GroupComparisonTest, BadInputThrows) {
  try {
    SummarizeGroups({{"x", {}}});
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "summary: group 'x' is empty");
  }
  GroupComparisonOptions options;
  options.tukey.alpha = 0.0;
  try {
    CompareGroups(UnequalExample(), options);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "group comparison: alpha must be in (0, 1), got 0");
  }
}

}  // namespace
}  // namespace dynid::stats
