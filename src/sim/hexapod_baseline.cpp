#include "dynid/sim/hexapod_baseline.h"

#include <fmt/format.h>
#include <Eigen/Cholesky>
#include <Eigen/QR>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>

#include "dynid/core/error.h"
#include "dynid/data/columns.h"
#include "dynid/data/reader.h"
#include "dynid/io/config.h"
#include "dynid/rbd/algorithms.h"
#include "dynid/sim/common.h"
#include "dynid/stats/metrics_json.h"

namespace dynid::sim {
namespace {

constexpr const char* kBaselineJoints[3] = {"coxa", "femur", "tibia"};

HexapodLegOptions ReadLegOptions(const HexapodBaselineOptions& o) {
  io::Config config =
      o.config.empty()
          ? io::Config::FromString("", "<defaults>", std::filesystem::current_path(), o.overrides)
          : io::Config::FromFile(o.config, o.overrides);
  Keys keys(&config, nullptr);
  HexapodLegOptions leg;
  leg.Bind(&keys);
  config.CheckAllUsed();
  std::string error;
  if (!leg.IsValid(&error)) throw Error(keys.source() + ": " + error);
  return leg;
}

}  // namespace

HexapodBaseline::HexapodBaseline(const HexapodLegOptions& leg, int history, int horizon, double dt)
    : model_(HexapodLegModel(leg)),
      data_(model_),
      servo_(leg.servo),
      modification_(leg.modification),
      history_(history),
      horizon_(horizon) {
  if (leg.modification.loosen_tibia) {
    throw Error("hexapod baseline: the loose tibia (preset loosen_t) is not modelled");
  }
  if (history < 2 || horizon < 1 || !(dt > 0.0)) {
    throw Error(
        fmt::format("hexapod baseline: needs history >= 2, horizon >= 1 and dt > 0 "
                    "(got {}, {}, {})",
                    history, horizon, dt));
  }
  steps_ = std::max(1, static_cast<int>(std::lround(horizon * dt * leg.control_rate)));
  h_ = horizon * dt / steps_;
  // Least-squares polynomial (degree 2, or 1 through two samples) in the time since the last
  // sample: its value and slope at 0 are fixed linear combinations of the samples.
  const int degree = std::min(2, history - 1);
  Eigen::MatrixXd v(history, degree + 1);
  for (int k = 0; k < history; ++k) {
    const double t = (k - (history - 1)) * dt;
    for (int p = 0; p <= degree; ++p) v(k, p) = std::pow(t, p);
  }
  const Eigen::MatrixXd pinv = v.completeOrthogonalDecomposition().pseudoInverse();
  position_weights_ = pinv.row(0).transpose();
  velocity_weights_ = pinv.row(1).transpose();
}

Eigen::Vector3d HexapodBaseline::Predict(const Eigen::Ref<const Eigen::Matrix3Xd>& real,
                                         const Eigen::Vector3d& des) {
  if (real.cols() != history_) {
    throw Error(fmt::format("hexapod baseline: {} measurements given, the model takes {}",
                            real.cols(), history_));
  }
  Eigen::Vector3d q = real * position_weights_;
  Eigen::Vector3d qd = real * velocity_weights_;
  const double armature = servo_.Armature(), damping = servo_.Damping();
  const double friction = servo_.FrictionLoss(), per_volt = servo_.TorquePerVolt();
  for (int s = 0; s < steps_; ++s) {
    Eigen::Vector3d tau;
    for (int i = 0; i < 3; ++i) {
      const double v = std::clamp(servo_.kp * (des(i) - Quantize(q(i), servo_.resolution)),
                                  -servo_.max_voltage, servo_.max_voltage);
      tau(i) = per_volt * v - damping * qd(i) -
               modification_.rubber_stiffness[static_cast<size_t>(i)] *
                   (q(i) - modification_.rubber_rest[static_cast<size_t>(i)]);
    }
    tau -= rbd::NonLinearEffects(model_, data_, q, qd);
    Eigen::Matrix3d m = rbd::MassMatrix(model_, data_, q);
    m.diagonal().array() += armature;
    Eigen::Vector3d next = qd + h_ * m.ldlt().solve(tau);
    // Dry friction as an impulse over the step, per joint (the armature dominates M's
    // diagonal): it brings the velocity to rest rather than through zero.
    for (int i = 0; i < 3; ++i) {
      const double dv = h_ * friction / m(i, i);
      next(i) = std::abs(next(i)) <= dv ? 0.0 : next(i) - std::copysign(dv, next(i));
    }
    qd = next;
    q += h_ * qd;
  }
  return q;
}

std::string HexapodBaseline::Description() const {
  return fmt::format(
      "hexapod leg baseline (eq. 1-2, Tables 1-2): quadratic state fit over {} samples, {} "
      "Euler steps of {:.3g} ms to {} samples ahead",
      history_, steps_, 1e3 * h_, horizon_);
}

bool HexapodBaselineOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& e) {
    if (error != nullptr) *error = e;
    return false;
  };
  if (data.empty()) return fail("--data must name at least one recording");
  if (history < 2) return fail(fmt::format("--history must be >= 2, got {}", history));
  if (horizon < 1) return fail(fmt::format("--horizon must be >= 1, got {}", horizon));
  if (!(threshold >= 0.0)) return fail(fmt::format("--threshold must be >= 0, got {}", threshold));
  for (const std::string* p : {&des, &real}) {
    if (p->find("{joint}") == std::string::npos) {
      return fail(fmt::format("column pattern '{}' needs {{joint}}", *p));
    }
  }
  return true;
}

