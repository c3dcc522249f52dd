// Whole training steps as `dynid train` runs them, and Levenberg–Marquardt epochs.
//
// BM_BrnnTrainingStep: the Baxter NID BRNN (14 inputs, 64 GRU units per direction, window 11 =
// 5 past + t + 5 future, 7 outputs, batch 32, float) through the library's own path: gather a
// shuffled batch from a prepared trajectory, Tape::Reset, forward, MSE, backward, Adam step,
// through train::TrainingStep, the step `dynid train` runs. Arg = threads (2: the two directions in
// parallel). Items = windows. Its PyTorch peer is benchmarks/brnn_train_peer_torch.py (same model,
// same work, torch.optim.Adam); benchmarks/compare_peers.sh runs both in one go and prints the
// ratio.
//
// BM_LevenbergMarquardtEpoch: MATLAB trainlm on the joint-module network (3 inputs, 10 tanh,
// 1 linear output) over 50,000 samples in double; one iteration = 10 LM epochs from the same
// start (Jacobian, normal equations, Cholesky solves, trial evaluations); the counter
// `ms_per_epoch` is the time of one epoch.
//
//   build/release/benchmarks/dynid_train_benchmark
#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <numeric>
#include <random>

#include "dynid/ad/ops.h"
#include "dynid/data/splits.h"
#include "dynid/nn/model.h"
#include "dynid/optim/adam.h"
#include "dynid/optim/feed_forward_residuals.h"
#include "dynid/optim/levenberg_marquardt.h"
#include "dynid/train/prepared_data.h"
#include "dynid/train/training_step.h"

namespace {

using namespace dynid;  // NOLINT(build/namespaces): a benchmark program

constexpr int kInputs = 14, kOutputs = 7, kPast = 5, kFuture = 5, kBatch = 32;
constexpr Eigen::Index kRows = 20000;

train::PreparedData<float> RandomTrajectory() {
  train::PreparedData<float> d;
  for (int i = 0; i < kInputs; ++i) d.columns.inputs.push_back(fmt::format("u{}", i));
  for (int i = 0; i < kOutputs; ++i) d.columns.outputs.push_back(fmt::format("y{}", i));
  d.window.past = kPast;
  d.window.future = kFuture;
  train::PreparedTrajectory<float> t;
  t.name = "random";
  t.X = Eigen::MatrixXf::Random(kInputs, kRows);
  t.Y = Eigen::MatrixXf::Random(kOutputs, kRows);
  d.trajectories.push_back(std::move(t));
  return d;
}

// The Baxter NID BRNN of both benchmarks (the model's default units unless a benchmark sets them).
nn::ModelConfig BaxterBrnnConfig(int threads) {
  nn::ModelConfig mc;
  mc.kind = nn::ModelKind::kBrnn;
  mc.num_inputs = kInputs;
  mc.num_outputs = kOutputs;
  mc.past = kPast;
  mc.future = kFuture;
  mc.threads = threads;
  return mc;
}

void BM_BrnnTrainingStep(benchmark::State& state) {
  const train::PreparedData<float> data = RandomTrajectory();
  std::vector<data::WindowIndex> windows;
  for (Eigen::Index r = kPast; r + kFuture < kRows; ++r) windows.push_back({0, r - kPast, r});
  const std::vector<size_t> perm = data::Permutation(windows.size(), 7);
  std::vector<data::WindowIndex> order(windows.size());
  for (size_t i = 0; i < perm.size(); ++i) order[i] = windows[perm[i]];

  nn::ModelConfig mc = BaxterBrnnConfig(static_cast<int>(state.range(0)));
  mc.units = {64};
  std::unique_ptr<nn::Model<float>> net = nn::CreateModel<float>(mc);
  nn::ParameterStore<float>& params = net->parameters();
  optim::Adam<float> adam(optim::AdamOptions{});
  for (int i = 0; i < params.size(); ++i) {
    adam.AddParameterBlock(params.at(i).mutable_value().data(), params.at(i).grad().data(),
                           params.at(i).value().size());
  }
  train::TrainingStep step(net.get(), &adam);
  size_t first = 0;
  for (auto _ : state) {
    if (first + kBatch > order.size()) first = 0;
    benchmark::DoNotOptimize(step.Run(data, order, first, kBatch, 0).mse);
    first += kBatch;
  }
  state.SetItemsProcessed(state.iterations() * kBatch);
  state.SetLabel(mc.threads >= 2 ? "2 threads" : "1 thread");
}
BENCHMARK(BM_BrnnTrainingStep)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMicrosecond)
    ->MinTime(3.0)
    ->UseRealTime();

// Single-window inference through the model (batch 1, no-grad), as `dynid predict` and an
// embedded controller run it.
void BM_BrnnInferenceOneWindow(benchmark::State& state) {
  // The config of the training benchmark; without a workspace (and at a batch of 1, below
  // kMinParallelBatch) Forward runs on the calling thread whatever its `threads`.
  const nn::ModelConfig mc = BaxterBrnnConfig(2);
  std::unique_ptr<nn::Model<float>> net = nn::CreateModel<float>(mc);
  const Eigen::MatrixXf x = Eigen::MatrixXf::Random(kInputs, mc.steps());
  ad::Tape<float> tape;
  ad::NoGradGuard no_grad;
  for (auto _ : state) {
    tape.Reset();
    const ad::Var<float> xv = tape.ConstantView(x.data(), kInputs, mc.steps());
    benchmark::DoNotOptimize(net->Forward(tape, xv, 1, {}).value()(0, 0));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_BrnnInferenceOneWindow)->Unit(benchmark::kMicrosecond)->MinTime(2.0)->UseRealTime();

void BM_LevenbergMarquardtEpoch(benchmark::State& state) {
  constexpr int kSamples = 50000, kEpochs = 10;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::MatrixXd X(3, kSamples), T(1, kSamples);
  for (int q = 0; q < kSamples; ++q) {
    X.col(q) << u(rng), u(rng), u(rng);
    // A joint-module-like torque: inertia, viscous and Coulomb-like friction terms.
    T(0, q) = 0.8 * X(2, q) + 0.3 * X(1, q) + 0.5 * std::tanh(20 * X(1, q)) + 0.05 * u(rng);
  }
  ad::FeedForwardSpec<double> spec;
  spec.layers.push_back(
      {Eigen::MatrixXd::Random(10, 3) * 0.5, Eigen::MatrixXd::Zero(10, 1), ad::Activation::kTanh});
  spec.layers.push_back(
      {Eigen::MatrixXd::Random(1, 10) * 0.5, Eigen::MatrixXd::Zero(1, 1), ad::Activation::kLinear});
  const optim::FeedForwardResiduals residuals(spec, X, T);
  const Eigen::VectorXd w0 = ad::PackParameters(spec);
  optim::LevenbergMarquardtOptions options;
  options.epochs = kEpochs;
  options.min_grad = 0.0;
  options.record_history = false;
  double seconds = 0.0;
  int epochs = 0;
  for (auto _ : state) {
    Eigen::VectorXd w = w0;
    optim::LevenbergMarquardtSummary summary;
    const auto t0 = std::chrono::steady_clock::now();
    optim::Solve(options, {&residuals, nullptr}, &w, &summary);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    epochs += summary.num_epochs;
    benchmark::DoNotOptimize(w.data());
  }
  state.counters["ms_per_epoch"] = 1e3 * seconds / std::max(1, epochs);
  state.counters["samples"] = kSamples;
}
BENCHMARK(BM_LevenbergMarquardtEpoch)->Unit(benchmark::kMillisecond)->MinTime(3.0)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
