// `dynid rbd`: rigid-body inverse dynamics of recorded trajectories from a URDF. Appends
// tau_rbd_<joint> columns to every file and, on request, compares them with the measured
// torques. The dynamics are dynid::rbd's; reading, differentiation and filtering dynid::data's;
// the metrics dynid::stats'. This file parses options, maps columns and prints.
#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "command.h"
#include "dynid/core/atomic_file.h"
#include "dynid/core/error.h"
#include "dynid/data/filters.h"
#include "dynid/data/reader.h"
#include "dynid/data/text_io.h"
#include "dynid/rbd/regressor.h"
#include "dynid/rbd/torques.h"
#include "dynid/rbd/urdf.h"
#include "dynid/stats/metrics.h"

namespace dynid::cli {
namespace {

using Json = nlohmann::ordered_json;

struct RbdArguments {
  std::string urdf;
  std::string base = "left_arm_mount";
  std::string tip = "left_hand";
  std::vector<std::string> data;
  std::string out;
  std::string params;
  std::string q_pattern = "ang_{joint}";
  std::string qd_pattern = "vel_{joint}";
  std::string tau_pattern = "torq_{joint}";
  double filter_hz = 0.0;
  double dt = 0.0;
  std::string on_bad_row = "error";
  bool report = false;
  bool json = false;
};

std::string ColumnName(const std::string& pattern, const std::string& joint) {
  const auto at = pattern.find("{joint}");
  if (at == std::string::npos) {
    throw Error("column pattern '" + pattern + "' has no {joint}");
  }
  std::string out = pattern;
  out.replace(at, 7, joint);
  return out;
}

Eigen::MatrixXd Columns(const data::Trajectory& t, const std::string& pattern,
                        const std::vector<std::string>& joints) {
  Eigen::MatrixXd out(t.rows(), static_cast<Eigen::Index>(joints.size()));
  for (size_t j = 0; j < joints.size(); ++j) {
    out.col(static_cast<Eigen::Index>(j)) =
        t.values.col(t.ColumnIndex(ColumnName(pattern, joints[j])));
  }
  return out;
}

// The identified-parameter file (docs/rbd.md):
//   {"parameters": {"left_s0.m": {"value": 5.7}, "left_s1.fc": {"value": 0.8}, ...},
//    "stribeck_velocity": 0.01, "stribeck_exponent": 2.0}
// Every friction kind gets columns; a joint gets a spring column if "<joint>.k" is given.
// Names not in the file keep the URDF's inertias and zero friction.
struct ParameterFile {
  rbd::RegressorLayout layout;
  Eigen::VectorXd pi;
  int given = 0;
};

ParameterFile ReadParameterFile(const std::string& path, const rbd::Model& model) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open the parameter file");
  Json root;
  try {
    root = Json::parse(in);
  } catch (const Json::parse_error& e) {
    throw Error(path + ": not valid JSON (" + e.what() + ")");
  }
  if (!root.is_object() || !root.contains("parameters") || !root["parameters"].is_object()) {
    throw Error(path + ": expected an object with a \"parameters\" object");
  }
  rbd::RegressorOptions options;
  options.coulomb = options.viscous = options.offset = options.stribeck = true;
  for (const char* key : {"stribeck_velocity", "stribeck_exponent"}) {
    if (!root.contains(key)) continue;
    if (!root[key].is_number()) throw Error(path + ": \"" + key + "\" must be a number");
    (std::string(key) == "stribeck_velocity" ? options.stribeck_velocity
                                             : options.stribeck_exponent) = root[key].get<double>();
  }
  std::vector<std::pair<std::string, double>> values;
  for (const auto& [name, entry] : root["parameters"].items()) {
    if (!entry.is_object() || !entry.contains("value") || !entry["value"].is_number()) {
      throw Error(path + ": parameters.\"" + name +
                  "\" must be an object with a numeric \"value\"");
    }
    values.emplace_back(name, entry["value"].get<double>());
    const std::string suffix = ".k";
    if (name.size() > suffix.size() && name.ends_with(suffix)) {
      const std::string joint = name.substr(0, name.size() - suffix.size());
      if (model.JointIndex(joint) < 0) {
        throw Error(path + ": unknown parameter '" + name + "' (no joint '" + joint + "')");
      }
      options.spring_joints.push_back(joint);
    }
  }
  rbd::RegressorLayout layout(model, options);
  Eigen::VectorXd pi =
      rbd::ParametersFromNames(layout, rbd::DefaultParameters(model, layout), values, path);
  return {std::move(layout), std::move(pi), static_cast<int>(values.size())};
}

Json MetricsJson(const stats::RegressionMetrics& m) {
  return {{"mae", m.mae},
          {"mae_mean", m.mae_mean},
          {"rmse", m.rmse},
          {"r2", m.r2},
          {"r2_mean", m.r2_mean},
          {"r2_global", m.r2_global},
          {"nmse", m.nmse},
          {"nrmse", m.nrmse},
          {"fit_percent", m.fit_percent},
          {"fit_percent_mean", m.fit_percent_mean}};
}

void PrintReport(const std::vector<std::string>& joints, const stats::RegressionMetrics& m,
                 const std::string& title, std::FILE* to) {
  std::fprintf(to, "%s\n", title.c_str());
  std::fprintf(to, "  %-12s %10s %10s %10s\n", "joint", "MAE [Nm]", "RMSE [Nm]", "r2");
  for (size_t j = 0; j < joints.size(); ++j) {
    std::fprintf(to, "  %-12s %10.4f %10.4f %10.4f\n", joints[j].c_str(), m.mae[j], m.rmse[j],
                 m.r2[j]);
  }
  std::fprintf(to, "  %-12s %10.4f %10.4f %10.4f   (r2 global %.4f)\n", "mean", m.mae_mean,
               m.rmse_mean, m.r2_mean, m.r2_global);
}

void RunRbd(const RbdArguments& args) {
  const rbd::Model model = rbd::LoadUrdfChain(args.urdf, args.base, args.tip);
  const std::vector<std::string> joints = model.JointNames();
  std::unique_ptr<ParameterFile> params;
  if (!args.params.empty()) {
    params = std::make_unique<ParameterFile>(ReadParameterFile(args.params, model));
  }

  data::ReadOptions read;
  read.on_bad_row = data::StringToOnBadRow(args.on_bad_row);
  read.dt = args.dt;
  data::ReadSummary summary;
  data::Dataset dataset = data::ReadDataset(args.data, read, &summary);
  for (const auto& t : summary.trajectories) {
    for (const auto& d : t.dropped) {
      std::fprintf(stderr, "dynid rbd: skipped %s\n", d.message.c_str());
    }
  }

  const std::string qdd_method =
      args.filter_hz > 0.0
          ? fmt::format(
                "central differences of {} after a zero-phase 2nd-order Butterworth "
                "low-pass at {:g} Hz (filtfilt)",
                args.qd_pattern, args.filter_hz)
          : fmt::format("central differences of {} (unfiltered)", args.qd_pattern);
  const bool compare = args.report || args.json;
  if (!args.out.empty()) std::filesystem::create_directories(args.out);

  stats::MetricsAccumulator all;
  Json per_file = Json::object();
  std::vector<std::pair<std::string, stats::RegressionMetrics>> file_metrics;
  for (size_t f = 0; f < dataset.trajectories.size(); ++f) {
    data::Trajectory& t = dataset.trajectories[f];
    if (!(t.dt > 0.0)) {
      throw Error(t.source + ": the sampling period is unknown; give it with --dt");
    }
    const Eigen::MatrixXd q = Columns(t, args.q_pattern, joints);
    const Eigen::MatrixXd qd = Columns(t, args.qd_pattern, joints);
    const Eigen::MatrixXd qd_for_qdd =
        args.filter_hz > 0.0
            ? data::FiltFilt(data::ButterworthLowPass2(args.filter_hz, 1.0 / t.dt), qd)
            : qd;
    const Eigen::MatrixXd qdd = data::CentralDifference(qd_for_qdd, t.dt);
    const Eigen::MatrixXd tau =
        params ? rbd::TrajectoryTorques(model, params->layout, params->pi, q, qd, qdd)
               : rbd::TrajectoryTorques(model, q, qd, qdd);
    if (compare) {
      const Eigen::MatrixXd measured = Columns(t, args.tau_pattern, joints);
      all.Add(measured, tau);
      file_metrics.emplace_back(t.name, stats::ComputeRegressionMetrics(measured, tau));
    }
    if (!args.out.empty()) {
      for (size_t j = 0; j < joints.size(); ++j) {
        t.AddColumn("tau_rbd_" + joints[j], tau.col(static_cast<Eigen::Index>(j)));
      }
      const std::filesystem::path out_path = std::filesystem::path(args.out) / t.name;
      const std::filesystem::path input[] = {t.source};
      CheckNotAnInput(out_path, input);
      const char delimiter = summary.trajectories[f].delimiter == "comma" ? ',' : ' ';
      data::WriteTextFile(out_path.string(), t, delimiter);
    }
  }

  std::fprintf(stderr, "dynid rbd: %s from '%s' to '%s', %d joints, %s; qdd: %s\n",
               args.urdf.c_str(), args.base.c_str(), args.tip.c_str(), model.nq(),
               params ? fmt::format("{} parameters from {}", params->given, args.params).c_str()
                      : "URDF inertias, no friction",
               qdd_method.c_str());
  if (!compare) return;
  const stats::RegressionMetrics total = all.Result();
  if (args.report) {
    // With --json stdout holds the JSON document alone.
    std::FILE* to = args.json ? stderr : stdout;
    for (const auto& [name, m] : file_metrics) PrintReport(joints, m, name, to);
    PrintReport(joints, total,
                fmt::format("all {} files ({} samples)", file_metrics.size(), all.samples()), to);
  }
  if (args.json) {
    Json out;
    out["outputs"] = joints;
    const Json totals = MetricsJson(total);
    for (auto& [key, value] : totals.items()) out[key] = value;
    out["samples"] = all.samples();
    out["qdd"] = qdd_method;
    out["parameters"] = params ? args.params : "urdf";
    for (const auto& [name, m] : file_metrics) {
      per_file[name] = MetricsJson(m);
    }
    out["per_file"] = per_file;
    std::puts(out.dump(2).c_str());
  }
}

void SetupRbdCommand(CLI::App& app) {
  auto args = std::make_shared<RbdArguments>();
  CLI::App* command = app.add_subcommand(
      "rbd",
      "Rigid-body inverse dynamics of recorded trajectories from a URDF.\n"
      "Loads the serial chain --base → --tip (fixed links merged), computes\n"
      "tau = M(q) qdd + C(q, qd) qd + g(q) (RNEA) for every sample, with qdd from central\n"
      "differences of the velocities (optionally low-passed first), appends columns\n"
      "tau_rbd_<joint> and writes each file to --out under its own name, in its own\n"
      "delimiter. --report / --json compare with the measured torques (MAE, RMSE, r2).\n"
      "Columns map to URDF joint names through patterns: {joint} is the joint name.");
  command->add_option("--urdf", args->urdf, "URDF file of the robot")->required();
  command->add_option("--base", args->base, "base link of the chain")->capture_default_str();
  command->add_option("--tip", args->tip, "tip link of the chain")->capture_default_str();
  command->add_option("--data", args->data, "recorded trajectories: files or folders")->required();
  command->add_option("--out", args->out,
                      "folder for the trajectories with tau_rbd_<joint> appended (created)");
  command->add_option("--params", args->params,
                      "identified parameters (JSON, see docs/rbd.md) instead of the URDF's");
  command->add_option("--q", args->q_pattern, "joint position column pattern")
      ->capture_default_str();
  command->add_option("--qd", args->qd_pattern, "joint velocity column pattern")
      ->capture_default_str();
  command->add_option("--tau", args->tau_pattern, "measured torque column pattern")
      ->capture_default_str();
  command
      ->add_option("--filter-hz", args->filter_hz,
                   "low-pass the velocities (2nd-order Butterworth, zero phase) at this "
                   "cut-off before differentiating; 0 = no filter")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  command
      ->add_option("--dt", args->dt,
                   "sampling period [s]; 0 = estimate from positions and velocities")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  command
      ->add_option("--on-bad-row", args->on_bad_row,
                   "a malformed row (e.g. truncated) is an error or is skipped (listed on "
                   "stderr)")
      ->check(CLI::IsMember({"error", "skip"}))
      ->capture_default_str();
  command->add_flag("--report", args->report,
                    "print MAE, RMSE and r2 per joint, per file and overall (on stderr with "
                    "--json)");
  command->add_flag("--json", args->json,
                    "print one JSON object: outputs, mae, mae_mean, rmse, r2, r2_mean, r2_global, "
                    "per_file");
  command->callback([args] {
    if (args->out.empty() && !args->report && !args->json) {
      throw CLI::RequiredError("--out, --report or --json");
    }
    RunRbd(*args);
  });
}

}  // namespace

DYNID_REGISTER_COMMAND(60, SetupRbdCommand);

}  // namespace dynid::cli
