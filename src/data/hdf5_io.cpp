#include "dynid/data/hdf5_io.h"

#include <H5Cpp.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <set>
#include <unordered_map>

#include "dynid/core/error.h"

namespace dynid::data {
namespace {

// The Debian HDF5 build is not thread-safe: every call into it goes through this lock.
std::mutex& Hdf5Mutex() {
  static std::mutex mutex;
  return mutex;
}

std::vector<std::string> ReadStrings(const H5::Attribute& attr) {
  const H5::DataType type = attr.getDataType();
  if (type.getClass() != H5T_STRING) throw Error("attribute is not a string");
  const H5::StrType str_type = attr.getStrType();
  const H5::DataSpace space = attr.getSpace();
  const auto n = static_cast<std::size_t>(space.getSimpleExtentNpoints());
  std::vector<std::string> out;
  if (str_type.isVariableStr()) {
    std::vector<char*> ptrs(n, nullptr);
    attr.read(str_type, ptrs.data());
    for (char* s : ptrs) out.emplace_back(s == nullptr ? "" : s);
    H5Dvlen_reclaim(str_type.getId(), space.getId(), H5P_DEFAULT, ptrs.data());
  } else {
    const std::size_t len = str_type.getSize();
    std::vector<char> buf(n * len);
    attr.read(str_type, buf.data());
    for (std::size_t i = 0; i < n; ++i) {
      std::string s(buf.data() + i * len, len);
      s.erase(std::find(s.begin(), s.end(), '\0'), s.end());
      while (!s.empty() && s.back() == ' ') s.pop_back();  // H5T_STR_SPACEPAD
      out.push_back(std::move(s));
    }
  }
  return out;
}

void WriteStrings(H5::H5Object& obj, const std::string& name, const std::vector<std::string>& v,
                  bool scalar) {
  const H5::StrType str_type(H5::PredType::C_S1, H5T_VARIABLE);
  const hsize_t dims[1] = {v.size()};
  const H5::DataSpace space = scalar ? H5::DataSpace(H5S_SCALAR) : H5::DataSpace(1, dims);
  H5::Attribute attr = obj.createAttribute(name, str_type, space);
  std::vector<const char*> ptrs;
  for (const std::string& s : v) ptrs.push_back(s.c_str());
  attr.write(str_type, ptrs.data());
}

struct Column {
  std::string name;
  std::vector<double> samples;
};

void CheckNumeric(const H5::DataSet& ds, const std::string& where) {
  const H5T_class_t c = ds.getTypeClass();
  if (c != H5T_FLOAT && c != H5T_INTEGER) {
    throw Error(fmt::format("{}: dataset is not numeric", where));
  }
}

// Reads one group (or the root) into a trajectory; `where` = "file.h5:/group".
Trajectory ReadGroup(const H5::Group& group, const std::string& where, const std::string& name,
                     const ReadOptions& options, TrajectorySummary* s) {
  Trajectory t;
  t.name = name;
  t.source = where;
  s->source = where;
  s->name = name;
  s->format = "hdf5";
  if (group.attrExists("dt")) {
    const H5::Attribute a = group.openAttribute("dt");
    double dt = 0.0;
    a.read(H5::PredType::NATIVE_DOUBLE, &dt);
    if (!(std::isfinite(dt) && dt >= 0.0)) {
      throw Error(fmt::format("{}: attribute 'dt' must be a finite non-negative number, got {}",
                              where, dt));
    }
    t.dt = dt;
  }
  Eigen::MatrixXd values;
  if (group.nameExists("values")) {  // layout A
    const H5::DataSet ds = group.openDataSet("values");
    CheckNumeric(ds, where + "/values");
    const H5::DataSpace space = ds.getSpace();
    if (space.getSimpleExtentNdims() != 2) {
      throw Error(fmt::format("{}/values: expected a 2-D dataset, found {} dimensions", where,
                              space.getSimpleExtentNdims()));
    }
    hsize_t dims[2];
    space.getSimpleExtentDims(dims);
    if (ds.attrExists("columns")) {
      t.columns = ReadStrings(ds.openAttribute("columns"));
    } else if (group.attrExists("columns")) {
      t.columns = ReadStrings(group.openAttribute("columns"));
    } else {
      throw Error(fmt::format("{}/values: missing attribute 'columns' (the column names)", where));
    }
    if (t.columns.size() != dims[1]) {
      throw Error(fmt::format("{}/values: attribute 'columns' has {} names, the dataset {} columns",
                              where, t.columns.size(), dims[1]));
    }
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rm(
        static_cast<Eigen::Index>(dims[0]), static_cast<Eigen::Index>(dims[1]));
    if (rm.size() > 0) ds.read(rm.data(), H5::PredType::NATIVE_DOUBLE);
    values = rm;
  } else {  // layout B
    std::vector<std::string> names;
    for (hsize_t i = 0; i < group.getNumObjs(); ++i) {
      if (group.getObjTypeByIdx(i) == H5G_DATASET) names.push_back(group.getObjnameByIdx(i));
    }
    if (group.attrExists("columns")) {
      std::vector<std::string> order = ReadStrings(group.openAttribute("columns"));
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
    hsize_t rows = 0;
    for (std::size_t j = 0; j < names.size(); ++j) {
      const H5::DataSet ds = group.openDataSet(names[j]);
      CheckNumeric(ds, where + "/" + names[j]);
      const H5::DataSpace space = ds.getSpace();
      if (space.getSimpleExtentNdims() != 1) {
        throw Error(fmt::format("{}/{}: expected a 1-D dataset (one column), found {} dimensions",
                                where, names[j], space.getSimpleExtentNdims()));
      }
      hsize_t n;
      space.getSimpleExtentDims(&n);
      if (j == 0) {
        rows = n;
        values.resize(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(names.size()));
      } else if (n != rows) {
        throw Error(fmt::format("{}/{}: {} rows, expected {} (as '{}')", where, names[j], n, rows,
                                names[0]));
      }
      if (n > 0)
        ds.read(values.col(static_cast<Eigen::Index>(j)).data(), H5::PredType::NATIVE_DOUBLE);
    }
    t.columns = names;
  }
  std::unordered_map<std::string, std::size_t> seen;
  for (std::size_t j = 0; j < t.columns.size(); ++j) {
    if (t.columns[j].empty())
      throw Error(fmt::format("{}: column {} has an empty name", where, j + 1));
    auto [it, inserted] = seen.emplace(t.columns[j], j);
    if (!inserted) {
      throw Error(fmt::format("{}: duplicate column name '{}' (columns {} and {})", where,
                              t.columns[j], it->second + 1, j + 1));
    }
  }
  s->file_columns = static_cast<Eigen::Index>(t.columns.size());
  // Non-finite values are bad rows, as in text files.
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
                                      bad + 1, values(i, bad), t.columns[bad]);
    if (options.on_bad_row == OnBadRow::kError) throw Error(message);
    s->dropped.push_back({i + 1, std::move(message)});
  }
  if (keep.empty()) {
    if (s->dropped.empty()) throw Error(fmt::format("{}: no data rows", where));
    throw Error(fmt::format("{}: no valid data rows ({} dropped, first: {})", where,
                            s->dropped.size(), s->dropped.front().message));
  }
  if (static_cast<Eigen::Index>(keep.size()) == values.rows()) {
    t.values = std::move(values);
  } else {
    t.values.resize(static_cast<Eigen::Index>(keep.size()), values.cols());
    for (std::size_t i = 0; i < keep.size(); ++i)
      t.values.row(static_cast<Eigen::Index>(i)) = values.row(keep[i]);
  }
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
  H5::Exception::dontPrint();
  std::vector<Trajectory> out;
  try {
    if (H5::H5File::isHdf5(path.c_str()) <= 0) {
      throw Error(fmt::format("{}: not an HDF5 file", path));
    }
    const H5::H5File file(path, H5F_ACC_RDONLY);
    const H5::Group root = file.openGroup("/");
    std::vector<std::string> groups;
    bool root_datasets = false;
    for (hsize_t i = 0; i < root.getNumObjs(); ++i) {
      const H5G_obj_t type = root.getObjTypeByIdx(i);
      if (type == H5G_GROUP) groups.push_back(root.getObjnameByIdx(i));
      if (type == H5G_DATASET) root_datasets = true;
    }
    if (root.attrExists("trajectories")) {
      std::vector<std::string> order = ReadStrings(root.openAttribute("trajectories"));
      for (const std::string& g : order) {
        if (std::find(groups.begin(), groups.end(), g) == groups.end()) {
          throw Error(fmt::format("{}: attribute 'trajectories' names '{}', which is not a group",
                                  path, g));
        }
      }
      groups = order;
    }
    const std::string file_name = std::filesystem::path(path).filename().string();
    if (groups.empty()) {
      if (!root_datasets)
        throw Error(fmt::format("{}: no trajectories (no groups, no datasets)", path));
      TrajectorySummary s;
      out.push_back(ReadGroup(root, path + ":/", file_name, options, &s));
      if (summaries != nullptr) summaries->push_back(std::move(s));
    }
    for (const std::string& g : groups) {
      TrajectorySummary s;
      out.push_back(ReadGroup(file.openGroup(g), path + ":/" + g, g, options, &s));
      if (summaries != nullptr) summaries->push_back(std::move(s));
    }
  } catch (const H5::Exception& e) {
    throw Error(fmt::format("{}: HDF5 error in {}: {}", path, e.getFuncName(), e.getDetailMsg()));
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
  H5::Exception::dontPrint();
  try {
    H5::H5File file(path, H5F_ACC_TRUNC);
    H5::Group root = file.openGroup("/");
    std::vector<std::string> order;
    for (const Trajectory& t : dataset.trajectories) order.push_back(t.name);
    WriteStrings(root, "trajectories", order, false);
    for (const Trajectory& t : dataset.trajectories) {
      H5::Group g = file.createGroup(t.name);
      if (t.dt > 0.0) {
        H5::Attribute a =
            g.createAttribute("dt", H5::PredType::NATIVE_DOUBLE, H5::DataSpace(H5S_SCALAR));
        a.write(H5::PredType::NATIVE_DOUBLE, &t.dt);
      }
      WriteStrings(g, "source", {t.source}, true);
      const hsize_t dims[2] = {static_cast<hsize_t>(t.values.rows()),
                               static_cast<hsize_t>(t.values.cols())};
      H5::DataSet ds = g.createDataSet("values", H5::PredType::IEEE_F64LE, H5::DataSpace(2, dims));
      const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rm = t.values;
      if (rm.size() > 0) ds.write(rm.data(), H5::PredType::NATIVE_DOUBLE);
      WriteStrings(ds, "columns", t.columns, false);
    }
  } catch (const H5::Exception& e) {
    throw Error(fmt::format("{}: HDF5 error in {}: {}", path, e.getFuncName(), e.getDetailMsg()));
  }
}

}  // namespace dynid::data
