#include "dynid/train/evaluate.h"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <limits>

#include "dynid/core/enum_names.h"
#include "dynid/core/error.h"
#include "dynid/data/columns.h"
#include "dynid/data/windows.h"
#include "dynid/stats/metrics_json.h"

namespace dynid::train {
namespace {

nlohmann::json MetricsObject(const std::vector<std::string>& outputs,
                             const stats::RegressionMetrics& m) {
  nlohmann::json j;
  j["outputs"] = outputs;
  j.update(stats::RegressionMetricsJson(m));
  return j;
}

// The prediction of every row of one trajectory by a series model (model.network_config.series).
FilePrediction PredictSeriesFile(const TrainedModel& model, const std::string& name,
                                 const PreparedTrajectory<float>& t) {
  FilePrediction fp;
  fp.name = name;
  const Eigen::Index rows = t.X.cols();
  if (rows == 0) throw Error(fmt::format("{}: no rows to predict", name));
  const Eigen::MatrixXd p = model.PredictNormalized(t.X, 1).cast<double>();
  const io::ColumnScaling& os = model.output_scaling;
  const Eigen::Index n_out = p.rows();
  fp.predicted.resize(rows, n_out);
  fp.measured = t.Y_raw.transpose();
  if (t.R.size() > 0) fp.baseline = t.R.transpose();
  for (Eigen::Index r = 0; r < rows; ++r) {
    for (Eigen::Index j = 0; j < n_out; ++j) {
      fp.predicted(r, j) = PredictionInUnits(os, t, j, r, p(j, r));
    }
    fp.rows.push_back(r);
  }
  return fp;
}

// Every input and output column of `model` in every trajectory, naming the file of a missing
// one, before any work.
void CheckColumns(const TrainedModel& model, const data::Dataset& dataset) {
  std::vector<std::string> needed = model.columns.inputs;
  needed.insert(needed.end(), model.columns.outputs.begin(), model.columns.outputs.end());
  for (const data::Trajectory& t : dataset.trajectories) {
    for (const std::string& c : needed) t.ColumnIndex(c);
  }
}

// The prediction of every window of trajectory `ti` of `dataset`, `batch` windows at a time.
FilePrediction PredictWindowedFile(const TrainedModel& model, const data::Dataset& dataset,
                                   const PreparedData<float>& prepared, size_t ti, int batch) {
  data::Dataset one;
  one.trajectories.push_back(dataset.trajectories[ti]);
  std::vector<data::WindowIndex> windows = data::MakeWindows(one, model.window);
  if (windows.empty()) {
    throw Error(fmt::format("{}: {} rows, shorter than the model's window ({} samples)",
                            dataset.trajectories[ti].source, dataset.trajectories[ti].rows(),
                            model.window.length()));
  }
  for (auto& w : windows) w.trajectory = static_cast<int>(ti);
  FilePrediction fp;
  fp.name = dataset.trajectories[ti].name;
  const auto n_out = static_cast<Eigen::Index>(model.columns.outputs.size());
  fp.predicted.resize(static_cast<Eigen::Index>(windows.size()), n_out);
  fp.measured.resize(fp.predicted.rows(), n_out);
  const auto& t = prepared.trajectories[ti];
  if (t.R.size() > 0) fp.baseline.resize(fp.predicted.rows(), n_out);
  const io::ColumnScaling& os = model.output_scaling;
  Eigen::MatrixXf x, y;
  for (size_t first = 0; first < windows.size(); first += static_cast<size_t>(batch)) {
    const size_t n = std::min(static_cast<size_t>(batch), windows.size() - first);
    GatherWindows(prepared, windows, first, n, model.layout(), &x, &y);
    const Eigen::MatrixXf p = model.PredictNormalized(x, static_cast<int>(n));
    for (size_t b = 0; b < n; ++b) {
      const Eigen::Index row = windows[first + b].target;
      const auto r = static_cast<Eigen::Index>(first + b);
      for (Eigen::Index j = 0; j < n_out; ++j) {
        fp.predicted(r, j) = PredictionInUnits(os, t, j, row, p(j, static_cast<Eigen::Index>(b)));
        if (t.R.size() > 0) fp.baseline(r, j) = t.R(j, row);
        fp.measured(r, j) = t.Y_raw(j, row);
      }
      fp.rows.push_back(row);
    }
  }
  return fp;
}

}  // namespace

std::vector<FilePrediction> PredictDataset(const TrainedModel& model, const data::Dataset& given,
                                           const EvaluationOptions& options) {
  if (options.batch < 1) throw Error("evaluation batch must be >= 1");
  if (options.shrink_outside && options.shrink_far) {
    throw Error(
        "shrink the residual either outside the training range or far from the training "
        "rows, not both");
  }
  // A [physics] model computes its τ_RBD columns from q, q̇ (replacing any of those names).
  data::Dataset with_physics;
  if (model.physics) {
    with_physics = given;
    model.physics->AddColumns(&with_physics);
  }
  const data::Dataset& dataset = model.physics ? with_physics : given;
  CheckColumns(model, dataset);
  PreparedData<float> prepared = Prepare<float>(dataset, model.columns, model.window,
                                                model.input_scaling, model.output_scaling);
  std::vector<FilePrediction> out;
  out.reserve(dataset.trajectories.size());
  for (size_t ti = 0; ti < dataset.trajectories.size(); ++ti) {
    if (model.network && model.network_config.series) {
      // A sequence-to-sequence LSTM reads the whole file from a zero state: every row.
      out.push_back(
          PredictSeriesFile(model, dataset.trajectories[ti].name, prepared.trajectories[ti]));
    } else {
      out.push_back(PredictWindowedFile(model, dataset, prepared, ti, options.batch));
    }
    if (options.shrink_outside) {
      ShrinkOutsideEnvelope(model.envelope, model.columns.inputs, dataset.trajectories[ti],
                            &out.back());
    }
    if (options.shrink_far)
      ShrinkFarFromSupport(model.support, dataset.trajectories[ti], &out.back());
  }
  return out;
}

void ShrinkOutsideEnvelope(const InputEnvelope& envelope, const std::vector<std::string>& inputs,
                           const data::Trajectory& t, FilePrediction* p) {
  if (p->baseline.size() == 0) {
    throw Error(
        "shrinking outside the training data needs an ESID model (a residual over tau_RBD)");
  }
  const auto n = static_cast<Eigen::Index>(inputs.size());
  if (envelope.empty()) {
    throw Error(
        "the model file has no input envelope (written before dynid recorded one): retrain it "
        "to shrink outside the training data");
  }
  if (envelope.min.size() != n || envelope.max.size() != n || envelope.scale.size() != n) {
    throw Error(fmt::format("input envelope of {} values for {} inputs", envelope.min.size(), n));
  }
  std::vector<Eigen::Index> idx;
  idx.reserve(inputs.size());
  for (const std::string& c : inputs) idx.push_back(t.ColumnIndex(c));
  p->gain.resize(p->predicted.rows());
  for (Eigen::Index w = 0; w < p->predicted.rows(); ++w) {
    const Eigen::Index row = p->rows[static_cast<size_t>(w)];
    double d2 = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double x = t.values(row, idx[static_cast<size_t>(i)]);
      const double excess = std::max({envelope.min(i) - x, x - envelope.max(i), 0.0});
      if (excess > 0.0) {
        d2 += envelope.scale(i) > 0.0 ? (excess / envelope.scale(i)) * (excess / envelope.scale(i))
                                      : std::numeric_limits<double>::infinity();
      }
    }
    const double gain = 1.0 / (1.0 + d2);
    p->gain(w) = gain;
    p->predicted.row(w) = p->baseline.row(w) + gain * (p->predicted.row(w) - p->baseline.row(w));
  }
}

