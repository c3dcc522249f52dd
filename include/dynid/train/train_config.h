// The configuration of a training run (`dynid train --config FILE.toml`), as typed structs
// with defaults and checks. docs/training.md lists every key; FromConfig rejects unknown ones.
#ifndef DYNID_TRAIN_TRAIN_CONFIG_H_
#define DYNID_TRAIN_TRAIN_CONFIG_H_

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "dynid/data/normalizer.h"
#include "dynid/data/reader.h"
#include "dynid/io/config.h"
#include "dynid/nn/model.h"
#include "dynid/optim/adam.h"
#include "dynid/physics/physics_options.h"

namespace dynid::train {

// The configuration's choices, parsed once by FromConfig. Each XToString gives the spelling of
// the configuration files (and of model.h5, run.json); each StringToX throws dynid::Error
// naming the allowed values.
// The model kinds are nn's (nn::ModelKind, nn::ModelKindToString, nn::StringToModelKind).
using nn::ModelKind;
using nn::ModelKindToString;
using nn::StringToModelKind;
enum class ModelConfiguration { kNid, kSid, kEsid };
enum class StabilityResidual { kIss, kDiss };
enum class SequenceMode { kWindow, kSeries };
enum class SplitKind { kShuffle, kTrajectory, kChronological };
enum class OptimizerKind { kAdam, kLm };
// A column scaling: a normaliser, or none ("none").
using Normalization = std::optional<data::NormalizerKind>;

const char* ModelConfigurationToString(ModelConfiguration configuration);
ModelConfiguration StringToModelConfiguration(std::string_view s);
const char* SequenceModeToString(SequenceMode mode);
SequenceMode StringToSequenceMode(std::string_view s);
std::string NormalizationToString(const Normalization& normalization);  // "none", "zscore", ...
// The other choices (stability residual, split and optimizer kind, optimizer.l2_mode, which is
// optim::WeightDecayTypeToString's spelling) are read by FromConfig only.

// Recurrent kinds (model.units applies).
bool IsRecurrent(ModelKind kind);
// brnn, brnn_lstm: a window around the target (past and future halves).
bool IsBidirectional(ModelKind kind);
// mlp, relu: feed-forward networks on the flattened window.
bool IsFeedForward(ModelKind kind);
// ols, poly: closed-form least squares.
bool IsLinear(ModelKind kind);

// [model]
struct ModelSpec {
  // brnn: forward GRU over the past half + t, backward GRU over the future half + t (the Baxter
  // study); gru: unidirectional, past half + t only; brnn_lstm: brnn with LSTM cells;
  // lstm: stacked LSTM over the whole window (the hydraulic-arm study); mlp / relu: dense
  // networks on the flattened window; ols / poly: linear least squares on the flattened window
  // (poly adds squares and cross products).
  ModelKind kind = ModelKind::kBrnn;
  // nid: inputs → τ; sid: inputs + τ_RBD → τ; esid: inputs + τ_RBD → τ − τ_RBD, predicting
  // τ_RBD + output.
  ModelConfiguration configuration = ModelConfiguration::kNid;
  std::vector<std::int64_t> units{64};  // recurrent layer sizes (per direction for brnn)
  std::vector<std::int64_t> hidden;     // dense hidden widths (mlp 64-128-64, relu 100, lstm head)
  // hidden dense activation: tanh | sigmoid | relu | leaky_relu | linear
  nn::Activation activation = nn::Activation::kTanh;
  double leaky_slope = 0.01;
  double dropout = 0.0;            // on the hidden dense layers / recurrent outputs (training only)
  double stability_weight = 0.0;   // λ of the GRU stability penalty λ·Σ max(ν + ε, 0)
  double stability_margin = 0.05;  // ε
  StabilityResidual stability = StabilityResidual::kIss;  // which residual the penalty uses
  double ridge = 0.0;  // ols / poly: ridge λ (0 = plain least squares)

