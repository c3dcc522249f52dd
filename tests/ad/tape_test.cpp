// The tape: dependency-counted backward (each node once, gradients summed over consumers),
// parameters accumulating across steps, very long chains without recursion, shared
// subexpressions in linear time, inference mode recording nothing, arena reuse.
#include "dynid/ad/tape.h"

#include <chrono>
#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/counting_allocator.h"
#include "dynid/ad/ops.h"
#include "dynid/ad/recurrent.h"
#include "dynid/core/error.h"

namespace dynid::ad {
namespace {

using V = Var<double>;

TEST(TapeTest, GradientSumsOverConsumers) {
  // y = sum(x .* x + 3 x): dy/dx = 2x + 3, x used by three consumers.
  Tape<double> t;
  Eigen::MatrixXd x0(2, 2);
  x0 << 1, -2, 0.5, 4;
  const V x = t.Variable(x0);
  const V y = Sum(Add(Mul(x, x), Scale(x, 3.0)));
  t.Backward(y);
  EXPECT_EQ(Eigen::MatrixXd(t.grad(x)), Eigen::MatrixXd((2.0 * x0.array() + 3.0).matrix()));
}

TEST(TapeTest, ParametersAccumulateAcrossResets) {
  Parameter<double> w(Eigen::MatrixXd::Constant(2, 3, 0.5));
  Tape<double> t;
  const Eigen::MatrixXd u = Eigen::MatrixXd::Ones(3, 1);
  for (int step = 0; step < 2; ++step) {
    t.Reset();
    t.Backward(Sum(MatMul(t.Param(w), t.Constant(u))));
  }
  // d sum(W u)/dW = 1 u^T each step, summed over two steps.
  EXPECT_EQ(w.grad(), Eigen::MatrixXd::Constant(2, 3, 2.0));
  w.ZeroGrad();
  EXPECT_EQ(w.grad(), Eigen::MatrixXd::Zero(2, 3));
}

TEST(TapeTest, ParametersLiveInAVector) {
  std::vector<Parameter<double>> params;
  params.emplace_back(Eigen::MatrixXd::Constant(2, 2, 1.0));
  params.emplace_back(Eigen::MatrixXd::Constant(2, 1, 2.0));
  Tape<double> t;
  t.Backward(Sum(MatMul(t.Param(params[0]), t.Param(params[1]))));
  EXPECT_EQ(params[0].grad(), Eigen::MatrixXd::Constant(2, 2, 2.0));  // 1 * x^T
  EXPECT_EQ(params[1].grad(), Eigen::MatrixXd::Constant(2, 1, 2.0));  // W^T 1
}

TEST(TapeTest, SeedAndConstantsWithoutGradient) {
  Tape<double> t;
  const V c = t.Constant(Eigen::MatrixXd::Ones(2, 1));
  const V y = Scale(c, 2.0);
  EXPECT_FALSE(y.requires_grad());
  EXPECT_EQ(t.num_nodes(), 0u);
  t.Backward(Sum(y));  // nothing tracked: a no-op
  const V x = t.Variable(Eigen::MatrixXd::Ones(2, 1));
  const V z = Scale(x, 5.0);
  Eigen::MatrixXd seed(2, 1);
  seed << 1, -1;
  t.Backward(z, seed);
  EXPECT_EQ(Eigen::MatrixXd(t.grad(x)), Eigen::MatrixXd(5.0 * seed));
  EXPECT_THAT(
      [&] { t.Backward(z); },
      ::testing::ThrowsMessage<Error>("ad: Backward() without a seed needs a 1x1 output, got 2x1"));
  EXPECT_THAT([&] { t.grad(c); }, ::testing::ThrowsMessage<Error>(
                                      "ad: grad() of a Var that is not tracked (a constant)"));
}

TEST(TapeTest, UnreachableNodesGetZeroGradient) {
  Tape<double> t;
  const V x = t.Variable(Eigen::MatrixXd::Ones(1, 1));
  const V unused = Exp(x);
  const V y = Scale(x, 2.0);
  t.Backward(y);
  EXPECT_EQ(t.grad(unused)(0, 0), 0.0);
  EXPECT_EQ(t.grad(x)(0, 0), 2.0);
}

TEST(TapeTest, HundredThousandNodeChainHasNoRecursion) {
  // x_{k+1} = 0.99999 x_k + 0 (as a Scale followed by a Tanh every 10 nodes would change
  // the value; a pure scaling chain has the closed form 0.99999^n).
  constexpr int kNodes = 100000;
  auto t = std::make_unique<Tape<double>>();
  const V x = t->Variable(Eigen::MatrixXd::Constant(1, 1, 1.0));
  V y = x;
  for (int i = 0; i < kNodes; ++i) y = Scale(y, 0.99999);
  EXPECT_EQ(t->num_nodes(), static_cast<std::size_t>(kNodes) + 1);
  t->Backward(y);
  EXPECT_NEAR(t->grad(x)(0, 0), std::pow(0.99999, kNodes), 1e-12);
  t->Reset();
  EXPECT_EQ(t->num_nodes(), 0u);
  t.reset();  // teardown of a long graph
}

TEST(TapeTest, RepeatedDiamondIsLinearTime) {
  // y_{k+1} = a(y_k) + b(y_k) with a = b = identity-like ops: 50 diamonds. A recursive
  // reverse mode visiting every path would take 2^50 steps; the tape takes ~200 nodes.
  Tape<double> t;
  const V x = t.Variable(Eigen::MatrixXd::Constant(1, 1, 1.0));
  V y = x;
  for (int i = 0; i < 50; ++i) y = Add(Scale(y, 0.5), Scale(y, 0.5));
  const auto start = std::chrono::steady_clock::now();
  t.Backward(y);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(t.num_nodes(), 1u + 50u * 3u);
  EXPECT_DOUBLE_EQ(t.grad(x)(0, 0), 1.0);
  EXPECT_LT(seconds, 0.1);
}

TEST(TapeTest, InferenceModeRecordsNothing) {
  Parameter<double> w(Eigen::MatrixXd::Ones(3, 3));
  Tape<double> t;
  {
    NoGradGuard no_grad;
    EXPECT_FALSE(GradModeEnabled());
    V h = t.Constant(Eigen::MatrixXd::Ones(3, 1));
    for (int i = 0; i < 10; ++i) h = Tanh(MatMul(t.Param(w), h));
    EXPECT_FALSE(h.requires_grad());
    EXPECT_EQ(t.num_nodes(), 0u);
    EXPECT_EQ(t.stats().num_operands, 0u);
    EXPECT_EQ(t.stats().grad_arena_bytes, 0u);
  }
  EXPECT_TRUE(GradModeEnabled());
  const V y = Sum(t.Param(w));
  EXPECT_EQ(t.num_nodes(), 2u);
  EXPECT_TRUE(y.requires_grad());
}

TEST(TapeTest, ResetReusesArena) {
  Tape<double> t;
  Parameter<double> w(Eigen::MatrixXd::Ones(50, 50));
  auto step = [&] {
    t.Reset();
    V h = t.Constant(Eigen::MatrixXd::Ones(50, 8));
    for (int i = 0; i < 20; ++i) h = Tanh(MatMul(t.Param(w), h));
    t.Backward(Sum(h));
  };
  step();
  const TapeStats warm = t.stats();
  for (int i = 0; i < 5; ++i) step();
  EXPECT_EQ(t.stats().value_arena_bytes, warm.value_arena_bytes);
  EXPECT_EQ(t.stats().grad_arena_bytes, warm.grad_arena_bytes);
}

// The Baxter BRNN training step in float (batch 32, 14 inputs, 64 GRU units per direction,
// 6 steps each way, dense 128 -> 7, MSE): after warm-up, forward + backward + reading the
// parameter gradients + zeroing them allocates nothing, with and without the worker thread.
class SteadyStateTest : public ::testing::TestWithParam<bool> {};

TEST_P(SteadyStateTest, TrainingStepAllocatesNothing) {
  const int B = 32, n_in = 14, n_h = 64, T = 6, n_out = 7;
  auto random = [](int r, int c) { return Eigen::MatrixXf(Eigen::MatrixXf::Random(r, c) * 0.3f); };
  Parameter<float> Wf(random(3 * n_h, n_in)), Uf(random(3 * n_h, n_h)), bf(random(3 * n_h, 1));
  Parameter<float> Wb(random(3 * n_h, n_in)), Ub(random(3 * n_h, n_h)), bb(random(3 * n_h, 1));
  Parameter<float> Wd(random(n_out, 2 * n_h)), bd(random(n_out, 1));
  const Eigen::MatrixXf Xf = random(n_in, T * B), Xb = random(n_in, T * B);
  const Eigen::MatrixXf h0 = Eigen::MatrixXf::Zero(n_h, B), y = random(n_out, B);
  ParallelWorker worker;
  ParallelWorker* w = GetParam() ? &worker : nullptr;
  Tape<float> tape;
  float checksum = 0;
  auto step = [&] {
    tape.Reset();
    const Var<float> zero = tape.ConstantView(h0.data(), n_h, B);
    GruSequenceArgs<float> fwd{tape.ConstantView(Xf.data(), n_in, T * B),
                               zero,
                               tape.Param(Wf),
                               tape.Param(Uf),
                               tape.Param(bf),
                               T,
                               false};
    GruSequenceArgs<float> bwd{
        tape.Constant(Xb), zero, tape.Param(Wb), tape.Param(Ub), tape.Param(bb), T, true};
    const Var<float> h = GruSequencePair(fwd, bwd, w);
    const Var<float> pred = Add(MatMul(tape.Param(Wd), Tanh(h)), tape.Param(bd));
    const Var<float> loss = MseLoss(pred, tape.Constant(y));
    tape.Backward(loss);
    checksum += Wf.grad()(0, 0) + Ub.grad()(1, 2) + bd.grad()(0, 0);
    for (Parameter<float>* p : {&Wf, &Uf, &bf, &Wb, &Ub, &bb, &Wd, &bd}) p->ZeroGrad();
  };
  step();
  step();
  const long before = dynid::test_support::AllocationCount();
  for (int i = 0; i < 20; ++i) step();
  const long after = dynid::test_support::AllocationCount();
  EXPECT_EQ(after - before, 0);
  EXPECT_TRUE(std::isfinite(checksum));
  EXPECT_NE(checksum, 0.0f);
  // The allocator is live: a tape recording a bigger graph must allocate.
  const long probe = dynid::test_support::AllocationCount();
  tape.Reset();
  tape.Constant(Eigen::MatrixXf::Zero(1000, 1000));
  EXPECT_GT(dynid::test_support::AllocationCount(), probe);
}

INSTANTIATE_TEST_SUITE_P(WithAndWithoutWorker, SteadyStateTest, ::testing::Bool());

TEST(InferenceTest, AllocatesNothingAndRecordsNothing) {
  Parameter<double> w(Eigen::MatrixXd::Constant(8, 8, 0.1));
  const Eigen::MatrixXd x = Eigen::MatrixXd::Ones(8, 4);
  Tape<double> tape;
  NoGradGuard no_grad;
  auto step = [&] {
    tape.Reset();
    Var<double> h = tape.ConstantView(x.data(), 8, 4);
    for (int i = 0; i < 5; ++i) h = Sigmoid(MatMul(tape.Param(w), h));
    return Mean(h).value()(0, 0);
  };
  step();
  const long before = dynid::test_support::AllocationCount();
  double total = 0;
  for (int i = 0; i < 10; ++i) total += step();
  EXPECT_EQ(dynid::test_support::AllocationCount() - before, 0);
  EXPECT_EQ(tape.num_nodes(), 0u);
  EXPECT_GT(total, 0.0);
}

}  // namespace
}  // namespace dynid::ad
