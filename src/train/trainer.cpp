#include "dynid/train/trainer.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "dynid/ad/ops.h"
#include "dynid/core/build_info.h"
#include "dynid/core/error.h"
#include "dynid/data/columns.h"
#include "dynid/data/splits.h"
#include "dynid/io/atomic_file.h"
#include "dynid/io/config.h"
#include "dynid/io/file_lock.h"
#include "dynid/io/h5_file.h"
#include "dynid/nn/mlp.h"
#include "dynid/optim/adam.h"
#include "dynid/optim/feed_forward_residuals.h"
#include "dynid/optim/levenberg_marquardt.h"
#include "dynid/stats/metrics.h"
#include "dynid/stats/metrics_json.h"
#include "dynid/train/model_store.h"
#include "dynid/train/prepared_data.h"
#include "dynid/train/training_step.h"
#include "train/trainer_internal.h"

namespace dynid::train {
namespace {

using Clock = std::chrono::steady_clock;
using MatrixXf = Eigen::MatrixXf;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

// SplitMix64 finaliser: decorrelated seeds for (seed, epoch, batch) without shared state.
std::uint64_t Mix(std::uint64_t a, std::uint64_t b, std::uint64_t c = 0) {
  std::uint64_t z = a + 0x9E3779B97F4A7C15ull * (b + 1) + 0xBF58476D1CE4E5B9ull * (c + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

std::string FormatDuration(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  const auto t = static_cast<std::int64_t>(std::llround(s));
  if (t >= 3600) return fmt::format("{}h{:02}m", t / 3600, (t / 60) % 60);
  if (t >= 60) return fmt::format("{}m{:02}s", t / 60, t % 60);
  return fmt::format("{}s", t);
}

std::string HistoryCsv(const std::vector<EpochRecord>& history) {
  std::string out = "epoch,train_loss,val_loss,seconds\n";
  for (const EpochRecord& e : history) {
    out += fmt::format("{},{:.9g},{:.9g},{:.6f}\n", e.epoch, e.train_loss, e.val_loss, e.seconds);
  }
  return out;
}

nlohmann::json MetricsJson(const TrainSummary& s) {
  nlohmann::json j;
  j["termination"] = TrainTerminationToString(s.termination);
  j["epochs"] = s.epochs_run;
  j["best_epoch"] = s.best_epoch;
  j["saved_epoch"] = s.saved_epoch;
  j["saved_train_loss"] = stats::FiniteOrNull(s.saved_train_loss);
  j["train_loss"] = stats::FiniteOrNull(s.final_train_loss);
  j["val_loss"] = stats::FiniteOrNull(s.final_val_loss);
  j["best_val_loss"] = stats::FiniteOrNull(s.best_val_loss);
  j["train_windows"] = s.train_windows;
  j["val_windows"] = s.val_windows;
  if (!s.selection.empty()) j["selection"] = s.selection;
  j["outputs"] = s.outputs;
  // Per output, in the outputs' units; NaN-filled (null) without validation windows.
  const auto per_output = [](const std::vector<double>& v) {
    nlohmann::json a = nlohmann::json::array();
    for (double x : v) a.push_back(stats::FiniteOrNull(x));
    return a;
  };
  j["val_mae"] = per_output(s.val_mae);
  j["val_rmse"] = per_output(s.val_rmse);
  j["val_mae_mean"] = stats::FiniteOrNull(s.val_mae_mean);
  // The cumulative MAE and nmse, nrmse, fit % per output (stats/metrics.h) as `dynid eval`
  // writes them; empty without validation windows.
  const nlohmann::json validation = stats::RegressionMetricsJson(s.validation);
  j["val_mae_cumulative"] = validation["mae_cumulative"];
  j["val_nmse"] = validation["nmse"];
  j["val_nrmse"] = validation["nrmse"];
  j["val_fit_percent"] = validation["fit_percent"];
  j["val_r2_global"] = stats::FiniteOrNull(s.val_r2_global);
  nlohmann::json nu = nlohmann::json::array();
  for (const auto& g : s.stability) {
    nu.push_back({{"layer", g.layer}, {"nu_iss", g.nu_iss}, {"nu_diss", g.nu_diss}});
  }
  j["stability"] = nu;
  if (!s.test_files.empty()) {
    // The object `dynid eval --json` prints for the same model and files, and the files.
    j["test"] = nlohmann::json::parse(EvaluationJson(s.test));
    j["test"]["files"] = s.test_files;
  }
  j["wall_seconds"] = s.seconds;
  return j;
}

// ---- progress -------------------------------------------------------------------------------

class Progress {
 public:
  Progress(bool enabled, int epochs)
      : tty_(enabled && ::isatty(2) == 1), enabled_(enabled), epochs_(epochs) {}
  // Progress output is best effort: a failed write to stderr is not an error of the training.
  void Batch(int epoch, std::int64_t batch, std::int64_t batches, double loss, double elapsed,
             double epoch_seconds_estimate) const {
    if (!tty_ || (batch % 16 != 0 && batch + 1 != batches)) return;
    const double frac = static_cast<double>(batch + 1) / static_cast<double>(batches);
    const int width = 30;
    const int filled = static_cast<int>(frac * width);
    const double eta = epoch_seconds_estimate * ((epochs_ - epoch - 1) + (1.0 - frac));
    static_cast<void>(
        std::fprintf(stderr, "\repoch %d/%d [%s%s] loss %.5f elapsed %s ETA %s   ", epoch + 1,
                     epochs_, std::string(static_cast<size_t>(filled), '#').c_str(),
                     std::string(static_cast<size_t>(width - filled), '.').c_str(), loss,
                     FormatDuration(elapsed).c_str(), FormatDuration(eta).c_str()));
    static_cast<void>(std::fflush(stderr));
  }
  void Epoch(const EpochRecord& e, bool best, double val_mae_mean, double eta) {
    if (!enabled_) return;
    if (tty_) static_cast<void>(std::fputs("\r\033[K", stderr));
    spdlog::info(
        "epoch {}/{}: train {:.6f} val {:.6f}{}, val MAE mean {:.4g} (outputs' units) "
        "({:.2f} s, ETA {})",
        e.epoch, epochs_, e.train_loss, e.val_loss, best ? " *" : "", val_mae_mean, e.seconds,
        FormatDuration(eta));
  }

 private:
  bool tty_;
  bool enabled_;
  int epochs_;
};

// The sum over outputs of normalised absolute errors, each in its output's units
// (normalisation is affine per output: |e_j| = scale_j · normalised |e_j|).
double AbsoluteErrorInUnits(const io::ColumnScaling& os, const Eigen::VectorXd& abs_sum) {
  double total = 0.0;
  for (Eigen::Index j = 0; j < abs_sum.size(); ++j) {
    total +=
        abs_sum(j) * (os.kind != io::ScalingKind::kNone && j < os.scale.size() ? os.scale(j) : 1.0);
  }
  return total;
}

}  // namespace

namespace internal {

double ValidationLoss(const TrainedModel& model, const PreparedData<float>& data,
                      const std::vector<data::WindowIndex>& windows, ValidationBuffers* buffers,
                      double* mae_mean, nn::Workspace* workspace) {
  if (mae_mean != nullptr) *mae_mean = std::numeric_limits<double>::quiet_NaN();
  if (windows.empty()) return std::numeric_limits<double>::quiet_NaN();
  double sum = 0.0;
  Eigen::VectorXd& abs_sum = buffers->abs_sum;
  abs_sum.setZero(data.num_outputs());
  const size_t chunk = 1024;
  for (size_t first = 0; first < windows.size(); first += chunk) {
    const size_t n = std::min(chunk, windows.size() - first);
    GatherWindows(data, windows, first, n, model.layout(), &buffers->x, &buffers->y);
    const BatchBuffer<float>::ConstMap p =
        model.PredictNormalized(buffers->x, static_cast<int>(n), workspace, &buffers->p);
    BatchBuffer<double>::Map e = buffers->e.Resize(p.rows(), p.cols());
    e = (p - buffers->y.view()).cast<double>();
    sum += e.squaredNorm();
    if (mae_mean != nullptr) abs_sum += e.cwiseAbs().rowwise().sum();
  }
  if (mae_mean != nullptr) {
    *mae_mean = AbsoluteErrorInUnits(model.output_scaling, abs_sum) /
                static_cast<double>(windows.size() * static_cast<size_t>(abs_sum.size()));
  }
  return sum / static_cast<double>(windows.size() * static_cast<size_t>(data.num_outputs()));
}

}  // namespace internal

namespace {

using internal::ValidationBuffers;
using internal::ValidationLoss;

// The summary's validation metrics (in physical units) of window and series runs alike.
void SetValidationMetrics(const stats::RegressionMetrics& m, TrainSummary* s) {
  s->validation = m;
  s->val_mae = m.mae;
  s->val_rmse = m.rmse;
  s->val_mae_mean = m.mae_mean;
  s->val_r2_global = m.r2_global;
}

// Validation metrics in the outputs' own units (denormalised; τ_RBD added back for esid).
void PhysicalMetrics(const TrainedModel& model, const PreparedData<float>& data,
                     const std::vector<data::WindowIndex>& windows, TrainSummary* s) {
  s->val_mae.assign(static_cast<size_t>(data.num_outputs()),
                    std::numeric_limits<double>::quiet_NaN());
  s->val_rmse = s->val_mae;
  s->val_mae_mean = s->val_r2_global = std::numeric_limits<double>::quiet_NaN();
  if (windows.empty()) return;
  stats::MetricsAccumulator acc;
  MatrixXf x, y;
  const size_t chunk = 1024;
  const io::ColumnScaling& os = model.output_scaling;
  for (size_t first = 0; first < windows.size(); first += chunk) {
    const size_t n = std::min(chunk, windows.size() - first);
    GatherWindows(data, windows, first, n, model.layout(), &x, &y);
    Eigen::MatrixXd p = model.PredictNormalized(x, static_cast<int>(n)).cast<double>();
    Eigen::MatrixXd truth(p.rows(), p.cols());
    for (Eigen::Index b = 0; b < p.cols(); ++b) {
      const data::WindowIndex& w = windows[first + static_cast<size_t>(b)];
      const auto& t = data.trajectories[static_cast<size_t>(w.trajectory)];
      for (Eigen::Index j = 0; j < p.rows(); ++j) {
        p(j, b) = PredictionInUnits(os, t, j, w.target, p(j, b));
        truth(j, b) = t.Y_raw(j, w.target);
      }
    }
    acc.Add(truth.transpose(), p.transpose());
  }
  SetValidationMetrics(acc.Result(), s);
}

// ---- data.sequence = "series" ------------------------------------------------------------------

// Normalised predictions of each series (num_outputs × its length), the LSTM run over each
// whole series from a zero state, in batches of series padded to the longest.
std::vector<MatrixXf> PredictSeries(const TrainedModel& model, const PreparedData<float>& data,
                                    const std::vector<SeriesIndex>& series,
                                    nn::Workspace* workspace = nullptr) {
  std::vector<MatrixXf> out;
  MatrixXf x, y, mask;
  const size_t chunk = 64;
  for (size_t first = 0; first < series.size(); first += chunk) {
    const size_t n = std::min(chunk, series.size() - first);
    GatherSeries(data, series, first, n, &x, &y, &mask);
    const MatrixXf p = model.PredictNormalized(x, static_cast<int>(n), workspace);
    const auto B = static_cast<Eigen::Index>(n);
    for (Eigen::Index b = 0; b < B; ++b) {
      const SeriesIndex& s = series[first + static_cast<size_t>(b)];
      MatrixXf one(p.rows(), s.length);
      for (Eigen::Index k = 0; k < s.length; ++k) one.col(k) = p.col(k * B + b);
      out.push_back(std::move(one));
    }
  }
  return out;
}

// ValidationLoss over series: the MSE over every real step and output, as over windows.
double SeriesValidationLoss(const TrainedModel& model, const PreparedData<float>& data,
                            const std::vector<SeriesIndex>& series, double* mae_mean = nullptr,
                            nn::Workspace* workspace = nullptr) {
  if (mae_mean != nullptr) *mae_mean = std::numeric_limits<double>::quiet_NaN();
  if (series.empty()) return std::numeric_limits<double>::quiet_NaN();
  const std::vector<MatrixXf> p = PredictSeries(model, data, series, workspace);
  double sum = 0.0;
  Eigen::VectorXd abs_sum = Eigen::VectorXd::Zero(data.num_outputs());
  std::int64_t samples = 0;
  for (size_t i = 0; i < series.size(); ++i) {
    const SeriesIndex& s = series[i];
    const auto& t = data.trajectories[static_cast<size_t>(s.trajectory)];
    const Eigen::MatrixXd e = (p[i] - t.Y.middleCols(s.start, s.length)).cast<double>();
    sum += e.squaredNorm();
    abs_sum += e.cwiseAbs().rowwise().sum();
    samples += s.length;
  }
  const double entries = static_cast<double>(samples) * static_cast<double>(data.num_outputs());
  if (mae_mean != nullptr) {
    *mae_mean = AbsoluteErrorInUnits(model.output_scaling, abs_sum) / entries;
  }
  return sum / entries;
}

// PhysicalMetrics over series: every sample of every validation series.
void SeriesPhysicalMetrics(const TrainedModel& model, const PreparedData<float>& data,
                           const std::vector<SeriesIndex>& series, TrainSummary* s) {
  s->val_mae.assign(static_cast<size_t>(data.num_outputs()),
                    std::numeric_limits<double>::quiet_NaN());
  s->val_rmse = s->val_mae;
  s->val_mae_mean = s->val_r2_global = std::numeric_limits<double>::quiet_NaN();
  if (series.empty()) return;
  const std::vector<MatrixXf> p = PredictSeries(model, data, series);
  const io::ColumnScaling& os = model.output_scaling;
  stats::MetricsAccumulator acc;
  for (size_t i = 0; i < series.size(); ++i) {
    const SeriesIndex& sr = series[i];
    const auto& t = data.trajectories[static_cast<size_t>(sr.trajectory)];
    Eigen::MatrixXd pred = p[i].cast<double>();
    for (Eigen::Index k = 0; k < sr.length; ++k) {
      for (Eigen::Index j = 0; j < pred.rows(); ++j) {
        pred(j, k) = PredictionInUnits(os, t, j, sr.start + k, pred(j, k));
      }
    }
    acc.Add(t.Y_raw.middleCols(sr.start, sr.length).transpose(), pred.transpose());
  }
  SetValidationMetrics(acc.Result(), s);
}

// Above this the Levenberg–Marquardt Jacobian is refused: JᵀJ and its solve grow as P², P³,
// so trainlm is for small networks (the joint-module study's 3-10-1) on tens of thousands of
// samples, not for the Baxter MLP on every window.
constexpr std::int64_t kMaxWorkspaceBytes = std::int64_t{4} << 30;

// Levenberg–Marquardt training of an MLP (MATLAB trainlm semantics, optim/levenberg_marquardt.h)
// in double on all training windows at once, with validation early stopping (max_fail) on the
// validation windows. Fills the history (one row per LM epoch) and the summary's losses; the
// model's weights end as the returned LM weights rounded to float.
void TrainWithLevenbergMarquardt(const TrainConfig& config, const PreparedData<double>& pd,
                                 const std::vector<data::WindowIndex>& train_w,
                                 const std::vector<data::WindowIndex>& val_w, nn::Mlp<float>* net,
                                 TrainSummary* summary) {
  Eigen::MatrixXd X, T, Xv, Tv;
  GatherWindows(pd, train_w, 0, train_w.size(), nn::InputLayout::kFlat, &X, &T);
  if (!val_w.empty()) GatherWindows(pd, val_w, 0, val_w.size(), nn::InputLayout::kFlat, &Xv, &Tv);
  ad::FeedForwardSpec<double> spec = nn::ToFeedForwardSpec(*net);
  const std::int64_t bytes = optim::FeedForwardResiduals::WorkspaceBytes(
      X.cols(), T.rows(), static_cast<std::int64_t>(spec.num_parameters()));
  if (bytes > kMaxWorkspaceBytes) {
    throw Error(fmt::format(
        "optimizer.kind = \"lm\": {} windows x {} outputs x {} weights need {:.1f} GiB for "
        "the Jacobian and normal equations (limit {} GiB); use fewer windows (data.stride), a "
        "smaller network, or adam",
        X.cols(), T.rows(), spec.num_parameters(), static_cast<double>(bytes) / (1 << 30),
        kMaxWorkspaceBytes >> 30));
  }
  const optim::FeedForwardResiduals residuals(spec, X, T);
  std::unique_ptr<optim::FeedForwardResiduals> validation;
  if (!val_w.empty()) validation = std::make_unique<optim::FeedForwardResiduals>(spec, Xv, Tv);

  const OptimizerSpec& os = config.optimizer;
  optim::LevenbergMarquardtOptions lo;
  lo.epochs = static_cast<int>(config.training.epochs);
  lo.mu = os.mu;
  lo.mu_dec = os.mu_dec;
  lo.mu_inc = os.mu_inc;
  lo.mu_max = os.mu_max;
  lo.min_grad = os.min_grad;
  lo.max_fail = static_cast<int>(os.max_fail);
  lo.return_best_validation_weights = config.training.restore_best;
  std::string error;
  if (!lo.IsValid(&error)) throw Error("optimizer: " + error);

  Eigen::VectorXd w = ad::PackParameters(spec);
  optim::LevenbergMarquardtSummary ls;
  optim::Solve(lo, {&residuals, validation.get()}, &w, &ls);
  if (!ls.IsSolutionUsable()) throw Error("Levenberg-Marquardt: " + ls.message);
  ad::UnpackParameters(w, &spec);
  nn::SetWeights(spec, net);

  for (size_t i = 1; i < ls.history.size(); ++i) {
    const optim::LevenbergMarquardtEpoch& e = ls.history[i];
    summary->history.push_back({e.epoch, e.performance, e.validation_performance,
                                e.time_seconds - ls.history[i - 1].time_seconds});
  }
  summary->epochs_run = ls.num_epochs;
  summary->best_epoch = ls.has_validation ? ls.best_validation_epoch : ls.num_epochs;
  summary->best_val_loss = ls.best_validation_performance;
  summary->final_train_loss = ls.final_performance;
  summary->message = fmt::format("Levenberg-Marquardt: {} ({})",
                                 optim::TerminationTypeToString(ls.termination_type), ls.message);
  switch (ls.termination_type) {
    case optim::TerminationType::kMaxEpochs:
      summary->termination = TrainTermination::kCompleted;
      break;
    case optim::TerminationType::kValidationStop:
      summary->termination = TrainTermination::kEarlyStopped;
      break;
    default:
      summary->termination = TrainTermination::kConverged;
  }
}

// The files of a finished or interrupted run in its output folder.
constexpr const char* kRunFiles[] = {"model.h5", "metrics.json", "history.csv", "checkpoint.h5"};
constexpr const char* kLockFile = ".train.lock";

// The run's output folder, held for the whole run (issue 19): an exclusive lock, so that a second
// `dynid train` into the same folder fails at once instead of both exiting 0 with one's results
// lost; another run's files refused unless options.force (which removes them first, so that an
// interrupted new run cannot leave the old model beside its own checkpoint) or options.resume;
// temporaries of killed writers swept; and no folder left behind by a run that failed before
// writing anything.
class RunFolder {
 public:
  explicit RunFolder(const TrainOptions& options) : dir_(options.out_dir) {
    std::error_code ec;
    created_ = !std::filesystem::exists(dir_, ec);
    std::filesystem::create_directories(dir_, ec);
    if (ec) throw Error(fmt::format("{}: cannot create folder: {}", dir_.string(), ec.message()));
    lock_ = std::make_unique<io::FileLock>(dir_ / kLockFile, io::FileLock::Mode::kTry);
    if (!lock_->held()) {
      lock_.reset();
      throw Error(fmt::format(
          "{}: another dynid train is writing to this folder (it holds {}); wait for it to "
          "finish or choose another --out",
          dir_.string(), (dir_ / kLockFile).string()));
    }
    try {
      io::SweepStaleTemporaries(dir_);
      if (!options.resume) Guard(options.force);
    } catch (...) {
      RemoveIfEmpty();
      throw;
    }
  }
  ~RunFolder() { RemoveIfEmpty(); }
  RunFolder(const RunFolder&) = delete;
  RunFolder& operator=(const RunFolder&) = delete;

 private:
  void Guard(bool force) const {
    std::vector<std::string> found;
    for (const char* f : kRunFiles) {
      std::error_code ec;
      if (std::filesystem::exists(dir_ / f, ec)) found.emplace_back(f);
    }
    if (found.empty()) return;
    if (!force) {
      throw Error(fmt::format(
          "{} holds another run ({}): --force replaces it, --resume continues it, or choose "
          "another --out",
          dir_.string(), fmt::join(found, ", ")));
    }
    for (const std::string& f : found) {
      std::error_code ec;
      std::filesystem::remove(dir_ / f, ec);
      if (ec) throw Error(fmt::format("{}: cannot remove: {}", (dir_ / f).string(), ec.message()));
    }
  }

  // A folder this run created and wrote nothing into goes (with its lock file).
  void RemoveIfEmpty() {
    if (!created_) {
      lock_.reset();
      return;
    }
    std::error_code ec;
    bool empty = true;
    for (const auto& e : std::filesystem::directory_iterator(dir_, ec)) {
      if (e.path().filename() != kLockFile) empty = false;
    }
    if (!ec && empty) {
      std::filesystem::remove(dir_ / kLockFile, ec);
      lock_.reset();
      std::filesystem::remove(dir_, ec);
    }
    lock_.reset();
  }

  std::filesystem::path dir_;
  bool created_ = false;
  std::unique_ptr<io::FileLock> lock_;
};

void CheckLevenbergMarquardtChoice(const TrainConfig& config, const TrainOptions& options) {
  const ModelSpec& ms = config.model;
  if (!IsFeedForward(ms.kind)) {
    throw Error(
        fmt::format("optimizer.kind = \"lm\" trains feed-forward networks (model.kind = \"mlp\" or "
                    "\"relu\"); model.kind = \"{}\" needs optimizer.kind = \"adam\"",
                    ModelKindToString(ms.kind)));
  }
  if (ms.dropout > 0)
    throw Error("optimizer.kind = \"lm\" does not use model.dropout; set it to 0");
  if (config.optimizer.l2 > 0)
    throw Error("optimizer.kind = \"lm\" does not use optimizer.l2; set it to 0");
  if (ms.stability_weight > 0)
    throw Error("optimizer.kind = \"lm\": model.stability_weight applies to GRU models only");
  if (config.training.input_noise > 0)
    throw Error("optimizer.kind = \"lm\" does not use training.input_noise; set it to 0");
  if (options.resume)
    throw Error(
        "--resume: Levenberg-Marquardt runs keep no checkpoint; run again without --resume");
}

// The recordings, their columns, windows and the train/validation split of the windows.
struct RunData {
  std::vector<std::string> files;
  std::vector<std::string> test_files;  // data.test_files, expanded and checked
  data::Dataset dataset;
  ColumnPlan plan;
  data::WindowOptions window;
  std::vector<data::WindowIndex> train_w, val_w;
  std::string selection;  // what SelectTrainingWindows kept, for metrics.json ("" = all)
  std::shared_ptr<const physics::RigidBodyTorques> physics;  // [physics]; null without
};

// The windows of each trajectory, in order (windows come sorted by trajectory, then target).
std::vector<std::vector<data::WindowIndex>> ByTrajectory(
    const std::vector<data::WindowIndex>& windows, std::size_t trajectories) {
  std::vector<std::vector<data::WindowIndex>> out(trajectories);
  for (const data::WindowIndex& w : windows) out[static_cast<size_t>(w.trajectory)].push_back(w);
  return out;
}

// split.kind = "chronological": a blocked split of each recording. The first part trains, the
// last validates, `gap` windows between them are dropped so that no validation window shares
// samples with a training one when gap >= past + future.
void SplitChronologically(const SplitSpec& split, const data::Dataset& dataset,
                          const std::vector<data::WindowIndex>& windows,
                          std::vector<data::WindowIndex>* train_w,
                          std::vector<data::WindowIndex>* val_w) {
  for (const auto& traj : ByTrajectory(windows, dataset.trajectories.size())) {
    const auto n = static_cast<std::int64_t>(traj.size());
    const auto n_train =
        static_cast<std::int64_t>(std::floor(split.train_fraction * static_cast<double>(n)));
    for (std::int64_t i = 0; i < n; ++i) {
      if (i < n_train) {
        train_w->push_back(traj[static_cast<size_t>(i)]);
      } else if (i >= n_train + split.gap) {
        val_w->push_back(traj[static_cast<size_t>(i)]);
      }
    }
  }
  if (val_w->empty()) {
    throw Error(
        fmt::format("split.kind = \"chronological\": train_fraction {} and gap {} "
                    "leave no validation windows",
                    split.train_fraction, split.gap));
  }
}

// The index of the trajectory named `name` (the last of that name), or an error listing them.
int TrajectoryNamed(const data::Dataset& dataset, const std::string& name) {
  int found = -1;
  const auto n_traj = static_cast<int>(dataset.trajectories.size());
  for (int i = 0; i < n_traj; ++i) {
    if (dataset.trajectories[static_cast<size_t>(i)].name == name) found = i;
  }
  if (found >= 0) return found;
  std::string names;
  for (const data::Trajectory& t : dataset.trajectories) {
    names += (names.empty() ? "" : ", ") + t.name;
  }
  throw Error(
      fmt::format("split.validation_files: no file '{}' among the data files ({})", name, names));
}

// split.kind = "trajectory": the trajectories that validate (split.validation_files by name,
// else the last split.validation_trajectories).
std::vector<int> HeldOutTrajectories(const SplitSpec& split, const data::Dataset& dataset) {
  std::vector<int> held;
  if (!split.validation_files.empty()) {
    for (const std::string& name : split.validation_files) {
      held.push_back(TrajectoryNamed(dataset, name));
    }
    return held;
  }
  const auto n_traj = static_cast<int>(dataset.trajectories.size());
  if (split.validation_trajectories >= n_traj) {
    throw Error(
        fmt::format("split.validation_trajectories = {} leaves no training file "
                    "(there are {})",
                    split.validation_trajectories, n_traj));
  }
  for (int i = n_traj - static_cast<int>(split.validation_trajectories); i < n_traj; ++i) {
    held.push_back(i);
  }
  return held;
}

void SplitWindows(const SplitSpec& split, const data::Dataset& dataset,
                  const std::vector<data::WindowIndex>& windows,
                  std::vector<data::WindowIndex>* train_w, std::vector<data::WindowIndex>* val_w) {
  if (split.kind == SplitKind::kShuffle) {
    data::Split s = data::ShuffleSplit(windows.size(), 1.0 - split.train_fraction, split.seed);
    *train_w = data::Subset(windows, s.train);
    *val_w = data::Subset(windows, s.test);
    return;
  }
  if (split.kind == SplitKind::kChronological) {
    SplitChronologically(split, dataset, windows, train_w, val_w);
    return;
  }
  data::Split s = data::SplitByTrajectory(windows, HeldOutTrajectories(split, dataset));
  *train_w = data::Subset(windows, s.train);
  *val_w = data::Subset(windows, s.test);
}

// data.fraction and data.segment_*: which training windows a run keeps. Returns a one-line
// description of the choice ("" when every window is kept).
std::string SelectTrainingWindows(const TrainConfig& config, const data::Dataset& dataset,
                                  std::vector<data::WindowIndex>* train_w) {
  const DataSpec& d = config.data;
  std::string described;
  if (d.fraction < 1.0) {
    // The first part of each recording, as if it had been recorded for a shorter time.
    std::vector<data::WindowIndex> kept;
    for (const auto& traj : ByTrajectory(*train_w, dataset.trajectories.size())) {
      if (traj.empty()) continue;
      const auto n = static_cast<size_t>(
          std::max(1.0, std::ceil(d.fraction * static_cast<double>(traj.size()))));
      kept.insert(kept.end(), traj.begin(), traj.begin() + static_cast<std::ptrdiff_t>(n));
    }
    described = fmt::format("data.fraction {}: {} of {} training windows", d.fraction, kept.size(),
                            train_w->size());
    *train_w = std::move(kept);
  }
  if (d.segment_seconds <= 0.0 && d.segment_samples <= 0) return described;

  // One random contiguous segment of m target samples, its start drawn uniformly over every
  // position where it fits in one training trajectory (hexapod study, Section 4: "a random
  // starting point within [0, n - m]").
  const auto per_traj = ByTrajectory(*train_w, dataset.trajectories.size());
  std::vector<Eigen::Index> m_of(per_traj.size(), 0), starts(per_traj.size(), 0);
  std::uint64_t total = 0;
  Eigen::Index longest = 0;
  for (size_t j = 0; j < per_traj.size(); ++j) {
    if (per_traj[j].empty()) continue;
    Eigen::Index m = d.segment_samples;
    if (d.segment_seconds > 0.0) {
      const double dt = dataset.trajectories[j].dt;
      if (!(dt > 0.0)) {
        throw Error(fmt::format(
            "data.segment_seconds: the sampling period of {} is unknown; set data.dt or use "
            "data.segment_samples",
            dataset.trajectories[j].name));
      }
      m = std::max<Eigen::Index>(1, std::llround(d.segment_seconds / dt));
    }
    m_of[j] = m;
    const Eigen::Index span = per_traj[j].back().target - per_traj[j].front().target + 1;
    longest = std::max(longest, span);
    starts[j] = std::max<Eigen::Index>(0, span - m + 1);
    total += static_cast<std::uint64_t>(starts[j]);
  }
  const Eigen::Index m_first = *std::max_element(m_of.begin(), m_of.end());
  if (total == 0) {
    throw Error(fmt::format("data.segment: no training trajectory spans {} samples (longest: {})",
                            m_first, longest));
  }
  const std::uint64_t seed =
      d.segment_seed >= 0 ? static_cast<std::uint64_t>(d.segment_seed) : config.split.seed;
  std::mt19937_64 rng(seed);
  std::uint64_t pick = data::UniformIndex(rng, total);
  size_t j = 0;
  while (pick >= static_cast<std::uint64_t>(starts[j]))
    pick -= static_cast<std::uint64_t>(starts[j++]);
  const Eigen::Index first = per_traj[j].front().target + static_cast<Eigen::Index>(pick);
  const Eigen::Index last = first + m_of[j] - 1;
  std::vector<data::WindowIndex> kept;
  for (const data::WindowIndex& w : per_traj[j]) {
    if (w.target >= first && w.target <= last) kept.push_back(w);
  }
  described += fmt::format("{}data.segment: rows {}..{} of {} ({} samples, {} training windows)",
                           described.empty() ? "" : "; ", first, last, dataset.trajectories[j].name,
                           m_of[j], kept.size());
  *train_w = std::move(kept);
  return described;
}

// data.test_files expanded (folders to their files), each checked to exist now, before the
// training, and to be none of the training files (by device and inode, not by name).
std::vector<std::string> HeldOutTestFiles(const DataSpec& spec,
                                          const std::vector<std::string>& training) {
  std::vector<std::string> out;
  for (const std::filesystem::path& p : spec.test_files) {
    std::vector<std::string> listed;
    try {
      listed = data::ListDataFiles(p.string());
    } catch (const Error& e) {
      throw Error(fmt::format("data.test_files: {}", e.what()));
    }
    for (const std::string& f : listed) {
      for (const std::string& t : training) {
        std::error_code ec;
        if (std::filesystem::equivalent(f, t, ec)) {
          throw Error(fmt::format(
              "data.test_files: '{}' is also a training file (data.dir, data.files): a test set "
              "must be held out",
              f));
        }
      }
      out.push_back(f);
    }
  }
  return out;
}

// [physics]: the rigid-body model that computes the τ_RBD columns (added to the dataset) and
// the column plan with them as inputs.
ColumnPlan PlanPhysicsColumns(const TrainConfig& config, data::Dataset* dataset,
                              std::shared_ptr<const physics::RigidBodyTorques>* out) {
  const data::Dataset& d = *dataset;
  // The model keeps the training data's sampling period for its q̈ estimate (physics.h):
  // the median over the training files (they share the reader's pooled estimate).
  physics::PhysicsOptions p = *config.physics;
  std::vector<double> periods;
  for (const data::Trajectory& t : d.trajectories) periods.push_back(t.dt);
  if (periods.empty()) throw Error("no trajectories to train on");
  std::nth_element(periods.begin(), periods.begin() + periods.size() / 2, periods.end());
  if (p.qdd.empty()) p.dt = periods[periods.size() / 2];
  auto torques = std::make_shared<const physics::RigidBodyTorques>(std::move(p));
  spdlog::info("physics: {}; qdd: {}", torques->ModelDescription(),
               torques->AccelerationDescription());
  // data.inputs and data.outputs select among the recordings' own columns; the computed τ_RBD
  // columns follow the inputs (so a glob such as "tau_*" never picks them up).
  ColumnPlan plan = PlanColumns(d, config.data, ModelConfiguration::kNid);
  // Each output is paired with its joint's τ_RBD: the outputs must be the chain's torque
  // columns, in chain order.
  const std::vector<std::string> torque_columns = torques->TorqueColumnNames();
  if (plan.outputs != torque_columns) {
    throw Error(
        fmt::format("data.outputs selects {}; with [physics] the outputs are the chain's torques "
                    "physics.tau = '{}', in chain order: {} (list them so in data.outputs)",
                    data::NameListForMessage(plan.outputs), torques->options().tau,
                    data::NameListForMessage(torque_columns)));
  }
  torques->AddColumns(dataset);
  plan.configuration = config.model.configuration;
  plan.rbd = torques->ColumnNames();
  for (const std::string& c : plan.rbd) {
    if (std::find(plan.inputs.begin(), plan.inputs.end(), c) != plan.inputs.end() ||
        std::find(plan.outputs.begin(), plan.outputs.end(), c) != plan.outputs.end()) {
      throw Error(fmt::format(
          "column '{}' is selected by data.inputs or data.outputs and computed by [physics] "
          "(physics.column): select the recordings' own columns only",
          c));
    }
    plan.inputs.push_back(c);
  }
  *out = std::move(torques);
  return plan;
}

// The windows of data.past, data.future, data.stride and data.offset, checked to fit in every
// trajectory.
data::WindowOptions WindowsOf(const DataSpec& spec, const data::Dataset& dataset) {
  std::string error;
  data::WindowOptions window;
  window.past = static_cast<int>(spec.past);
  window.future = static_cast<int>(spec.future);
  window.stride = static_cast<int>(spec.stride);
  window.target_offset = static_cast<int>(spec.offset);
  if (!window.IsValid(&error)) throw Error("data: " + error);
  const Eigen::Index needed = window.length() + std::max(0, window.target_offset - window.future);
  for (const data::Trajectory& t : dataset.trajectories) {
    if (t.rows() < needed) {
      throw Error(fmt::format("{}: {} rows, shorter than one window ({} samples)", t.source,
                              t.rows(), needed));
    }
  }
  return window;
}

RunData LoadAndSplit(const TrainConfig& config) {
  std::vector<std::string> files = ResolveDataFiles(config.data);
  data::ReadSummary read_summary;
  data::Dataset dataset = ReadRecordings(files, config.data, &read_summary);
  if (read_summary.dropped_rows > 0) {
    spdlog::warn("skipped {} malformed rows (data.on_bad_row = \"skip\"):\n{}",
                 read_summary.dropped_rows, read_summary.Report());
  }
  std::shared_ptr<const physics::RigidBodyTorques> torques;
  ColumnPlan plan = config.physics ? PlanPhysicsColumns(config, &dataset, &torques)
                                   : PlanColumns(dataset, config.data, config.model.configuration);
  const data::WindowOptions window = WindowsOf(config.data, dataset);
  const std::vector<data::WindowIndex> windows = data::MakeWindows(dataset, window);

  std::vector<data::WindowIndex> train_w, val_w;
  SplitWindows(config.split, dataset, windows, &train_w, &val_w);
  if (config.split.kind == SplitKind::kShuffle && !val_w.empty() &&
      window.length() > window.stride) {
    spdlog::warn(
        "split.kind = \"shuffle\" with windows of {} samples at stride {}: validation windows "
        "share samples with training windows, so the validation loss flatters; "
        "split.kind = \"chronological\" or \"trajectory\" measures it on unseen data "
        "(docs/training.md)",
        window.length(), window.stride);
  }
  std::string selection = SelectTrainingWindows(config, dataset, &train_w);
  if (train_w.empty()) throw Error("no training windows");
  std::vector<std::string> test_files = HeldOutTestFiles(config.data, files);

  return {
      std::move(files),   std::move(test_files), std::move(dataset),   std::move(plan),   window,
      std::move(train_w), std::move(val_w),      std::move(selection), std::move(torques)};
}

// Closed-form least squares (ols, poly) on the flattened windows, in double.
void TrainLinear(const TrainConfig& config, const RunData& run, const PreparedData<float>& prepared,
                 TrainedModel* model, TrainSummary* summary) {
  const ModelSpec& ms = config.model;
  const data::Dataset& dataset = run.dataset;
  const ColumnPlan& plan = run.plan;
  const data::WindowOptions& window = run.window;
  const std::vector<data::WindowIndex>& train_w = run.train_w;
  const std::vector<data::WindowIndex>& val_w = run.val_w;
  const PreparedData<double> pd =
      Prepare<double>(dataset, plan, window, model->input_scaling, model->output_scaling);
  // The history's seconds are the fit's (design matrix and solve), as an epoch's are the
  // epoch's: the hexapod study's Fig. 6 times the training, not the reading of the data.
  const Clock::time_point fit_start = Clock::now();
  Eigen::MatrixXd X, Y;
  GatherWindows(pd, train_w, 0, train_w.size(), nn::InputLayout::kFlat, &X, &Y);
  nn::LinearModel linear_model;
  nn::LinearModelOptions lo;
  lo.polynomial = ms.kind == ModelKind::kPoly;
  lo.ridge = ms.ridge;
  nn::LinearModelSummary ls = linear_model.Fit(X.transpose(), Y.transpose(), lo);
  const double fit_seconds = Seconds(fit_start);
  if (ls.condition > 1e8) {
    spdlog::warn(
        "model.kind = \"{}\": the {} features of the {} training windows are nearly collinear "
        "(condition number >= {:.2g}, model.ridge = {:g}): the fit can follow the noise; raise "
        "model.ridge (docs/training.md)",
        ModelKindToString(ms.kind), ls.num_features, ls.num_samples, ls.condition, ms.ridge);
  }
  model->linear = std::move(linear_model);
  summary->termination = TrainTermination::kConverged;
  summary->epochs_run = 1;
  summary->best_epoch = 1;
  summary->final_train_loss = ls.train_mse;
  ValidationBuffers buffers;
  summary->final_val_loss = ValidationLoss(*model, prepared, val_w, &buffers);
  summary->best_val_loss = summary->final_val_loss;
  summary->history.push_back({1, ls.train_mse, summary->final_val_loss, fit_seconds});
}

// The network of model.kind with the data's input and output counts.
nn::ModelConfig NetworkConfig(const TrainConfig& config, const PreparedData<float>& prepared,
                              const data::WindowOptions& window) {
  nn::ModelConfig mc =
      NetworkConfigOf(config.model, prepared.num_inputs(), prepared.num_outputs(), window);
  mc.seed = config.training.seed;
  mc.threads = static_cast<int>(config.training.threads);
  mc.series = config.data.sequence == SequenceMode::kSeries;
  return mc;
}

optim::AdamOptions AdamOptionsOf(const OptimizerSpec& o) {
  optim::AdamOptions ao;
  ao.learning_rate = o.lr;
  ao.beta1 = o.beta1;
  ao.beta2 = o.beta2;
  ao.epsilon = o.epsilon;
  ao.weight_decay = o.l2;
  ao.weight_decay_type = o.l2_mode;
  return ao;
}

TrainingStepOptions StepOptionsOf(const ModelSpec& ms, const TrainingSpec& ts) {
  TrainingStepOptions so;
  so.input_noise = ts.input_noise;
  so.stability_weight = ms.stability_weight;
  so.stability_diss = ms.stability == StabilityResidual::kDiss;
  so.stability_margin = ms.stability_margin;
  return so;
}

// Mini-batch Adam training of the model's network with checkpoints (every N epochs, on a stop
// request), --resume, early stopping on the validation loss and best-weight restore. A training
// example is a window, or with data.sequence = "series" a whole series; the shuffle of an epoch
// and the dropout masks of a batch are pure functions of (seed, epoch, batch), so that a resumed
// run ends bit for bit as an uninterrupted one.
class AdamTraining {
 public:
  AdamTraining(const TrainConfig& config, const TrainOptions& options,
               const PreparedData<float>& prepared, const std::vector<data::WindowIndex>& train_w,
               const std::vector<data::WindowIndex>& val_w, const std::vector<SeriesIndex>& train_s,
               const std::vector<SeriesIndex>& val_s, Clock::time_point start, TrainedModel* model)
      : config_(config),
        options_(options),
        prepared_(prepared),
        train_w_(train_w),
        val_w_(val_w),
        train_s_(train_s),
        val_s_(val_s),
        start_(start),
        model_(*model),
        params_(model->network->parameters()),
        adam_(AdamOptionsOf(config.optimizer)),
        step_(model->network.get(), &adam_, StepOptionsOf(config.model, config.training)),
        series_(model->network_config.series),
        batch_(static_cast<size_t>(config.training.batch)),
        epochs_(static_cast<int>(config.training.epochs)),
        n_items_(series_ ? train_s.size() : train_w.size()),
        n_batches_(static_cast<std::int64_t>((n_items_ + batch_ - 1) / batch_)),
        order_(series_ ? 0 : train_w.size()),
        order_s_(series_ ? train_s.size() : 0),
        ck_path_(internal::CheckpointPath(options)),
        progress_(options.progress, epochs_) {
    for (int i = 0; i < params_.size(); ++i) {
      adam_.AddParameterBlock(params_.at(i).mutable_value().data(), params_.at(i).grad().data(),
                              params_.at(i).value().size());
    }
  }

  // Returns false if the run was interrupted (the summary says where; the checkpoint holds the
  // state); a non-finite loss throws after filling the summary.
  bool Run(const std::string& data_fingerprint, TrainSummary* summary) {
    Start(data_fingerprint);
    summary->termination = TrainTermination::kCompleted;
    bool running = true;
    for (int epoch = ck_.epoch; epoch < epochs_ && running; ++epoch) {
      const auto epoch_start = Clock::now();
      Shuffle(epoch);
      running = RunBatches(epoch, epoch_start, summary) && EndEpoch(epoch, epoch_start, summary);
    }
    return Finish(summary);
  }

 private:
  // The initial weights, or with --resume the checkpoint's state.
  void Start(const std::string& data_fingerprint) {
    ck_.config_toml = config_.toml;
    ck_.data_fingerprint = data_fingerprint;
    params_.GetValues(&ck_.best_weights);
    if (!options_.resume) return;
    ck_ = internal::ReadCheckpointToResume(ck_path_, config_, options_.extend, data_fingerprint,
                                           params_.NumScalars());
    params_.SetValues(ck_.weights);
    adam_.SetState(ck_.adam);
    spdlog::info("resuming at epoch {}, batch {}", ck_.epoch + 1, ck_.batch);
  }

  // The epoch's order of the training examples.
  void Shuffle(int epoch) {
    const std::vector<size_t> perm = data::Permutation(n_items_, Mix(config_.training.seed, epoch));
    for (size_t i = 0; i < perm.size(); ++i) {
      if (series_) {
        order_s_[i] = train_s_[perm[i]];
      } else {
        order_[i] = train_w_[perm[i]];
      }
    }
  }

  // The epoch's batches from the checkpoint's position. Returns false when the loss became
  // non-finite or a stop was requested (checkpoint written).
  bool RunBatches(int epoch, Clock::time_point epoch_start, TrainSummary* summary) {
    for (std::int64_t k = ck_.batch; k < n_batches_; ++k) {
      const size_t first = static_cast<size_t>(k) * batch_;
      const size_t n = std::min(batch_, n_items_ - first);
      const std::uint64_t dropout_seed =
          Mix(config_.training.seed, epoch, static_cast<std::uint64_t>(k));
      const TrainingStepResult r =
          series_ ? step_.RunSeries(prepared_, order_s_, first, n, dropout_seed)
                  : step_.Run(prepared_, order_, first, n, dropout_seed);
      if (!r.finite) {
        nonfinite_ = true;
        summary->termination = TrainTermination::kNonFinite;
        summary->message = fmt::format(
            "loss is {} at epoch {}, batch {}; stopped (last good checkpoint kept; try a "
            "smaller optimizer.lr)",
            std::isfinite(r.mse) ? r.loss : r.mse, epoch + 1, k + 1);
        return false;
      }
      // The epoch's loss is the mean over samples (real steps of series), as one batch's is.
      const std::int64_t weight = series_ ? r.samples : static_cast<std::int64_t>(n);
      ck_.epoch_loss_sum += r.mse * static_cast<double>(weight);
      ck_.epoch_windows += weight;
      ++batches_this_process_;
      progress_.Batch(
          epoch, k, n_batches_, ck_.epoch_loss_sum / ck_.epoch_windows, Seconds(start_),
          epoch_estimate_ > 0 ? epoch_estimate_ : Seconds(epoch_start) * n_batches_ / (k + 1));
      if (StopRequested() && !(epoch + 1 == epochs_ && k + 1 == n_batches_)) {
        ck_.epoch = epoch;
        ck_.batch = k + 1;  // == n_batches: the epoch's bookkeeping is done on resume
        SaveState(ck_path_);
        stopped_ = true;
        summary->termination = TrainTermination::kInterrupted;
        summary->message =
            fmt::format("stopped at epoch {}, batch {}; checkpoint {} (resume with --resume)",
                        epoch + 1, k + 1, ck_path_.string());
        return false;
      }
    }
    return true;
  }

  bool StopRequested() const {
    return (options_.stop != nullptr && options_.stop->load()) ||
           (options_.stop_after_batches > 0 &&
            batches_this_process_ >= options_.stop_after_batches);
  }

  // The epoch's record, validation pass, best weights and checkpoint. Returns false when the
  // patience is exhausted.
  bool EndEpoch(int epoch, Clock::time_point epoch_start, TrainSummary* summary) {
    EpochRecord rec;
    rec.epoch = epoch + 1;
    rec.train_loss = ck_.epoch_loss_sum / static_cast<double>(ck_.epoch_windows);
    double val_mae = 0.0;
    const Clock::time_point val_start = Clock::now();
    rec.val_loss = Validation(&val_mae);
    ck_.validation_seconds += Seconds(val_start);
    rec.seconds = Seconds(epoch_start);
    epoch_estimate_ = rec.seconds;
    ck_.history.push_back(rec);
    const double score = std::isfinite(rec.val_loss) ? rec.val_loss : rec.train_loss;
    const bool best = score < ck_.best_val;
    if (best) {
      ck_.best_val = score;
      ck_.best_epoch = rec.epoch;
      params_.GetValues(&ck_.best_weights);
      ck_.bad_epochs = 0;
    } else {
      ++ck_.bad_epochs;
    }
    progress_.Epoch(rec, best, val_mae, rec.seconds * static_cast<double>(epochs_ - rec.epoch));
    ck_.epoch = epoch + 1;
    ck_.batch = 0;
    ck_.epoch_loss_sum = 0.0;
    ck_.epoch_windows = 0;
    const bool early = config_.training.patience > 0 && ck_.bad_epochs >= config_.training.patience;
    if (config_.training.checkpoint_every > 0 &&
        (rec.epoch % config_.training.checkpoint_every == 0 || early) && epoch + 1 < epochs_) {
      SaveState(ck_path_);
    }
    if (early) {
      summary->termination = TrainTermination::kEarlyStopped;
      summary->message = fmt::format("no validation improvement for {} epochs", ck_.bad_epochs);
      return false;
    }
    return true;
  }

  // The validation loss (normalised) and, with mae_mean, the MAE mean in the outputs' units.
  // On the step's workspace: one BRNN worker thread for training and validation.
  double Validation(double* mae_mean) {
    nn::Workspace* workspace = step_.workspace();
    return series_ ? SeriesValidationLoss(model_, prepared_, val_s_, mae_mean, workspace)
                   : ValidationLoss(model_, prepared_, val_w_, &validation_, mae_mean, workspace);
  }

  void SaveState(const std::filesystem::path& path) {
    params_.GetValues(&ck_.weights);
    ck_.adam = adam_.GetState();
    internal::WriteCheckpoint(path, ck_);
  }

  // The summary after the loop; the best weights restored (training.restore_best).
  bool Finish(TrainSummary* summary) {
    summary->history = ck_.history;
    summary->epochs_run = static_cast<int>(ck_.history.size());
    summary->validation_seconds = ck_.validation_seconds;
    if (!options_.final_checkpoint.empty() &&
        summary->termination == TrainTermination::kCompleted) {
      // The state after the last epoch (before restore_best), for a longer run to extend.
      SaveState(options_.final_checkpoint);
    }
    summary->best_epoch = ck_.best_epoch;
    summary->best_val_loss = ck_.best_val;
    if (stopped_ || nonfinite_) {
      if (!ck_.history.empty()) {
        summary->final_train_loss = ck_.history.back().train_loss;
        summary->final_val_loss = ck_.history.back().val_loss;
      }
      summary->seconds = Seconds(start_);
      if (nonfinite_) throw Error(summary->message);
      return false;
    }
    if (config_.training.restore_best && ck_.best_epoch > 0) params_.SetValues(ck_.best_weights);
    summary->final_train_loss = ck_.history.empty() ? 0.0 : ck_.history.back().train_loss;
    summary->final_val_loss = Validation(nullptr);
    summary->stability = model_.network->Stability();
    return true;
  }

  const TrainConfig& config_;
  const TrainOptions& options_;
  const PreparedData<float>& prepared_;
  const std::vector<data::WindowIndex>& train_w_;
  const std::vector<data::WindowIndex>& val_w_;
  const std::vector<SeriesIndex>& train_s_;
  const std::vector<SeriesIndex>& val_s_;
  const Clock::time_point start_;
  TrainedModel& model_;
  nn::ParameterStore<float>& params_;
  optim::Adam<float> adam_;
  TrainingStep step_;
  const bool series_;
  const size_t batch_;
  const int epochs_;
  const size_t n_items_;
  const std::int64_t n_batches_;
  std::vector<data::WindowIndex> order_;
  std::vector<SeriesIndex> order_s_;
  const std::filesystem::path ck_path_;
  Progress progress_;
  internal::Checkpoint ck_;
  ValidationBuffers validation_;  // grow-only: a steady-state validation pass allocates nothing
  std::int64_t batches_this_process_ = 0;
  double epoch_estimate_ = 0.0;
  bool stopped_ = false;
  bool nonfinite_ = false;
};

}  // namespace

const char* TrainTerminationToString(TrainTermination t) {
  switch (t) {
    case TrainTermination::kCompleted:
      return "completed";
    case TrainTermination::kEarlyStopped:
      return "early_stopped";
    case TrainTermination::kInterrupted:
      return "interrupted";
    case TrainTermination::kNonFinite:
      return "non_finite_loss";
    case TrainTermination::kConverged:
      return "converged";
  }
  return "unknown";
}

bool TrainOptions::IsValid(std::string* error) const {
  if (out_dir.empty()) {
    if (error != nullptr) *error = "no output folder given (--out DIR)";
    return false;
  }
  if (extend && !resume) {
    if (error != nullptr) *error = "extend continues a checkpoint: it needs resume";
    return false;
  }
  return true;
}

std::string TrainSummary::BriefReport() const {
  // Every figure is of the saved weights' epoch, which the line names (issue 18 item 6).
  std::string which;
  if (termination == TrainTermination::kConverged && epochs_run == 1 && message.empty()) {
    which = "the least-squares solution";  // ols, poly: one closed-form "epoch"
  } else if (restored_best) {
    which = "best validation loss, training.restore_best";
  } else if (val_windows > 0 && best_epoch > 0 && best_epoch != saved_epoch) {
    which = fmt::format("the last; the best validation loss was epoch {}'s", best_epoch);
  } else if (val_windows > 0 && best_epoch == saved_epoch) {
    which = "the last, also the best validation loss";
  } else {
    which = "the last";
  }
  const std::string test_part =
      test_files.empty() ? std::string()
                         : fmt::format("; test MAE mean {:.4g} ({} files, {} windows)",
                                       test.overall.mae_mean, test_files.size(), test.windows);
  return fmt::format(
      "{}: {} epochs; model.h5 holds epoch {} ({}): train loss {:.6g}, val loss {:.6g}, val MAE "
      "mean {:.4g}{}; {} train / {} val windows, {:.1f} s{}{}",
      TrainTerminationToString(termination), epochs_run, saved_epoch, which, saved_train_loss,
      final_val_loss, val_mae_mean, test_part, train_windows, val_windows, seconds,
      message.empty() ? "" : ": ", message);
}

namespace {

// The columns the model learns: the outputs, or for esid τ − τ_RBD (added to the dataset as
// esid_target_<output>).
std::vector<std::string> TargetColumns(const ColumnPlan& plan, data::Dataset* dataset) {
  if (plan.configuration != ModelConfiguration::kEsid) return plan.outputs;
  for (data::Trajectory& t : dataset->trajectories) {
    for (size_t j = 0; j < plan.outputs.size(); ++j) {
      const std::string name = "esid_target_" + plan.outputs[j];
      if (t.FindColumn(name) < 0)
        t.AddColumn(name, t.Column(plan.outputs[j]) - t.Column(plan.rbd[j]));
    }
  }
  std::vector<std::string> target_columns;
  for (const std::string& o : plan.outputs) target_columns.push_back("esid_target_" + o);
  return target_columns;
}

// ESID: the training rows' inputs other than τ_RBD (q, q̇), whose distance from a new row
// shrinks the residual there (dynid eval --shrink-far). ℓ is measured on the validation
// trajectories when the split holds whole ones out; overlapping or chronological validation
// windows would measure the training data against itself.
InputSupport SupportOf(const TrainConfig& config, const RunData& run) {
  std::vector<std::string> columns;
  for (const std::string& c : run.plan.inputs) {
    if (std::find(run.plan.rbd.begin(), run.plan.rbd.end(), c) == run.plan.rbd.end()) {
      columns.push_back(c);
    }
  }
  const bool whole = config.split.kind == SplitKind::kTrajectory;
  return FitSupport(run.dataset, columns, data::TargetRows(run.train_w),
                    whole ? data::TargetRows(run.val_w) : std::vector<data::RowRef>{});
}

// The model before training: its columns, window and the scalings fitted on the training part
// only, and the run's provenance.
TrainedModel UntrainedModel(const TrainConfig& config, RunData* run) {
  const std::vector<std::string> target_columns = TargetColumns(run->plan, &run->dataset);
  TrainedModel model;
  model.kind = config.model.kind;
  model.columns = run->plan;
  model.physics = run->physics;
  model.window = run->window;
  const std::vector<data::RowRef> input_rows = data::InputRows(run->train_w, run->window);
  model.input_scaling =
      FitScaling(config.normalization.inputs, run->dataset, run->plan.inputs, input_rows);
  model.output_scaling = FitScaling(config.normalization.outputs, run->dataset, target_columns,
                                    data::TargetRows(run->train_w));
  model.envelope = FitEnvelope(run->dataset, run->plan.inputs, input_rows);
  if (run->plan.configuration == ModelConfiguration::kEsid) model.support = SupportOf(config, *run);
  model.provenance = {{"dynid", BuildInfo()},
                      {"config", config.toml},
                      {"files", run->files},
                      {"train_windows", static_cast<std::int64_t>(run->train_w.size())},
                      {"val_windows", static_cast<std::int64_t>(run->val_w.size())},
                      {"seed", config.training.seed},
                      {"threads", config.training.threads}};
  return model;
}

// The end of a run that trained: validation metrics in physical units, the held-out test files,
// then model file, learning curve and metrics.
void FinishRun(const TrainConfig& config, const TrainOptions& options, const RunData& run,
               const PreparedData<float>& prepared, const std::vector<SeriesIndex>& val_s,
               Clock::time_point start, TrainedModel* model, TrainSummary* summary) {
  summary->restored_best = config.training.restore_best && !run.val_w.empty() &&
                           summary->best_epoch > 0 && summary->best_epoch < summary->epochs_run;
  summary->saved_epoch = summary->restored_best ? summary->best_epoch : summary->epochs_run;
  summary->saved_train_loss = summary->final_train_loss;
  for (const EpochRecord& e : summary->history) {
    if (e.epoch == summary->saved_epoch) summary->saved_train_loss = e.train_loss;
  }
  if (model->network && model->network_config.series) {
    SeriesPhysicalMetrics(*model, prepared, val_s, summary);
  } else {
    PhysicalMetrics(*model, prepared, run.val_w, summary);
  }
  if (!run.test_files.empty()) {
    EvaluationOptions eo;
    eo.on_bad_row = config.data.on_bad_row;
    summary->test_files = run.test_files;
    summary->test = Evaluate(*model, run.test_files, eo);
    spdlog::info("test ({} files, {} windows): MAE mean {:.6g}, r2 global {:.6f}",
                 run.test_files.size(), summary->test.windows, summary->test.overall.mae_mean,
                 summary->test.overall.r2_global);
  }
  summary->seconds = Seconds(start);
  model->provenance["wall_seconds"] = summary->seconds;
  model->provenance["termination"] = TrainTerminationToString(summary->termination);
  // The three files are one result: a full disk at metrics.json leaves none of them (the
  // checkpoint stays for --resume), not a model without its metrics.
  io::OutputSet outputs;
  io::WriteModelFile(options.out_dir / "model.h5", ToModelFile(*model));
  outputs.Add(options.out_dir / "model.h5");
  outputs.Write(options.out_dir / "history.csv", HistoryCsv(summary->history));
  outputs.Write(options.out_dir / "metrics.json", MetricsJson(*summary).dump(2) + "\n");
  outputs.Commit();
}

}  // namespace

TrainSummary Train(const TrainConfig& config, const TrainOptions& options) {
  const auto start = Clock::now();
  std::string error;
  if (!config.IsValid(&error)) throw Error(error);
  if (!options.IsValid(&error)) throw Error(error);
  const ModelSpec& ms = config.model;
  const bool lm = config.optimizer.kind == OptimizerKind::kLm;
  if (lm) CheckLevenbergMarquardtChoice(config, options);
  const RunFolder folder(options);
  RunData run = LoadAndSplit(config);
  const data::WindowOptions& window = run.window;
  // data.sequence = "series": the windows (one per sample) joined into whole series.
  std::vector<SeriesIndex> train_s, val_s;
  if (config.data.sequence == SequenceMode::kSeries) {
    train_s = SeriesOfWindows(run.train_w);
    val_s = SeriesOfWindows(run.val_w);
    spdlog::info("data.sequence = \"series\": {} training series, {} validation series",
                 train_s.size(), val_s.size());
  }
  TrainedModel model = UntrainedModel(config, &run);
  const PreparedData<float> prepared =
      Prepare<float>(run.dataset, run.plan, window, model.input_scaling, model.output_scaling);

  TrainSummary summary;
  summary.outputs = run.plan.outputs;
  summary.train_windows = static_cast<std::int64_t>(run.train_w.size());
  summary.val_windows = static_cast<std::int64_t>(run.val_w.size());
  summary.selection = run.selection;
  if (!run.selection.empty()) spdlog::info("{}", run.selection);
  if (IsLinear(ms.kind)) {
    TrainLinear(config, run, prepared, &model, &summary);
  } else {
    model.network_config = NetworkConfig(config, prepared, window);
    model.network = nn::CreateModel<float>(model.network_config);
    if (lm) {
      const PreparedData<double> pd =
          Prepare<double>(run.dataset, run.plan, window, model.input_scaling, model.output_scaling);
      TrainWithLevenbergMarquardt(config, pd, run.train_w, run.val_w,
                                  dynamic_cast<nn::Mlp<float>*>(model.network.get()), &summary);
      ValidationBuffers buffers;
      summary.final_val_loss = ValidationLoss(model, prepared, run.val_w, &buffers);
    } else {
      AdamTraining adam(config, options, prepared, run.train_w, run.val_w, train_s, val_s, start,
                        &model);
      if (!adam.Run(internal::DataFingerprint(run.dataset), &summary)) {
        return summary;  // interrupted: the checkpoint is the output
      }
    }
  }
  FinishRun(config, options, run, prepared, val_s, start, &model, &summary);
  return summary;
}

nn::ModelConfig NetworkConfigOf(const ModelSpec& model, int num_inputs, int num_outputs,
                                const data::WindowOptions& window) {
  if (window.target_offset != 0 && IsBidirectional(model.kind)) {
    throw Error("data.offset needs a past-only window: not available for brnn models");
  }
  nn::ModelConfig mc;
  mc.kind = model.kind;
  mc.num_inputs = num_inputs;
  mc.num_outputs = num_outputs;
  mc.past = window.past;
  mc.future = window.future;
  mc.units.assign(model.units.begin(), model.units.end());
  mc.hidden.assign(model.hidden.begin(), model.hidden.end());
  mc.activation = model.activation;
  mc.leaky_slope = model.leaky_slope;
  mc.dropout = model.dropout;
  return mc;
}

}  // namespace dynid::train
