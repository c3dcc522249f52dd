// Internals of the trainer shared between its sources (trainer.cpp, checkpointing.cpp) and
// their tests; not part of the public API.
#ifndef DYNID_TRAIN_TRAINER_INTERNAL_H_
#define DYNID_TRAIN_TRAINER_INTERNAL_H_

#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "dynid/data/trajectory.h"
#include "dynid/data/windows.h"
#include "dynid/optim/adam.h"
#include "dynid/train/model_store.h"
#include "dynid/train/prepared_data.h"
#include "dynid/train/train_config.h"
#include "dynid/train/trainer.h"

namespace dynid::train::internal {

// The state of an Adam run between two batches: enough to continue it bit for bit.
struct Checkpoint {
  int epoch = 0;           // epoch in progress (0-based)
  std::int64_t batch = 0;  // next batch of that epoch
  double epoch_loss_sum = 0.0;
  std::int64_t epoch_windows = 0;
  int best_epoch = 0;
  double best_val = std::numeric_limits<double>::infinity();
  int bad_epochs = 0;
  Eigen::VectorXf weights, best_weights;
  optim::AdamState<float> adam;
  std::vector<EpochRecord> history;
  std::string config_toml;
  std::string data_fingerprint;  // DataFingerprint of the run's data; empty in old checkpoints
  // Seconds of the per-epoch validation passes so far (0 in old checkpoints): a resumed run's
  // training time excludes the passes of every epoch, not only this process's.
  double validation_seconds = 0.0;
};

std::filesystem::path CheckpointPath(const TrainOptions& o);
// Written atomically (a killed run leaves the previous checkpoint).
void WriteCheckpoint(const std::filesystem::path& path, const Checkpoint& c);
// Throws dynid::Error when the file is no checkpoint or its vectors do not hold num_weights.
Checkpoint ReadCheckpoint(const std::filesystem::path& path, Eigen::Index num_weights);

// The checkpoint at `path` that a run of `config` on data with `data_fingerprint` continues
// (--resume): written with the same configuration, or with `extend` one differing only in a
// training.epochs no larger than this run's, and for the same data. Throws dynid::Error
// naming the file and the difference otherwise.
Checkpoint ReadCheckpointToResume(const std::filesystem::path& path, const TrainConfig& config,
                                  bool extend, const std::string& data_fingerprint,
                                  Eigen::Index num_weights);

// What the run trains on, for --resume to refuse a checkpoint of other data (a deleted or
// edited file would otherwise resume on half the windows, issue 19): per trajectory its source,
// shape and an FNV-1a hash of its column names and values, one line each.
std::string DataFingerprint(const data::Dataset& dataset);
// The first line where two fingerprints differ, said in words ("b.csv changed").
std::string FingerprintDifference(const std::string& saved, const std::string& now);

// The per-epoch validation pass's batches, reused from epoch to epoch: they only grow, so once
// the largest chunk (and the short last one) was seen a pass allocates nothing.
struct ValidationBuffers {
  BatchBuffer<float> x, y, p;  // gathered inputs and targets, normalised predictions
  BatchBuffer<double> e;       // p − y
  Eigen::VectorXd abs_sum;     // per output: Σ |e|
};

// Mean validation MSE (normalised units) over `windows` in chunks of 1024, no gradients. With
// `mae_mean`, also the mean over outputs of the validation MAE in the outputs' units
// (normalisation is affine per output: MAE_j = scale_j · normalised MAE_j). `workspace` as in
// TrainedModel::PredictNormalized.
double ValidationLoss(const TrainedModel& model, const PreparedData<float>& data,
                      const std::vector<data::WindowIndex>& windows, ValidationBuffers* buffers,
                      double* mae_mean = nullptr, nn::Workspace* workspace = nullptr);

}  // namespace dynid::train::internal

#endif  // DYNID_TRAIN_TRAINER_INTERNAL_H_
