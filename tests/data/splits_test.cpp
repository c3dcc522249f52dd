#include "dynid/data/splits.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "dynid/core/error.h"

namespace dynid::data {
namespace {

TEST(SplitsTest, Mt19937_64IsTheStandardOne) {
  // [rand.predef]: the 10000th output of a default-constructed mt19937_64.
  std::mt19937_64 rng;
  rng.discard(9999);
  EXPECT_EQ(rng(), 9981545732273789042ull);
}

TEST(SplitsTest, PermutationReference) {
  // Reference: an independent Python implementation of mt19937_64 (checked against the
  // standard's 10000th value above) running the same rejection sampling and Fisher–Yates,
  // /usr/bin/python3 3.11, script kept in docs/data.md ("Splits").
  EXPECT_EQ(Permutation(10, 42), (std::vector<std::size_t>{1, 7, 9, 0, 3, 8, 4, 2, 5, 6}));
  EXPECT_EQ(Permutation(7, 0), (std::vector<std::size_t>{4, 0, 1, 2, 6, 5, 3}));
  EXPECT_TRUE(Permutation(0, 1).empty());
}

TEST(SplitsTest, UniformIndexBounds) {
  std::mt19937_64 rng(7);
  std::vector<int> counts(3, 0);
  for (int i = 0; i < 3000; ++i) ++counts[UniformIndex(rng, 3)];
  for (int c : counts) EXPECT_GT(c, 850);
  EXPECT_EQ(UniformIndex(rng, 1), 0u);
  EXPECT_THROW(UniformIndex(rng, 0), Error);
}

TEST(SplitsTest, ShuffleSplitDeterministicDisjoint) {
  const Split a = ShuffleSplit(10, 0.25, 42);
  // ceil(0.25 * 10) = 3 test items: the first 3 of Permutation(10, 42), sorted.
  EXPECT_EQ(a.test, (std::vector<std::size_t>{1, 7, 9}));
  EXPECT_EQ(a.train, (std::vector<std::size_t>{0, 2, 3, 4, 5, 6, 8}));
  const Split b = ShuffleSplit(10, 0.25, 42);
  EXPECT_EQ(a.test, b.test);
  EXPECT_NE(ShuffleSplit(1000, 0.2, 1).test, ShuffleSplit(1000, 0.2, 2).test);
  const Split c = ShuffleSplit(1000, 0.2, 3);
  EXPECT_EQ(c.test.size(), 200u);
  std::set<std::size_t> all(c.train.begin(), c.train.end());
  for (std::size_t i : c.test) EXPECT_TRUE(all.insert(i).second);
  EXPECT_EQ(all.size(), 1000u);
  try {
    ShuffleSplit(10, 1.0, 0);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "shuffle split: test fraction must be in (0, 1), got 1");
  }
  EXPECT_THROW(ShuffleSplit(1, 0.5, 0), Error);
}

TEST(SplitsTest, KFoldSizesCoverEverything) {
  const std::vector<Split> f = KFold(10, 3, false, 0);
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f[0].test, (std::vector<std::size_t>{0, 1, 2, 3}));
  EXPECT_EQ(f[1].test, (std::vector<std::size_t>{4, 5, 6}));
  EXPECT_EQ(f[2].test, (std::vector<std::size_t>{7, 8, 9}));
  EXPECT_EQ(f[1].train, (std::vector<std::size_t>{0, 1, 2, 3, 7, 8, 9}));
  const std::vector<Split> s = KFold(10, 3, true, 42);
  // Shuffled: blocks of Permutation(10, 42) = {1,7,9,0 | 3,8,4 | 2,5,6}.
  EXPECT_EQ(s[0].test, (std::vector<std::size_t>{0, 1, 7, 9}));
  EXPECT_EQ(s[2].test, (std::vector<std::size_t>{2, 5, 6}));
  std::vector<int> seen(10, 0);
  for (const Split& x : s) {
    for (std::size_t i : x.test) ++seen[i];
    EXPECT_EQ(x.test.size() + x.train.size(), 10u);
  }
  for (int c : seen) EXPECT_EQ(c, 1);
  try {
    KFold(3, 4, false, 0);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "k-fold: need 2 <= k <= n, got k = 4 for n = 3");
  }
}

TEST(SplitsTest, LeaveOneTrajectoryOut) {
  const std::vector<WindowIndex> w = {{0, 0, 1}, {0, 1, 2}, {2, 0, 1}, {2, 3, 4}, {2, 5, 6}};
  const std::vector<Split> s = LeaveOneTrajectoryOut(w);
  ASSERT_EQ(s.size(), 2u);  // trajectory 1 has no windows
  EXPECT_EQ(s[0].test, (std::vector<std::size_t>{0, 1}));
  EXPECT_EQ(s[0].train, (std::vector<std::size_t>{2, 3, 4}));
  EXPECT_EQ(s[1].test, (std::vector<std::size_t>{2, 3, 4}));
  const std::vector<WindowIndex> test = Subset(w, s[1].test);
  for (const WindowIndex& x : test) EXPECT_EQ(x.trajectory, 2);
  try {
    LeaveOneTrajectoryOut({{0, 0, 1}});
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "leave-one-trajectory-out needs windows from at least 2 trajectories, got 1");
  }
  EXPECT_THROW(Subset(w, {5}), Error);
}

}  // namespace
}  // namespace dynid::data
