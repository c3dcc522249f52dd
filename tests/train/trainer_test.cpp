#include "dynid/train/trainer.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/counting_allocator.h"
#include "common/error_message.h"
#include "common/temp_dir.h"
#include "dynid/core/error.h"
#include "dynid/io/config.h"
#include "dynid/io/model_file.h"
#include "dynid/train/evaluate.h"
#include "dynid/train/model_store.h"
#include "train/trainer_internal.h"

namespace dynid::train {
namespace {

namespace fs = std::filesystem;

using test_support::ErrorMessage;

// A model of `kind` (3 inputs, 2 outputs, windows of past 2) on one random trajectory of
// `windows` + 2 rows, and its windows.
struct ValidationCase {
  TrainedModel model;
  PreparedData<float> data;
  std::vector<data::WindowIndex> windows;
};

ValidationCase MakeValidationCase(nn::ModelKind kind, Eigen::Index windows) {
  ValidationCase c;
  c.data.columns.inputs = {"u0", "u1", "u2"};
  c.data.columns.outputs = {"y0", "y1"};
  c.data.window.past = 2;
  c.data.window.future = 0;
  PreparedTrajectory<float> t;
  t.name = "t";
  t.X = Eigen::MatrixXf::Random(3, windows + 2);
  t.Y = Eigen::MatrixXf::Random(2, windows + 2);
  c.data.trajectories.push_back(std::move(t));
  for (Eigen::Index r = 2; r < windows + 2; ++r) c.windows.push_back({0, r - 2, r});
  c.model.kind = kind;
  c.model.window = c.data.window;
  c.model.network_config.kind = kind;
  c.model.network_config.num_inputs = 3;
  c.model.network_config.num_outputs = 2;
  c.model.network_config.past = 2;
  c.model.network_config.future = 0;
  c.model.network_config.units = {4};
  c.model.network_config.hidden = {5};
  c.model.network = nn::CreateModel<float>(c.model.network_config);
  return c;
}

// The per-epoch validation pass over 1500 windows (a chunk of 1024 and a short one of 476) is
// the MSE and MAE of the chunks' predictions, bit for bit as the pass computed them on fresh
// Eigen matrices before its buffers were reused; once its buffers have seen both chunk shapes,
// a pass (an epoch's validation) allocates nothing.
TEST(ValidationLossTest, IsTheChunksMseAndAllocatesNothingOnceBothChunksWereSeen) {
  for (nn::ModelKind kind : {nn::ModelKind::kMlp, nn::ModelKind::kGru}) {
    SCOPED_TRACE(nn::ModelKindToString(kind));
    const ValidationCase c = MakeValidationCase(kind, 1500);
    double sum = 0.0;
    Eigen::VectorXd abs_sum = Eigen::VectorXd::Zero(2);
    for (size_t first = 0; first < 1500; first += 1024) {
      const size_t n = std::min<size_t>(1024, 1500 - first);
      Eigen::MatrixXf x, y;
      GatherWindows(c.data, c.windows, first, n, c.model.layout(), &x, &y);
      const Eigen::MatrixXd e =
          (c.model.PredictNormalized(x, static_cast<int>(n)) - y).cast<double>();
      sum += e.squaredNorm();
      abs_sum += e.cwiseAbs().rowwise().sum();
    }
    internal::ValidationBuffers buffers;
    nn::Workspace workspace(*c.model.network);
    double mae_mean = 0.0;
    const double mse =
        internal::ValidationLoss(c.model, c.data, c.windows, &buffers, &mae_mean, &workspace);
    EXPECT_EQ(mse, sum / 3000.0);
    EXPECT_EQ(mae_mean, abs_sum.sum() / 3000.0);  // output scaling "none": already in units
    EXPECT_GT(mse, 0.0);

    const long before = test_support::AllocationCount();
    double again = 0.0;
    double mae_again = 0.0;
    for (int epoch = 0; epoch < 2; ++epoch) {
      again =
          internal::ValidationLoss(c.model, c.data, c.windows, &buffers, &mae_again, &workspace);
    }
    EXPECT_EQ(test_support::AllocationCount() - before, 0);
    EXPECT_EQ(again, mse);
    EXPECT_EQ(mae_again, mae_mean);
  }
}

// The network of a [model] section: the section's kind, sizes and activation, the data's column
// counts and the window's halves; a target offset refuses the bidirectional kinds.
TEST(NetworkConfigOfTest, TakesTheSectionTheColumnsAndTheWindow) {
  ModelSpec m;
  m.kind = ModelKind::kRelu;
  m.units = {};
  m.hidden = {100, 7};
  m.activation = nn::Activation::kLeakyRelu;
  m.leaky_slope = 0.05;
  m.dropout = 0.25;
  data::WindowOptions w;
  w.past = 3;
  w.future = 0;
  w.target_offset = 2;
  const nn::ModelConfig c = NetworkConfigOf(m, 6, 3, w);
  EXPECT_EQ(c.kind, nn::ModelKind::kRelu);
  EXPECT_EQ(c.num_inputs, 6);
  EXPECT_EQ(c.num_outputs, 3);
  EXPECT_EQ(c.past, 3);
  EXPECT_EQ(c.future, 0);
  EXPECT_TRUE(c.units.empty());
  EXPECT_EQ(c.hidden, (std::vector<int>{100, 7}));
  EXPECT_EQ(c.activation, nn::Activation::kLeakyRelu);
  EXPECT_EQ(c.leaky_slope, 0.05);
  EXPECT_EQ(c.dropout, 0.25);
  EXPECT_EQ(c.seed, 1u);    // nn's default: Train sets [training] seed
  EXPECT_EQ(c.threads, 1);  // and threads
  m.kind = ModelKind::kBrnn;
  EXPECT_EQ(ErrorMessage([&] { NetworkConfigOf(m, 6, 3, w); }),
            "data.offset needs a past-only window: not available for brnn models");
}

class TrainerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test_support::FreshTestDir("dynid_train");
    fs::create_directories(dir_ / "data");
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Files with columns u0 u1 y: u random in [-1, 1] (seeded), y[k] = u0[k - delay] (a delayed
  // copy: only a model that carries the past can predict it) plus 0.5 u1[k].
  void WriteDelayData(int files, int rows, int delay) {
    std::mt19937_64 rng(123);
    for (int f = 0; f < files; ++f) {
      std::ofstream out(dir_ / "data" / ("run" + std::to_string(f) + ".csv"));
      out.precision(17);
      out << "u0 u1 y\n";
      std::vector<double> u0(static_cast<size_t>(rows)), u1(u0.size());
      for (int k = 0; k < rows; ++k) {
        u0[static_cast<size_t>(k)] = static_cast<double>(rng() >> 11) * 0x1.0p-53 * 2 - 1;
        u1[static_cast<size_t>(k)] = static_cast<double>(rng() >> 11) * 0x1.0p-53 * 2 - 1;
      }
      for (int k = 0; k < rows; ++k) {
        const double y = (k >= delay ? u0[static_cast<size_t>(k - delay)] : 0.0) +
                         0.5 * u1[static_cast<size_t>(k)];
        out << u0[static_cast<size_t>(k)] << " " << u1[static_cast<size_t>(k)] << " " << y << "\n";
      }
    }
  }

  // Files with columns u0 u1 y, y = tanh(2 u0)·u1 + 0.3 u0² (a static nonlinear map).
  void WriteStaticData(int files, int rows) {
    std::mt19937_64 rng(321);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int f = 0; f < files; ++f) {
      std::ofstream out(dir_ / "data" / ("map" + std::to_string(f) + ".csv"));
      out.precision(17);
      out << "u0 u1 y\n";
      for (int k = 0; k < rows; ++k) {
        const double u0 = u(rng), u1 = u(rng);
        out << u0 << " " << u1 << " " << std::tanh(2 * u0) * u1 + 0.3 * u0 * u0 << "\n";
      }
    }
  }

