// A sweep's results table (DIR/results.csv): one row per run and evaluation set, every axis
// value as written, seeds, metrics per output and their means, epochs and timings. Rows are
// appended under a lock as runs finish (several processes, local or on Slurm nodes, append to
// one file), and the table can always be rebuilt from the run folders' rows.csv files.
#ifndef DYNID_SWEEP_RESULTS_H_
#define DYNID_SWEEP_RESULTS_H_

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace dynid::sweep {

// Column names and rows of text fields.
struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;

  // The index of `column` in header, or -1.
  int Find(const std::string& column) const;
};

// One row as (column, value) pairs in column order.
using Row = std::vector<std::pair<std::string, std::string>>;

// A table from rows whose columns may differ: the header is the union in order of first
// appearance; missing fields are empty.
Table TableOfRows(const std::vector<Row>& rows);

// `b`'s rows after `a`'s, over the union of both headers.
Table Concatenate(const Table& a, const Table& b);

// CSV text (RFC 4180 quoting where a field needs it), header first, '\n' line ends.
std::string FormatCsv(const Table& table);
// Parses CSV text; `source` names it in errors. A last line without its line end (a write cut
// short) is dropped when `drop_torn_last_line` is set, an error otherwise.
Table ParseCsv(const std::string& text, const std::string& source, bool drop_torn_last_line);
Table ReadCsvFile(const std::filesystem::path& path, bool drop_torn_last_line);

// Appends `rows` to the CSV at `path` under an exclusive lock on `path`.lock: one write(2) of
// whole lines, then fsync. A torn last line left by a crash is cut first. When `rows` bring
// columns the file lacks, the file is rewritten atomically over the union of the columns.
void AppendRows(const std::filesystem::path& path, const Table& rows);

// Replaces the CSV at `path` atomically (under the same lock as AppendRows).
void ReplaceTable(const std::filesystem::path& path, const Table& table);

}  // namespace dynid::sweep

#endif  // DYNID_SWEEP_RESULTS_H_
