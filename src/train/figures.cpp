#include "dynid/train/figures.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "dynid/core/error.h"
#include "dynid/data/reader.h"
#include "dynid/train/evaluate.h"
#include "dynid/train/model_store.h"

namespace dynid::train {
namespace {

namespace fs = std::filesystem;

// history.csv: epoch,train_loss,val_loss,seconds (trainer.cpp writes it).
plot::Figure LearningCurveFigure(const fs::path& run_dir) {
  const fs::path path = run_dir / "history.csv";
  std::ifstream in(path);
  if (!in) throw Error(fmt::format("{}: cannot open (not a `dynid train` folder?)", path.string()));
  std::string line;
  std::getline(in, line);
  if (line.rfind("epoch,train_loss,val_loss", 0) != 0) {
    throw Error(
        fmt::format("{}:1: expected the header epoch,train_loss,val_loss,seconds", path.string()));
  }
  plot::Series train{"train", {}, {}, {}, "line+markers"};
  plot::Series val{"validation", {}, {}, {}, "line+markers"};
  for (int number = 2; std::getline(in, line); ++number) {
    if (line.empty()) continue;
    double epoch = 0, tl = 0, vl = 0;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream fields(line);
    std::string t, v;
    if (!(fields >> epoch >> t >> v)) {
      throw Error(fmt::format("{}:{}: expected epoch,train_loss,val_loss", path.string(), number));
    }
    // nan/inf (no validation windows, a diverged epoch) are left out of the log-scale axis.
    tl = std::strtod(t.c_str(), nullptr);
    vl = std::strtod(v.c_str(), nullptr);
    if (std::isfinite(tl) && tl > 0) {
      train.x.push_back(epoch);
      train.y.push_back(tl);
    }
    if (std::isfinite(vl) && vl > 0) {
      val.x.push_back(epoch);
      val.y.push_back(vl);
    }
  }
  plot::Figure f;
  f.file = "learning_curve";
  f.title = fmt::format("Learning curve of {}", run_dir.filename().string());
  plot::Panel p{"loss (normalised MSE)", "epoch", "loss", false, true, {}, {}};
  p.series.push_back(std::move(train));
  if (!val.x.empty()) p.series.push_back(std::move(val));
  f.panels.push_back(std::move(p));
  return f;
}

}  // namespace

bool RunFigureOptions::IsValid(std::string* error) const {
  if (max_samples < 1) {
    if (error != nullptr) *error = "max_samples must be >= 1";
    return false;
  }
  return true;
}

std::vector<plot::Figure> RunFigures(const fs::path& run_dir, const RunFigureOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw Error(error);
  std::vector<plot::Figure> figures = {LearningCurveFigure(run_dir)};
  if (options.data.empty()) return figures;
  const TrainedModel model = LoadTrainedModel(run_dir / "model.h5");
  const data::Dataset d = data::ReadDataset(options.data, {}, nullptr);
  data::Dataset first;
  first.trajectories.push_back(d.trajectories.front());
  const FilePrediction p = PredictDataset(model, first, {}).front();
  const double dt = first.trajectories.front().dt;
  const Eigen::Index n = std::min<Eigen::Index>(p.predicted.rows(), options.max_samples);
  plot::Figure compare, resid;
  compare.file = "predicted";
  compare.title = fmt::format("Predicted and measured on {} ({} samples)", p.name, n);
  resid.file = "residuals";
  resid.title = fmt::format("Residuals (measured − predicted) on {}", p.name);
  for (size_t o = 0; o < model.columns.outputs.size(); ++o) {
    const auto j = static_cast<Eigen::Index>(o);
    const std::string& name = model.columns.outputs[o];
    plot::Panel pc{name, dt > 0 ? "time [s]" : "sample", name, false, false, {}, {}};
    plot::Panel pr = pc;
    plot::Series measured{"measured", {}, {}, {}, "line"};
    plot::Series predicted{"predicted", {}, {}, {}, "line"};
    plot::Series residual{"measured − predicted", {}, {}, {}, "line"};
    for (Eigen::Index i = 0; i < n; ++i) {
      const auto row = static_cast<double>(p.rows[static_cast<size_t>(i)]);
      const double x = dt > 0 ? row * dt : row;
      measured.x.push_back(x);
      measured.y.push_back(p.measured(i, j));
      predicted.x.push_back(x);
      predicted.y.push_back(p.predicted(i, j));
      residual.x.push_back(x);
      residual.y.push_back(p.measured(i, j) - p.predicted(i, j));
    }
    pc.series = {std::move(measured), std::move(predicted)};
    pr.series = {std::move(residual)};
    compare.panels.push_back(std::move(pc));
    resid.panels.push_back(std::move(pr));
  }
  figures.push_back(std::move(compare));
  figures.push_back(std::move(resid));
  return figures;
}

}  // namespace dynid::train
