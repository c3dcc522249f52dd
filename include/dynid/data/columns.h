// Column selection by name, glob or index, and a compact display of column names.
#ifndef DYNID_DATA_COLUMNS_H_
#define DYNID_DATA_COLUMNS_H_

#include <Eigen/Core>

#include <string>
#include <string_view>
#include <vector>

#include "dynid/data/trajectory.h"

namespace dynid::data {

// True if `name` matches `pattern`, where '*' matches any run of characters (also empty)
// and '?' exactly one character; every other character matches itself (case-sensitive).
bool GlobMatch(std::string_view pattern, std::string_view name);

// Resolves column selectors against `columns` (the names of a file's columns), in selector
// order. A selector is
//   - a non-negative integer "N": the column at 0-based index N;
//   - a pattern containing '*' or '?': every matching column, in file order;
//   - otherwise an exact column name.
// Throws dynid::Error "<source>: ..." when a name or index does not exist, a pattern matches
// nothing, or a column is selected twice. An empty `selectors` selects every column.
std::vector<Eigen::Index> SelectColumns(const std::vector<std::string>& columns,
                                        const std::vector<std::string>& selectors,
                                        std::string_view source);

// The trajectory restricted to the selected columns (in selector order). Throws as above,
// naming trajectory.source.
Trajectory SelectColumns(const Trajectory& trajectory, const std::vector<std::string>& selectors);

// Names joined compactly: runs of consecutive names that share the text up to their last
// '_' are written "prefix_{a,b,c}", e.g. "ang_left_{s0,s1,e0} vel_left_{s0,s1,e0}".
std::string CompactColumnNames(const std::vector<std::string>& columns);

// Up to `max_names` names joined by ", ", then "... (N in all)": for error messages that show
// what there is.
std::string NameListForMessage(const std::vector<std::string>& names, std::size_t max_names = 12);

// A joint's column under a pattern in which "{joint}" stands for the joint name:
// ("ang_{joint}", "left_s0") gives "ang_left_s0". Every occurrence is replaced. Throws
// dynid::Error when the pattern has no "{joint}" (every joint would read the same column).
std::string JointColumnName(std::string_view pattern, std::string_view joint);

// The columns JointColumnName(pattern, joint) of every joint, samples in rows (rows × joints).
// Throws dynid::Error naming trajectory.source and the column when one is missing.
Eigen::MatrixXd JointColumns(const Trajectory& trajectory, std::string_view pattern,
                             const std::vector<std::string>& joints);

}  // namespace dynid::data

#endif  // DYNID_DATA_COLUMNS_H_
