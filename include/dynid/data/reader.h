// Reading recordings into a Dataset: delimited text and HDF5 files, or folders of them.
//
//   dynid::data::ReadOptions options;              // defaults: auto delimiter and header
//   options.columns = {"ang_left_*", "vel_left_*"};  // names, globs or 0-based indices
//   dynid::data::ReadSummary summary;
//   Dataset d = dynid::data::ReadDataset({"/data/baxter/train"}, options, &summary);
//   fmt::print("{}", summary.Report());
//
// Errors (dynid::Error) have the form "path:line:column: message" where `line` is the 1-based
// line of the text file (header included) and `column` the 1-based field number; parts that
// do not apply are left out ("path:line: message", "path: message"). HDF5 errors use the
// object path in place of the line: "file.h5:/group/values:row:column: message".
// Layout of the HDF5 files and the exact rules: docs/data.md.
#ifndef DYNID_DATA_READER_H_
#define DYNID_DATA_READER_H_

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "dynid/data/trajectory.h"

namespace dynid::data {

enum class Delimiter { kAuto, kWhitespace, kComma };
inline constexpr Delimiter kAllDelimiters[] = {Delimiter::kAuto, Delimiter::kWhitespace,
                                               Delimiter::kComma};
enum class HeaderMode { kAuto, kYes, kNo };
inline constexpr HeaderMode kAllHeaderModes[] = {HeaderMode::kAuto, HeaderMode::kYes,
                                                 HeaderMode::kNo};
enum class OnBadRow { kError, kSkip };
inline constexpr OnBadRow kAllOnBadRows[] = {OnBadRow::kError, OnBadRow::kSkip};
// The kind of file a trajectory was read from (TrajectorySummary::format).
enum class FileFormat { kText, kHdf5 };
// Where the sampling period of a trajectory comes from (see ReadOptions::dt).
enum class DtSource { kUnknown, kGiven, kFile, kTimeColumn, kPositionVelocity };

std::string DelimiterToString(Delimiter d);
Delimiter StringToDelimiter(std::string_view s);  // "auto", "whitespace", "comma"; throws
std::string HeaderModeToString(HeaderMode h);
HeaderMode StringToHeaderMode(std::string_view s);  // "auto", "yes", "no"; throws
std::string OnBadRowToString(OnBadRow p);
OnBadRow StringToOnBadRow(std::string_view s);  // "error", "skip"; throws
// The same without throwing: false (leaving *out alone) for an unknown spelling, for callers
// that report it with their own file:line:column.
bool TryStringToOnBadRow(std::string_view s, OnBadRow* out);
std::string FileFormatToString(FileFormat f);
FileFormat StringToFileFormat(std::string_view s);  // "text", "hdf5"; throws
std::string DtSourceToString(DtSource s);

struct ReadOptions {
  // Text files: kAuto takes comma if the first non-blank line holds a ',', else whitespace
  // (spaces and tabs, any run of them).
  Delimiter delimiter = Delimiter::kAuto;
  // kAuto: the first non-blank line is a header if any of its fields is not a number.
  // Without a header the columns are called col0, col1, ...
  HeaderMode header = HeaderMode::kAuto;
  // A row with a wrong field count, a non-numeric token or a NaN/Inf value is an error
  // (kError) or is dropped and listed in the summary (kSkip).
  OnBadRow on_bad_row = OnBadRow::kError;
  // Columns to keep, in this order (see SelectColumns in columns.h); empty keeps all.
  std::vector<std::string> columns;

  // Sampling period, chosen in this order:
  //  1. dt > 0: given;
  //  2. time_column non-empty: median step of that column (it must increase strictly);
  //  3. an HDF5 "dt" attribute;
  //  4. a column named "time" or "t": as 2;
  //  5. position/velocity column pairs (dt_pairs, tried in order, first that matches wins):
  //     the median of (q[k+1] - q[k-1]) / (2 qd[k]) over the samples where
  //     |qd[k]| >= dt_min_velocity_fraction * max_k |qd[k]| of that column;
  //  6. otherwise dt = 0 (unknown).
  // The estimates are computed on all columns of a file, before column selection.
  double dt = 0.0;
  std::string time_column;
  // Pairs of globs {position, velocity}: a position column P matching the first glob pairs
  // with the velocity column whose name is the second glob with '*' replaced by the text
  // the '*' matched in P (each glob has exactly one '*').
  std::vector<std::pair<std::string, std::string>> dt_pairs = {
      {"ang_*", "vel_*"}, {"q_*", "qd_*"}, {"pos_*", "vel_*"}, {"position_*", "velocity_*"}};
  double dt_min_velocity_fraction = 0.1;
  // true: one estimate (method 5) for the whole dataset, the median pooled over all files,
  // since the files of one dataset come from one recording system; every trajectory gets it.
  // false: each file keeps its own estimate. Per-file estimates are reported either way.
  bool dt_pooled = true;

  // All trajectories must have the same columns after selection (names and order).
  bool require_same_columns = true;
  // Threads parsing text files in parallel; 0 = std::thread::hardware_concurrency().
  int threads = 0;

  bool IsValid(std::string* error) const;
};

struct DroppedRow {
  std::int64_t line = 0;  // 1-based line in the text file (row for HDF5)
  std::string message;    // the error that row would have raised
};

// What was read for one trajectory.
struct TrajectorySummary {
  std::string source;  // file path (HDF5: "file.h5:/group")
  std::string name;    // trajectory name
  FileFormat format = FileFormat::kText;
  Delimiter delimiter = Delimiter::kAuto;  // text: kWhitespace or kComma; HDF5: kAuto
  bool header = false;                     // text: the first line was a header
  Eigen::Index file_columns = 0;           // columns in the file, before selection
  Eigen::Index rows = 0;                   // rows kept
  std::vector<DroppedRow> dropped;
  double dt = 0.0;  // the period the trajectory got
  DtSource dt_source = DtSource::kUnknown;
  std::string dt_method;          // how it was obtained, in words
  double dt_file_estimate = 0.0;  // this file's own estimate (0 if none)
};

struct ReadSummary {
  std::vector<TrajectorySummary> trajectories;  // in dataset order
  std::vector<std::string> files;               // files read, in order
  Eigen::Index rows = 0;                        // total rows kept
  Eigen::Index dropped_rows = 0;                // total rows dropped (kSkip)
  double seconds = 0.0;                         // wall time of ReadDataset
  // One line per trajectory plus dropped lines, e.g. for the CLI and logs.
  std::string Report() const;
};

// Files a path stands for: the file itself, or the *.csv, *.txt, *.h5 and *.hdf5 files of a
// folder (not recursive), sorted by name. Throws if the path does not exist or a folder has
// no such file.
std::vector<std::string> ListDataFiles(const std::string& path);

// Reads every file of every path (see ListDataFiles) in order: one trajectory per text file,
// one per HDF5 group. Throws dynid::Error on bad input (see the top of this header).
// `summary` may be null.
Dataset ReadDataset(const std::vector<std::string>& paths, const ReadOptions& options,
                    ReadSummary* summary);

// Reads one file (text or HDF5, by extension: .h5/.hdf5 is HDF5) without column selection
// nor dt estimation. Appends one TrajectorySummary per trajectory to `summaries` (may be null).
std::vector<Trajectory> ReadFile(const std::string& path, const ReadOptions& options,
                                 std::vector<TrajectorySummary>* summaries);

}  // namespace dynid::data

#endif  // DYNID_DATA_READER_H_
