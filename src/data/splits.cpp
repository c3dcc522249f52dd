#include "dynid/data/splits.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "dynid/core/error.h"

namespace dynid::data {

std::uint64_t UniformIndex(std::mt19937_64& rng, std::uint64_t bound) {
  if (bound == 0) throw Error("UniformIndex: bound must be >= 1");
  // Accept r < limit, the largest multiple of bound that fits, so r % bound is unbiased.
  const std::uint64_t max = std::numeric_limits<std::uint64_t>::max();
  const std::uint64_t limit = max - (max % bound + 1) % bound;  // inclusive upper bound
  std::uint64_t r;
  do {
    r = rng();
  } while (r > limit);
  return r % bound;
}

std::vector<std::size_t> Permutation(std::size_t n, std::uint64_t seed) {
  std::vector<std::size_t> p(n);
  for (std::size_t i = 0; i < n; ++i) p[i] = i;
  std::mt19937_64 rng(seed);
  for (std::size_t i = n; i > 1; --i) {
    const auto j = static_cast<std::size_t>(UniformIndex(rng, i));
    std::swap(p[i - 1], p[j]);
  }
  return p;
}

Split ShuffleSplit(std::size_t n, double test_fraction, std::uint64_t seed) {
  if (!(test_fraction > 0.0 && test_fraction < 1.0)) {
    throw Error(
        fmt::format("shuffle split: test fraction must be in (0, 1), got {}", test_fraction));
  }
  const auto n_test = static_cast<std::size_t>(std::ceil(test_fraction * static_cast<double>(n)));
  if (n_test == 0 || n_test >= n) {
    throw Error(fmt::format("shuffle split: {} items with test fraction {} leave an empty part", n,
                            test_fraction));
  }
  const std::vector<std::size_t> p = Permutation(n, seed);
  Split s;
  s.test.assign(p.begin(), p.begin() + static_cast<std::ptrdiff_t>(n_test));
  s.train.assign(p.begin() + static_cast<std::ptrdiff_t>(n_test), p.end());
  std::sort(s.test.begin(), s.test.end());
  std::sort(s.train.begin(), s.train.end());
  return s;
}

std::vector<Split> KFold(std::size_t n, int k, bool shuffle, std::uint64_t seed) {
  if (k < 2 || static_cast<std::size_t>(k) > n) {
    throw Error(fmt::format("k-fold: need 2 <= k <= n, got k = {} for n = {}", k, n));
  }
  std::vector<std::size_t> order(n);
  if (shuffle) {
    order = Permutation(n, seed);
  } else {
    for (std::size_t i = 0; i < n; ++i) order[i] = i;
  }
  const auto kk = static_cast<std::size_t>(k);
  std::vector<std::size_t> fold_of(n);
  std::size_t pos = 0;
  for (std::size_t f = 0; f < kk; ++f) {
    const std::size_t size = n / kk + (f < n % kk ? 1 : 0);
    for (std::size_t i = 0; i < size; ++i) fold_of[order[pos++]] = f;
  }
  std::vector<Split> folds(kk);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t f = 0; f < kk; ++f)
      (f == fold_of[i] ? folds[f].test : folds[f].train).push_back(i);
  }
  return folds;
}

Split SplitByTrajectory(const std::vector<WindowIndex>& windows,
                        const std::vector<int>& test_trajectories) {
  const std::set<int> test(test_trajectories.begin(), test_trajectories.end());
  Split s;
  for (std::size_t i = 0; i < windows.size(); ++i) {
    (test.contains(windows[i].trajectory) ? s.test : s.train).push_back(i);
  }
  return s;
}

std::vector<Split> LeaveOneTrajectoryOut(const std::vector<WindowIndex>& windows) {
  std::set<int> trajectories;
  for (const WindowIndex& w : windows) trajectories.insert(w.trajectory);
  if (trajectories.size() < 2) {
    throw Error(
        fmt::format("leave-one-trajectory-out needs windows from at least 2 trajectories, "
                    "got {}",
                    trajectories.size()));
  }
  std::vector<Split> splits;
  splits.reserve(trajectories.size());
  for (int t : trajectories) splits.push_back(SplitByTrajectory(windows, {t}));
  return splits;
}

std::vector<WindowIndex> Subset(const std::vector<WindowIndex>& windows,
                                const std::vector<std::size_t>& indices) {
  std::vector<WindowIndex> out;
  out.reserve(indices.size());
  for (std::size_t i : indices) {
    if (i >= windows.size()) {
      throw Error(fmt::format("window index {} out of range ({} windows)", i, windows.size()));
    }
    out.push_back(windows[i]);
  }
  return out;
}

}  // namespace dynid::data