void ShrinkFarFromSupport(const InputSupport& support, const data::Trajectory& t,
                          FilePrediction* p) {
  if (p->baseline.size() == 0) {
    throw Error(
        "shrinking far from the training data needs an ESID model (a residual over tau_RBD)");
  }
  if (support.empty()) {
    throw Error(
        "the model file has no input support (written before dynid recorded one, or not an "
        "ESID model): retrain it to shrink far from the training data");
  }
  p->distance = NearestSupportDistances(support, GatherRows(t, support.columns, p->rows));
  p->gain.resize(p->predicted.rows());
  for (Eigen::Index w = 0; w < p->predicted.rows(); ++w) {
    const double gain = SupportGain(support, p->distance(w));
    p->gain(w) = gain;
    p->predicted.row(w) = p->baseline.row(w) + gain * (p->predicted.row(w) - p->baseline.row(w));
  }
}

EnsembleCombine StringToEnsembleCombine(const std::string& name) {
  EnsembleCombine c = EnsembleCombine::kMean;
  if (FromName(name, kAllEnsembleCombines, EnsembleCombineToString, &c)) return c;
  throw Error(fmt::format("ensemble combination '{}': expected mean or shrink", name));
}

const char* EnsembleCombineToString(EnsembleCombine c) {
  return c == EnsembleCombine::kMean ? "mean" : "shrink";
}

