#include "dynid/stats/letters.h"

#include <gtest/gtest.h>

#include <random>
#include <set>

#include "dynid/core/error.h"

namespace dynid::stats {
namespace {

// algorithms.md §2 unequal-n example: significant pairs (Tukey–Kramer, alpha 0.05) are
// B–A, C–A, C–B, D–C; D–A and D–B are not. Means A 4.18, B 4.85, C 5.55, D 4.5.
using Pairs = std::vector<std::pair<std::size_t, std::size_t>>;
const Pairs kNoPairs;
const std::vector<double> kMeans = {4.18, 4.85, 5.55, 4.5};
const std::vector<std::pair<std::size_t, std::size_t>> kSignificant = {
    {1, 0}, {2, 0}, {2, 1}, {3, 2}};

// algorithms.md's letters {A: a, B: b, C: c, D: ab} are those of the insert–absorb run in the
// groups' own order (A, B, C, D): hand-run of the algorithm there gives columns {A, D}, {B, D},
// {C}.
TEST(LettersTest, GroupOrderMatchesAlgorithmsExample) {
  const auto letters = CompactLetterDisplay(kMeans, kSignificant, LetterOrder::kGroupOrder);
  EXPECT_EQ(letters, (std::vector<std::string>{"a", "b", "c", "ab"}));
}

// Sorted by decreasing mean (C, B, D, A) the same partition is named from the highest mean:
// hand-run gives columns {C}, {B, D}, {D, A} → C a, B b, D bc, A c.
TEST(LettersTest, DecreasingMeanMarksHighestWithA) {
  const auto letters = CompactLetterDisplay(kMeans, kSignificant);
  EXPECT_EQ(letters, (std::vector<std::string>{"c", "b", "a", "bc"}));
}

TEST(LettersTest, FromTukeyResult) {
  const std::vector<Group> groups = {{"A", {4.1, 3.9, 4.5, 4.4, 4.0}},
                                     {"B", {4.6, 4.8, 5.1, 4.9}},
                                     {"C", {5.6, 5.2, 5.9, 5.4, 5.7, 5.5}},
                                     {"D", {4.3, 4.7, 4.4, 4.6}}};
  const TukeyResult tukey = TukeyHsd(groups);
  EXPECT_EQ(CompactLetterDisplay(tukey, LetterOrder::kGroupOrder),
            (std::vector<std::string>{"a", "b", "c", "ab"}));
  EXPECT_EQ(CompactLetterDisplay(tukey), (std::vector<std::string>{"c", "b", "a", "bc"}));
}

TEST(LettersTest, NoSignificantPairGivesOneLetter) {
  EXPECT_EQ(CompactLetterDisplay(std::vector<double>{1.0, 2.0, 3.0}, kNoPairs),
            (std::vector<std::string>{"a", "a", "a"}));
}

// All pairs significant: every group its own letter, 'a' on the highest mean.
TEST(LettersTest, AllSignificant) {
  EXPECT_EQ(CompactLetterDisplay(std::vector<double>{1.0, 3.0, 2.0}, Pairs{{0, 1}, {0, 2}, {1, 2}}),
            (std::vector<std::string>{"c", "a", "b"}));
}

// The defining property of a letter display, on random significance patterns: two groups share
// a letter exactly when they are not significantly different. Seed printed for reproduction.
TEST(LettersTest, SharingALetterMeansNotSignificant) {
  const unsigned seed = 7;
  SCOPED_TRACE(::testing::Message() << "seed " << seed);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    const std::size_t k = 2 + trial % 7;
    std::vector<double> means(k);
    for (double& m : means) m = uniform(rng);
    std::set<std::pair<std::size_t, std::size_t>> significant;
    std::vector<std::pair<std::size_t, std::size_t>> pairs;
    for (std::size_t i = 0; i < k; ++i) {
      for (std::size_t j = i + 1; j < k; ++j) {
        if (uniform(rng) < 0.5) {
          significant.insert({i, j});
          pairs.emplace_back(j, i);
        }
      }
    }
    for (LetterOrder order : {LetterOrder::kDecreasingMean, LetterOrder::kGroupOrder}) {
      const auto letters = CompactLetterDisplay(means, pairs, order);
      for (std::size_t i = 0; i < k; ++i) {
        ASSERT_FALSE(letters[i].empty());
        for (std::size_t j = i + 1; j < k; ++j) {
          const bool share = letters[i].find_first_of(letters[j]) != std::string::npos;
          EXPECT_EQ(share, significant.count({i, j}) == 0) << "trial " << trial;
        }
      }
    }
  }
}

TEST(LettersTest, BadInputThrows) {
  try {
    CompactLetterDisplay(std::vector<double>{1.0, 2.0}, Pairs{{0, 2}});
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "letter display: pair (0, 2) is not a pair of distinct groups among 2");
  }
  try {
    StringToLetterOrder("alphabetical");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "letter order 'alphabetical' is unknown (use 'mean' or 'given')");
  }
  EXPECT_EQ(StringToLetterOrder(LetterOrderToString(LetterOrder::kGroupOrder)),
            LetterOrder::kGroupOrder);
}

}  // namespace
}  // namespace dynid::stats
