#include "dynid/stats/tukey.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "dynid/core/error.h"

namespace dynid::stats {
namespace {

std::vector<Group> UnequalExample() {  // algorithms.md §2
  return {{"A", {4.1, 3.9, 4.5, 4.4, 4.0}},
          {"B", {4.6, 4.8, 5.1, 4.9}},
          {"C", {5.6, 5.2, 5.9, 5.4, 5.7, 5.5}},
          {"D", {4.3, 4.7, 4.4, 4.6}}};
}

// References: algorithms.md §2 (Tukey–Kramer p of B–A, D–A, D–B, C–B; MSE) and scipy 1.10.1
// (/usr/bin/python3):
//   t = scipy.stats.tukey_hsd(A, B, C, D); ci = t.confidence_interval(0.95)
//   t.statistic[i][j] (diff), ci.low[i][j], ci.high[i][j], t.pvalue[i][j] for row "i-j";
//   scipy.stats.studentized_range.ppf(0.95, 4, 15) = 4.075973736606698.
struct Expected {
  const char* a;
  const char* b;
  double diff, lower, upper, p;
};
constexpr Expected kScipy[] = {
    {"B", "A", 0.67, 0.22545717999451093, 1.114542820005489, 0.002896193432176619},
    {"C", "A", 1.37, 0.9687241175300263, 1.771275882469974, 3.3912176022887763e-07},
    {"D", "A", 0.32, -0.12454282000548872, 0.7645428200054893, 0.20583429883631466},
    {"C", "B", 0.70, 0.2722384720058595, 1.1277615279941409, 0.0014040595870303818},
    {"D", "B", -0.35, -0.8185892762305366, 0.11858927623053728, 0.18159019425412515},
    {"D", "C", -1.05, -1.4777615279941405, -0.6222384720058591, 2.0329958961173844e-05},
};

TEST(TukeyTest, UnequalGroupsMatchScipyAndAlgorithmsTable) {
  const TukeyResult r = TukeyHsd(UnequalExample());
  EXPECT_NEAR(r.mse, 0.0528666666666667, 1e-15);
  EXPECT_EQ(r.df, 15);
  EXPECT_NEAR(r.q_critical, 4.075973736606698, 1e-9);
  ASSERT_EQ(r.pairs.size(), 6u);
  for (std::size_t i = 0; i < 6; ++i) {
    const TukeyPair& p = r.pairs[i];
    const Expected& e = kScipy[i];
    SCOPED_TRACE(std::string(e.a) + "-" + e.b);
    EXPECT_EQ(p.name_a, e.a);
    EXPECT_EQ(p.name_b, e.b);
    EXPECT_NEAR(p.diff, e.diff, 1e-14);
    EXPECT_NEAR(p.lower, e.lower, 1e-9);
    EXPECT_NEAR(p.upper, e.upper, 1e-9);
    // p below 1e-5 differs between R and scipy at ~1e-4 relative (algorithms.md); above, scipy's
    // 1 − CDF carries ~1e-13 absolute error.
    EXPECT_NEAR(p.p, e.p, e.p < 1e-5 ? 1e-4 * e.p : 1e-12);
    EXPECT_EQ(p.significant, e.p < 0.05);
  }
  // algorithms.md §2 values (13 digits as printed there) carry the ~3e-12 error of R's rule
  // layout (a Python port of R's ptukey gives 0.20583429883901805 for D–A, scipy
  // 0.20583429883631466): 5e-12 here, 1e-13 with StudentizedRangeOptions::RCompatible().
  EXPECT_NEAR(r.pairs[0].p, 2.896193432327e-03, 5e-12);
  EXPECT_NEAR(r.pairs[2].p, 0.2058342988390, 5e-12);
  EXPECT_NEAR(r.pairs[4].p, 0.1815901942573, 5e-12);
  EXPECT_NEAR(r.pairs[3].p, 1.404059587337e-03, 5e-12);
  TukeyOptions r_layout;
  r_layout.distribution = StudentizedRangeOptions::RCompatible();
  const TukeyResult rr = TukeyHsd(UnequalExample(), r_layout);
  EXPECT_NEAR(rr.pairs[0].p, 2.896193432327e-03, 1e-13);
  EXPECT_NEAR(rr.pairs[2].p, 0.2058342988390, 1e-13);
  EXPECT_NEAR(rr.pairs[4].p, 0.1815901942573, 1e-13);
  EXPECT_NEAR(rr.pairs[3].p, 1.404059587337e-03, 1e-13);
}

TEST(TukeyTest, AlphaChangesIntervalsNotPValues) {
  TukeyOptions options;
  options.alpha = 0.01;
  const TukeyResult r99 = TukeyHsd(UnequalExample(), options);
  const TukeyResult r95 = TukeyHsd(UnequalExample());
  // scipy 1.10.1: scipy.stats.studentized_range.ppf(0.99, 4, 15) = 5.251806677537222
  EXPECT_NEAR(r99.q_critical, 5.251806677537222, 1e-9);
  EXPECT_GT(r99.pairs[0].upper - r99.pairs[0].lower, r95.pairs[0].upper - r95.pairs[0].lower);
  EXPECT_EQ(r99.pairs[0].p, r95.pairs[0].p);
  EXPECT_TRUE(r99.pairs[0].significant);  // p = 0.0029 < 0.01
  EXPECT_FALSE(r99.pairs[2].significant);
}

TEST(TukeyTest, BadOptionsThrow) {
  TukeyOptions options;
  options.alpha = 1.5;
  try {
    TukeyHsd(UnequalExample(), options);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "Tukey HSD: alpha must be in (0, 1), got 1.5");
  }
}

}  // namespace
}  // namespace dynid::stats
