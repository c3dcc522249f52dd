// Train/test splits of windows (or of any list of n items): shuffle-split, k-fold and
// leave-one-trajectory-out. Deterministic across platforms and standard libraries: the
// random source is std::mt19937_64 (whose output sequence the C++ standard fixes), turned
// into bounded integers by rejection sampling here rather than by std::uniform_int_distribution
// (whose algorithm is left to each library), and shuffled by an explicit Fisher–Yates.
//
// Windows of one trajectory overlap; a shuffle-split of windows therefore puts near-identical
// samples on both sides. Use LeaveOneTrajectoryOut (or a split of trajectories) to measure
// generalisation to unseen motions.
#ifndef DYNID_DATA_SPLITS_H_
#define DYNID_DATA_SPLITS_H_

#include <cstdint>
#include <random>
#include <vector>

#include "dynid/data/windows.h"

namespace dynid::data {

struct Split {
  std::vector<std::size_t> train;  // indices into the split list, increasing
  std::vector<std::size_t> test;   // indices into the split list, increasing
};

// Uniform integer in [0, bound) from `rng` (rejection sampling; bound >= 1).
std::uint64_t UniformIndex(std::mt19937_64& rng, std::uint64_t bound);

// The permutation of 0..n-1 given by Fisher–Yates (from the last position down: swap i with
// UniformIndex(rng, i + 1)) with rng = std::mt19937_64(seed).
std::vector<std::size_t> Permutation(std::size_t n, std::uint64_t seed);

// Test = the first ceil(test_fraction * n) items of Permutation(n, seed) (as scikit-learn's
// ShuffleSplit rounds), train = the rest. Throws dynid::Error unless 0 < test_fraction < 1 and
// both parts are non-empty.
Split ShuffleSplit(std::size_t n, double test_fraction, std::uint64_t seed);

// k folds: items (permuted by Permutation(n, seed) if shuffle, else in order) are cut into k
// consecutive blocks, the first n % k of size n / k + 1 and the rest n / k (as scikit-learn's
// KFold); fold i tests block i and trains on the others. Throws unless 2 <= k <= n.
std::vector<Split> KFold(std::size_t n, int k, bool shuffle, std::uint64_t seed);

// One split per trajectory that has windows, in trajectory order: test = its windows, train =
// all others. Throws if fewer than 2 trajectories have windows.
std::vector<Split> LeaveOneTrajectoryOut(const std::vector<WindowIndex>& windows);

// Test = the windows of the listed trajectories, train = the others.
Split SplitByTrajectory(const std::vector<WindowIndex>& windows,
                        const std::vector<int>& test_trajectories);

// The windows at `indices` (e.g. Split::train).
std::vector<WindowIndex> Subset(const std::vector<WindowIndex>& windows,
                                const std::vector<std::size_t>& indices);

}  // namespace dynid::data

#endif  // DYNID_DATA_SPLITS_H_
