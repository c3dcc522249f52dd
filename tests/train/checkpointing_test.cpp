// Checkpoints of Adam training and the data fingerprint (src/train/checkpointing.cpp): a
// checkpoint reads back exactly what was written, --resume refuses one of another configuration
// or other data with the difference in words.
#include <gtest/gtest.h>

#include <cmath>

#include "common/error_message.h"
#include "common/temp_dir.h"
#include "dynid/io/config.h"
#include "train/trainer_internal.h"

namespace dynid::train::internal {
namespace {

using test_support::ErrorMessage;

Checkpoint Example() {
  return {.epoch = 3,
          .batch = 7,
          .epoch_loss_sum = 1.25,
          .epoch_windows = 224,
          .best_epoch = 2,
          .best_val = 0.0625,
          .bad_epochs = 1,
          .weights = (Eigen::VectorXf(3) << 0.1f, -2.5f, 3e-8f).finished(),
          .best_weights = (Eigen::VectorXf(3) << 0.2f, -2.0f, 1e-7f).finished(),
          .adam = {.step = 42,
                   .first_moment = {0.01f, 0.02f, -0.03f},
                   .second_moment = {1e-4f, 2e-4f, 3e-4f}},
          .history = {{1, 0.5, 0.25, 1.5}, {2, 0.375, 0.0625, 1.25}, {3, 0.3, 0.07, 1.0}},
          .config_toml = "[training]\nepochs = 5\n",
          .data_fingerprint = "a.csv\t4x3\t0123456789abcdef\n",
          .validation_seconds = 0.75};
}

TEST(CheckpointTest, ReadsBackExactlyWhatWasWritten) {
  const test_support::TempDir temp("checkpointing");
  const std::filesystem::path dir = temp.path();
  const Checkpoint c = Example();
  WriteCheckpoint(dir / "checkpoint.h5", c);
  const Checkpoint r = ReadCheckpoint(dir / "checkpoint.h5", 3);
  EXPECT_EQ(r.epoch, 3);
  EXPECT_EQ(r.batch, 7);
  EXPECT_EQ(r.epoch_loss_sum, 1.25);
  EXPECT_EQ(r.epoch_windows, 224);
  EXPECT_EQ(r.best_epoch, 2);
  EXPECT_EQ(r.best_val, 0.0625);
  EXPECT_EQ(r.bad_epochs, 1);
  EXPECT_EQ(r.weights, c.weights);  // float32 storage of float values: exact
  EXPECT_EQ(r.best_weights, c.best_weights);
  EXPECT_EQ(r.adam.step, 42);
  EXPECT_EQ(r.adam.first_moment, c.adam.first_moment);
  EXPECT_EQ(r.adam.second_moment, c.adam.second_moment);
  ASSERT_EQ(r.history.size(), 3u);
  EXPECT_EQ(r.history[1].epoch, 2);
  EXPECT_EQ(r.history[1].train_loss, 0.375);
  EXPECT_EQ(r.history[2].val_loss, 0.07);
  EXPECT_EQ(r.history[0].seconds, 1.5);
  EXPECT_EQ(r.config_toml, c.config_toml);
  EXPECT_EQ(r.data_fingerprint, c.data_fingerprint);
  EXPECT_EQ(r.validation_seconds, 0.75);
  TrainOptions o;
  o.out_dir = dir;
  EXPECT_EQ(CheckpointPath(o), dir / "checkpoint.h5");
}

TEST(CheckpointTest, ResumeRefusesAnotherConfigurationUnlessOnlyTheEpochsGrew) {
  const test_support::TempDir temp("checkpointing");
  const std::filesystem::path dir = temp.path();
  const std::filesystem::path path = dir / "checkpoint.h5";
  EXPECT_EQ(ErrorMessage([&] { ReadCheckpointToResume(path, TrainConfig{}, false, "", 3); }),
            "--resume: no checkpoint at " + path.string());
  WriteCheckpoint(path, Example());
  TrainConfig same;
  same.toml = "[training]\nepochs = 5\n";
  same.training.epochs = 5;
  EXPECT_EQ(ReadCheckpointToResume(path, same, false, Example().data_fingerprint, 3).batch, 7);

  TrainConfig longer = same;
  longer.toml = "[training]\nepochs = 8\n";
  longer.training.epochs = 8;
  EXPECT_EQ(ErrorMessage([&] {
              ReadCheckpointToResume(path, longer, false, Example().data_fingerprint, 3);
            }),
            path.string() + ": checkpoint was written with a different configuration");
  // extend: the same configuration apart from more epochs continues, as this run's.
  const Checkpoint extended =
      ReadCheckpointToResume(path, longer, true, Example().data_fingerprint, 3);
  EXPECT_EQ(extended.epoch, 3);
  EXPECT_EQ(extended.config_toml, longer.toml);
  TrainConfig shorter = same;
  shorter.toml = "[training]\nepochs = 2\n";
  shorter.training.epochs = 2;
  EXPECT_EQ(ErrorMessage([&] {
              ReadCheckpointToResume(path, shorter, true, Example().data_fingerprint, 3);
            }),
            path.string() + ": checkpoint is at epoch 3, past training.epochs = 2");
  EXPECT_EQ(ErrorMessage([&] {
              ReadCheckpointToResume(path, same, false, "a.csv\t4x3\tfedcba9876543210\n", 3);
            }),
            path.string() +
                ": checkpoint was written for other data (a.csv changed); restore the data, or "
                "start again with --force instead of --resume");
}

TEST(DataFingerprintTest, OneLinePerTrajectoryAndTheDifferenceInWords) {
  data::Dataset d;
  data::Trajectory t;
  t.name = "a.csv";
  t.source = "/d/a.csv";
  t.columns = {"q"};
  t.values = Eigen::MatrixXd::Constant(2, 1, 1.0);
  d.trajectories.push_back(t);
  const std::string one = DataFingerprint(d);
  // source, rows x columns, 16 hex digits of the FNV-1a hash.
  ASSERT_EQ(one.size(), std::string("/d/a.csv\t2x1\t").size() + 17);
  EXPECT_EQ(one.substr(0, 13), "/d/a.csv\t2x1\t");
  EXPECT_EQ(one.back(), '\n');
  d.trajectories[0].values(1, 0) = 2.0;
  const std::string edited = DataFingerprint(d);
  EXPECT_NE(edited, one);
  EXPECT_EQ(FingerprintDifference(one, edited), "/d/a.csv changed");
  t.source = "/d/b.csv";
  d.trajectories.push_back(t);
  const std::string two = DataFingerprint(d);
  EXPECT_EQ(FingerprintDifference(edited, two), "/d/b.csv is new");
  EXPECT_EQ(FingerprintDifference(two, edited), "/d/b.csv is gone");
}

}  // namespace
}  // namespace dynid::train::internal
