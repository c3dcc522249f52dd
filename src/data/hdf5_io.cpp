#include "dynid/data/hdf5_io.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <mutex>
#include <set>
#include <unordered_map>

#include "dynid/core/error.h"
#include "dynid/io/atomic_file.h"
#include "dynid/io/h5_file.h"

// On io::H5Reader / io::H5Writer: their checks (types, shapes and sizes validated before any
// read, variable-length strings decoded with bounds, checksums written and verified, writes
// that fail cleanly on a full disk) apply to data files as to model files.
namespace dynid::data {
namespace {

using io::H5Reader;

// The Debian HDF5 build is not thread-safe: every call into it goes through this lock.
std::mutex& Hdf5Mutex() {
  static std::mutex mutex;
  return mutex;
}

// Layout A: one 2-D dataset "values" with the column names as its (or the group's) attribute.
Eigen::MatrixXd ReadValuesDataset(const H5Reader& r, const std::string& group,
                                  const std::string& prefix, const std::string& where,
                                  std::vector<std::string>* columns) {
  const std::string ds = prefix + "values";
  const std::vector<std::int64_t> dims = r.NumericShape(ds);
  if (dims.size() != 2) {
    throw Error(
        fmt::format("{}/values: expected a 2-D dataset, found {} dimensions", where, dims.size()));
  }
  if (r.HasAttribute(ds, "columns")) {
    *columns = r.StringsAttribute(ds, "columns");
  } else if (r.HasAttribute(group, "columns")) {
    *columns = r.StringsAttribute(group, "columns");
  } else {
    throw Error(fmt::format("{}/values: missing attribute 'columns' (the column names)", where));
  }
  if (static_cast<std::int64_t>(columns->size()) != dims[1]) {
    throw Error(fmt::format("{}/values: attribute 'columns' has {} names, the dataset {} columns",
                            where, columns->size(), dims[1]));
  }
  return r.ReadMatrix(ds);
}

// Layout B: one 1-D dataset per column, in the order of the group's "columns" attribute if it
// has one.
Eigen::MatrixXd ReadColumnDatasets(const H5Reader& r, const std::string& group,
                                   const std::string& prefix, const std::string& where,
                                   std::vector<std::string>* columns) {
  Eigen::MatrixXd values;
  std::vector<std::string> names;
  for (const std::string& child : r.Children(group)) {
    if (r.KindOf(prefix + child) == H5Reader::Kind::kDataset) names.push_back(child);
  }
  if (r.HasAttribute(group, "columns")) {
    std::vector<std::string> order = r.StringsAttribute(group, "columns");
    for (const std::string& c : order) {
      if (std::find(names.begin(), names.end(), c) == names.end()) {
        throw Error(
            fmt::format("{}: attribute 'columns' names '{}', which is not a dataset of "
                        "the group",
                        where, c));
      }
    }
    names = order;
  }
  if (names.empty()) throw Error(fmt::format("{}: no datasets", where));
  std::int64_t rows = 0;
  for (std::size_t j = 0; j < names.size(); ++j) {
    const std::vector<std::int64_t> dims = r.NumericShape(prefix + names[j]);
    if (dims.size() != 1) {
      throw Error(fmt::format("{}/{}: expected a 1-D dataset (one column), found {} dimensions",
                              where, names[j], dims.size()));
    }
    if (j == 0) {
      rows = dims[0];
    } else if (dims[0] != rows) {
      throw Error(fmt::format("{}/{}: {} rows, expected {} (as '{}')", where, names[j], dims[0],
                              rows, names[0]));
    }
    Eigen::VectorXd column = r.ReadVector(prefix + names[j], rows);
    if (j == 0) values.resize(rows, static_cast<Eigen::Index>(names.size()));
    values.col(static_cast<Eigen::Index>(j)) = column;
  }
  *columns = names;
  return values;
}

void CheckColumnNames(const std::vector<std::string>& columns, const std::string& where) {
  std::unordered_map<std::string, std::size_t> seen;
  for (std::size_t j = 0; j < columns.size(); ++j) {
    if (columns[j].empty())
      throw Error(fmt::format("{}: column {} has an empty name", where, j + 1));
    auto [it, inserted] = seen.emplace(columns[j], j);
    if (!inserted) {
      throw Error(fmt::format("{}: duplicate column name '{}' (columns {} and {})", where,
                              columns[j], it->second + 1, j + 1));
    }
  }
}

// The rows without a non-finite value; the others are bad rows, as in text files.
Eigen::MatrixXd DropBadRows(Eigen::MatrixXd values, const std::vector<std::string>& columns,
                            const std::string& where, const ReadOptions& options,
                            TrajectorySummary* s) {
  Eigen::MatrixXd out;
  std::vector<Eigen::Index> keep;
  keep.reserve(static_cast<std::size_t>(values.rows()));
  for (Eigen::Index i = 0; i < values.rows(); ++i) {
    Eigen::Index bad = -1;
    for (Eigen::Index j = 0; j < values.cols(); ++j) {
      if (!std::isfinite(values(i, j))) {
        bad = j;
        break;
      }
    }
    if (bad < 0) {
      keep.push_back(i);
      continue;
    }
    std::string message = fmt::format("{}:{}:{}: non-finite value {} (column '{}')", where, i + 1,
                                      bad + 1, values(i, bad), columns[bad]);
    if (options.on_bad_row == OnBadRow::kError) throw Error(message);
    s->dropped.push_back({i + 1, std::move(message)});
  }
  if (keep.empty()) {
    if (s->dropped.empty()) throw Error(fmt::format("{}: no data rows", where));
    throw Error(fmt::format("{}: no valid data rows ({} dropped, first: {})", where,
                            s->dropped.size(), s->dropped.front().message));
  }
  if (static_cast<Eigen::Index>(keep.size()) == values.rows()) {
    out = std::move(values);
  } else {
    out.resize(static_cast<Eigen::Index>(keep.size()), values.cols());
    for (std::size_t i = 0; i < keep.size(); ++i)
      out.row(static_cast<Eigen::Index>(i)) = values.row(keep[i]);
  }
  return out;
}

// Reads one group (or the root) into a trajectory; `where` = "file.h5:/group", `group` the
// object path inside the file.
Trajectory ReadGroup(const H5Reader& r, const std::string& group, const std::string& where,
                     const std::string& name, const ReadOptions& options, TrajectorySummary* s) {
  Trajectory t;
  t.name = name;
  t.source = where;
  s->source = where;
  s->name = name;
  s->format = FileFormat::kHdf5;
  const std::string prefix = group == "/" ? "/" : group + "/";
  if (r.HasAttribute(group, "dt")) {
    const double dt = r.DoubleAttribute(group, "dt");
    if (!(std::isfinite(dt) && dt >= 0.0)) {
      throw Error(fmt::format("{}: attribute 'dt' must be a finite non-negative number, got {}",
                              where, dt));
    }
    t.dt = dt;
  }
  Eigen::MatrixXd values = r.KindOf(prefix + "values") == H5Reader::Kind::kDataset
                               ? ReadValuesDataset(r, group, prefix, where, &t.columns)
                               : ReadColumnDatasets(r, group, prefix, where, &t.columns);
  CheckColumnNames(t.columns, where);
  s->file_columns = static_cast<Eigen::Index>(t.columns.size());
  t.values = DropBadRows(std::move(values), t.columns, where, options, s);
  s->rows = t.values.rows();
  return t;
}

}  // namespace

std::vector<Trajectory> ReadHdf5File(const std::string& path, const ReadOptions& options,
                                     std::vector<TrajectorySummary>* summaries) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw Error(fmt::format("{}: no such file", path));
  if (std::filesystem::file_size(path, ec) == 0) throw Error(fmt::format("{}: empty file", path));
  std::lock_guard<std::mutex> lock(Hdf5Mutex());
  {
    // The old message for files that are not HDF5 at all.
    // Read only: a failed close loses nothing.
    const std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"),
                                                            &std::fclose);
    char magic[8] = {};
    const bool read = f != nullptr && std::fread(magic, 1, 8, f.get()) == 8;
    if (!read || std::memcmp(magic, "\x89HDF\r\n\x1a\n", 8) != 0) {
      throw Error(fmt::format("{}: not an HDF5 file", path));
    }
  }
  const H5Reader r(path);
  std::vector<Trajectory> out;
  std::vector<std::string> groups;
  bool root_datasets = false;
  for (const std::string& child : r.Children("/")) {
    const H5Reader::Kind kind = r.KindOf("/" + child);
    if (kind == H5Reader::Kind::kGroup) groups.push_back(child);
    if (kind == H5Reader::Kind::kDataset) root_datasets = true;
  }
  if (r.HasAttribute("/", "trajectories")) {
    std::vector<std::string> order = r.StringsAttribute("/", "trajectories");
    for (const std::string& g : order) {
      if (std::find(groups.begin(), groups.end(), g) == groups.end()) {
        throw Error(
            fmt::format("{}: attribute 'trajectories' names '{}', which is not a group", path, g));
      }
    }
    groups = order;
  }
  const std::string file_name = std::filesystem::path(path).filename().string();
  if (groups.empty()) {
    if (!root_datasets)
      throw Error(fmt::format("{}: no trajectories (no groups, no datasets)", path));
    TrajectorySummary s;
    out.push_back(ReadGroup(r, "/", path + ":/", file_name, options, &s));
    if (summaries != nullptr) summaries->push_back(std::move(s));
  }
  for (const std::string& g : groups) {
    TrajectorySummary s;
    out.push_back(ReadGroup(r, "/" + g, fmt::format("{}:/{}", path, g), g, options, &s));
    if (summaries != nullptr) summaries->push_back(std::move(s));
  }
  return out;
}