std::vector<FilePrediction> CombinePredictions(
    const std::vector<std::vector<FilePrediction>>& members, EnsembleCombine combine) {
  if (members.empty()) throw Error("an ensemble needs at least one member");
  if (members.size() == 1) return members.front();
  std::vector<FilePrediction> out = members.front();
  const auto k = static_cast<double>(members.size());
  for (size_t f = 0; f < out.size(); ++f) {
    FilePrediction& p = out[f];
    for (size_t m = 1; m < members.size(); ++m) {
      const FilePrediction& q = members[m].at(f);
      if (q.name != p.name || q.rows != p.rows || q.predicted.cols() != p.predicted.cols() ||
          q.baseline.size() != p.baseline.size()) {
        throw Error(fmt::format(
            "{}: the ensemble's members predict different windows or outputs (every member "
            "needs the same window, outputs and configuration)",
            p.name));
      }
    }
    // Mean and spread (population standard deviation over the members) of the residual each
    // member adds to its own τ_RBD (ESID), or of their whole predictions; the baseline is the
    // members' mean τ_RBD (equal when they share the rigid-body model).
    const bool residual = p.baseline.size() > 0;
    Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(p.predicted.rows(), p.predicted.cols());
    Eigen::MatrixXd sum_sq = sum;
    Eigen::MatrixXd baseline = sum;
    for (const auto& member : members) {
      const FilePrediction& q = member[f];
      const Eigen::MatrixXd r = residual ? Eigen::MatrixXd(q.predicted - q.baseline) : q.predicted;
      sum += r;
      sum_sq += r.cwiseProduct(r);
      if (residual) baseline += q.baseline;
    }
    const Eigen::MatrixXd mean = sum / k;
    p.spread = (sum_sq / k - mean.cwiseProduct(mean)).cwiseMax(0.0).cwiseSqrt();
    if (residual) p.baseline = baseline / k;
    Eigen::MatrixXd kept = mean;
    if (combine == EnsembleCombine::kShrink && residual) {
      const Eigen::ArrayXXd m2 = mean.array().square();
      const Eigen::ArrayXXd gain =
          (m2 + p.spread.array().square() > 0.0).select(m2 / (m2 + p.spread.array().square()), 1.0);
      kept = (mean.array() * gain).matrix();
    }
    p.predicted = residual ? Eigen::MatrixXd(p.baseline + kept) : kept;
  }
  return out;
}

Evaluation Evaluate(const TrainedModel& model, const std::vector<std::string>& paths,
                    const EvaluationOptions& options) {
  return Evaluate(std::vector<const TrainedModel*>{&model}, paths, options, EnsembleCombine::kMean);
}