nlohmann::ordered_json HexapodBaselineSummary::ToJson() const {
  nlohmann::ordered_json j;
  j["outputs"] = outputs;
  const nlohmann::json metrics = stats::RegressionMetricsJson(overall);
  for (const auto& [k, v] : metrics.items()) j[k] = v;
  nlohmann::ordered_json per = nlohmann::ordered_json::object();
  for (size_t i = 0; i < per_file.size(); ++i) {
    nlohmann::json f = stats::RegressionMetricsJson(per_file[i].second);
    if (i < exceeds_row.size()) f["exceeds_row"] = exceeds_row[i];
    per[per_file[i].first] = f;
  }
  j["per_file"] = per;
  if (threshold > 0.0) j["threshold"] = threshold;
  j["predictions"] = predictions;
  j["microseconds_per_prediction"] = microseconds_per_prediction;
  j["model"] = model;
  return j;
}

std::string HexapodBaselineSummary::Report() const {
  std::string s = fmt::format("{}\n{} predictions, {:.3g} us each\n", model, predictions,
                              microseconds_per_prediction);
  for (size_t j = 0; j < outputs.size(); ++j) {
    s += fmt::format("  {}: MAE {:.6g} RMSE {:.6g}\n", outputs[j], overall.mae[j], overall.rmse[j]);
  }
  s += fmt::format("cumulative MAE {:.6g} (the joints' MAE summed), mean {:.6g}\n",
                   overall.mae_cumulative, overall.mae_mean);
  return s;
}

HexapodBaselineSummary RunHexapodBaseline(const HexapodBaselineOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw Error(error);
  const HexapodLegOptions leg = ReadLegOptions(options);
  data::ReadOptions ro;
  ro.on_bad_row = options.on_bad_row;
  const data::Dataset dataset = data::ReadDataset(options.data, ro, nullptr);
  HexapodBaselineSummary summary;
  for (const char* joint : kBaselineJoints) {
    summary.outputs.push_back(data::JointColumnName(options.real, joint));
  }
  const std::vector<std::string> joints(std::begin(kBaselineJoints), std::end(kBaselineJoints));
  stats::MetricsAccumulator all;
  double seconds = 0.0;
  for (const data::Trajectory& t : dataset.trajectories) {
    if (!(t.dt > 0.0)) {
      throw Error(
          fmt::format("{}: no sampling period (give the recording a 't' column)", t.source));
    }
    const Eigen::MatrixXd real = data::JointColumns(t, options.real, joints);
    const Eigen::MatrixXd des = data::JointColumns(t, options.des, joints);
    const Eigen::Index n = options.history, m = options.horizon;
    const Eigen::Index count = t.rows() - (n - 1) - m;
    if (count <= 0) {
      throw Error(fmt::format("{}: {} rows; the baseline needs more than history + horizon = {}",
                              t.source, t.rows(), n + m - 1));
    }
    HexapodBaseline model(leg, options.history, options.horizon, t.dt);
    summary.model = model.Description();
    const Eigen::Matrix3Xd real_t = real.transpose();
    Eigen::MatrixXd predicted(count, 3), measured(count, 3);
    const auto start = std::chrono::steady_clock::now();
    for (Eigen::Index k = 0; k < count; ++k) {
      const Eigen::Index last = k + n - 1;  // the newest measurement
      predicted.row(k) =
          model.Predict(real_t.middleCols(k, n), des.row(last).transpose()).transpose();
    }
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    measured = real.middleRows(n - 1 + m, count);
    all.Add(measured, predicted);
    summary.per_file.emplace_back(t.name, stats::ComputeRegressionMetrics(measured, predicted));
    if (options.threshold > 0.0) {
      Eigen::Index row = -1;
      for (Eigen::Index k = 0; k < count && row < 0; ++k) {
        if ((predicted.row(k) - measured.row(k)).cwiseAbs().maxCoeff() > options.threshold) {
          row = k + n - 1 + m;  // the target's data row
        }
      }
      summary.exceeds_row.push_back(row);
    }
    summary.predictions += count;
  }
  summary.overall = all.Result();
  summary.threshold = options.threshold;
  summary.microseconds_per_prediction = 1e6 * seconds / static_cast<double>(summary.predictions);
  return summary;
}

}  // namespace dynid::sim
