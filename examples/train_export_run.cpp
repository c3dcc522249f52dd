// Train a model through dynid's C++ API, export it, and run it in the header-only runtime as
// a control loop would: one sample per tick, the torque of the window's target sample out.
// Checks the runtime against the engine's predictions (what `dynid predict` prints).
//
//   train_export_run <shared dir> <work dir>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "dynid/data/reader.h"
#include "dynid/io/config.h"
#include "dynid/runtime/export.h"
#include "dynid/runtime/json.h"
#include "dynid/runtime/models.h"
#include "dynid/train/evaluate.h"
#include "dynid/train/trainer.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s <shared dir> <work dir>\n", argv[0]);
    return 2;
  }
  const std::string shared = argv[1];
  const std::filesystem::path work = argv[2];
  const std::string recording = "sin_XYZ_8s_T2_Tz_4T_r5_ang_vel_torq.csv";
  try {
    // 1. Train a small MLP (window 2 past + t + 2 future) on one Baxter recording.
    const std::string toml =
        "[model]\nkind = \"mlp\"\nhidden = [32]\n"
        "[data]\ndir = \"" +
        shared + "/datasets/baxter/train\"\nfiles = [\"" + recording +
        "\"]\npast = 2\nfuture = 2\non_bad_row = \"skip\"\n"
        "[training]\nepochs = 3\nbatch = 64\n";
    dynid::io::Config config = dynid::io::Config::FromString(toml, "example", work);
    dynid::train::TrainOptions options;
    options.out_dir = work / "run";
    options.progress = false;
    const dynid::train::TrainSummary summary =
        dynid::train::Train(dynid::train::TrainConfig::FromConfig(config), options);
    std::printf("%s\n", summary.BriefReport().c_str());

    // 2. Export: JSON for the runtime, and the C header a microcontroller would compile.
    const std::filesystem::path model_file = work / "run" / "model.h5";
    dynid::runtime::ExportOptions json;
    json.format = dynid::runtime::ExportFormat::kJson;
    dynid::runtime::ExportModelFile(model_file, work / "model.json", json);
    dynid::runtime::ExportOptions c;
    c.format = dynid::runtime::ExportFormat::kC;
    c.name = "baxter_mlp";
    dynid::runtime::ExportModelFile(model_file, work / "baxter_mlp.h", c);

    // 3. Run the exported model sample by sample, as a controller would.
    dynid::runtime::AnyModel model(dynid::runtime::ReadModelJson(work / "model.json"));
    const dynid::train::TrainedModel trained = dynid::train::LoadTrainedModel(model_file);
    dynid::data::ReadOptions ro;
    ro.on_bad_row = dynid::data::OnBadRow::kSkip;
    const dynid::data::Dataset data =
        dynid::data::ReadDataset({shared + "/datasets/baxter/train/" + recording}, ro, nullptr);
    const dynid::data::Trajectory& t = data.trajectories.front();
    const std::vector<dynid::train::FilePrediction> engine =
        dynid::train::PredictDataset(trained, data, {});
    std::vector<float> x(static_cast<size_t>(model.num_inputs()));
    std::vector<float> y(static_cast<size_t>(model.num_outputs()));
    double worst = 0.0;
    Eigen::Index compared = 0;
    const auto& p = engine.front();
    const Eigen::VectorXd scale = p.measured.array().square().colwise().mean().sqrt();
    for (Eigen::Index r = 0; r < t.rows(); ++r) {
      for (size_t j = 0; j < x.size(); ++j) {
        x[j] = static_cast<float>(t.values(r, t.ColumnIndex(trained.columns.inputs[j])));
      }
      if (!model.Step(x.data(), y.data())) continue;
      const Eigen::Index w = r - model.latency() - p.rows.front();  // engine window index
      for (Eigen::Index j = 0; j < p.predicted.cols(); ++j) {
        const double b = p.predicted(w, j);
        worst = std::max(worst,
                         std::abs(y[static_cast<size_t>(j)] - b) / std::max(std::abs(b), scale(j)));
      }
      ++compared;
    }
    std::printf("runtime vs engine: %ld windows, max relative error %.2e\n",
                static_cast<long>(compared), worst);
    return compared == p.predicted.rows() && worst <= 1e-5 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
}
