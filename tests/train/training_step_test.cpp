// TrainingStep: one Adam step of `dynid train` (and of the training-step benchmark).
#include "dynid/train/training_step.h"

#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "common/counting_allocator.h"
#include "dynid/ad/ops.h"

namespace dynid::train {
namespace {

PreparedData<float> Trajectory(int inputs, int outputs, int past, int future, Eigen::Index rows) {
  PreparedData<float> d;
  for (int i = 0; i < inputs; ++i) d.columns.inputs.push_back(fmt::format("u{}", i));
  for (int i = 0; i < outputs; ++i) d.columns.outputs.push_back(fmt::format("y{}", i));
  d.window.past = past;
  d.window.future = future;
  PreparedTrajectory<float> t;
  t.name = "t";
  t.X = Eigen::MatrixXf::Random(inputs, rows);
  t.Y = Eigen::MatrixXf::Random(outputs, rows);
  d.trajectories.push_back(std::move(t));
  return d;
}

nn::ModelConfig Config(const std::string& kind) {
  nn::ModelConfig mc;
  mc.kind = nn::StringToModelKind(kind);
  mc.num_inputs = 3;
  mc.num_outputs = 2;
  mc.past = 2;
  mc.future = kind == "brnn" ? 2 : 0;
  mc.units = {4};
  mc.hidden = {5};
  return mc;
}

void Register(nn::Model<float>& net, optim::Adam<float>* adam) {
  for (int i = 0; i < net.parameters().size(); ++i) {
    auto& p = net.parameters().at(i);
    adam->AddParameterBlock(p.mutable_value().data(), p.grad().data(), p.value().size());
  }
}

std::vector<data::WindowIndex> Windows(const PreparedData<float>& d, Eigen::Index rows) {
  std::vector<data::WindowIndex> w;
  for (Eigen::Index r = d.window.past; r + d.window.future < rows; ++r) {
    w.push_back({0, r - d.window.past, r});
  }
  return w;
}

// The loss is the MSE of the model's forward pass on the gathered batch, and the update is
// Adam's first step: every weight with a gradient moves by lr·g/(|g| + ε) ≈ lr against g.
TEST(TrainingStepTest, LossIsTheBatchMseAndTheUpdateIsAdams) {
  const PreparedData<float> data = Trajectory(3, 2, 2, 0, 40);
  const std::vector<data::WindowIndex> windows = Windows(data, 40);
  auto net = nn::CreateModel<float>(Config("mlp"));
  optim::AdamOptions ao;
  ao.learning_rate = 1e-2;
  optim::Adam<float> adam(ao);
  Register(*net, &adam);
  Eigen::VectorXf before;
  net->parameters().GetValues(&before);

  // The expected loss and gradient, computed separately on another tape.
  Eigen::MatrixXf x, y;
  GatherWindows(data, windows, 5, 8, net->layout(), &x, &y);
  ad::Tape<float> tape;
  net->parameters().ZeroGrad();
  const ad::Var<float> loss =
      ad::MseLoss(net->Forward(tape, tape.Constant(x), 8, {true, 0}), tape.Constant(y));
  const double expected = loss.value()(0, 0);
  tape.Backward(loss);
  std::vector<Eigen::MatrixXf> grads;
  for (int i = 0; i < net->parameters().size(); ++i)
    grads.push_back(net->parameters().at(i).grad());

  TrainingStep step(net.get(), &adam);
  const TrainingStepResult r = step.Run(data, windows, 5, 8, 0);
  EXPECT_TRUE(r.finite);
  EXPECT_NEAR(r.mse, expected, 1e-6 * expected);
  EXPECT_EQ(r.loss, r.mse);
  Eigen::VectorXf after;
  net->parameters().GetValues(&after);
  Eigen::Index offset = 0;
  for (const Eigen::MatrixXf& g : grads) {
    for (Eigen::Index j = 0; j < g.size(); ++j, ++offset) {
      const double step_expected = -1e-2 * g(j) / (std::abs(g(j)) + 1e-8);
      EXPECT_NEAR(after(offset) - before(offset), step_expected, 1e-6) << "weight " << offset;
    }
  }
  EXPECT_EQ(offset, after.size());
}

// A non-finite target gives a non-finite loss: nothing is updated.
TEST(TrainingStepTest, NonFiniteLossLeavesTheWeights) {
  PreparedData<float> data = Trajectory(3, 2, 2, 0, 40);
  data.trajectories[0].Y(1, 10) = std::numeric_limits<float>::quiet_NaN();
  const std::vector<data::WindowIndex> windows = Windows(data, 40);
  auto net = nn::CreateModel<float>(Config("mlp"));
  optim::Adam<float> adam(optim::AdamOptions{});
  Register(*net, &adam);
  Eigen::VectorXf before, after;
  net->parameters().GetValues(&before);
  TrainingStep step(net.get(), &adam);
  const TrainingStepResult r = step.Run(data, windows, 4, 8, 0);  // targets 6..13
  EXPECT_FALSE(r.finite);
  EXPECT_TRUE(std::isnan(r.mse));
  net->parameters().GetValues(&after);
  EXPECT_EQ(before, after);
  EXPECT_EQ(adam.step_count(), 0);
}

// training.input_noise: the batch's noise is drawn from its seed alone. The same seed gives
// bitwise the same step, another seed another one, and both differ from the noiseless step;
// σ = 0 is the noiseless step exactly.
TEST(TrainingStepTest, InputNoiseIsDrawnFromTheBatchSeedAlone) {
  const PreparedData<float> data = Trajectory(3, 2, 2, 0, 40);
  const std::vector<data::WindowIndex> windows = Windows(data, 40);
  auto step_with = [&](double sigma, std::uint64_t seed) {
    auto net = nn::CreateModel<float>(Config("mlp"));
    optim::Adam<float> adam(optim::AdamOptions{});
    Register(*net, &adam);
    TrainingStepOptions options;
    options.input_noise = sigma;
    TrainingStep step(net.get(), &adam, options);
    const TrainingStepResult r = step.Run(data, windows, 5, 8, seed);
    Eigen::VectorXf w;
    net->parameters().GetValues(&w);
    return std::make_pair(r.mse, w);
  };
  const auto plain = step_with(0.0, 3);
  EXPECT_EQ(step_with(0.0, 4), plain);  // no noise: the seed only feeds dropout (none here)
  const auto noisy = step_with(0.5, 3);
  EXPECT_EQ(step_with(0.5, 3), noisy);
  EXPECT_NE(noisy.first, plain.first);
  EXPECT_NE(step_with(0.5, 4).first, noisy.first);
}

// With a stability weight the loss adds λ·Σ max(ν + ε, 0) over the BRNN's two GRUs.
TEST(TrainingStepTest, StabilityPenaltyIsAddedToTheLoss) {
  const PreparedData<float> data = Trajectory(3, 2, 2, 2, 40);
  const std::vector<data::WindowIndex> windows = Windows(data, 40);
  auto net = nn::CreateModel<float>(Config("brnn"));
  optim::Adam<float> adam(optim::AdamOptions{});
  Register(*net, &adam);
  double penalty = 0.0;
  for (const auto& s : net->Stability()) penalty += std::max(s.nu_iss + 1.5, 0.0);
  ASSERT_GT(penalty, 0.0);
  TrainingStepOptions options;
  options.stability_weight = 0.25;
  options.stability_margin = 1.5;
  TrainingStep step(net.get(), &adam, options);
  const TrainingStepResult r = step.Run(data, windows, 0, 8, 0);
  EXPECT_TRUE(r.finite);
  EXPECT_NEAR(r.loss - r.mse, 0.25 * penalty, 1e-4 * (1.0 + penalty));
}

// The epoch's short last batch and the next epoch's first full one alternate: once both shapes
// were seen, a step allocates nothing (the batch buffers only grow; before, the gathered x and
// y were reallocated at every change of batch size).
TEST(TrainingStepTest, StepsAllocateNothingOnceTheLargestBatchWasSeen) {
  const PreparedData<float> data = Trajectory(3, 2, 2, 0, 60);
  const std::vector<data::WindowIndex> windows = Windows(data, 60);
  auto net = nn::CreateModel<float>(Config("mlp"));
  optim::Adam<float> adam(optim::AdamOptions{});
  Register(*net, &adam);
  TrainingStep step(net.get(), &adam);
  step.Run(data, windows, 0, 8, 0);
  step.Run(data, windows, 8, 3, 1);
  const long before = test_support::AllocationCount();
  for (std::uint64_t i = 0; i < 4; ++i) {
    EXPECT_TRUE(step.Run(data, windows, 0, 8, 2 * i).finite);
    EXPECT_TRUE(step.Run(data, windows, 8, 3, 2 * i + 1).finite);
  }
  EXPECT_EQ(test_support::AllocationCount() - before, 0);
}

// Series batches are padded to their longest series, so T changes from batch to batch: after
// the longest batch, steps on shorter ones allocate nothing.
TEST(TrainingStepTest, SeriesStepsAllocateNothingOnceTheLongestBatchWasSeen) {
  const PreparedData<float> data = Trajectory(3, 2, 0, 0, 60);
  const std::vector<SeriesIndex> series = {{0, 0, 12}, {0, 12, 7}, {0, 19, 5}, {0, 24, 3}};
  nn::ModelConfig mc = Config("lstm");
  mc.past = 0;
  mc.future = 0;
  mc.series = true;
  auto net = nn::CreateModel<float>(mc);
  optim::Adam<float> adam(optim::AdamOptions{});
  Register(*net, &adam);
  TrainingStep step(net.get(), &adam);
  EXPECT_EQ(step.RunSeries(data, series, 0, 2, 0).samples, 19);  // T = 12
  EXPECT_EQ(step.RunSeries(data, series, 2, 2, 1).samples, 8);   // T = 5
  const long before = test_support::AllocationCount();
  for (std::uint64_t i = 0; i < 3; ++i) {
    EXPECT_TRUE(step.RunSeries(data, series, 2, 2, 2 * i).finite);
    EXPECT_TRUE(step.RunSeries(data, series, 0, 2, 2 * i + 1).finite);
    EXPECT_TRUE(step.RunSeries(data, series, 1, 2, 2 * i + 1).finite);  // T = 7
  }
  EXPECT_EQ(test_support::AllocationCount() - before, 0);
}

}  // namespace
}  // namespace dynid::train