void CheckEnsembleMembers(const std::vector<const TrainedModel*>& models) {
  if (models.empty()) throw Error("an ensemble needs at least one model");
  const TrainedModel& first = *models.front();
  for (const TrainedModel* m : models) {
    if (m->columns.outputs != first.columns.outputs ||
        m->columns.configuration != first.columns.configuration) {
      throw Error(fmt::format(
          "the ensemble's members differ: {} ({}) against {} ({}); every member needs the same "
          "outputs, in the same order, and the same configuration",
          data::CompactColumnNames(m->columns.outputs),
          ModelConfigurationToString(m->columns.configuration),
          data::CompactColumnNames(first.columns.outputs),
          ModelConfigurationToString(first.columns.configuration)));
    }
  }
}

Evaluation Evaluate(const std::vector<const TrainedModel*>& models,
                    const std::vector<std::string>& paths, const EvaluationOptions& options,
                    EnsembleCombine combine) {
  CheckEnsembleMembers(models);
  data::ReadOptions ro;
  ro.on_bad_row = options.on_bad_row;
  ro.require_same_columns = false;
  data::ReadSummary summary;
  data::Dataset dataset = data::ReadDataset(paths, ro, &summary);
  Evaluation e;
  for (const data::TrajectorySummary& t : summary.trajectories) {
    for (const data::DroppedRow& d : t.dropped) e.dropped.push_back(d.message);
  }
  e.outputs = models.front()->columns.outputs;
  std::vector<std::vector<FilePrediction>> members;
  members.reserve(models.size());
  for (const TrainedModel* m : models) members.push_back(PredictDataset(*m, dataset, options));
  stats::MetricsAccumulator all;
  Eigen::VectorXd spread_sum = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(e.outputs.size()));
  double gain_sum = 0.0;
  for (const FilePrediction& p : CombinePredictions(members, combine)) {
    all.Add(p.measured, p.predicted);
    e.per_file.emplace_back(p.name, stats::ComputeRegressionMetrics(p.measured, p.predicted));
    if (options.threshold > 0.0) e.exceeds_row.push_back(FirstExceedance(p, options.threshold));
    e.windows += p.predicted.rows();
    if (p.spread.size() > 0) spread_sum += p.spread.colwise().sum().transpose();
    if (p.gain.size() > 0) {
      gain_sum += p.gain.sum();
      e.file_gain_mean.push_back(p.gain.mean());
    }
  }
  e.overall = all.Result();
  e.shrink_outside = options.shrink_outside;
  e.shrink_far = options.shrink_far;
  if ((e.shrink_outside || e.shrink_far) && e.windows > 0)
    e.gain_mean = gain_sum / static_cast<double>(e.windows);
  e.threshold = options.threshold;
  e.members = static_cast<int>(models.size());
  if (e.members > 1) {
    // Shrinking acts on ESID residuals; other models are averaged, and the result says so.
    const bool residual = models.front()->columns.configuration == ModelConfiguration::kEsid;
    e.combine = EnsembleCombineToString(residual ? combine : EnsembleCombine::kMean);
    for (Eigen::Index j = 0; j < spread_sum.size(); ++j) {
      e.spread_mean.push_back(spread_sum(j) / static_cast<double>(e.windows));
    }
  }
  return e;
}

std::string EvaluationJson(const Evaluation& e) {
  nlohmann::json j = MetricsObject(e.outputs, e.overall);
  nlohmann::json per = nlohmann::json::object();
  for (size_t i = 0; i < e.per_file.size(); ++i) {
    const auto& [name, m] = e.per_file[i];
    nlohmann::json f = MetricsObject(e.outputs, m);
    f.erase("outputs");
    if (i < e.exceeds_row.size()) f["exceeds_row"] = e.exceeds_row[i];
    if (i < e.file_gain_mean.size()) f["shrink_gain_mean"] = e.file_gain_mean[i];
    per[name] = f;
  }
  if (e.threshold > 0.0) j["threshold"] = e.threshold;
  j["per_file"] = per;
  j["windows"] = e.windows;
  j["dropped_rows"] = e.dropped.size();
  if (e.shrink_outside || e.shrink_far) {
    j[e.shrink_far ? "shrink_far" : "shrink_outside"] = true;
    j["shrink_gain_mean"] = e.gain_mean;
  }
  if (e.members > 1) {
    j["members"] = e.members;
    j["combine"] = e.combine;
    j["spread_mean"] = e.spread_mean;
  }
  return j.dump();
}

