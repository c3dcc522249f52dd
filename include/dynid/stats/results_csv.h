// A small reader for results tables: plain CSV with a header line, one row per run, a group
// column (text or numbers: model, configuration, …) and numeric metric columns. Self-contained
// (the data module's readers are for trajectories).
#ifndef DYNID_STATS_RESULTS_CSV_H_
#define DYNID_STATS_RESULTS_CSV_H_

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "dynid/stats/group.h"

namespace dynid::stats {

struct GroupedColumnOptions {
  std::size_t min_groups = 1;            // fewer distinct groups → error
  std::size_t min_values_per_group = 2;  // a group with fewer values → error
  // Only rows whose column has this text (`--where eval=validation`); every filter must hold.
  std::vector<std::pair<std::string, std::string>> where;
  // Columns whose selected rows must agree (a sweep's `eval`: mixing evaluation sets would
  // compare unlike numbers); the error lists the values and how to pick one.
  std::vector<std::string> single_valued;
  // When the table has this column, rows whose value is not "ok" (failed runs) are skipped and
  // counted in *skipped_rows ("" = keep every row).
  std::string status_column;
  std::size_t* skipped_rows = nullptr;
};

// Splits one CSV line into fields: comma-separated, surrounding spaces trimmed, fields may be
// double-quoted ("a, b" and "say ""x""" as in RFC 4180; no line breaks inside quotes). Throws
// dynid::Error naming `where` (file:line) for an unterminated quote.
std::vector<std::string> SplitCsvLine(const std::string& line, const std::string& where);

// Reads `metric_column` of the CSV file at `path`, grouped by the text of `group_column`;
// groups in the order of their first row. Blank lines are skipped; a trailing '\r' is dropped.
// Throws dynid::Error with one line for: a file that cannot be opened, an empty file, an
// unknown column (naming the available ones), a row with the wrong number of fields, a metric
// value that is not a finite number (file:line), and the options' group limits.
std::vector<Group> ReadGroupedColumn(const std::string& path, const std::string& group_column,
                                     const std::string& metric_column,
                                     const GroupedColumnOptions& options = {});

}  // namespace dynid::stats

#endif  // DYNID_STATS_RESULTS_CSV_H_
