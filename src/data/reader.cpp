#include "dynid/data/reader.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <filesystem>
#include <thread>

#include "dynid/core/enum_names.h"
#include "dynid/core/error.h"
#include "dynid/data/columns.h"
#include "dynid/data/hdf5_io.h"
#include "dynid/data/sampling.h"
#include "dynid/data/text_io.h"

namespace dynid::data {
namespace fs = std::filesystem;

std::string DelimiterToString(Delimiter d) {
  switch (d) {
    case Delimiter::kWhitespace:
      return "whitespace";
    case Delimiter::kComma:
      return "comma";
    default:
      return "auto";
  }
}
Delimiter StringToDelimiter(std::string_view s) {
  Delimiter d = Delimiter::kAuto;
  if (FromName(s, kAllDelimiters, DelimiterToString, &d)) {
    return d;
  }
  throw Error(fmt::format("unknown delimiter '{}' (expected auto, whitespace or comma)", s));
}
std::string HeaderModeToString(HeaderMode h) {
  switch (h) {
    case HeaderMode::kYes:
      return "yes";
    case HeaderMode::kNo:
      return "no";
    default:
      return "auto";
  }
}
HeaderMode StringToHeaderMode(std::string_view s) {
  HeaderMode h = HeaderMode::kAuto;
  if (FromName(s, kAllHeaderModes, HeaderModeToString, &h)) {
    return h;
  }
  throw Error(fmt::format("unknown header mode '{}' (expected auto, yes or no)", s));
}
std::string OnBadRowToString(OnBadRow p) { return p == OnBadRow::kSkip ? "skip" : "error"; }
bool TryStringToOnBadRow(std::string_view s, OnBadRow* out) {
  return FromName(s, kAllOnBadRows, OnBadRowToString, out);
}
OnBadRow StringToOnBadRow(std::string_view s) {
  OnBadRow p = OnBadRow::kError;
  if (TryStringToOnBadRow(s, &p)) return p;
  throw Error(fmt::format("unknown bad-row policy '{}' (expected error or skip)", s));
}
std::string FileFormatToString(FileFormat f) { return f == FileFormat::kHdf5 ? "hdf5" : "text"; }
FileFormat StringToFileFormat(std::string_view s) {
  FileFormat f = FileFormat::kText;
  if (FromName(s, {FileFormat::kText, FileFormat::kHdf5}, FileFormatToString, &f)) return f;
  throw Error(fmt::format("unknown file format '{}' (expected text or hdf5)", s));
}
std::string DtSourceToString(DtSource s) {
  switch (s) {
    case DtSource::kGiven:
      return "given";
    case DtSource::kFile:
      return "file";
    case DtSource::kTimeColumn:
      return "time-column";
    case DtSource::kPositionVelocity:
      return "position-velocity";
    default:
      return "unknown";
  }
}

bool ReadOptions::IsValid(std::string* error) const {
  auto fail = [error](std::string m) {
    if (error != nullptr) *error = std::move(m);
    return false;
  };
  if (!(std::isfinite(dt) && dt >= 0.0)) return fail(fmt::format("dt must be >= 0, got {}", dt));
  if (!(dt_min_velocity_fraction > 0.0 && dt_min_velocity_fraction < 1.0)) {
    return fail(fmt::format("dt_min_velocity_fraction must be in (0, 1), got {}",
                            dt_min_velocity_fraction));
  }
  for (const auto& [p, v] : dt_pairs) {
    if (std::count(p.begin(), p.end(), '*') != 1 || std::count(v.begin(), v.end(), '*') != 1) {
      return fail(fmt::format("dt pair '{}','{}': each glob needs exactly one '*'", p, v));
    }
  }
  if (threads < 0) return fail(fmt::format("threads must be >= 0, got {}", threads));
  return true;
}

std::string ReadSummary::Report() const {
  std::string out;
  for (const TrajectorySummary& t : trajectories) {
    out += fmt::format("{}: {} rows, {} columns, dt {:.6g} s ({})", t.source, t.rows,
                       t.file_columns, t.dt, t.dt_method);
    if (!t.dropped.empty()) out += fmt::format(", {} rows dropped", t.dropped.size());
    out += '\n';
    for (const DroppedRow& d : t.dropped) out += fmt::format("  dropped: {}\n", d.message);
  }
  out += fmt::format("{} trajectories, {} rows, {} dropped, {:.3f} s\n", trajectories.size(), rows,
                     dropped_rows, seconds);
  return out;
}

namespace {

bool IsHdf5Name(const fs::path& p) {
  const std::string e = p.extension().string();
  return e == ".h5" || e == ".hdf5";
}
bool IsDataName(const fs::path& p) {
  const std::string e = p.extension().string();
  return e == ".csv" || e == ".txt" || IsHdf5Name(p);
}

}  // namespace

std::vector<std::string> ListDataFiles(const std::string& path) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw Error(fmt::format("{}: no such file or directory", path));
  if (!fs::is_directory(st)) return {path};
  std::vector<std::string> files;
  for (const fs::directory_entry& e : fs::directory_iterator(path)) {
    if (e.is_regular_file() && IsDataName(e.path())) files.push_back(e.path().string());
  }
  if (files.empty()) {
    throw Error(fmt::format("{}: directory holds no *.csv, *.txt, *.h5 or *.hdf5 file", path));
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::vector<Trajectory> ReadFile(const std::string& path, const ReadOptions& options,
                                 std::vector<TrajectorySummary>* summaries) {
  if (IsHdf5Name(path)) return ReadHdf5File(path, options, summaries);
  TrajectorySummary s;
  std::vector<Trajectory> out;
  out.push_back(ReadTextFile(path, options, &s));
  if (summaries != nullptr) summaries->push_back(std::move(s));
  return out;
}

namespace {

std::vector<std::string> ExpandPaths(const std::vector<std::string>& paths) {
  std::vector<std::string> files;
  for (const std::string& p : paths) {
    std::vector<std::string> f = ListDataFiles(p);
    files.insert(files.end(), f.begin(), f.end());
  }
  return files;
}

struct FileResult {
  std::vector<Trajectory> trajectories;
  std::vector<TrajectorySummary> summaries;
  std::exception_ptr error;
};

// Parses files in parallel; results and errors are kept per file and used in file order, so
// the outcome (and the first error reported) does not depend on the thread schedule.
std::vector<FileResult> ReadFilesInParallel(const std::vector<std::string>& files,
                                            const ReadOptions& options) {
  std::vector<FileResult> results(files.size());
  unsigned n_threads = options.threads > 0 ? static_cast<unsigned>(options.threads)
                                           : std::max(1u, std::thread::hardware_concurrency());
  n_threads = std::min<unsigned>(n_threads, static_cast<unsigned>(files.size()));
  std::atomic<std::size_t> next{0};
  auto work = [&]() {
    for (std::size_t i = next++; i < files.size(); i = next++) {
      try {
        results[i].trajectories = ReadFile(files[i], options, &results[i].summaries);
      } catch (...) {
        results[i].error = std::current_exception();
      }
    }
  };
  if (n_threads <= 1) {
    work();
  } else {
    std::vector<std::thread> pool;
    for (unsigned k = 0; k < n_threads; ++k) pool.emplace_back(work);
    for (std::thread& t : pool) t.join();
  }
  for (const FileResult& r : results) {
    if (r.error) std::rethrow_exception(r.error);
  }
  return results;
}

// The position/velocity estimates of the files that have no other source of dt.
struct DtPool {
  std::vector<double> ratios;
  std::vector<std::size_t> members;  // trajectory indices
  std::size_t pairs = 0;
  double file_min = 0.0, file_max = 0.0;
};

// dt from central dq/qd ratios of the position/velocity column pairs; false if there are none.
bool EstimateDtFromPairs(const ReadOptions& options, std::size_t i, Trajectory* trajectory,
                         TrajectorySummary* summary, DtPool* pool) {
  Trajectory& t = *trajectory;
  TrajectorySummary& ts = *summary;
  const auto pairs = FindPositionVelocityPairs(t.columns, options.dt_pairs);
  std::vector<double> ratios;
  for (const auto& [qc, vc] : pairs) {
    AppendDtRatios(t.values.col(qc), t.values.col(vc), options.dt_min_velocity_fraction, &ratios);
  }
  if (ratios.empty()) {
    ts.dt_method = "unknown (no time column, no position/velocity pairs)";
    return false;
  }
  pool->ratios.insert(pool->ratios.end(), ratios.begin(), ratios.end());
  pool->members.push_back(i);
  pool->pairs += pairs.size();
  const std::size_t n_ratios = ratios.size();
  t.dt = MedianInPlace(&ratios);
  ts.dt_file_estimate = t.dt;
  ts.dt_source = DtSource::kPositionVelocity;
  ts.dt_method =
      fmt::format("median of central dq/qd over {} samples of {} column pairs ({}/{}...)", n_ratios,
                  pairs.size(), t.columns[pairs[0].first], t.columns[pairs[0].second]);
  if (pool->members.size() == 1) pool->file_min = pool->file_max = t.dt;
  pool->file_min = std::min(pool->file_min, t.dt);
  pool->file_max = std::max(pool->file_max, t.dt);
  return true;
}

// The sampling period of trajectory i (on all columns, before selection): given, from a time
// column, from the file, or estimated from position/velocity pairs.
void EstimateSamplingPeriod(const ReadOptions& options, std::size_t i, Trajectory* trajectory,
                            TrajectorySummary* summary, DtPool* pool) {
  Trajectory& t = *trajectory;
  TrajectorySummary& ts = *summary;
  std::string time_column = options.time_column;
  if (time_column.empty() && options.dt <= 0.0 && t.dt <= 0.0) {
    if (t.FindColumn("time") >= 0)
      time_column = "time";
    else if (t.FindColumn("t") >= 0)
      time_column = "t";
  }
  if (options.dt > 0.0) {
    t.dt = options.dt;
    ts.dt_source = DtSource::kGiven;
    ts.dt_method = "given";
  } else if (!options.time_column.empty() || (t.dt <= 0.0 && !time_column.empty())) {
    t.dt = EstimateDtFromTime(t, time_column);
    ts.dt_file_estimate = t.dt;
    ts.dt_source = DtSource::kTimeColumn;
    ts.dt_method = fmt::format("median step of time column '{}'", time_column);
  } else if (t.dt > 0.0) {
    ts.dt_source = DtSource::kFile;
    ts.dt_method = "HDF5 attribute 'dt'";
  } else if (!EstimateDtFromPairs(options, i, &t, &ts, pool)) {
    return;
  }
  ts.dt = t.dt;
}

// One dt for all pooled files: the median of all their ratios.
void PoolDt(const ReadOptions& options, DtPool* pool, Dataset* dataset, ReadSummary* s) {
  if (!options.dt_pooled || pool->members.size() <= 1) return;
  const std::size_t n = pool->ratios.size();
  const double dt = MedianInPlace(&pool->ratios);
  for (std::size_t i : pool->members) {
    dataset->trajectories[i].dt = dt;
    s->trajectories[i].dt = dt;
    s->trajectories[i].dt_method = fmt::format(
        "median of central dq/qd pooled over {} files ({} samples, {} column pairs); this "
        "file alone: {:.6g} s; per-file range {:.6g}..{:.6g} s",
        pool->members.size(), n, pool->pairs, s->trajectories[i].dt_file_estimate, pool->file_min,
        pool->file_max);
  }
}

// Column selection and alignment check; counts the rows.
void SelectAndAlignColumns(const ReadOptions& options, Dataset* dataset, ReadSummary* s) {
  for (std::size_t i = 0; i < dataset->trajectories.size(); ++i) {
    Trajectory& t = dataset->trajectories[i];
    if (!options.columns.empty()) t = SelectColumns(t, options.columns);
    const Trajectory& first = dataset->trajectories[0];
    if (options.require_same_columns && i > 0 && t.columns != first.columns) {
      const std::vector<std::string>& c0 = first.columns;
      std::size_t j = 0;
      while (j < t.columns.size() && j < c0.size() && t.columns[j] == c0[j]) ++j;
      throw Error(fmt::format(
          "{}: columns differ from {} ({} vs {} columns; first difference at column {}: '{}' vs "
          "'{}')",
          t.source, first.source, t.columns.size(), c0.size(), j + 1,
          j < t.columns.size() ? t.columns[j] : "", j < c0.size() ? c0[j] : ""));
    }
    s->rows += t.rows();
    s->dropped_rows += static_cast<Eigen::Index>(s->trajectories[i].dropped.size());
  }
}

}  // namespace

Dataset ReadDataset(const std::vector<std::string>& paths, const ReadOptions& options,
                    ReadSummary* summary) {
  const auto start = std::chrono::steady_clock::now();
  std::string error;
  if (!options.IsValid(&error)) throw Error("read options: " + error);
  if (paths.empty()) throw Error("no input files given");
  const std::vector<std::string> files = ExpandPaths(paths);
  std::vector<FileResult> results = ReadFilesInParallel(files, options);

  Dataset dataset;
  ReadSummary local;
  ReadSummary& s = summary != nullptr ? *summary : local;
  s = ReadSummary();
  s.files = files;
  for (FileResult& r : results) {
    for (std::size_t k = 0; k < r.trajectories.size(); ++k) {
      dataset.trajectories.push_back(std::move(r.trajectories[k]));
      s.trajectories.push_back(std::move(r.summaries[k]));
    }
  }
  DtPool pool;
  for (std::size_t i = 0; i < dataset.trajectories.size(); ++i) {
    EstimateSamplingPeriod(options, i, &dataset.trajectories[i], &s.trajectories[i], &pool);
  }
  PoolDt(options, &pool, &dataset, &s);
  SelectAndAlignColumns(options, &dataset, &s);
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return dataset;
}

}  // namespace dynid::data
