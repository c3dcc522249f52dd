// dynid train / eval / predict: the learning commands. Thin: parse, call dynid::train, print.
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "command.h"
#include "dynid/core/error.h"
#include "dynid/io/atomic_file.h"
#include "dynid/io/config.h"
#include "dynid/train/evaluate.h"
#include "dynid/train/trainer.h"

namespace dynid::cli {
namespace {

std::atomic<bool> g_stop{false};
extern "C" void OnStopSignal(int /*signal*/) { g_stop.store(true); }

struct TrainArgs {
  std::string config;
  std::vector<std::string> sets;
  std::string out;
  bool resume = false;
  bool force = false;
  bool quiet = false;
};

void RunTrain(const TrainArgs& a) {
  io::Config c = io::Config::FromFile(a.config, a.sets);
  train::TrainConfig tc = train::TrainConfig::FromConfig(c);
  train::TrainOptions o;
  o.out_dir = a.out;
  o.resume = a.resume;
  o.force = a.force;
  o.progress = !a.quiet;
  // --quiet: warnings and errors only (the run's notes, such as the [physics] line, are info).
  if (a.quiet) spdlog::set_level(spdlog::level::warn);
  o.stop = &g_stop;
  // SIGINT and SIGTERM are valid signals: std::signal cannot fail here.
  (void)std::signal(SIGINT, OnStopSignal);
  (void)std::signal(SIGTERM, OnStopSignal);
  train::TrainSummary s = train::Train(tc, o);
  (void)std::signal(SIGINT, SIG_DFL);
  (void)std::signal(SIGTERM, SIG_DFL);
  if (s.termination == train::TrainTermination::kInterrupted) throw Error(s.message);
  if (a.quiet) return;  // the files are the result; warnings and errors still reach stderr
  Print(s.BriefReport() + "\n");
  Print(fmt::format("wrote {}/model.h5, metrics.json, history.csv\n", a.out));
}

struct EvalArgs {
  std::vector<std::string> models;
  std::vector<std::string> data;
  bool json = false;
  std::string on_bad_row = "error";
  std::string combine = "mean";
  double threshold = 0.0;
  bool shrink_outside = false;
  bool shrink_far = false;
};

// Every --model, loaded (an ensemble when there are several).
std::vector<train::TrainedModel> LoadModels(const std::vector<std::string>& paths) {
  std::vector<train::TrainedModel> models;
  models.reserve(paths.size());
  for (const std::string& p : paths) models.push_back(train::LoadTrainedModel(p));
  return models;
}

// --shrink-outside needs every model's input envelope: refused before any prediction, naming
// the model file.
// --shrink-far needs every model's input support with its distance scale.
void CheckEnvelopes(const std::vector<train::TrainedModel>& models,
                    const std::vector<std::string>& paths, bool shrink_outside, bool shrink_far) {
  for (size_t i = 0; i < models.size(); ++i) {
    if (shrink_outside && models[i].envelope.empty()) {
      throw Error(paths[i] +
                  ": --shrink-outside: the model file has no input envelope (written before "
                  "dynid recorded one); retrain it");
    }
    if (shrink_far && models[i].support.empty()) {
      throw Error(paths[i] +
                  ": --shrink-far: the model file has no input support (not an ESID model, or "
                  "written before dynid recorded one); retrain it");
    }
    if (shrink_far && !(models[i].support.length > 0.0)) {
      throw Error(paths[i] +
                  ": --shrink-far: the model was trained on one trajectory without a held-out "
                  "one, so its support has no distance scale; train on two or more recordings");
    }
  }
}

std::vector<const train::TrainedModel*> Pointers(const std::vector<train::TrainedModel>& models) {
  std::vector<const train::TrainedModel*> out;
  out.reserve(models.size());
  for (const train::TrainedModel& m : models) out.push_back(&m);
  return out;
}

void RunEval(const EvalArgs& a) {
  const std::vector<train::TrainedModel> models = LoadModels(a.models);
  CheckEnvelopes(models, a.models, a.shrink_outside, a.shrink_far);
  train::EvaluationOptions o;
  o.on_bad_row = data::StringToOnBadRow(a.on_bad_row);
  o.threshold = a.threshold;
  o.shrink_outside = a.shrink_outside;
  o.shrink_far = a.shrink_far;
  train::Evaluation e =
      train::Evaluate(Pointers(models), a.data, o, train::StringToEnsembleCombine(a.combine));
  if (!e.dropped.empty()) {
    // On stderr, so that --json stays one document on stdout.
    std::string note = fmt::format("dynid eval: skipped {} malformed rows (--on-bad-row skip):\n",
                                   e.dropped.size());
    const std::size_t shown = std::min<std::size_t>(e.dropped.size(), 5);
    for (std::size_t i = 0; i < shown; ++i) note += "  " + e.dropped[i] + "\n";
    if (shown < e.dropped.size())
      note += fmt::format("  ... and {} more\n", e.dropped.size() - shown);
    Print(note, stderr);
  }
  if (a.json) {
    Print(train::EvaluationJson(e) + "\n");
  } else {
    Print(train::EvaluationTable(e));
  }
}

struct PredictArgs {
  std::vector<std::string> models;
  std::string data;
  std::string out;
  std::string on_bad_row = "error";
  std::string combine = "mean";
  bool shrink_outside = false;
  bool shrink_far = false;
};

void RunPredict(const PredictArgs& a) {
  const std::vector<train::TrainedModel> models = LoadModels(a.models);
  train::CheckEnsembleMembers(Pointers(models));
  CheckEnvelopes(models, a.models, a.shrink_outside, a.shrink_far);
  data::ReadOptions ro;
  ro.on_bad_row = data::StringToOnBadRow(a.on_bad_row);
  data::Dataset d = data::ReadDataset({a.data}, ro, nullptr);
  if (d.trajectories.size() != 1) {
    throw Error(a.data + ": predict takes one file (" + std::to_string(d.trajectories.size()) +
                " trajectories found); use eval for folders");
  }
  train::EvaluationOptions o;
  o.shrink_outside = a.shrink_outside;
  o.shrink_far = a.shrink_far;
  std::vector<std::vector<train::FilePrediction>> members;
  members.reserve(models.size());
  for (const train::TrainedModel& m : models) members.push_back(train::PredictDataset(m, d, o));
  const std::vector<train::FilePrediction> p =
      train::CombinePredictions(members, train::StringToEnsembleCombine(a.combine));
  io::WriteFileAtomic(a.out, train::PredictionCsv(p.front(), models.front().columns.outputs));
  Print(fmt::format("wrote {} predictions to {}\n", p.front().predicted.rows(), a.out));
}

constexpr const char* kShrinkOutsideHelp =
    "ESID models: multiply the learned residual over tau_RBD by 1/(1 + d^2), d^2 the squared "
    "distance of the target row's inputs outside the training range in training standard "
    "deviations (kept inside the range, halved one deviation outside it; JSON: "
    "shrink_gain_mean)";

constexpr const char* kShrinkFarHelp =
    "ESID models: multiply the learned residual over tau_RBD by 1/(1 + max(d/l - 1, 0)^2), d "
    "the distance of the target row's q, qd to the nearest training row in training standard "
    "deviations and l the distance 95% of a held-out training trajectory keeps (kept within l, "
    "halved at 2l; catches motions inside every column's range that no training row resembles; "
    "JSON: shrink_gain_mean)";

void SetupTrainCommands(CLI::App& app) {
  auto targs = std::make_shared<TrainArgs>();
  CLI::App* t = app.add_subcommand(
      "train",
      "Train a model from a TOML configuration (docs/training.md lists every key).\n"
      "Writes DIR/model.h5 (the model, docs/model-format.md), DIR/metrics.json (final losses,\n"
      "validation MAE/RMSE per output in the outputs' units, GRU stability residuals, window\n"
      "counts, wall time), DIR/history.csv (epoch,train_loss,val_loss,seconds) and\n"
      "DIR/checkpoint.h5 (every training.checkpoint_every epochs and on Ctrl-C/SIGTERM).\n"
      "Example: dynid train --config experiments/baxter/nid.toml --out runs/nid");
  t->add_option("--config", targs->config, "TOML configuration file")->required();
  t->add_option("--set", targs->sets,
                "Override a key: --set training.epochs=50 --set data.dir=PATH (repeatable)");
  t->add_option("--out", targs->out, "Output folder (created if missing)")->required();
  t->add_flag(
      "--resume", targs->resume,
      "Continue from DIR/checkpoint.h5; ends with the same weights as an uninterrupted run");
  t->add_flag("--force", targs->force,
              "Replace the run DIR holds (its model.h5, metrics.json, history.csv, "
              "checkpoint.h5); without it such a DIR is refused");
  t->add_flag("--quiet", targs->quiet,
              "No progress and no summary line (warnings and errors still go to stderr)");
  t->callback([targs] { RunTrain(*targs); });

  auto eargs = std::make_shared<EvalArgs>();
  CLI::App* e = app.add_subcommand(
      "eval",
      "Evaluate a trained model on recordings: MAE, RMSE and r² per output in the outputs'\n"
      "units, their means, the global r² of the Baxter study's code, per file and overall.\n"
      "With --json one object: {\"outputs\", \"mae\", \"mae_mean\", \"rmse\", \"r2\", "
      "\"r2_mean\",\n"
      "\"r2_global\", \"per_file\": {file: {same fields}}}; for an ensemble also \"members\",\n"
      "\"combine\" and \"spread_mean\" (the members' mean standard deviation per output).");
  e->add_option("--model", eargs->models,
                "model.h5 written by dynid train; repeat it for an ensemble (e.g. one model per "
                "training seed): the members' predictions are combined (--combine) and their "
                "spread reported")
      ->required();
  e->add_option("--combine", eargs->combine,
                "ensembles: mean of the members, or shrink (ESID: the mean residual r times "
                "r^2/(r^2 + spread^2), so that where the members disagree the rigid-body model "
                "is left)")
      ->check(CLI::IsMember(NamesOf(train::kAllEnsembleCombines, train::EnsembleCombineToString)))
      ->capture_default_str();
  e->add_option("--data", eargs->data, "Recording files or folders")->required();
  e->add_flag("--json", eargs->json, "Print one JSON object");
  AddOnBadRowOption(e, &eargs->on_bad_row, "error (default) or skip malformed rows");
  e->add_option("--threshold", eargs->threshold,
                "contact detection by prediction error (the hexapod study's Fig. 7): per file, "
                "the first target row where |predicted - measured| of any output exceeds this "
                "(JSON: per_file.<file>.exceeds_row, -1 for none)")
      ->check(CLI::NonNegativeNumber);
  CLI::Option* outside = e->add_flag("--shrink-outside", eargs->shrink_outside, kShrinkOutsideHelp);
  e->add_flag("--shrink-far", eargs->shrink_far, kShrinkFarHelp)->excludes(outside);
  e->callback([eargs] { RunEval(*eargs); });

  auto pargs = std::make_shared<PredictArgs>();
  CLI::App* p = app.add_subcommand(
      "predict",
      "Predict the outputs of one recording and write them beside the measured ones as CSV:\n"
      "row,<out>_pred,<out>,... (row = 0-based data row of the window's target).");
  p->add_option("--model", pargs->models,
                "model.h5 written by dynid train; repeat it for an ensemble (adds <out>_spread "
                "columns: the members' standard deviation)")
      ->required();
  p->add_option("--combine", pargs->combine, "ensembles: mean or shrink (as dynid eval)")
      ->check(CLI::IsMember(NamesOf(train::kAllEnsembleCombines, train::EnsembleCombineToString)))
      ->capture_default_str();
  p->add_option("--data", pargs->data, "One recording file")->required();
  p->add_option("--out", pargs->out, "Output CSV file")->required();
  AddOnBadRowOption(p, &pargs->on_bad_row, "error (default) or skip malformed rows");
  CLI::Option* p_outside =
      p->add_flag("--shrink-outside", pargs->shrink_outside,
                  std::string(kShrinkOutsideHelp) + "; adds a shrink_gain column");
  p->add_flag("--shrink-far", pargs->shrink_far,
              std::string(kShrinkFarHelp) + "; adds shrink_gain and support_distance columns")
      ->excludes(p_outside);
  p->callback([pargs] { RunPredict(*pargs); });
}

}  // namespace

DYNID_REGISTER_COMMAND(10, SetupTrainCommands);

}  // namespace dynid::cli
