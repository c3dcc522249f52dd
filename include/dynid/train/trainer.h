// A training run end to end: data → windows → split → normalisation → model → optimiser →
// model file, metrics and learning curve (docs/training.md). Deterministic: the same
// configuration, seed and thread count give bitwise-identical weights, and a run interrupted
// (SIGINT/SIGTERM, or `stop_after_batches` in tests) and resumed from its checkpoint ends with
// the same weights as an uninterrupted one: shuffling and dropout are pure functions of
// (seed, epoch, batch), and the checkpoint holds weights, Adam moments, the position in the
// epoch and the history.
#ifndef DYNID_TRAIN_TRAINER_H_
#define DYNID_TRAIN_TRAINER_H_

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "dynid/nn/model.h"
#include "dynid/stats/metrics.h"
#include "dynid/train/evaluate.h"
#include "dynid/train/train_config.h"

namespace dynid::train {

struct TrainOptions {
  std::filesystem::path out_dir;  // model.h5, metrics.json, history.csv, checkpoint.h5
  bool resume = false;            // continue from out_dir/checkpoint.h5
  // With resume: the checkpoint may also be a shorter run's whose configuration differs from
  // this one only in training.epochs (at most this run's). The run continues it, and ends bit
  // for bit as if trained from the start: shuffles and dropout masks depend on the seed and the
  // epoch only (a sweep's chained epoch counts, docs/sweeps.md).
  bool extend = false;
  // A run that completes all its epochs also writes its final state here (a checkpoint, before
  // restore_best) for a longer run to extend. Empty: none.
  std::filesystem::path final_checkpoint;
  // Replace another run's files in out_dir (else a folder holding model.h5, metrics.json,
  // history.csv or checkpoint.h5 is refused unless resume is set).
  bool force = false;
  bool progress = true;  // progress bar on a terminal, log lines otherwise
  // Stop (checkpointing) when *stop becomes true, checked after every batch (signal handlers
  // set it). May be null.
  const std::atomic<bool>* stop = nullptr;
  // Tests: behave as if stopped after this many batches of this process (0 = never).
  std::int64_t stop_after_batches = 0;

  bool IsValid(std::string* error) const;
};

enum class TrainTermination {
  kCompleted,     // all epochs
  kEarlyStopped,  // patience exhausted
  kInterrupted,   // stop requested; checkpoint written, resume with --resume
  kNonFinite,     // loss became NaN/Inf; last good checkpoint kept
  kConverged,     // Levenberg–Marquardt / closed-form fit finished
};
const char* TrainTerminationToString(TrainTermination t);

struct EpochRecord {
  int epoch = 0;            // 1-based
  double train_loss = 0.0;  // mean training MSE (normalised units) over the epoch's batches
  double val_loss = 0.0;    // validation MSE (normalised), NaN without validation windows
  double seconds = 0.0;     // wall time of the epoch
};

struct TrainSummary {
  TrainTermination termination = TrainTermination::kCompleted;
  std::string message;
  int epochs_run = 0;
  int best_epoch = 0;
  double best_val_loss = 0.0;
  double final_train_loss = 0.0;  // the last epoch's
  double final_val_loss = 0.0;    // of the saved weights (saved_epoch's)
  // The epoch whose weights model.h5 holds: best_epoch with training.restore_best (and
  // validation windows), else the last; saved_train_loss is that epoch's training loss.
  int saved_epoch = 0;
  bool restored_best = false;
  double saved_train_loss = 0.0;
  std::int64_t train_windows = 0;
  std::int64_t val_windows = 0;
  std::string selection;  // data.fraction / data.segment_*: what was kept ("" = every window)
  std::vector<EpochRecord> history;
  std::vector<nn::GruStability> stability;
  std::vector<std::string> outputs;
  // Validation metrics in the outputs' own units (e.g. Nm); empty vectors without validation
  // windows. val_mae, val_rmse, val_mae_mean and val_r2_global repeat its fields.
  stats::RegressionMetrics validation{};
  std::vector<double> val_mae;  // per output, in the outputs' own units (e.g. Nm)
  std::vector<double> val_rmse;
  double val_mae_mean = 0.0;
  double val_r2_global = 0.0;
  // data.test_files: the saved model on the held-out recordings (test_files resolved).
  std::vector<std::string> test_files;
  Evaluation test;
  double seconds = 0.0;
  // Of the history's seconds, those spent in the per-epoch validation passes of Adam training
  // (the epochs this process ran: after --resume, not the earlier ones').
  double validation_seconds = 0.0;

  std::string BriefReport() const;
};

// The network a [model] section describes for data of num_inputs input and num_outputs output
// columns read through `window`: what Train builds (Train then sets the seed, threads and
// sequence mode from [training] and [data]). Throws dynid::Error for a target offset with a
// bidirectional kind.
nn::ModelConfig NetworkConfigOf(const ModelSpec& model, int num_inputs, int num_outputs,
                                const data::WindowOptions& window);

// Runs `config`. Throws dynid::Error for bad input before anything is written.
TrainSummary Train(const TrainConfig& config, const TrainOptions& options);

}  // namespace dynid::train

#endif  // DYNID_TRAIN_TRAINER_H_
