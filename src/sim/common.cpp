#include "dynid/sim/common.h"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>

#include "dynid/core/error.h"
#include "dynid/data/hdf5_io.h"
#include "dynid/data/text_io.h"
#include "dynid/io/atomic_file.h"
#include "dynid/io/config.h"

namespace dynid::sim {
namespace {

std::string Number(double v) { return fmt::format("{}", v); }

std::string Numbers(const std::vector<double>& v) {
  std::string s = "[";
  for (size_t i = 0; i < v.size(); ++i) s += (i != 0u ? ", " : "") + Number(v[i]);
  return s + "]";
}

}  // namespace

const std::string& Keys::source() const {
  static const std::string none = "<defaults>";
  return config_ != nullptr ? config_->source() : none;
}

bool Keys::Has(const std::string& key) const { return config_ != nullptr && config_->Has(key); }

void Keys::Fail(const std::string& key, const std::string& message) const {
  throw Error(fmt::format("{}: key '{}' {}", config_ != nullptr ? config_->OriginOf(key) : source(),
                          key, message));
}

void Keys::Document(const std::string& key, const std::string& value, const std::string& help) {
  if (docs_ != nullptr) docs_->push_back({key, value, help});
}

void Keys::Double(const std::string& key, double* value, const std::string& help, double lo,
                  double hi) {
  Document(key, Number(*value), help);
  if (!reading()) return;
  const double v = config_->GetDouble(key, *value);
  if (!std::isfinite(v) || v < lo || v > hi) {
    Fail(key, fmt::format("must be finite and in [{}, {}], got {}", lo, hi, v));
  }
  *value = v;
}

void Keys::Positive(const std::string& key, double* value, const std::string& help) {
  Document(key, Number(*value), help);
  if (!reading()) return;
  const double v = config_->GetDouble(key, *value);
  if (!std::isfinite(v) || !(v > 0.0)) Fail(key, fmt::format("must be positive, got {}", v));
  *value = v;
}

void Keys::Int(const std::string& key, int* value, const std::string& help, int lo, int hi) {
  Document(key, std::to_string(*value), help);
  if (!reading()) return;
  const std::int64_t v = config_->GetInt(key, *value);
  if (v < lo || v > hi) Fail(key, fmt::format("must be in [{}, {}], got {}", lo, hi, v));
  *value = static_cast<int>(v);
}

void Keys::Seed(const std::string& key, std::uint64_t* value, const std::string& help) {
  Document(key, std::to_string(*value), help);
  if (!reading()) return;
  const std::int64_t v = config_->GetInt(key, static_cast<std::int64_t>(*value));
  if (v < 0) Fail(key, fmt::format("must be non-negative, got {}", v));
  *value = static_cast<std::uint64_t>(v);
}

void Keys::Bool(const std::string& key, bool* value, const std::string& help) {
  Document(key, *value ? "true" : "false", help);
  if (reading()) *value = config_->GetBool(key, *value);
}

void Keys::String(const std::string& key, std::string* value, const std::string& help) {
  Document(key, "\"" + *value + "\"", help);
  if (reading()) *value = config_->GetString(key, *value);
}

void Keys::Choice(const std::string& key, std::string* value,
                  const std::vector<std::string>& choices, const std::string& help) {
  std::string list;
  for (const std::string& c : choices) list += (list.empty() ? "" : " | ") + c;
  Document(key, "\"" + *value + "\"", help + " (" + list + ")");
  if (reading()) *value = config_->GetChoice(key, *value, choices);
}

void Keys::Doubles(const std::string& key, std::vector<double>* value, const std::string& help,
                   double lo, double hi) {
  Document(key, Numbers(*value), help);
  if (!reading()) return;
  const std::vector<double> v = config_->GetDoubles(key, *value);
  for (double x : v) {
    if (!std::isfinite(x) || x < lo || x > hi) {
      Fail(key, fmt::format("entries must be finite and in [{}, {}], got {}", lo, hi, x));
    }
  }
  *value = v;
}

void Keys::Path(const std::string& key, std::string* value, const std::string& help) {
  Document(key, "\"" + *value + "\"", help);
  if (!reading() || !config_->Has(key)) return;
  *value = config_->GetPath(key, *value).string();
}

void OutputOptions::Bind(Keys* keys) {
  keys->Choice(
      "output.format", &format,
      {{"csv", OutputFormat::kCsv}, {"h5", OutputFormat::kHdf5}, {"both", OutputFormat::kBoth}},
      "recordings as text files (one .csv per recording), one HDF5 file, or both");
}

std::vector<std::string> WriteRecordings(const data::Dataset& dataset, const std::string& dir,
                                         const std::string& h5_name, const OutputOptions& options,
                                         const nlohmann::json& truth) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir)) {
    throw Error(fmt::format("{}: cannot create the output folder{}", dir,
                            ec ? ": " + ec.message() : std::string()));
  }
  std::vector<std::string> files;
  if (options.format != OutputFormat::kHdf5) {
    for (const data::Trajectory& t : dataset.trajectories) {
      const fs::path path = fs::path(dir) / (t.name + ".csv");
      data::WriteTextFile(path.string(), t, ',');  // atomic itself, its messages name `path`
      files.push_back(path.string());
    }
  }
  if (options.format != OutputFormat::kCsv) {
    const fs::path path = fs::path(dir) / h5_name;
    data::WriteHdf5File(path.string(), dataset);  // atomic itself, its messages name `path`
    files.push_back(path.string());
  }
  const fs::path truth_path = fs::path(dir) / "truth.json";
  io::WriteFileAtomic(truth_path, truth.dump(2) + "\n");
  files.push_back(truth_path.string());
  return files;
}

data::Trajectory MakeTrajectory(const std::string& name, double dt,
                                const std::vector<std::string>& columns,
                                const Eigen::MatrixXd& values) {
  if (static_cast<Eigen::Index>(columns.size()) != values.cols()) {
    throw Error(
        fmt::format("{}: {} column names for {} columns", name, columns.size(), values.cols()));
  }
  data::Trajectory t;
  t.name = name;
  t.source = "dynid simulate";
  t.columns = columns;
  t.values = values;
  t.dt = dt;
  return t;
}

}  // namespace dynid::sim
