#include "dynid/train/evaluate.h"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "dynid/core/error.h"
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

}  // namespace

std::vector<FilePrediction> PredictDataset(const TrainedModel& model, const data::Dataset& given,
                                           const EvaluationOptions& options) {
  if (options.batch < 1) throw Error("evaluation batch must be >= 1");
  // A [physics] model computes its τ_RBD columns from q, q̇ (replacing any of those names).
  data::Dataset with_physics;
  if (model.physics) {
    with_physics = given;
    model.physics->AddColumns(&with_physics);
  }
  const data::Dataset& dataset = model.physics ? with_physics : given;
  // Check every column is there, naming the file, before any work.
  std::vector<std::string> needed = model.columns.inputs;
  needed.insert(needed.end(), model.columns.outputs.begin(), model.columns.outputs.end());
  for (const data::Trajectory& t : dataset.trajectories) {
    for (const std::string& c : needed) t.ColumnIndex(c);
  }
  PreparedData<float> prepared = Prepare<float>(dataset, model.columns, model.window,
                                                model.input_scaling, model.output_scaling);
  std::vector<FilePrediction> out;
  Eigen::MatrixXf x, y;
  const io::ColumnScaling& os = model.output_scaling;
  for (size_t ti = 0; ti < dataset.trajectories.size(); ++ti) {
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
    for (size_t first = 0; first < windows.size(); first += static_cast<size_t>(options.batch)) {
      const size_t n = std::min(static_cast<size_t>(options.batch), windows.size() - first);
      GatherWindows(prepared, windows, first, n, model.layout(), &x, &y);
      const Eigen::MatrixXf p = model.PredictNormalized(x, static_cast<int>(n));
      for (size_t b = 0; b < n; ++b) {
        const Eigen::Index row = windows[first + b].target;
        const auto r = static_cast<Eigen::Index>(first + b);
        for (Eigen::Index j = 0; j < n_out; ++j) {
          double v = p(j, static_cast<Eigen::Index>(b));
          if (os.kind != "none") v = os.offset(j) + os.scale(j) * v;
          if (t.R.size() > 0) v += t.R(j, row);
          fp.predicted(r, j) = v;
          fp.measured(r, j) = t.Y_raw(j, row);
        }
        fp.rows.push_back(row);
      }
    }
    out.push_back(std::move(fp));
  }
  return out;
}

Evaluation Evaluate(const TrainedModel& model, const std::vector<std::string>& paths,
                    const EvaluationOptions& options) {
  data::ReadOptions ro;
  ro.on_bad_row = options.on_bad_row;
  ro.require_same_columns = false;
  data::ReadSummary summary;
  data::Dataset dataset = data::ReadDataset(paths, ro, &summary);
  Evaluation e;
  for (const data::TrajectorySummary& t : summary.trajectories) {
    for (const data::DroppedRow& d : t.dropped) e.dropped.push_back(d.message);
  }
  e.outputs = model.columns.outputs;
  stats::MetricsAccumulator all;
  for (const FilePrediction& p : PredictDataset(model, dataset, options)) {
    all.Add(p.measured, p.predicted);
    e.per_file.emplace_back(p.name, stats::ComputeRegressionMetrics(p.measured, p.predicted));
    e.windows += p.predicted.rows();
  }
  e.overall = all.Result();
  return e;
}

std::string EvaluationJson(const Evaluation& e) {
  nlohmann::json j = MetricsObject(e.outputs, e.overall);
  nlohmann::json per = nlohmann::json::object();
  for (const auto& [name, m] : e.per_file) {
    nlohmann::json f = MetricsObject(e.outputs, m);
    f.erase("outputs");
    per[name] = f;
  }
  j["per_file"] = per;
  j["windows"] = e.windows;
  j["dropped_rows"] = e.dropped.size();
  return j.dump();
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
  if (e.per_file.size() > 1) {
    s += "\nper file: mean MAE, r2 global\n";
    for (const auto& [name, m] : e.per_file) {
      s += fmt::format("  {:<52} {:>8.4f} {:>8.4f}\n", name, m.mae_mean, m.r2_global);
    }
  }
  return s;
}

std::string PredictionCsv(const FilePrediction& p, const std::vector<std::string>& outputs) {
  std::string s = "row";
  for (const std::string& o : outputs) s += "," + o + "_pred," + o;
  s += "\n";
  for (Eigen::Index r = 0; r < p.predicted.rows(); ++r) {
    s += std::to_string(p.rows[static_cast<size_t>(r)]);
    for (Eigen::Index j = 0; j < p.predicted.cols(); ++j) {
      s += fmt::format(",{:.9g},{:.9g}", p.predicted(r, j), p.measured(r, j));
    }
    s += "\n";
  }
  return s;
}

}  // namespace dynid::train