void WriteHdf5File(const std::string& path, const Dataset& dataset) {
  std::set<std::string> names;
  for (const Trajectory& t : dataset.trajectories) {
    if (t.name.empty() || t.name.find('/') != std::string::npos || t.name == ".") {
      throw Error(
          fmt::format("{}: trajectory name '{}' cannot be an HDF5 group name", path, t.name));
    }
    if (!names.insert(t.name).second) {
      throw Error(fmt::format("{}: two trajectories are called '{}'", path, t.name));
    }
    if (static_cast<Eigen::Index>(t.columns.size()) != t.values.cols()) {
      throw Error(fmt::format("{}: trajectory '{}' has {} column names for {} columns", path,
                              t.name, t.columns.size(), t.values.cols()));
    }
  }
  std::lock_guard<std::mutex> lock(Hdf5Mutex());
  // Atomic: a full disk or a crash never leaves a half-written file (nor the temporary).
  io::WriteAtomically(path, [&](const std::filesystem::path& tmp) {
    io::H5Writer w(tmp, path);
    std::vector<std::string> order;
    for (const Trajectory& t : dataset.trajectories) order.push_back(t.name);
    w.SetAttribute("/", "trajectories", order);
    for (const Trajectory& t : dataset.trajectories) {
      const std::string g = "/" + t.name;
      w.CreateGroup(g);
      if (t.dt > 0.0) w.SetAttribute(g, "dt", t.dt);
      w.SetAttribute(g, "source", t.source);
      w.WriteMatrix(g + "/values", t.values);
      w.SetAttribute(g + "/values", "columns", t.columns);
    }
    w.Close();
  });
}

}  // namespace dynid::data