  TrainConfig Config(const std::string& text, std::vector<std::string> sets = {}) {
    sets.push_back("data.dir=" + (dir_ / "data").string());
    io::Config c = io::Config::FromString(text, "test.toml", dir_, sets);
    return TrainConfig::FromConfig(c);
  }

  TrainOptions Options(const std::string& out) {
    TrainOptions o;
    o.out_dir = dir_ / out;
    o.progress = false;
    return o;
  }

  static Eigen::VectorXd Weights(const fs::path& model) {
    io::ModelFile f = io::ReadModelFile(model);
    std::vector<double> all;
    for (const auto& [name, m] : f.weights) all.insert(all.end(), m.data(), m.data() + m.size());
    return Eigen::Map<Eigen::VectorXd>(all.data(), static_cast<Eigen::Index>(all.size()));
  }

  fs::path dir_;
};

constexpr const char* kGru = R"(
[model]
kind = "gru"
units = [12]
[data]
inputs = ["u*"]
outputs = ["y"]
past = 4
future = 0
[split]
kind = "trajectory"
validation_trajectories = 1
[optimizer]
lr = 0.01
[training]
epochs = 25
batch = 32
seed = 3
)";

// The delayed copy y[k] = u0[k-3] + 0.5 u1[k] needs the recurrence: the GRU that reads the 5
// last samples learns it; the same GRU reading only the current sample cannot (its best is
// the variance of u0, 1/3, in normalised units ≈ 0.8 of the target variance).
TEST_F(TrainerTest, RecurrenceIsNeededAndLearned) {
  WriteDelayData(3, 500, 3);
  TrainSummary with = Train(Config(kGru), Options("with"));
  TrainSummary without = Train(Config(kGru, {"data.past=0"}), Options("without"));
  EXPECT_EQ(with.termination, TrainTermination::kCompleted);
  EXPECT_LT(with.final_val_loss, 0.1) << with.BriefReport();
  EXPECT_GT(without.final_val_loss, 0.6) << without.BriefReport();
  EXPECT_EQ(with.train_windows, 2 * (500 - 4));
  EXPECT_EQ(with.val_windows, 500 - 4);
  ASSERT_EQ(with.history.size(), 25u);
  EXPECT_LT(with.history.back().train_loss, with.history.front().train_loss);
  // Outputs exist and are consistent.
  for (const char* f : {"model.h5", "metrics.json", "history.csv"}) {
    EXPECT_TRUE(fs::exists(dir_ / "with" / f)) << f;
  }
  std::ifstream h(dir_ / "with" / "history.csv");
  std::string header;
  std::getline(h, header);
  EXPECT_EQ(header, "epoch,train_loss,val_loss,seconds");
  ASSERT_EQ(with.stability.size(), 1u);
  EXPECT_EQ(with.stability[0].layer, "gru0");
}