Eigen::Index FirstExceedance(const FilePrediction& p, double threshold) {
  for (Eigen::Index k = 0; k < p.predicted.rows(); ++k) {
    if ((p.predicted.row(k) - p.measured.row(k)).cwiseAbs().maxCoeff() > threshold) {
      return p.rows[static_cast<size_t>(k)];
    }
  }
  return -1;
}

std::string EvaluationTable(const Evaluation& e) {
  std::string s =
      fmt::format("{:<24} {:>10} {:>10} {:>8} {:>8}\n", "output", "MAE", "RMSE", "r2", "fit %");
  for (size_t j = 0; j < e.outputs.size(); ++j) {
    s +=
        fmt::format("{:<24} {:>10.4f} {:>10.4f} {:>8.4f} {:>8.2f}\n", e.outputs[j],
                    e.overall.mae[j], e.overall.rmse[j], e.overall.r2[j], e.overall.fit_percent[j]);
  }
  s +=
      fmt::format("{:<24} {:>10.4f} {:>10.4f} {:>8.4f} {:>8.2f}   (r2 global {:.4f}, {} windows)\n",
                  "mean", e.overall.mae_mean, e.overall.rmse_mean, e.overall.r2_mean,
                  e.overall.fit_percent_mean, e.overall.r2_global, e.windows);
  if (e.members > 1) {
    s += fmt::format("ensemble of {} models ({}); mean spread per output:", e.members, e.combine);
    for (double v : e.spread_mean) s += fmt::format(" {:.4g}", v);
    s += "\n";
  }
  if (e.shrink_outside) {
    s += fmt::format(
        "residual shrunk outside the training data: mean gain {:.4f} (1 = every target row "
        "inside the training range)\n",
        e.gain_mean);
  }
  if (e.shrink_far) {
    s += fmt::format(
        "residual shrunk far from the training rows: mean gain {:.4f} (1 = every target row "
        "within the distance a held-out training trajectory keeps)\n",
        e.gain_mean);
  }
  if (e.per_file.size() > 1 || !e.exceeds_row.empty()) {
    s += e.exceeds_row.empty()
             ? "\nper file: mean MAE, r2 global\n"
             : fmt::format("\nper file: mean MAE, r2 global, first row with an error above {:g}\n",
                           e.threshold);
    for (size_t i = 0; i < e.per_file.size(); ++i) {
      const auto& [name, m] = e.per_file[i];
      s += fmt::format("  {:<52} {:>8.4f} {:>8.4f}", name, m.mae_mean, m.r2_global);
      if (i < e.exceeds_row.size()) {
        s += e.exceeds_row[i] >= 0 ? fmt::format(" {:>6}", e.exceeds_row[i]) : "   none";
      }
      s += "\n";
    }
  }
  return s;
}

std::string PredictionCsv(const FilePrediction& p, const std::vector<std::string>& outputs) {
  std::string s = "row";
  for (const std::string& o : outputs) s.append(",").append(o).append("_pred,").append(o);
  if (p.spread.size() > 0) {
    for (const std::string& o : outputs) s += "," + o + "_spread";
  }
  if (p.gain.size() > 0) s += ",shrink_gain";
  if (p.distance.size() > 0) s += ",support_distance";
  s += "\n";
  for (Eigen::Index r = 0; r < p.predicted.rows(); ++r) {
    s += std::to_string(p.rows[static_cast<size_t>(r)]);
    for (Eigen::Index j = 0; j < p.predicted.cols(); ++j) {
      s += fmt::format(",{:.9g},{:.9g}", p.predicted(r, j), p.measured(r, j));
    }
    for (Eigen::Index j = 0; j < p.spread.cols(); ++j) s += fmt::format(",{:.9g}", p.spread(r, j));
    if (p.gain.size() > 0) s += fmt::format(",{:.9g}", p.gain(r));
    if (p.distance.size() > 0) s += fmt::format(",{:.9g}", p.distance(r));
    s += "\n";
  }
  return s;
}

}  // namespace dynid::train