  bool IsValid(std::string* error) const;
};

// [data]
struct DataSpec {
  std::filesystem::path dir;            // folder with the recordings (data.dir)
  std::vector<std::string> files{"*"};  // file globs inside dir
  std::vector<std::string> inputs{"ang_left_*", "vel_left_*"};  // column names or globs
  std::vector<std::string> outputs{"torq_left_*"};
  std::vector<std::string> rbd{"tau_rbd_left_*"};  // τ_RBD columns (sid / esid)
  std::int64_t past = 5;                           // samples before the target instant
  std::int64_t future = 5;                         // samples after it
  std::int64_t stride = 1;
  std::int64_t offset = 0;  // predict the output `offset` samples after the window's last input
  // window: many-to-one on windows of past + 1 + future samples; series: sequence to sequence
  // (model.kind lstm, past = future = 0): the LSTM reads each whole training series from a
  // zero state and predicts the outputs at every step, batches of whole series.
  SequenceMode sequence = SequenceMode::kWindow;
  data::OnBadRow on_bad_row = data::OnBadRow::kError;
  double dt = 0.0;  // sampling period [s]; 0 = estimate
  // Training-set selections, applied to the training windows after the split (the studies'
  // training-size sweeps). At most one segment length may be set (0 = off).
  double segment_seconds = 0.0;      // one random contiguous segment of this duration
  std::int64_t segment_samples = 0;  // ... or of this many target samples
  std::int64_t segment_seed = -1;    // its seed; -1 = split.seed
  double fraction = 1.0;             // the first fraction of each training trajectory's windows
  // Held-out recordings (files or folders) that the saved model is evaluated on after training,
  // as `dynid eval` does: metrics.json "test", the summary line. None may be a training file.
  std::vector<std::filesystem::path> test_files;

  bool IsValid(std::string* error) const;
};

// [split]
struct SplitSpec {
  // shuffle: seeded shuffle-split of windows (the studies'); trajectory: whole files held out
  // for validation (validation_files, or the last `validation_trajectories` files);
  // chronological: the first train_fraction of each trajectory's windows train, the rest
  // validate, with `gap` windows dropped between them.
  SplitKind kind = SplitKind::kShuffle;
  double train_fraction = 0.8;
  std::int64_t gap = 0;
  std::uint64_t seed = 1;
  std::vector<std::string> validation_files;
  std::int64_t validation_trajectories = 1;

  bool IsValid(std::string* error) const;
};

// [normalization]
struct NormalizationSpec {
  Normalization inputs = data::NormalizerKind::kZScore;  // none | zscore | minmax01 | minmax11
  Normalization outputs = data::NormalizerKind::kZScore;

  bool IsValid(std::string* error) const;
};

// [optimizer]
struct OptimizerSpec {
  OptimizerKind kind = OptimizerKind::kAdam;
  double lr = 1e-3;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double epsilon = 1e-7;  // Keras's default (the Baxter study's code)
  double l2 = 0.0;
  // loss (kL2; MATLAB L2Regularization: λ/2‖w‖² in the loss) | decoupled (AdamW), spelt as
  // optim::WeightDecayTypeToString
  optim::WeightDecayType l2_mode = optim::WeightDecayType::kL2;
  // Levenberg–Marquardt (MATLAB trainlm defaults).
  double mu = 1e-3;
  double mu_dec = 0.1;
  double mu_inc = 10.0;
  double mu_max = 1e10;
  double min_grad = 1e-7;
  std::int64_t max_fail = 6;

  bool IsValid(std::string* error) const;
};

// [training]
struct TrainingSpec {
  std::int64_t epochs = 200;
  std::int64_t batch = 32;
  std::uint64_t seed = 1;  // weights, shuffling and dropout
  std::int64_t threads = 2;
  std::int64_t patience = 0;  // early stopping: epochs without validation improvement; 0 = off
  std::int64_t checkpoint_every = 10;  // epochs between checkpoints (0 = only at the end/signal)
  bool restore_best = true;            // end with the best-validation weights
  // σ of zero-mean Gaussian noise added to every normalised input of every training batch
  // (a fresh draw per batch; 0 = off): the residual is fitted to a neighbourhood of each
  // training row, not to the row alone. Adam-trained networks only.
  double input_noise = 0.0;

  bool IsValid(std::string* error) const;
};

struct TrainConfig {
  ModelSpec model;
  DataSpec data;
  SplitSpec split;
  NormalizationSpec normalization;
  OptimizerSpec optimizer;
  TrainingSpec training;
  // [physics]: sid/esid models compute their τ_RBD columns from q, q̇ with this rigid-body
  // model (files read: the texts are set) instead of reading data.rbd columns.
  std::optional<physics::PhysicsOptions> physics;
  std::string toml;  // the configuration after overrides, for provenance

  // Reads every section and rejects unknown keys and invalid values (dynid::Error naming the
  // file and key).
  static TrainConfig FromConfig(io::Config& config);
  bool IsValid(std::string* error) const;
};

}  // namespace dynid::train

#endif  // DYNID_TRAIN_TRAIN_CONFIG_H_
