#include "dynid/ident/identify.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string_view>

#include "dynid/core/enum_names.h"
#include "dynid/core/error.h"
#include "dynid/core/read_file.h"
#include "dynid/data/columns.h"
#include "dynid/data/filters.h"
#include "dynid/data/reader.h"
#include "dynid/io/atomic_file.h"
#include "dynid/io/config.h"
#include "dynid/rbd/torques.h"
#include "dynid/rbd/urdf.h"
#include "dynid/stats/metrics_json.h"
#include "ident/chain_model_section_internal.h"

namespace dynid::ident {
namespace {

namespace fs = std::filesystem;

bool IsGlob(const std::string& name) { return name.find_first_of("*?[") != std::string::npos; }

// A path key with ${NAME} expanded; relative paths resolve against the configuration's folder
// (or, for --set overrides, the working directory: io::Config::GetPath).
fs::path PathKey(io::Config* config, const std::string& key, const fs::path& fallback) {
  if (!config->Has(key)) return fallback;
  const std::string raw = config->GetString(key, "");
  if (raw.find("${") == std::string::npos) return config->GetPath(key, fallback);
  const fs::path p = ExpandEnvironment(raw, config->source(), key);
  return p.is_absolute() ? p : config->directory() / p;
}

// [section] files = [...] (relative to `dir`, itself relative to the configuration's folder;
// entries may be globs such as "sin_*.csv"), or every *.csv in `dir` when `files` is absent;
// [section] exclude = [...] (globs on file names) drops files.
// Every *.csv in `dir`, sorted.
std::vector<std::string> CsvFilesIn(const fs::path& dir, io::Config* config,
                                    const std::string& dir_key) {
  if (!fs::is_directory(dir)) {
    throw Error(
        fmt::format("{}: key '{}': '{}' is not a folder", config->source(), dir_key, dir.string()));
  }
  std::vector<std::string> out;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() == ".csv") out.push_back(entry.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

// The regular files of `folder` whose names match the glob `pattern` (full paths), sorted; the
// empty list if the folder does not exist.
std::vector<std::string> GlobFiles(const fs::path& folder, const std::string& pattern) {
  std::vector<std::string> matched;
  if (!fs::is_directory(folder)) return matched;
  for (const auto& entry : fs::directory_iterator(folder)) {
    if (entry.is_regular_file() && data::GlobMatch(pattern, entry.path().filename().string())) {
      matched.push_back(entry.path().lexically_normal().string());
    }
  }
  std::sort(matched.begin(), matched.end());
  return matched;
}

// "<source>: key '<files_key>': '<p>' matches no file (files there: ...)" or "(no such
// folder: ...)".
[[noreturn]] void ThrowNoMatch(io::Config* config, const std::string& files_key,
                               const fs::path& p) {
  const fs::path folder = p.parent_path();
  std::vector<std::string> names;
  if (fs::is_directory(folder)) {
    for (const auto& entry : fs::directory_iterator(folder)) {
      if (entry.is_regular_file()) names.push_back(entry.path().filename().string());
    }
  }
  std::sort(names.begin(), names.end());
  throw Error(
      fmt::format("{}: key '{}': '{}' matches no file ({}: {})", config->source(), files_key,
                  p.string(), fs::is_directory(folder) ? "files there" : "no such folder",
                  fs::is_directory(folder) ? data::NameListForMessage(names) : folder.string()));
}

// [section] files = [...] (relative to `dir`, itself relative to the configuration's folder;
// entries may be globs such as "sin_*.csv"), or every *.csv in `dir` when `files` is absent;
// [section] exclude = [...] (globs on file names) drops files.
std::vector<std::string> DataFiles(io::Config* config, const std::string& section, bool required) {
  const std::string dir_key = section + ".dir", files_key = section + ".files";
  const fs::path dir = PathKey(config, dir_key, config->directory());
  std::vector<std::string> files = config->GetStrings(files_key, {});
  const std::vector<std::string> exclude = config->GetStrings(section + ".exclude", {});
  std::vector<std::string> out;
  if (files.empty() && config->Has(dir_key)) out = CsvFilesIn(dir, config, dir_key);
  for (const std::string& raw : files) {
    const std::string f = ExpandEnvironment(raw, config->source(), files_key);
    const fs::path p = fs::path(f).is_absolute() ? fs::path(f) : dir / f;
    if (!IsGlob(p.filename().string())) {
      out.push_back(p.lexically_normal().string());
      continue;
    }
    const std::vector<std::string> matched = GlobFiles(p.parent_path(), p.filename().string());
    if (matched.empty()) ThrowNoMatch(config, files_key, p);
    out.insert(out.end(), matched.begin(), matched.end());
  }
  std::erase_if(out, [&](const std::string& f) {
    const std::string name = fs::path(f).filename().string();
    return std::any_of(exclude.begin(), exclude.end(),
                       [&](const std::string& g) { return data::GlobMatch(g, name); });
  });
  if (out.empty() && required) {
    throw Error(fmt::format("{}: [{}] needs 'files' or a 'dir' holding *.csv files",
                            config->source(), section));
  }
  return out;
}

// A key holding a name of `values` (default: `fallback`'s), read through the enum's own name
// table: GetChoice's error names the file, line and these names.
template <typename Enum, std::size_t N, typename NameFn>
Enum NamedKey(io::Config* config, const std::string& key, Enum fallback, const Enum (&values)[N],
              NameFn name) {
  Enum value = fallback;
  (void)FromName(config->GetChoice(key, name(fallback), NamesOf(values, name)), values, name,
                 &value);
  return value;
}

double Positive(io::Config* config, const std::string& key, double fallback) {
  const double v = config->GetDouble(key, fallback);
  if (!(v > 0.0))
    throw Error(
        fmt::format("{}: key '{}' must be positive, got {}", config->OriginOf(key), key, v));
  return v;
}

// Reads the files and gathers q̇, q̈, τ over all of them (q̈ differentiated per file if needed).
JointModuleSamples ReadSamples(const IdentifyConfig& config,
                               const std::vector<std::string>& files) {
  std::vector<Eigen::VectorXd> qd, qdd, tau;
  Eigen::Index total = 0;
  for (const std::string& file : files) {
    std::vector<data::Trajectory> read = data::ReadFile(file, data::ReadOptions(), nullptr);
    if (read.size() != 1) {
      throw Error(fmt::format("{}: holds {} trajectories, expected one", file, read.size()));
    }
    const data::Trajectory& trajectory = read.front();
    Eigen::VectorXd v = trajectory.Column(config.qd);
    Eigen::VectorXd a;
    if (config.qdd_required || trajectory.FindColumn(config.qdd) >= 0) {
      a = trajectory.Column(config.qdd);
    } else {
      Eigen::VectorXd t;
      if (config.rate > 0.0) {
        t = Eigen::VectorXd::LinSpaced(v.size(), 0.0, (v.size() - 1) / config.rate);
      } else if (trajectory.FindColumn(config.t) >= 0) {
        t = trajectory.Column(config.t);
      } else {
        throw Error(
            fmt::format("{}: no column named '{}' and no column '{}' (or [data] rate) to "
                        "differentiate '{}' by",
                        file, config.qdd, config.t, config.qd));
      }
      try {
        a = data::CentralDifferenceAtTimes(v, t);
      } catch (const Error& e) {
        throw Error(file + ": " + e.what());
      }
    }
    qd.push_back(v);
    qdd.push_back(a);
    tau.push_back(trajectory.Column(config.tau));
    total += v.size();
  }
  JointModuleSamples samples;
  samples.qd.resize(total);
  samples.qdd.resize(total);
  samples.tau.resize(total);
  Eigen::Index at = 0;
  for (size_t k = 0; k < qd.size(); ++k) {
    samples.qd.segment(at, qd[k].size()) = qd[k];
    samples.qdd.segment(at, qd[k].size()) = qdd[k];
    samples.tau.segment(at, qd[k].size()) = tau[k];
    at += qd[k].size();
  }
  return samples;
}

struct ChainFiles {
  std::vector<std::string> names;     // file names
  std::vector<ChainSamples> samples;  // one per file
  std::vector<double> dt;             // each file's sampling period (0: unknown)
  Eigen::Index dropped_rows = 0;
};

// Reads a chain recording per file: q, q̇, τ columns by pattern; q̈ from its column, or
// data::EstimateAcceleration of q̇, as `dynid rbd` and [physics] models compute it.
ChainFiles ReadChainFiles(const IdentifyConfig& config, const std::vector<std::string>& files,
                          double filter_hz) {
  const std::vector<std::string> joints = config.chain->model.JointNames();
  const auto n = static_cast<Eigen::Index>(joints.size());
  data::ReadOptions options;
  options.on_bad_row = config.on_bad_row;
  options.dt = config.dt;
  options.threads = 1;
  data::ReadSummary summary;
  const data::Dataset dataset = data::ReadDataset(files, options, &summary);
  ChainFiles out;
  out.dropped_rows = summary.dropped_rows;
  for (const data::Trajectory& t : dataset.trajectories) {
    ChainSamples part{Eigen::MatrixXd(t.rows(), n), Eigen::MatrixXd(t.rows(), n),
                      Eigen::MatrixXd(t.rows(), n), Eigen::MatrixXd(t.rows(), n)};
    std::vector<Eigen::Index> differentiate;
    for (Eigen::Index j = 0; j < n; ++j) {
      const std::string& joint = joints[static_cast<size_t>(j)];
      part.q.col(j) = t.Column(data::JointColumnName(config.q, joint));
      part.qd.col(j) = t.Column(data::JointColumnName(config.qd, joint));
      part.tau.col(j) = t.Column(data::JointColumnName(config.tau, joint));
      const std::string qdd = data::JointColumnName(config.qdd, joint);
      if (config.qdd_required || t.FindColumn(qdd) >= 0) {
        part.qdd.col(j) = t.Column(qdd);
      } else {
        differentiate.push_back(j);
      }
    }
    if (!differentiate.empty()) {
      if (!(t.dt > 0.0)) {
        throw Error(fmt::format(
            "{}: the sampling period is unknown (no time column, no position/velocity pairs); "
            "set [data] dt",
            t.source));
      }
      try {
        const Eigen::MatrixXd qdd = data::EstimateAcceleration(part.qd, t.dt, filter_hz);
        for (Eigen::Index j : differentiate) part.qdd.col(j) = qdd.col(j);
      } catch (const Error& e) {
        throw Error(t.source + ": " + e.what());
      }
    }
    out.names.push_back(t.name);
    out.samples.push_back(std::move(part));
    out.dt.push_back(t.dt);
  }
  return out;
}

ChainSamples Concatenate(const std::vector<const ChainSamples*>& parts) {
  Eigen::Index rows = 0;
  for (const ChainSamples* p : parts) rows += p->q.rows();
  const Eigen::Index n = parts.front()->q.cols();
  ChainSamples out{Eigen::MatrixXd(rows, n), Eigen::MatrixXd(rows, n), Eigen::MatrixXd(rows, n),
                   Eigen::MatrixXd(rows, n)};
  Eigen::Index at = 0;
  for (const ChainSamples* p : parts) {
    const Eigen::Index r = p->q.rows();
    out.q.middleRows(at, r) = p->q;
    out.qd.middleRows(at, r) = p->qd;
    out.qdd.middleRows(at, r) = p->qdd;
    out.tau.middleRows(at, r) = p->tau;
    at += r;
  }
  return out;
}

ChainSamples ConcatenateAll(const ChainFiles& files) {
  std::vector<const ChainSamples*> parts;
  for (const ChainSamples& s : files.samples) parts.push_back(&s);
  return Concatenate(parts);
}

// `files` with each one's kinematics read `delay` seconds later than its torques (the
// kinematics_delay of IdentifyConfig), the rows that would read past its end dropped.
ChainFiles Delayed(const ChainFiles& files, double delay) {
  if (delay == 0.0) return files;
  ChainFiles out;
  out.names = files.names;
  out.dt = files.dt;
  out.dropped_rows = files.dropped_rows;
  out.samples.reserve(files.samples.size());
  for (size_t i = 0; i < files.samples.size(); ++i) {
    const double dt = files.dt[i];
    if (!(dt > 0.0)) {
      throw Error(fmt::format(
          "{}: the sampling period is unknown, so the kinematics cannot be read {:g} s later "
          "(kinematics_delay); set [data] dt",
          files.names[i], delay));
    }
    const double shift = delay / dt;
    const ChainSamples& s = files.samples[i];
    const Eigen::Index n = s.q.rows();
    // Rows whose kinematics would be read past an end (up to rounding of shift).
    const auto drop = static_cast<Eigen::Index>(std::ceil(std::abs(shift) - 1e-9));
    if (n - drop < 3) {
      throw Error(fmt::format("{}: {} rows are too few for a kinematics delay of {:g} s",
                              files.names[i], n, delay));
    }
    const Eigen::Index keep = n - drop;
    const Eigen::Index first = shift > 0.0 ? 0 : drop;
    out.samples.push_back({data::ReadAhead(s.q, shift).middleRows(first, keep),
                           data::ReadAhead(s.qd, shift).middleRows(first, keep),
                           data::ReadAhead(s.qdd, shift).middleRows(first, keep),
                           s.tau.middleRows(first, keep)});
  }
  return out;
}

std::string ChainHeader(const IdentifyConfig& config, size_t files, Eigen::Index samples) {
  const rbd::RegressorOptions& o = config.chain->layout.options();
  std::string springs;
  for (const std::string& j : o.spring_joints) springs += (springs.empty() ? "" : ", ") + j;
  if (springs.empty()) springs = "none";
  if (!config.spring_choices.empty()) {
    springs = fmt::format("chosen among '{}' by leaving one file out",
                          fmt::join(config.spring_choice_names, "', '"));
  }
  return fmt::format(
      "chain {} -> {} ({} joints) from {}; friction: coulomb {}, viscous {}, offset {}; "
      "springs: {}; {} of {} parameters identifiable (base); solver {}; {} file(s), {} samples; "
      "qdd: {}{}\n",
      config.chain->model.base_link(), config.chain->model.tip_link(), config.chain->nq(),
      config.urdf, o.coulomb ? "yes" : "no", o.viscous ? "yes" : "no", o.offset ? "yes" : "no",
      springs, config.chain->num_base(), config.chain->layout.num_parameters(),
      ChainSolverToString(config.chain_options.solver), files, samples,
      !config.filter_hz_choices.empty()
          ? fmt::format("central differences of {} after a zero-phase 2nd-order Butterworth "
                        "low-pass at the cut-off chosen per fold among {} Hz by the OLS fit "
                        "(filter_hz_choices; 0 = none)",
                        config.qd, fmt::join(config.filter_hz_choices, ", "))
      : config.filter_hz > 0.0
          ? fmt::format("central differences of {} after a zero-phase 2nd-order Butterworth "
                        "low-pass at {:g} Hz (unless a {} column exists)",
                        config.qd, config.filter_hz, config.qdd)
          : fmt::format("central differences of {} (unless a {} column exists)", config.qd,
                        config.qdd),
      !config.kinematics_delay_choices.empty()
          ? fmt::format("; kinematics read later than the torques by the delay chosen per fold "
                        "among {} s by the OLS fit (kinematics_delay_choices)",
                        fmt::join(config.kinematics_delay_choices, ", "))
      : config.kinematics_delay != 0.0
          ? fmt::format("; kinematics read {:g} s later than the torques (kinematics_delay)",
                        config.kinematics_delay)
          : std::string());
}

std::string ReadUrdfText(const std::string& path) { return ReadFileText(path, "URDF file"); }

// The [model] keys of an io::Config, for the chain loader identify shares with excite.
class ConfigModelKeys : public internal::ModelKeys {
 public:
  explicit ConfigModelKeys(io::Config* config) : config_(config) {}
  const std::string& source() const override { return config_->source(); }
  bool Has(const std::string& key) const override { return config_->Has(key); }
  std::string String(const std::string& key) override { return config_->RequireString(key); }
  bool Bool(const std::string& key, bool fallback) override {
    return config_->GetBool(key, fallback);
  }
  std::vector<std::string> Strings(const std::string& key) override {
    return config_->GetStrings(key, {});
  }
  fs::path Path(const std::string& key) override { return PathKey(config_, key, {}); }

 private:
  io::Config* config_;
};

// [model]: the URDF chain and its regressor columns; identify's offset column is on unless
// [model] offset = false (docs/identification.md).
void LoadChainModel(io::Config* config, IdentifyConfig* out) {
  ConfigModelKeys keys(config);
  internal::ChainModelSection section =
      internal::LoadChainModelSection(&keys, /*default_offset=*/true);
  out->urdf = std::move(section.urdf);
  out->chain = std::move(section.chain);
  const char* key = "model.spring_joints_choices";
  if (!config->Has(key)) return;
  out->spring_choice_names = config->GetStrings(key, {});
  if (out->spring_choice_names.size() < 2) {
    throw Error(
        fmt::format("{}: key '{}' needs at least 2 sets of joints", config->OriginOf(key), key));
  }
  const std::vector<std::string> joints = out->chain->model.JointNames();
  for (const std::string& name : out->spring_choice_names) {
    rbd::RegressorOptions options = out->chain->layout.options();
    options.spring_joints.clear();
    std::string text = name == "none" ? std::string() : name;
    if (name == "all") text = fmt::format("{}", fmt::join(joints, " "));
    std::replace_if(
        text.begin(), text.end(), [](char c) { return c == ',' || c == '+'; }, ' ');
    std::istringstream in(text);
    for (std::string word; in >> word;) {
      if (std::find(joints.begin(), joints.end(), word) == joints.end()) {
        throw Error(
            fmt::format("{}: key '{}': '{}' names no joint of the chain ({}); a set is "
                        "\"none\", \"all\" or joint names",
                        config->OriginOf(key), key, word, fmt::join(joints, ", ")));
      }
      options.spring_joints.push_back(word);
    }
    rbd::Model model = out->chain->model;
    rbd::RegressorLayout layout(model, options);
    out->spring_choices.push_back(
        std::make_shared<const ChainModel>(std::move(model), std::move(layout)));
  }
  // The cut-off and the delay are chosen before the springs, with the first set's chain.
  out->chain = out->spring_choices.front();
}

// [data] filter_hz_choices, kinematics_delay_choices: absent (empty), or at least 2 finite
// values (non-negative ones when asked).
std::vector<double> Choices(io::Config* config, const char* key, const char* what,
                            bool non_negative) {
  if (!config->Has(key)) return {};
  std::vector<double> values = config->GetDoubles(key, {});
  if (values.size() < 2) {
    throw Error(fmt::format("{}: key '{}' needs at least 2 {}", config->OriginOf(key), key, what));
  }
  for (double v : values) {
    if (!std::isfinite(v) || (non_negative && v < 0.0)) {
      throw Error(fmt::format("{}: key '{}': {} must be finite{}, got {}", config->OriginOf(key),
                              key, what, non_negative ? " and non-negative" : "", v));
    }
  }
  return values;
}

// [data] and [validation]: the recordings and their column patterns.
void LoadChainData(io::Config* config, IdentifyConfig* out) {
  const std::string& source = out->source;
  out->files = DataFiles(config, "data", /*required=*/true);
  const std::pair<const char*, std::string*> patterns[4] = {
      {"data.q", &out->q}, {"data.qd", &out->qd}, {"data.qdd", &out->qdd}, {"data.tau", &out->tau}};
  out->q = "ang_{joint}";
  out->qd = "vel_{joint}";
  out->qdd = "qdd_{joint}";
  out->tau = "torq_{joint}";
  out->qdd_required = config->Has("data.qdd");
  for (const auto& [key, value] : patterns) {
    *value = config->GetString(key, *value);
    if (value->find("{joint}") == std::string::npos) {
      throw Error(
          fmt::format("{}: key '{}': column pattern '{}' has no {{joint}}", source, key, *value));
    }
  }
  out->filter_hz = config->GetDouble("data.filter_hz", 0.0);
  if (!(out->filter_hz >= 0.0)) {
    throw Error(fmt::format("{}: key 'data.filter_hz' must be non-negative, got {}", source,
                            out->filter_hz));
  }
  // Each *_choices key replaces its single value (so that --set can turn a file's fixed value
  // into a choice).
  out->filter_hz_choices =
      Choices(config, "data.filter_hz_choices", "cut-offs", /*non_negative=*/true);
  out->kinematics_delay = config->GetDouble("data.kinematics_delay", 0.0);
  if (!std::isfinite(out->kinematics_delay)) {
    throw Error(fmt::format("{}: key 'data.kinematics_delay' must be finite, got {}",
                            config->OriginOf("data.kinematics_delay"), out->kinematics_delay));
  }
  out->kinematics_delay_choices =
      Choices(config, "data.kinematics_delay_choices", "delays", /*non_negative=*/false);
  if (config->Has("data.dt")) out->dt = Positive(config, "data.dt", 1.0);
  out->on_bad_row = NamedKey(config, "data.on_bad_row", data::OnBadRow::kError, data::kAllOnBadRows,
                             data::OnBadRowToString);
  out->validation_files = DataFiles(config, "validation", /*required=*/false);
}

// [solver]: the fit and its loss.
void LoadChainSolver(io::Config* config, IdentifyConfig* out) {
  const std::string& source = out->source;
  ChainIdentificationOptions& o = out->chain_options;
  o.solver = NamedKey(config, "solver.method", ChainSolver::kWeighted, kAllChainSolvers,
                      ChainSolverToString);
  if (config->Has("solver.prior_weight")) {
    if (o.solver != ChainSolver::kConsistent) {
      throw Error(fmt::format("{}: key 'solver.prior_weight' needs solver.method = \"consistent\"",
                              config->OriginOf("solver.prior_weight")));
    }
    o.prior_weight = Positive(config, "solver.prior_weight", o.prior_weight);
  }
  // The consistent fit identifies each joint's child link; the links welded to it keep their
  // URDF values (as the URDF write-back does), so every written link is consistent.
  if (o.solver == ChainSolver::kConsistent) {
    o.fixed_inertial = WeldedInertials(ReadUrdfText(out->urdf), out->chain->model, out->urdf);
  }
  o.loss = NamedKey(config, "solver.loss", LossKind::kNone, kAllLossKinds, LossKindToString);
  if (o.loss != LossKind::kNone && o.solver != ChainSolver::kCeres) {
    throw Error(source + ": key 'solver.loss' needs solver.method = \"ceres\"");
  }
  o.loss_scale = Positive(config, "solver.loss_scale", o.loss_scale);
  o.max_iterations =
      static_cast<int>(config->GetInt("solver.max_iterations", o.max_iterations, 1, 1000000));
  o.sparse_from_rows = static_cast<int>(
      config->GetInt("solver.sparse_from_rows", o.sparse_from_rows, 1, 2000000000));
}

// [output]: where the parameters and the written-back URDF go.
void LoadChainOutput(io::Config* config, IdentifyConfig* out) {
  const std::string& source = out->source;
  if (config->Has("output.params")) {
    out->params_out = PathKey(config, "output.params", {}).lexically_normal().string();
  }
  if (config->Has("output.urdf")) {
    out->urdf_out = PathKey(config, "output.urdf", {}).lexically_normal().string();
    std::error_code ec;
    if (fs::equivalent(out->urdf_out, out->urdf, ec)) {
      throw Error(source + ": key 'output.urdf' would overwrite the input URDF " + out->urdf);
    }
  }
}

void LoadChainConfig(io::Config* config, IdentifyConfig* out) {
  LoadChainModel(config, out);
  LoadChainData(config, out);
  LoadChainSolver(config, out);
  LoadChainOutput(config, out);
}

// The q̈ low-pass cut-offs a run considers: filter_hz_choices, or filter_hz alone.
std::vector<double> FilterCandidates(const IdentifyConfig& config) {
  return config.filter_hz_choices.empty() ? std::vector<double>{config.filter_hz}
                                          : config.filter_hz_choices;
}

// The kinematics delays a run considers: kinematics_delay_choices, or kinematics_delay alone.
std::vector<double> DelayCandidates(const IdentifyConfig& config) {
  return config.kinematics_delay_choices.empty() ? std::vector<double>{config.kinematics_delay}
                                                 : config.kinematics_delay_choices;
}

// filter_hz_choices, kinematics_delay_choices: the candidate whose OLS fit to its samples
// leaves the smallest residual RMS over all joints, and each candidate's RMS. The OLS fit is the
// criterion whatever the solver: its residual is comparable between candidates (WLS weights
// change with them), and it costs one QR.
struct OlsChoice {
  size_t chosen = 0;
  std::vector<double> rmse;
};

// samples(i): candidate i's samples; made one at a time, so that only one is held. known(i):
// candidate i's RMSE when an earlier choice has fitted the same samples (the aligned candidate
// of the delays is the chosen cut-off's), else a negative number.
template <class Samples, class Known>
OlsChoice ChooseByOls(const ChainModel& chain, size_t count, Samples samples, Known known) {
  OlsChoice c;
  ChainIdentificationOptions ols;
  ols.solver = ChainSolver::kOrdinary;
  for (size_t i = 0; i < count; ++i) {
    const double k = count == 1 ? 0.0 : known(i);
    c.rmse.push_back(k >= 0.0 ? k : IdentifyChain(chain, ols, samples(i)).fit.rmse);
    if (c.rmse[i] < c.rmse[c.chosen]) c.chosen = i;
  }
  return c;
}

template <class Samples>
OlsChoice ChooseByOls(const ChainModel& chain, size_t count, Samples samples) {
  return ChooseByOls(chain, count, samples, [](size_t) { return -1.0; });
}

// For the delay choice after a cut-off choice: the RMSE of delay 0, which that choice fitted.
auto AlignedRmse(const std::vector<double>& delays, size_t filter_count, const OlsChoice& filter) {
  return [&delays, filter_count, &filter](size_t i) {
    return delays[i] == 0.0 && filter_count > 1 ? filter.rmse[filter.chosen] : -1.0;
  };
}

// model.spring_joints_choices: the candidate chain whose OLS fit on all files but one predicts
// that one best, pooled over the files (RMSE over every held-out sample and joint). Each file's
// [W_b τ] is reduced to its R factor once per candidate; a fit without file k is the QR of the
// other files' stacked R factors (the same least-squares problem), and its error on file k is
// ‖R_k [θ; −1]‖. The identification files are `all` without file `skip` (none: SIZE_MAX); at
// least 2.
struct SpringChoice {
  size_t chosen = 0;
  std::vector<double> rmse;
};

SpringChoice ChooseSprings(const std::vector<std::shared_ptr<const ChainModel>>& chains,
                           const ChainFiles& all, size_t skip = SIZE_MAX) {
  std::vector<const ChainSamples*> files;
  for (size_t i = 0; i < all.samples.size(); ++i) {
    if (i != skip) files.push_back(&all.samples[i]);
  }
  if (files.size() < 2) {
    throw Error(
        "model.spring_joints_choices leaves one identification file out at a time: it needs at "
        "least 2 files");
  }
  SpringChoice c;
  for (const auto& chain : chains) {
    std::vector<Eigen::MatrixXd> r;  // per file: (r + 1) × (r + 1) upper triangle of [W_b τ]
    double samples = 0.0;
    for (const ChainSamples* f : files) {
      const Eigen::Index rows = f->q.rows() * chain->nq();
      Eigen::MatrixXd a(rows, chain->num_base() + 1);
      a.leftCols(chain->num_base()) = StackBaseRegressor(*chain, f->q, f->qd, f->qdd);
      const Eigen::MatrixXd tau_t = f->tau.transpose();  // sample-major, as the regressor rows
      a.rightCols(1) = Eigen::Map<const Eigen::VectorXd>(tau_t.data(), rows);
      if (rows < a.cols()) {
        throw Error(fmt::format("a file of {} samples is too short for {} base parameters",
                                f->q.rows(), chain->num_base()));
      }
      Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
      r.emplace_back(qr.matrixQR().topRows(a.cols()).triangularView<Eigen::Upper>());
      samples += static_cast<double>(rows);
    }
    const Eigen::Index p = chain->num_base();
    double sse = 0.0;
    for (size_t k = 0; k < r.size(); ++k) {
      Eigen::MatrixXd others((static_cast<Eigen::Index>(r.size()) - 1) * (p + 1), p + 1);
      Eigen::Index row = 0;
      for (size_t j = 0; j < r.size(); ++j) {
        if (j == k) continue;
        others.middleRows(row, p + 1) = r[j];
        row += p + 1;
      }
      const Eigen::VectorXd theta =
          others.leftCols(p).colPivHouseholderQr().solve(others.rightCols(1));
      sse += (r[k].leftCols(p) * theta - r[k].rightCols(1)).squaredNorm();
    }
    c.rmse.push_back(std::sqrt(sse / samples));
    if (c.rmse.back() < c.rmse[c.chosen]) c.chosen = c.rmse.size() - 1;
  }
  return c;
}

std::string SpringChoiceLine(const std::vector<std::string>& names, const SpringChoice& c) {
  std::string line = fmt::format("spring_joints '{}' chosen (leave-one-file-out OLS RMSE per set:",
                                 names[c.chosen]);
  for (size_t i = 0; i < names.size(); ++i)
    line += fmt::format(" '{}' {:.5g}", names[i], c.rmse[i]);
  return line + ")\n";
}

nlohmann::json SpringChoiceJson(const IdentifyConfig& config, const SpringChoice& c) {
  nlohmann::json rmse = nlohmann::json::object();
  for (size_t i = 0; i < c.rmse.size(); ++i) rmse[config.spring_choice_names[i]] = c.rmse[i];
  return {{"spring_joints", config.spring_choices[c.chosen]->layout.options().spring_joints},
          {"choice", config.spring_choice_names[c.chosen]},
          {"loo_rmse", rmse}};
}

std::string FilterChoiceLine(const std::vector<double>& hz, const OlsChoice& c) {
  std::string line =
      fmt::format("filter_hz {:g} chosen (OLS training RMSE per cut-off:", hz[c.chosen]);
  for (size_t i = 0; i < hz.size(); ++i) line += fmt::format(" {:g} Hz {:.5g}", hz[i], c.rmse[i]);
  return line + ")\n";
}

std::string DelayChoiceLine(const std::vector<double>& delay, const OlsChoice& c) {
  std::string line =
      fmt::format("kinematics_delay {:g} s chosen (OLS training RMSE per delay:", delay[c.chosen]);
  for (size_t i = 0; i < delay.size(); ++i) {
    line += fmt::format(" {:g} s {:.5g}", delay[i], c.rmse[i]);
  }
  return line + ")\n";
}

nlohmann::json ChoiceJson(const char* key, const std::vector<double>& values, const OlsChoice& c) {
  nlohmann::json rmse = nlohmann::json::object();
  for (size_t i = 0; i < values.size(); ++i) rmse[fmt::format("{:g}", values[i])] = c.rmse[i];
  return {{key, values[c.chosen]}, {"ols_rmse", rmse}};
}

// The full parameters of the fit, and the [output] files: the parameter file and the URDF
// with the identified inertials.
void WriteChainOutputs(const IdentifyConfig& config, IdentifyResult* result) {
  const ChainModel& chain = *config.chain;
  const bool consistent = config.chain_options.solver == ChainSolver::kConsistent;
  result->full_parameters =
      consistent ? result->chain.full_parameters
                 : ClosestFullParameters(chain.base, result->chain.values,
                                         rbd::DefaultParameters(chain.model, chain.layout),
                                         PriorScales(chain.model, chain.layout));
  if (!config.params_out.empty()) {
    nlohmann::json file = ParameterFileJson(chain.layout, result->full_parameters);
    file["note"] = consistent
                       ? "physically consistent full parameters (dynid identify, solver.method = "
                         "\"consistent\", docs/identification.md)"
                       : "full parameters closest to the URDF's with the identified base "
                         "parameters (dynid identify, docs/identification.md)";
    io::WriteFileAtomic(config.params_out, file.dump(2) + "\n");
    result->report += "wrote the full parameters to " + config.params_out + "\n";
    result->json["params_file"] = config.params_out;
  }
  if (!config.urdf_out.empty()) {
    const UrdfWriteBack back =
        WriteBackInertials(ReadUrdfText(config.urdf), chain.model,
                           result->full_parameters.head(chain.layout.num_inertial()), config.urdf);
    io::WriteFileAtomic(config.urdf_out, back.xml);
    result->warnings = back.warnings;
    result->report += fmt::format("wrote {} with {} of {} links identified\n", config.urdf_out,
                                  back.updated.size(), chain.nq());
    result->json["urdf_file"] = config.urdf_out;
    result->json["urdf_updated"] = back.updated;
    result->json["warnings"] = back.warnings;
  }
}

IdentifyResult RunChainIdentify(const IdentifyConfig& given) {
  const ChainModel& chain = *given.chain;
  const std::vector<double> hz = FilterCandidates(given);
  std::vector<ChainFiles> read;
  std::vector<ChainSamples> candidates;
  for (double f : hz) {
    read.push_back(ReadChainFiles(given, given.files, f));
    candidates.push_back(ConcatenateAll(read.back()));
  }
  const OlsChoice choice =
      ChooseByOls(chain, hz.size(), [&](size_t i) -> const ChainSamples& { return candidates[i]; });
  IdentifyConfig config = given;
  config.filter_hz = hz[choice.chosen];
  config.filter_hz_choices.clear();  // the header names the choice; the next line says why
  const ChainFiles& train = read[choice.chosen];
  // The kinematics delay, chosen at that cut-off (after it: one OLS fit per candidate, not
  // one per pair; the two act on different things, q̈'s noise and the rows' alignment).
  const std::vector<double> delays = DelayCandidates(given);
  const OlsChoice delay_choice = ChooseByOls(
      chain, delays.size(), [&](size_t i) { return ConcatenateAll(Delayed(train, delays[i])); },
      AlignedRmse(delays, hz.size(), choice));
  config.kinematics_delay = delays[delay_choice.chosen];
  config.kinematics_delay_choices.clear();
  const bool aligned = config.kinematics_delay == 0.0;
  const ChainFiles shifted = aligned ? ChainFiles{} : Delayed(train, config.kinematics_delay);
  const ChainFiles& delayed = aligned ? train : shifted;
  const ChainSamples samples =
      aligned ? std::move(candidates[choice.chosen]) : ConcatenateAll(delayed);
  candidates.clear();
  // The springs, at that cut-off and delay.
  SpringChoice springs;
  if (!given.spring_choices.empty()) {
    springs = ChooseSprings(given.spring_choices, delayed);
    config.chain = given.spring_choices[springs.chosen];
    config.spring_choices.clear();
  }
  const ChainModel& chosen_chain = *config.chain;
  ChainSamples validation;
  const bool has_validation = !config.validation_files.empty();
  if (has_validation) {
    validation =
        ConcatenateAll(Delayed(ReadChainFiles(config, config.validation_files, config.filter_hz),
                               config.kinematics_delay));
  }
  IdentifyResult result;
  const ChainIdentificationOptions& options = config.chain_options;
  result.chain =
      IdentifyChain(chosen_chain, options, samples, has_validation ? &validation : nullptr);
  const ChainIdentificationSummary& s = result.chain;
  result.report = ChainHeader(config, config.files.size(), samples.q.rows());
  if (hz.size() > 1) result.report += FilterChoiceLine(hz, choice);
  if (delays.size() > 1) result.report += DelayChoiceLine(delays, delay_choice);
  if (!given.spring_choices.empty()) {
    result.report += SpringChoiceLine(given.spring_choice_names, springs);
  }
  if (train.dropped_rows > 0) {
    result.report += fmt::format("skipped {} malformed row(s) ([data] on_bad_row = \"skip\")\n",
                                 train.dropped_rows);
  }
  result.report += s.Report();
  result.json = s.ToJson();
  result.json["filter_hz"] = config.filter_hz;
  if (hz.size() > 1) result.json["filter_selection"] = ChoiceJson("filter_hz", hz, choice);
  result.json["kinematics_delay"] = config.kinematics_delay;
  if (delays.size() > 1) {
    result.json["delay_selection"] = ChoiceJson("kinematics_delay", delays, delay_choice);
  }
  if (!given.spring_choices.empty())
    result.json["spring_selection"] = SpringChoiceJson(given, springs);
  WriteChainOutputs(config, &result);
  return result;
}

}  // namespace

std::string ExpandEnvironment(const std::string& value, const std::string& source,
                              const std::string& key) {
  std::string out;
  size_t at = 0;
  while (true) {
    const size_t open = value.find("${", at);
    if (open == std::string::npos) break;
    const size_t close = value.find('}', open);
    if (close == std::string::npos) {
      throw Error(fmt::format("{}: key '{}': unclosed '${{' in '{}'", source, key, value));
    }
    const std::string name = value.substr(open + 2, close - open - 2);
    // getenv: read while a configuration loads, before any worker thread starts; nothing in
    // dynid sets the environment.
    // NOLINTNEXTLINE(concurrency-mt-unsafe)
    const char* v = std::getenv(name.c_str());
    if (v == nullptr) {
      throw Error(
          fmt::format("{}: key '{}': environment variable {} is not set", source, key, name));
    }
    out += value.substr(at, open - at) + v;
    at = close + 1;
  }
  return out + value.substr(at);
}

namespace {

// One leave-one-trajectory-out fold: the model identified without file k (at the cut-off its
// training files choose among `hz`; `read` holds every file at each) and scored on file k.
LotoFold LotoFoldWithout(const IdentifyConfig& config, const std::vector<double>& hz,
                         const std::vector<ChainFiles>& read, size_t k, std::string* choices) {
  const ChainModel& chain = *config.chain;
  auto without_k = [k](const ChainFiles& c) {
    std::vector<const ChainSamples*> parts;
    for (size_t i = 0; i < c.samples.size(); ++i) {
      if (i != k) parts.push_back(&c.samples[i]);
    }
    return Concatenate(parts);
  };
  LotoFold fold;
  fold.file = read.front().names[k];
  const OlsChoice choice =
      ChooseByOls(chain, hz.size(), [&](size_t i) { return without_k(read[i]); });
  if (hz.size() > 1) *choices += fold.file + ": " + FilterChoiceLine(hz, choice);
  fold.filter_hz = hz[choice.chosen];
  // The delay at the fold's cut-off, on its training files too (as RunChainIdentify).
  const std::vector<double> delays = DelayCandidates(config);
  const OlsChoice delay_choice = ChooseByOls(
      chain, delays.size(),
      [&](size_t i) { return without_k(Delayed(read[choice.chosen], delays[i])); },
      AlignedRmse(delays, hz.size(), choice));
  if (delays.size() > 1) *choices += fold.file + ": " + DelayChoiceLine(delays, delay_choice);
  fold.kinematics_delay = delays[delay_choice.chosen];
  const ChainFiles files = Delayed(read[choice.chosen], fold.kinematics_delay);
  const ChainSamples& held = files.samples[k];
  // The springs on the fold's training files (leaving each of them out in turn).
  const ChainModel* fold_chain = &chain;
  if (!config.spring_choices.empty()) {
    const SpringChoice springs = ChooseSprings(config.spring_choices, files, k);
    *choices += fold.file + ": " + SpringChoiceLine(config.spring_choice_names, springs);
    fold_chain = config.spring_choices[springs.chosen].get();
  }
  fold.spring_joints = fold_chain->layout.options().spring_joints;
  const ChainIdentificationSummary s =
      IdentifyChain(*fold_chain, config.chain_options, without_k(files), &held);
  fold.identified = s.validation_metrics;
  fold.urdf = stats::ComputeRegressionMetrics(
      held.tau, rbd::TrajectoryTorques(chain.model, held.q, held.qd, held.qdd));
  return fold;
}

}  // namespace

LotoResult RunIdentifyLoto(const IdentifyConfig& config) {
  if (config.chain == nullptr) {
    throw Error(config.source + ": --loto needs [model] kind = \"chain\"");
  }
  if (config.files.size() < 3) {
    throw Error(fmt::format("{}: --loto needs at least 3 data files, got {}", config.source,
                            config.files.size()));
  }
  const ChainModel& chain = *config.chain;
  // Every file read once per candidate cut-off; each fold chooses among them on its own
  // training files (filter_hz_choices), so the held-out file takes no part in the choice.
  const std::vector<double> hz = FilterCandidates(config);
  std::vector<ChainFiles> read;
  read.reserve(hz.size());
  for (double f : hz) read.push_back(ReadChainFiles(config, config.files, f));
  const ChainFiles& files = read.front();
  LotoResult result;
  result.joints = chain.model.JointNames();
  std::string choices;
  for (size_t k = 0; k < files.samples.size(); ++k) {
    try {
      result.folds.push_back(LotoFoldWithout(config, hz, read, k, &choices));
    } catch (const Error& e) {
      throw Error(fmt::format("fold without {}: {}", files.names[k], e.what()));
    }
  }
  const size_t n = result.joints.size(), F = result.folds.size();
  std::string& r = result.report;
  Eigen::Index total = 0;
  for (const ChainSamples& s : files.samples) total += s.q.rows();
  r = ChainHeader(config, config.files.size(), total) +
      fmt::format("leave-one-trajectory-out: identify on {} files, MAE [Nm] on the held-out one\n",
                  F - 1) +
      choices;
  auto table = [&](const char* title, auto get) {
    r += fmt::format("{}\n  {:<48}", title, "held-out file");
    for (const std::string& j : result.joints) r += fmt::format(" {:>8}", j);
    r += fmt::format(" {:>8}\n", "mean");
    std::vector<double> sum(n + 1, 0.0);
    for (const LotoFold& f : result.folds) {
      const stats::RegressionMetrics& m = get(f);
      r += fmt::format("  {:<48}", f.file);
      for (size_t j = 0; j < n; ++j) {
        r += fmt::format(" {:>8.4f}", m.mae[j]);
        sum[j] += m.mae[j];
      }
      r += fmt::format(" {:>8.4f}\n", m.mae_mean);
      sum[n] += m.mae_mean;
    }
    r += fmt::format("  {:<48}", "mean over folds");
    for (size_t j = 0; j <= n; ++j) r += fmt::format(" {:>8.4f}", sum[j] / static_cast<double>(F));
    r += "\n";
    return sum[n] / static_cast<double>(F);
  };
  const double identified =
      table("identified model (base parameters, friction, springs):",
            [](const LotoFold& f) -> const stats::RegressionMetrics& { return f.identified; });
  const double urdf =
      table("URDF model (RNEA, no friction, no spring):",
            [](const LotoFold& f) -> const stats::RegressionMetrics& { return f.urdf; });
  nlohmann::json folds = nlohmann::json::array();
  for (const LotoFold& f : result.folds) {
    folds.push_back({{"file", f.file},
                     {"filter_hz", f.filter_hz},
                     {"kinematics_delay", f.kinematics_delay},
                     {"spring_joints", f.spring_joints},
                     {"identified", stats::RegressionMetricsJson(f.identified)},
                     {"urdf", stats::RegressionMetricsJson(f.urdf)}});
  }
  result.json = {{"joints", result.joints},
                 {"folds", folds},
                 {"identified_mae_mean", identified},
                 {"urdf_mae_mean", urdf}};
  return result;
}

IdentifyConfig LoadIdentifyConfig(const std::string& path,
                                  const std::vector<std::string>& overrides) {
  io::Config config = io::Config::FromFile(path, overrides);
  IdentifyConfig out;
  out.source = config.source();
  // GetChoice refuses other spellings (naming the file, line and the choices).
  out.kind =
      NamedKey(&config, "model.kind", ModelKind::kSingleJoint, kAllModelKinds, ModelKindToString);
  if (out.kind == ModelKind::kChain) {
    LoadChainConfig(&config, &out);
    config.CheckAllUsed();
    return out;
  }
  out.joint.friction = NamedKey(&config, "model.friction", FrictionKind::kCoulombViscous,
                                kAllFrictionKinds, FrictionKindToString);
  out.joint.offset = config.GetBool("model.offset", false);
  out.joint.sign.mode =
      NamedKey(&config, "model.sign", SignMode::kExact, kAllSignModes, SignModeToString);
  out.joint.sign.epsilon = Positive(&config, "model.sign_epsilon", out.joint.sign.epsilon);
  out.joint.v_s_initial = config.GetDouble("model.v_s_initial", out.joint.v_s_initial);
  out.joint.delta_initial = Positive(&config, "model.delta_initial", out.joint.delta_initial);

  out.files = DataFiles(&config, "data", /*required=*/true);
  out.t = config.GetString("data.t", out.t);
  out.q = config.GetString("data.q", out.q);
  out.qd = config.GetString("data.qd", out.qd);
  out.qdd_required = config.Has("data.qdd");
  out.qdd = config.GetString("data.qdd", out.qdd);
  out.tau = config.RequireString("data.tau");
  if (config.Has("data.rate")) out.rate = Positive(&config, "data.rate", 1.0);
  out.validation_files = DataFiles(&config, "validation", /*required=*/false);

  out.joint.loss =
      NamedKey(&config, "solver.loss", LossKind::kNone, kAllLossKinds, LossKindToString);
  out.joint.loss_scale = Positive(&config, "solver.loss_scale", out.joint.loss_scale);
  out.joint.max_iterations = static_cast<int>(
      config.GetInt("solver.max_iterations", out.joint.max_iterations, 1, 1000000));
  config.CheckAllUsed();
  std::string error;
  if (!out.joint.IsValid(&error)) throw Error(out.source + ": " + error);
  return out;
}

namespace {

// Estimates that fit the data but not the physics, and a residual bias the model lacks.
std::vector<std::string> PlausibilityWarnings(const IdentifyConfig& config,
                                              const JointModuleSummary& s,
                                              const Eigen::VectorXd& residual) {
  std::vector<std::string> out;
  for (size_t k = 0; k < s.names.size(); ++k) {
    const std::string& name = s.names[k];
    const double value = s.values(static_cast<Eigen::Index>(k));
    if ((name == "f_c" || name == "f_v" || name == "f_s" || name == "I") && value < 0.0) {
      out.push_back(fmt::format(
          "{} = {:.6g} is negative (std error {:.3g}): friction and inertia are >= 0 for a "
          "passive joint; check the signs of the columns and the excitation",
          name, value, s.std_errors(static_cast<Eigen::Index>(k))));
    }
  }
  // Without an offset a constant bias (e.g. a current sensor's) stays in the residuals.
  const double mean = residual.mean();
  if (!config.joint.offset && s.fit.rmse > 0.0 && std::abs(mean) > 0.1 * s.fit.rmse) {
    out.push_back(fmt::format(
        "the residual mean {:.6g} is {:.0f}% of the RMSE {:.6g}: a constant bias the model "
        "lacks; set [model] offset = true",
        mean, 100.0 * std::abs(mean) / s.fit.rmse, s.fit.rmse));
  }
  return out;
}

}  // namespace

IdentifyResult RunIdentify(const IdentifyConfig& config) {
  if (config.chain != nullptr) return RunChainIdentify(config);
  const JointModuleSamples samples = ReadSamples(config, config.files);
  JointModuleSamples validation;
  const bool has_validation = !config.validation_files.empty();
  if (has_validation) validation = ReadSamples(config, config.validation_files);
  IdentifyResult result;
  result.joint = IdentifyJointModule(config.joint, samples, has_validation ? &validation : nullptr);
  const JointModuleSummary& s = result.joint;
  result.report =
      fmt::format("single joint, friction {}, offset {}, {} file(s), {} samples\n",
                  FrictionKindToString(config.joint.friction), config.joint.offset ? "yes" : "no",
                  config.files.size(), samples.tau.size()) +
      s.Report();
  nlohmann::json parameters = nlohmann::json::object();
  for (size_t k = 0; k < s.names.size(); ++k) {
    const auto i = static_cast<Eigen::Index>(k);
    parameters[s.names[k]] = {{"value", s.values(i)}, {"std_error", s.std_errors(i)}};
  }
  result.json = {{"parameters", parameters},
                 {"rmse", s.fit.rmse},
                 {"r2", s.fit.r2},
                 {"num_samples", s.fit.num_samples},
                 {"termination", s.termination},
                 {"iterations", s.iterations}};
  if (s.has_validation) {
    result.json["validation"] = {{"rmse", s.validation.rmse},
                                 {"r2", s.validation.r2},
                                 {"num_samples", s.validation.num_samples}};
  }
  const Eigen::VectorXd fit = PredictJointModule(config.joint, s.values, samples.qd, samples.qdd);
  const Eigen::VectorXd val_fit =
      has_validation ? PredictJointModule(config.joint, s.values, validation.qd, validation.qdd)
                     : Eigen::VectorXd();
  const Eigen::Index n = samples.tau.size(), n_val = has_validation ? validation.tau.size() : 0;
  result.measured.resize(n + n_val);
  result.fitted.resize(n + n_val);
  result.measured.head(n) = samples.tau;
  result.fitted.head(n) = fit;
  if (n_val > 0) {
    result.measured.tail(n_val) = validation.tau;
    result.fitted.tail(n_val) = val_fit;
  }
  result.validation.assign(static_cast<size_t>(samples.tau.size()), false);
  result.validation.resize(static_cast<size_t>(result.measured.size()), true);
  result.warnings = PlausibilityWarnings(config, s, samples.tau - fit);
  result.json["warnings"] = result.warnings;
  result.json["residual_mean"] = (samples.tau - fit).mean();
  return result;
}

namespace {

// The 5 comma-separated numbers of a ResidualsCsv row; false unless the whole line is that
// (blanks around the numbers and a CR of a CRLF file allowed, nothing else after the last).
bool ParseResidualRow(std::string_view line, std::array<double, 5>* v) {
  const char* at = line.data();
  const char* const end = line.data() + line.size();
  auto skip_blanks = [&] {
    while (at != end && (*at == ' ' || *at == '\t' || *at == '\r')) ++at;
  };
  for (size_t k = 0; k < v->size(); ++k) {
    if (k > 0) {
      if (at == end || *at != ',') return false;
      ++at;
    }
    skip_blanks();
    const auto [ptr, ec] = std::from_chars(at, end, (*v)[k]);
    if (ec != std::errc()) return false;
    at = ptr;
    skip_blanks();
  }
  return at == end;
}

}  // namespace

std::vector<plot::Figure> IdentifyFigures(const std::string& residuals_csv) {
  std::ifstream in(residuals_csv);
  if (!in) throw Error(fmt::format("{}: cannot open", residuals_csv));
  std::string line;
  std::getline(in, line);
  if (line != "sample,validation,measured,fitted,residual") {
    throw Error(fmt::format(
        "{}:1: expected the header sample,validation,measured,fitted,residual (dynid identify "
        "--residuals writes it)",
        residuals_csv));
  }
  // [0]: identification rows, [1]: validation rows.
  std::array<plot::Series, 2> measured, fitted, residual;
  for (int number = 2; std::getline(in, line); ++number) {
    std::array<double, 5> v{};
    if (!ParseResidualRow(line, &v)) {
      throw Error(fmt::format("{}:{}: expected 5 numbers", residuals_csv, number));
    }
    const size_t set = v[1] != 0.0 ? 1 : 0;
    measured[set].x.push_back(v[0]);
    measured[set].y.push_back(v[2]);
    fitted[set].x.push_back(v[0]);
    fitted[set].y.push_back(v[3]);
    residual[set].x.push_back(v[0]);
    residual[set].y.push_back(v[4]);
  }
  plot::Figure f;
  f.file = "identification";
  f.title = fmt::format("Identification fit and residuals ({})",
                        fs::path(residuals_csv).filename().string());
  f.columns = 2;
  for (size_t set = 0; set < 2; ++set) {
    if (measured[set].x.empty()) continue;
    const char* name = set == 0 ? "identification" : "validation";
    measured[set].label = "measured";
    fitted[set].label = "fitted";
    residual[set].label = "residual";
    for (plot::Series* s : {&measured[set], &fitted[set], &residual[set]}) s->style = "line";
    plot::Panel fit{fmt::format("fit ({})", name), "sample", "tau", false, false, {}, {}};
    fit.series = {measured[set], fitted[set]};
    plot::Panel res{
        fmt::format("residuals ({})", name), "sample", "tau − fit", false, false, {}, {}};
    res.series = {residual[set]};
    f.panels.push_back(std::move(fit));
    f.panels.push_back(std::move(res));
  }
  if (f.panels.empty()) throw Error(fmt::format("{}: no samples", residuals_csv));
  return {f};
}

std::string ResidualsCsv(const IdentifyResult& result) {
  if (!result.chain.joints.empty() || result.measured.size() == 0) {
    throw Error("residuals CSV: only kind = \"single_joint\" results have them");
  }
  std::string out = "sample,validation,measured,fitted,residual\n";
  Eigen::Index sample = 0;
  for (Eigen::Index i = 0; i < result.measured.size(); ++i) {
    const bool v = result.validation[static_cast<size_t>(i)];
    if (i > 0 && v && !result.validation[static_cast<size_t>(i - 1)]) sample = 0;
    out += fmt::format("{},{},{:.17g},{:.17g},{:.17g}\n", sample++, v ? 1 : 0, result.measured(i),
                       result.fitted(i), result.measured(i) - result.fitted(i));
  }
  return out;
}

}  // namespace dynid::ident
