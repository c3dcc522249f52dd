#include "dynid/stats/letters.h"

#include <fmt/format.h>

#include <algorithm>
#include <numeric>

#include "dynid/core/enum_names.h"
#include "dynid/core/error.h"

namespace dynid::stats {
namespace {

using Column = std::vector<bool>;  // membership by position in the processing order

bool IsSubset(const Column& a, const Column& b) {
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i] && !b[i]) return false;
  }
  return true;
}

// Absorb: remove every column contained in another (of two equal columns keep the first).
void Absorb(std::vector<Column>& columns) {
  std::vector<bool> removed(columns.size(), false);
  for (std::size_t i = 0; i < columns.size(); ++i) {
    for (std::size_t j = 0; j < columns.size() && !removed[i]; ++j) {
      if (i == j || removed[j]) continue;
      if (IsSubset(columns[i], columns[j]) && (columns[i] != columns[j] || j < i))
        removed[i] = true;
    }
  }
  std::vector<Column> kept;
  for (std::size_t i = 0; i < columns.size(); ++i) {
    if (!removed[i]) kept.push_back(std::move(columns[i]));
  }
  columns = std::move(kept);
}

std::string LetterName(std::size_t column) {
  // {c}: the one-character string (std::string's initializer-list constructor).
  if (column < 26) return {static_cast<char>('a' + column)};
  if (column < 52) return {static_cast<char>('A' + column - 26)};
  throw Error(
      fmt::format("letter display: {} letter columns needed, at most 52 supported", column + 1));
}

}  // namespace

const char* LetterOrderToString(LetterOrder order) {
  return order == LetterOrder::kDecreasingMean ? "mean" : "given";
}

LetterOrder StringToLetterOrder(const std::string& name) {
  LetterOrder order = LetterOrder::kDecreasingMean;
  if (FromName(name, kAllLetterOrders, LetterOrderToString, &order)) return order;
  throw Error(fmt::format("letter order '{}' is unknown (use 'mean' or 'given')", name));
}

std::vector<std::string> CompactLetterDisplay(
    const std::vector<double>& means,
    const std::vector<std::pair<std::size_t, std::size_t>>& significant_pairs, LetterOrder order) {
  const std::size_t k = means.size();
  // position → group index
  std::vector<std::size_t> group_at(k);
  std::iota(group_at.begin(), group_at.end(), 0);
  if (order == LetterOrder::kDecreasingMean) {
    std::stable_sort(group_at.begin(), group_at.end(),
                     [&](std::size_t a, std::size_t b) { return means[a] > means[b]; });
  }
  std::vector<std::size_t> position(k);
  for (std::size_t p = 0; p < k; ++p) position[group_at[p]] = p;

  // Significant pairs as positions (i < j), processed in lexicographic order.
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  for (const auto& [a, b] : significant_pairs) {
    if (a >= k || b >= k || a == b) {
      throw Error(
          fmt::format("letter display: pair ({}, {}) is not a pair of distinct groups "
                      "among {}",
                      a, b, k));
    }
    pairs.emplace_back(std::min(position[a], position[b]), std::max(position[a], position[b]));
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());

  std::vector<Column> columns = {Column(k, true)};
  for (const auto& [i, j] : pairs) {
    const std::size_t count = columns.size();
    for (std::size_t c = 0; c < count; ++c) {
      if (!(columns[c][i] && columns[c][j])) continue;
      Column copy = columns[c];
      copy[i] = false;        // the copy keeps j
      columns[c][j] = false;  // the original keeps i
      columns.push_back(std::move(copy));
    }
    Absorb(columns);
  }
  // Order by first member, then by the rest of the membership (earlier members first).
  std::sort(columns.begin(), columns.end(), [](const Column& a, const Column& b) {
    for (std::size_t p = 0; p < a.size(); ++p) {
      if (a[p] != b[p]) return static_cast<bool>(a[p]);
    }
    return false;
  });
  std::vector<std::string> letters(k);
  for (std::size_t c = 0; c < columns.size(); ++c) {
    const std::string name = LetterName(c);
    for (std::size_t p = 0; p < k; ++p) {
      if (columns[c][p]) letters[group_at[p]] += name;
    }
  }
  return letters;
}

std::vector<std::string> CompactLetterDisplay(const TukeyResult& tukey, LetterOrder order) {
  std::vector<std::pair<std::size_t, std::size_t>> significant;
  for (const TukeyPair& pair : tukey.pairs) {
    if (pair.significant) significant.emplace_back(pair.a, pair.b);
  }
  return CompactLetterDisplay(tukey.means, significant, order);
}

}  // namespace dynid::stats