// Issue 18 item 6: the end-of-training line and metrics.json name the epoch whose weights are
// saved, and every loss they print is of that epoch: the best one with restore_best, the last
// one without.
TEST_F(TrainerTest, SummaryNamesTheSavedEpoch) {
  WriteDelayData(2, 300, 2);
  // The first learning rate at which the validation loss rises again before epoch 8.
  std::vector<std::string> small;
  TrainSummary best;
  int argmin = 8;
  for (const char* lr : {"0.05", "0.2", "0.5", "1.0", "2.0"}) {
    small = {"training.epochs=8", "model.units=[6]", std::string("optimizer.lr=") + lr};
    TrainOptions o = Options("best");
    o.force = true;  // each learning rate replaces the last one's run
    best = Train(Config(kGru, small), o);
    ASSERT_EQ(best.history.size(), 8u);
    argmin = 1;
    for (const EpochRecord& e : best.history) {
      if (e.val_loss < best.history[static_cast<size_t>(argmin - 1)].val_loss) argmin = e.epoch;
    }
    if (argmin < 8) break;
  }
  ASSERT_LT(argmin, 8) << "no learning rate made the validation loss rise after its best epoch";
  std::vector<std::string> last_sets = small;
  last_sets.push_back("training.restore_best=false");
  const TrainSummary last = Train(Config(kGru, last_sets), Options("last"));
  ASSERT_EQ(best.best_epoch, argmin);
  EXPECT_EQ(best.saved_epoch, argmin);
  EXPECT_TRUE(best.restored_best);
  EXPECT_NEAR(best.final_val_loss, best.history[static_cast<size_t>(argmin - 1)].val_loss, 1e-6);
  EXPECT_EQ(best.saved_train_loss, best.history[static_cast<size_t>(argmin - 1)].train_loss);
  EXPECT_NE(best.BriefReport().find("completed: 8 epochs; model.h5 holds epoch " +
                                    std::to_string(argmin) +
                                    " (best validation loss, training.restore_best): train loss "),
            std::string::npos)
      << best.BriefReport();
  // Same seed, so the same trajectory; the last epoch's weights are kept.
  EXPECT_EQ(last.best_epoch, argmin);
  EXPECT_EQ(last.saved_epoch, 8);
  EXPECT_FALSE(last.restored_best);
  EXPECT_NEAR(last.final_val_loss, last.history.back().val_loss, 1e-6);
  EXPECT_NE(last.BriefReport().find("completed: 8 epochs; model.h5 holds epoch 8 (the last; the "
                                    "best validation loss was epoch " +
                                    std::to_string(argmin) + "'s): train loss "),
            std::string::npos)
      << last.BriefReport();
  std::ifstream in(dir_ / "last" / "metrics.json");
  const std::string metrics((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(metrics.find("\"saved_epoch\": 8"), std::string::npos) << metrics;
  // The validation passes are timed apart, inside the epochs' seconds (sweeps report training
  // time without them).
  double epoch_seconds = 0.0;
  for (const EpochRecord& e : last.history) epoch_seconds += e.seconds;
  EXPECT_GT(last.validation_seconds, 0.0);
  EXPECT_LT(last.validation_seconds, epoch_seconds);
}

// Interrupting after 7 batches and resuming ends with bitwise the same weights as one run;
// two uninterrupted runs are identical too (seeded shuffling, initialisation, dropout and input
// noise, which changes the weights).
TEST_F(TrainerTest, ResumeGivesTheSameWeights) {
  WriteDelayData(2, 300, 2);
  const std::vector<std::string> small = {"training.epochs=3", "model.units=[6]",
                                          "training.checkpoint_every=1",
                                          "training.input_noise=0.1"};
  Train(Config(kGru, small), Options("full"));
  Train(Config(kGru, small), Options("again"));
  EXPECT_EQ(Weights(dir_ / "full" / "model.h5"), Weights(dir_ / "again" / "model.h5"));
  std::vector<std::string> quiet = small;
  quiet.back() = "training.input_noise=0";
  Train(Config(kGru, quiet), Options("noiseless"));
  EXPECT_NE(Weights(dir_ / "full" / "model.h5"), Weights(dir_ / "noiseless" / "model.h5"));

  TrainOptions first = Options("resumed");
  first.stop_after_batches = 7;  // epoch 1 has 10 batches of 32 (296 windows)
  TrainSummary s1 = Train(Config(kGru, small), first);
  EXPECT_EQ(s1.termination, TrainTermination::kInterrupted);
  EXPECT_TRUE(fs::exists(dir_ / "resumed" / "checkpoint.h5"));
  EXPECT_FALSE(fs::exists(dir_ / "resumed" / "model.h5"));
  TrainOptions second = Options("resumed");
  second.resume = true;
  second.stop_after_batches = 12;  // stop again inside epoch 2
  EXPECT_EQ(Train(Config(kGru, small), second).termination, TrainTermination::kInterrupted);
  TrainOptions third = Options("resumed");
  third.resume = true;
  TrainSummary s3 = Train(Config(kGru, small), third);
  EXPECT_EQ(s3.termination, TrainTermination::kCompleted);
  EXPECT_EQ(s3.history.size(), 3u);
  EXPECT_EQ(Weights(dir_ / "full" / "model.h5"), Weights(dir_ / "resumed" / "model.h5"));

  // A checkpoint from another configuration is refused.
  TrainOptions other = Options("resumed");
  other.resume = true;
  EXPECT_EQ(
      ErrorMessage([&] {
        Train(Config(kGru, {"training.epochs=4", "model.units=[6]", "training.checkpoint_every=1"}),
              other);
      }),
      (dir_ / "resumed" / "checkpoint.h5").string() +
          ": checkpoint was written with a different configuration");
}

// extend: a 5-epoch run that continues a 2-epoch run's final checkpoint ends bit for bit where
// a 5-epoch run from the start ends (dropout on, restore_best on: the best weights and the
// early-stopping state travel in the checkpoint); another configuration is still refused, and
// so is a checkpoint past the run's epochs. Its training time excludes every epoch's validation.
TEST_F(TrainerTest, ExtendContinuesAShorterRunBitForBit) {
  WriteDelayData(2, 300, 2);
  const std::vector<std::string> base = {"model.units=[6]", "model.kind=\"lstm\"",
                                         "model.hidden=[5]", "model.dropout=0.2",
                                         "training.restore_best=true"};
  auto with = [&base](const std::string& epochs) {
    std::vector<std::string> sets = base;
    sets.push_back("training.epochs=" + epochs);
    return sets;
  };
  const TrainSummary fresh = Train(Config(kGru, with("5")), Options("fresh"));
  TrainOptions short_run = Options("short");
  short_run.final_checkpoint = dir_ / "short_final.h5";
  const TrainSummary s2 = Train(Config(kGru, with("2")), short_run);
  ASSERT_EQ(s2.termination, TrainTermination::kCompleted);
  ASSERT_TRUE(fs::exists(dir_ / "short_final.h5"));

  fs::create_directories(dir_ / "long");
  fs::copy_file(dir_ / "short_final.h5", dir_ / "long" / "checkpoint.h5");
  TrainOptions long_run = Options("long");
  long_run.resume = true;
  // Without extend the other epoch count is another configuration.
  EXPECT_EQ(ErrorMessage([&] { Train(Config(kGru, with("5")), long_run); }),
            (dir_ / "long" / "checkpoint.h5").string() +
                ": checkpoint was written with a different configuration");
  long_run.extend = true;
  EXPECT_EQ(ErrorMessage([&] { Train(Config(kGru, with("1")), long_run); }),
            (dir_ / "long" / "checkpoint.h5").string() +
                ": checkpoint is at epoch 2, past training.epochs = 1");
  std::vector<std::string> other = with("5");
  other.push_back("optimizer.lr=0.02");
  EXPECT_EQ(ErrorMessage([&] { Train(Config(kGru, other), long_run); }),
            (dir_ / "long" / "checkpoint.h5").string() +
                ": checkpoint was written with a different configuration");
  const TrainSummary extended = Train(Config(kGru, with("5")), long_run);
  EXPECT_EQ(extended.termination, TrainTermination::kCompleted);
  EXPECT_EQ(Weights(dir_ / "fresh" / "model.h5"), Weights(dir_ / "long" / "model.h5"));
  ASSERT_EQ(extended.history.size(), 5u);
  for (size_t e = 0; e < 5; ++e) {
    EXPECT_EQ(extended.history[e].train_loss, fresh.history[e].train_loss) << e;
    EXPECT_EQ(extended.history[e].val_loss, fresh.history[e].val_loss) << e;
  }
  EXPECT_EQ(extended.best_epoch, fresh.best_epoch);
  EXPECT_EQ(extended.final_val_loss, fresh.final_val_loss);
  // The short run's two validation passes are counted with the long run's three.
  EXPECT_GE(extended.validation_seconds, s2.validation_seconds);
  EXPECT_GT(s2.validation_seconds, 0.0);
  TrainOptions bad = Options("bad");
  bad.extend = true;
  std::string error;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_EQ(error, "extend continues a checkpoint: it needs resume");
}

// Issue 19: --resume after a data file was deleted trained on half the windows and exited 0.
// The checkpoint carries a fingerprint of the data (per file: source, shape, content hash).
TEST_F(TrainerTest, ResumeRefusesACheckpointOfOtherData) {
  WriteDelayData(3, 200, 2);
  const std::vector<std::string> small = {"training.epochs=2", "model.units=[4]"};
  TrainOptions first = Options("run");
  first.stop_after_batches = 3;
  ASSERT_EQ(Train(Config(kGru, small), first).termination, TrainTermination::kInterrupted);
  TrainOptions again = Options("run");
  again.resume = true;
  const std::string ck = (dir_ / "run" / "checkpoint.h5").string();
  const fs::path run2 = dir_ / "data" / "run2.csv";
  const fs::path kept = dir_ / "run2.csv";
  fs::rename(run2, kept);
  EXPECT_EQ(ErrorMessage([&] { Train(Config(kGru, small), again); }),
            ck + ": checkpoint was written for other data (" + run2.string() +
                " is gone); restore the data, or start again with --force instead of --resume");
  // The same file, one value edited.
  std::string text;
  {
    std::ifstream in(kept);
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  // The first digit after the decimal point of the first value: a change of 0.1 or so.
  const std::size_t digit = text.find('.', text.find('\n')) + 1;
  text[digit] = text[digit] == '1' ? '2' : '1';
  std::ofstream(run2) << text;
  EXPECT_EQ(ErrorMessage([&] { Train(Config(kGru, small), again); }),
            ck + ": checkpoint was written for other data (" + run2.string() +
                " changed); restore the data, or start again with --force instead of --resume");
  fs::rename(kept, run2);
  EXPECT_EQ(Train(Config(kGru, small), again).termination, TrainTermination::kCompleted);
}

constexpr const char* kLstmSeries = R"(
[model]
kind = "lstm"
units = [12]
[data]
inputs = ["u*"]
outputs = ["y"]
past = 0
future = 0
sequence = "series"
[split]
kind = "trajectory"
validation_trajectories = 2
[optimizer]
lr = 0.02
[training]
epochs = 80
batch = 3
seed = 3
)";

// data.sequence = "series": the LSTM reads each whole file from a zero state and learns the
// delayed copy y[k] = u0[k-3] + 0.5 u1[k] that a memoryless model cannot (val loss > 0.6, see
// RecurrenceIsNeededAndLearned), with batches of whole series (6 training files of different
// lengths, batch 3: 2 steps an epoch, 80 epochs); evaluation predicts every row of a file.
TEST_F(TrainerTest, SeriesModeLearnsTheRecurrenceOnWholeSeries) {
  WriteDelayData(8, 240, 3);
  // Files of different lengths, so batches are padded.
  for (int f = 0; f < 8; f += 2) {
    const fs::path p = dir_ / "data" / ("run" + std::to_string(f) + ".csv");
    std::ifstream in(p);
    std::string text, line;
    for (int k = 0; k < 1 + 240 - 40 * (f / 2 + 1) && std::getline(in, line); ++k) {
      text += line + "\n";
    }
    in.close();
    std::ofstream(p) << text;
  }
  const TrainSummary s = Train(Config(kLstmSeries), Options("series"));
  EXPECT_EQ(s.termination, TrainTermination::kCompleted);
  ASSERT_EQ(s.history.size(), 80u);
  // Samples, not windows: every row of the 6 training and 2 validation files.
  EXPECT_EQ(s.train_windows, 200 + 240 + 160 + 240 + 120 + 240);
  EXPECT_EQ(s.val_windows, 80 + 240);
  // Seen: epoch 1 train 0.92, val 0.83; epoch 80 train 0.0038, val 0.0051, RMSE 0.046 (y's
  // standard deviation is 0.65).
  EXPECT_GT(s.history.front().val_loss, 0.5) << s.BriefReport();
  EXPECT_LT(s.history.back().train_loss, 0.02) << s.BriefReport();
  EXPECT_LT(s.final_val_loss, 0.02) << s.BriefReport();
  ASSERT_EQ(s.val_rmse.size(), 1u);
  EXPECT_LT(s.val_rmse[0], 0.1);

  // The saved model predicts every row of a file, each alone as training validated them in a
  // padded batch: the same RMSE.
  const TrainedModel model = LoadTrainedModel(dir_ / "series" / "model.h5");
  EXPECT_TRUE(model.network_config.series);
  const Evaluation e = Evaluate(
      model, {(dir_ / "data" / "run6.csv").string(), (dir_ / "data" / "run7.csv").string()}, {});
  EXPECT_EQ(e.windows, 80 + 240);
  ASSERT_EQ(e.overall.rmse.size(), 1u);
  EXPECT_NEAR(e.overall.rmse[0], s.val_rmse[0], 1e-5 * s.val_rmse[0]);

  // Interrupted and resumed: the same weights as the uninterrupted run.
  TrainOptions first = Options("resumed");
  first.stop_after_batches = 5;
  EXPECT_EQ(Train(Config(kLstmSeries), first).termination, TrainTermination::kInterrupted);
  TrainOptions second = Options("resumed");
  second.resume = true;
  EXPECT_EQ(Train(Config(kLstmSeries), second).termination, TrainTermination::kCompleted);
  EXPECT_EQ(Weights(dir_ / "series" / "model.h5"), Weights(dir_ / "resumed" / "model.h5"));
}

// Issue 19: a new run into a finished run's folder, interrupted, left the old model.h5 and
// metrics.json beside the new checkpoint. The library refuses another run's files unless
// force (which removes them first); a run that fails before writing leaves no folder.
TEST_F(TrainerTest, AnotherRunsFolderNeedsForceAndFailedRunsLeaveNoFolder) {
  WriteDelayData(2, 200, 2);
  const std::vector<std::string> small = {"training.epochs=1", "model.units=[4]"};
  Train(Config(kGru, small), Options("run"));
  EXPECT_EQ(ErrorMessage([&] { Train(Config(kGru, small), Options("run")); }),
            (dir_ / "run").string() +
                " holds another run (model.h5, metrics.json, history.csv): --force replaces it, "
                "--resume continues it, or choose another --out");
  TrainOptions forced = Options("run");
  forced.force = true;
  forced.stop_after_batches = 1;
  ASSERT_EQ(Train(Config(kGru, small), forced).termination, TrainTermination::kInterrupted);
  EXPECT_TRUE(fs::exists(dir_ / "run" / "checkpoint.h5"));
  EXPECT_FALSE(fs::exists(dir_ / "run" / "model.h5"));
  EXPECT_FALSE(fs::exists(dir_ / "run" / "metrics.json"));
  // Fails after the folder was made (the window is longer than the files): nothing stays.
  EXPECT_NE(ErrorMessage([&] { Train(Config(kGru, {"data.past=300"}), Options("new/sub")); }), "");
  EXPECT_FALSE(fs::exists(dir_ / "new" / "sub"));
}

TEST_F(TrainerTest, BadInputNamesTheProblemAndWritesNothing) {
  WriteDelayData(1, 50, 1);
  EXPECT_EQ(
      ErrorMessage([&] { Train(Config(kGru, {"data.outputs=[\"torque\"]"}), Options("o1")); }),
      (dir_ / "data" / "run0.csv").string() + ": no column named 'torque' (columns: u0 u1 y)");
  // An unquoted list on the command line is one string: the message shows the TOML array.
  EXPECT_EQ(ErrorMessage([&] { Train(Config(kGru, {"data.inputs=u*,y"}), Options("o1")); }),
            (dir_ / "data" / "run0.csv").string() +
                ": no column matches 'u*,y' (columns: u0 u1 y); several columns are a TOML "
                "array: [\"u*\", \"y\"]");
  EXPECT_EQ(
      ErrorMessage([&] { Train(Config(kGru, {"data.past=60"}), Options("o2")); }),
      (dir_ / "data" / "run0.csv").string() + ": 50 rows, shorter than one window (61 samples)");
  EXPECT_EQ(ErrorMessage([&] { Train(Config(kGru, {"data.files=[\"*.txt\"]"}), Options("o3")); }),
            "data.dir '" + (dir_ / "data").string() +
                "': no file matches data.files = [\"*.txt\"] (files: run0.csv)");
  EXPECT_FALSE(fs::exists(dir_ / "o1"));
  EXPECT_FALSE(fs::exists(dir_ / "o2"));
  EXPECT_FALSE(fs::exists(dir_ / "o3"));
}

// ols recovers an exactly linear relation on the window and eval reproduces the metrics.
TEST_F(TrainerTest, LeastSquaresModelAndEvaluation) {
  WriteDelayData(3, 200, 2);
  TrainSummary s = Train(Config(R"(
[model]
kind = "ols"
[data]
inputs = ["u*"]
outputs = ["y"]
past = 3
future = 0
[split]
kind = "trajectory"
)"),
                         Options("ols"));
  EXPECT_EQ(s.termination, TrainTermination::kConverged);
  // Fitted in double; predictions run in float (the inference path of every model).
  EXPECT_LT(s.final_val_loss, 1e-10);
  EXPECT_LT(s.val_mae_mean, 1e-5);
  TrainedModel m = LoadTrainedModel(dir_ / "ols" / "model.h5");
  Evaluation e = Evaluate(m, {(dir_ / "data").string()}, {});
  EXPECT_EQ(e.per_file.size(), 3u);
  EXPECT_EQ(e.windows, 3 * (200 - 3));
  EXPECT_LT(e.overall.mae_mean, 1e-5);
  EXPECT_NEAR(e.overall.r2_global, 1.0, 1e-9);
}

constexpr const char* kLm = R"(
[model]
kind = "mlp"
hidden = [8]
[data]
inputs = ["u*"]
outputs = ["y"]
past = 0
future = 0
[split]
kind = "trajectory"
[optimizer]
kind = "lm"
[training]
epochs = 200
seed = 5
)";

// trainlm on a 2-8-1 tanh network fits a static nonlinear map to far below what Adam reaches
// in the same number of epochs; every LM epoch lowers the training MSE (a step is accepted
// only when it does), and the model file and metrics are written as for Adam.
TEST_F(TrainerTest, LevenbergMarquardtTrainsAnMlp) {
  WriteStaticData(3, 400);
  TrainSummary s = Train(Config(kLm), Options("lm"));
  EXPECT_NE(s.termination, TrainTermination::kNonFinite) << s.BriefReport();
  EXPECT_LT(s.final_val_loss, 1e-4) << s.BriefReport();
  EXPECT_LT(s.val_mae_mean, 1e-2) << s.BriefReport();
  ASSERT_GE(s.history.size(), 5u);
  EXPECT_EQ(static_cast<int>(s.history.size()), s.epochs_run);
  for (size_t i = 1; i < s.history.size(); ++i) {
    EXPECT_LE(s.history[i].train_loss, s.history[i - 1].train_loss) << "epoch " << i + 1;
  }
  EXPECT_EQ(s.train_windows, 800);
  EXPECT_EQ(s.val_windows, 400);
  TrainedModel m = LoadTrainedModel(dir_ / "lm" / "model.h5");
  Evaluation e = Evaluate(m, {(dir_ / "data" / "map2.csv").string()}, {});
  EXPECT_NEAR(e.overall.mae_mean, s.val_mae_mean, 1e-6);

  // The same epochs of Adam (batch 32, lr 1e-3) stay far above.
  TrainSummary adam =
      Train(Config(kLm, {"optimizer.kind=\"adam\"", "training.epochs=20"}), Options("adam"));
  EXPECT_GT(adam.final_val_loss, 10 * s.final_val_loss) << adam.BriefReport();
}

TEST_F(TrainerTest, LevenbergMarquardtRefusesWhatItCannotTrain) {
  WriteStaticData(2, 50);
  EXPECT_EQ(ErrorMessage([&] { Train(Config(kLm, {"model.kind=\"gru\""}), Options("o1")); }),
            "optimizer.kind = \"lm\" trains feed-forward networks (model.kind = \"mlp\" or "
            "\"relu\"); model.kind = \"gru\" needs optimizer.kind = \"adam\"");
  EXPECT_EQ(ErrorMessage([&] { Train(Config(kLm, {"model.dropout=0.2"}), Options("o2")); }),
            "optimizer.kind = \"lm\" does not use model.dropout; set it to 0");
  EXPECT_EQ(ErrorMessage([&] { Train(Config(kLm, {"model.hidden=[2048, 2048]"}), Options("o3")); }),
            "optimizer.kind = \"lm\": 50 windows x 1 outputs x 4204545 weights need 263427.3 GiB "
            "for the Jacobian and normal equations (limit 4 GiB); use fewer windows "
            "(data.stride), a smaller network, or adam");
  EXPECT_FALSE(fs::exists(dir_ / "o1"));
  EXPECT_FALSE(fs::exists(dir_ / "o2"));
  EXPECT_FALSE(fs::exists(dir_ / "o3"));
}

}  // namespace
}  // namespace dynid::train
