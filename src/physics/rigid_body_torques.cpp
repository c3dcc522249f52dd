#include "dynid/physics/rigid_body_torques.h"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "dynid/core/atomic_file.h"
#include "dynid/core/error.h"
#include "dynid/data/columns.h"
#include "dynid/data/filters.h"
#include "dynid/data/text_io.h"
#include "dynid/rbd/torques.h"
#include "dynid/rbd/urdf.h"
#include "dynid/stats/metrics_json.h"

namespace dynid::physics {
namespace {

// Sets the columns `names` of t to the columns of tau, replacing columns of those names.
void SetColumns(const std::vector<std::string>& names, const Eigen::MatrixXd& tau,
                data::Trajectory* t) {
  for (size_t j = 0; j < names.size(); ++j) {
    const auto c = static_cast<Eigen::Index>(j);
    const Eigen::Index at = t->FindColumn(names[j]);
    if (at >= 0) {
      t->values.col(at) = tau.col(c);
    } else {
      t->AddColumn(names[j], tau.col(c));
    }
  }
}

}  // namespace

RigidBodyTorques::RigidBodyTorques(PhysicsOptions options) : options_(std::move(options)) {
  std::string error;
  if (!options_.IsValid(&error)) throw Error(error);
  model_ = rbd::ParseUrdfChain(options_.urdf_text, options_.base, options_.tip, {}, options_.urdf);
  joints_ = model_.JointNames();
  if (!options_.parameters.empty()) {
    parameters_ = rbd::ParametersOnModel(
        rbd::ParseParameterFile(options_.parameters_text, options_.parameters), model_);
  }
}

std::vector<std::string> RigidBodyTorques::ColumnNames() const {
  std::vector<std::string> names;
  for (const std::string& j : joints_) names.push_back(data::JointColumnName(options_.column, j));
  return names;
}

std::vector<std::string> RigidBodyTorques::TorqueColumnNames() const {
  std::vector<std::string> names;
  for (const std::string& j : joints_) names.push_back(data::JointColumnName(options_.tau, j));
  return names;
}

std::string RigidBodyTorques::ModelDescription() const {
  return fmt::format(
      "{} from '{}' to '{}', {} joints, {}", options_.urdf, options_.base, options_.tip,
      model_.nq(),
      parameters_ ? fmt::format("{} parameters from {}", parameters_->given, options_.parameters)
                  : std::string("URDF inertias, no friction"));
}

std::string RigidBodyTorques::AccelerationDescription() const {
  const std::string delay = options_.kinematics_delay != 0.0
                                ? fmt::format("; kinematics read {:g} s later than the torques",
                                              options_.kinematics_delay)
                                : std::string();
  if (!options_.qdd.empty()) return "the columns " + options_.qdd + delay;
  return data::DescribeAccelerationEstimate(options_.qd, options_.filter_hz) + delay;
}

Eigen::MatrixXd RigidBodyTorques::Compute(const data::Trajectory& t) const {
  Eigen::MatrixXd q = data::JointColumns(t, options_.q, joints_);
  Eigen::MatrixXd qd = data::JointColumns(t, options_.qd, joints_);
  const bool estimate = options_.qdd.empty();
  const double dt = options_.dt > 0.0 ? options_.dt : t.dt;
  if ((estimate || options_.kinematics_delay != 0.0) && !(dt > 0.0)) {
    throw Error(t.source + ": the sampling period is unknown, so " +
                (estimate ? "q̈ cannot be estimated" : "the kinematics delay cannot be applied") +
                "; give it (dynid rbd --dt, data.dt in a training config)");
  }
  if ((estimate || options_.kinematics_delay != 0.0) && options_.dt > 0.0 && t.dt > 0.0 &&
      std::abs(t.dt / options_.dt - 1.0) > kRateTolerance) {
    throw Error(fmt::format(
        "{}: sampled every {:g} s; the model's rigid-body part was made for {:g} s (more than "
        "{:g}% apart: another rate)",
        t.source, t.dt, options_.dt, 100.0 * kRateTolerance));
  }
  Eigen::MatrixXd qdd;
  if (!estimate) {
    qdd = data::JointColumns(t, options_.qdd, joints_);
  } else {
    try {
      qdd = data::EstimateAcceleration(qd, dt, options_.filter_hz);
    } catch (const Error& e) {
      throw Error(t.source + ": " + e.what());
    }
  }
  if (options_.kinematics_delay != 0.0) {
    // q̈ estimated before the shift, as dynid identify does (the filter and the difference see
    // the recording's own rows).
    const double shift = options_.kinematics_delay / dt;
    q = data::ReadAhead(q, shift);
    qd = data::ReadAhead(qd, shift);
    qdd = data::ReadAhead(qdd, shift);
  }
  return parameters_
             ? rbd::TrajectoryTorques(model_, parameters_->layout, parameters_->pi, q, qd, qdd)
             : rbd::TrajectoryTorques(model_, q, qd, qdd);
}

void RigidBodyTorques::AddColumns(data::Dataset* dataset) const {
  const std::vector<std::string> names = ColumnNames();
  for (data::Trajectory& t : dataset->trajectories) SetColumns(names, Compute(t), &t);
}

nlohmann::ordered_json InverseDynamicsResult::Json() const {
  nlohmann::ordered_json out;
  out["outputs"] = joints;
  if (total) {
    const nlohmann::json metrics = stats::RegressionMetricsJson(*total);
    for (const auto& [key, value] : metrics.items()) out[key] = value;
  }
  out["samples"] = samples;
  out["qdd"] = acceleration_description;
  out["parameters"] = parameters.empty() ? std::string("urdf") : parameters;
  out["model"] = model_description;
  nlohmann::ordered_json files = nlohmann::ordered_json::object();
  for (const auto& [name, m] : per_file) files[name] = stats::RegressionMetricsJson(m);
  out["per_file"] = files;
  return out;
}

InverseDynamicsResult RunInverseDynamics(const InverseDynamicsOptions& options) {
  const RigidBodyTorques torques(options.physics);
  InverseDynamicsResult result;
  result.joints = torques.joints();
  result.model_description = torques.ModelDescription();
  result.acceleration_description = torques.AccelerationDescription();
  result.parameters = options.physics.parameters;

  data::ReadOptions read;
  read.on_bad_row = options.on_bad_row;
  read.dt = options.dt;
  data::ReadSummary summary;
  data::Dataset dataset = data::ReadDataset(options.data, read, &summary);
  for (const auto& t : summary.trajectories) {
    for (const auto& d : t.dropped) result.skipped_rows.push_back(d.message);
  }
  stats::MetricsAccumulator all;
  const std::vector<std::string> names = torques.ColumnNames();
  for (data::Trajectory& t : dataset.trajectories) {
    const Eigen::MatrixXd tau = torques.Compute(t);
    if (options.compare) {
      const Eigen::MatrixXd measured = data::JointColumns(t, options.tau, result.joints);
      all.Add(measured, tau);
      result.per_file.emplace_back(t.name, stats::ComputeRegressionMetrics(measured, tau));
    }
    if (!options.out.empty()) SetColumns(names, tau, &t);
  }
  if (options.compare) {
    result.total = all.Result();
    result.samples = all.samples();
  }
  if (options.out.empty()) return result;
  // Every output checked before the first is written.
  std::vector<std::filesystem::path> inputs;
  for (const data::Trajectory& t : dataset.trajectories) inputs.emplace_back(t.source);
  for (const data::Trajectory& t : dataset.trajectories) {
    CheckNotAnInput(std::filesystem::path(options.out) / t.name, inputs);
  }
  std::filesystem::create_directories(options.out);
  // One result: a failure at the k-th file (a full disk) leaves none of them.
  OutputSet outputs;
  for (size_t f = 0; f < dataset.trajectories.size(); ++f) {
    const data::Trajectory& t = dataset.trajectories[f];
    const std::filesystem::path path = std::filesystem::path(options.out) / t.name;
    const char delimiter = summary.trajectories[f].delimiter == data::Delimiter::kComma ? ',' : ' ';
    data::WriteTextFile(path.string(), t, delimiter);  // atomic, naming `path` on failure
    outputs.Add(path);
    result.written.push_back(path.string());
  }
  outputs.Commit();
  return result;
}

}  // namespace dynid::physics
