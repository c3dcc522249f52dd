#include "dynid/ident/identify.h"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>

#include "dynid/core/error.h"
#include "dynid/data/reader.h"
#include "dynid/io/config.h"

namespace dynid::ident {
namespace {

namespace fs = std::filesystem;

// [section] files = [...] (relative to `dir`, itself relative to the configuration's folder),
// or every *.csv in `dir` when `files` is absent.
std::vector<std::string> DataFiles(io::Config* config, const std::string& section, bool required) {
  const std::string dir_key = section + ".dir", files_key = section + ".files";
  const fs::path dir = config->GetPath(dir_key, config->directory());
  std::vector<std::string> files = config->GetStrings(files_key, {});
  std::vector<std::string> out;
  if (files.empty() && config->Has(dir_key)) {
    if (!fs::is_directory(dir)) {
      throw Error(fmt::format("{}: key '{}': '{}' is not a folder", config->source(), dir_key,
                              dir.string()));
    }
    for (const auto& entry : fs::directory_iterator(dir)) {
      if (entry.path().extension() == ".csv") out.push_back(entry.path().string());
    }
    std::sort(out.begin(), out.end());
  }
  for (const std::string& f : files) {
    const fs::path p = fs::path(f).is_absolute() ? fs::path(f) : dir / f;
    out.push_back(p.lexically_normal().string());
  }
  if (out.empty() && required) {
    throw Error(fmt::format("{}: [{}] needs 'files' or a 'dir' holding *.csv files",
                            config->source(), section));
  }
  return out;
}

double Positive(io::Config* config, const std::string& key, double fallback) {
  const double v = config->GetDouble(key, fallback);
  if (!(v > 0.0))
    throw Error(fmt::format("{}: key '{}' must be positive, got {}", config->source(), key, v));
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
        a = DifferentiateCentral(v, t);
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

}  // namespace

Eigen::VectorXd DifferentiateCentral(const Eigen::VectorXd& x, const Eigen::VectorXd& t) {
  const Eigen::Index n = x.size();
  if (t.size() != n || n < 2) {
    throw Error(
        fmt::format("differentiation needs at least 2 samples and as many times ({} "
                    "and {})",
                    n, t.size()));
  }
  for (Eigen::Index i = 1; i < n; ++i) {
    if (!(t(i) > t(i - 1))) {
      throw Error(fmt::format("time is not strictly increasing at sample {} ({} after {})", i, t(i),
                              t(i - 1)));
    }
  }
  Eigen::VectorXd d(n);
  d(0) = (x(1) - x(0)) / (t(1) - t(0));
  d(n - 1) = (x(n - 1) - x(n - 2)) / (t(n - 1) - t(n - 2));
  for (Eigen::Index i = 1; i + 1 < n; ++i) d(i) = (x(i + 1) - x(i - 1)) / (t(i + 1) - t(i - 1));
  return d;
}

IdentifyConfig LoadIdentifyConfig(const std::string& path,
                                  const std::vector<std::string>& overrides) {
  io::Config config = io::Config::FromFile(path, overrides);
  IdentifyConfig out;
  out.source = config.source();
  out.kind = config.GetChoice("model.kind", "single_joint", {"single_joint"});
  const std::string friction =
      config.GetChoice("model.friction", "coulomb_viscous", {"coulomb_viscous", "stribeck"});
  StringToFrictionKind(friction, &out.joint.friction);
  out.joint.offset = config.GetBool("model.offset", false);
  const std::string sign = config.GetChoice("model.sign", "exact", {"exact", "dead_band", "tanh"});
  StringToSignMode(sign, &out.joint.sign.mode);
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

  const std::string loss = config.GetChoice("solver.loss", "none", {"none", "huber", "cauchy"});
  StringToLossKind(loss, &out.joint.loss);
  out.joint.loss_scale = Positive(&config, "solver.loss_scale", out.joint.loss_scale);
  const std::int64_t iterations = config.GetInt("solver.max_iterations", out.joint.max_iterations);
  if (iterations < 1 || iterations > 1000000) {
    throw Error(fmt::format("{}: key 'solver.max_iterations' must be in [1, 1000000], got {}",
                            out.source, iterations));
  }
  out.joint.max_iterations = static_cast<int>(iterations);
  config.CheckAllUsed();
  std::string error;
  if (!out.joint.IsValid(&error)) throw Error(out.source + ": " + error);
  return out;
}

IdentifyResult RunIdentify(const IdentifyConfig& config) {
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
  return result;
}

}  // namespace dynid::ident
