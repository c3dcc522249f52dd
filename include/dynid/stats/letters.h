// Compact letter display of pairwise comparisons: groups that share a letter are not
// significantly different (Piepho 2004, "An algorithm for a letter-based representation of
// all-pairwise comparisons", J. Comput. Graph. Stat. 13(2); the insert–absorb method of R's
// multcompView).
#ifndef DYNID_STATS_LETTERS_H_
#define DYNID_STATS_LETTERS_H_

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "dynid/stats/tukey.h"

namespace dynid::stats {

// The order of the groups in which the algorithm runs; letter columns are named a, b, c, …
// in the order of their first member in it.
enum class LetterOrder {
  kDecreasingMean,  // groups sorted by decreasing mean (ties: input order): 'a' marks the highest
  kGroupOrder,      // the groups' input order (multcompLetters on the factor levels)
};
inline constexpr LetterOrder kAllLetterOrders[] = {LetterOrder::kDecreasingMean,
                                                   LetterOrder::kGroupOrder};

const char* LetterOrderToString(LetterOrder order);
// "mean" or "given"; throws dynid::Error otherwise.
LetterOrder StringToLetterOrder(const std::string& name);

// Letters per group (in input order) for k = means.size() groups, given the pairs (i, j) of
// group indices that differ significantly. Insert–absorb: start with one column holding every
// group; for each significant pair (i, j), in the chosen order, and each column holding both,
// duplicate the column, drop i from the copy and j from the original; after each insertion
// delete every column whose set is a subset of another. Columns are then sorted by their first
// member and named a–z, then A–Z. Throws dynid::Error for an out-of-range pair or more than 52
// columns.
std::vector<std::string> CompactLetterDisplay(
    const std::vector<double>& means,
    const std::vector<std::pair<std::size_t, std::size_t>>& significant_pairs,
    LetterOrder order = LetterOrder::kDecreasingMean);

// Letters from a Tukey result (its significant pairs and group means).
std::vector<std::string> CompactLetterDisplay(const TukeyResult& tukey,
                                              LetterOrder order = LetterOrder::kDecreasingMean);

}  // namespace dynid::stats

#endif  // DYNID_STATS_LETTERS_H_
