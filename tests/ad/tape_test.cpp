// The tape: dependency-counted backward (each node once, gradients summed over consumers),
// parameters accumulating across steps, very long chains without recursion, shared
// subexpressions in linear time, inference mode recording nothing, arena reuse.
#include "dynid/ad/tape.h"

#include <chrono>
#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "dynid/ad/ops.h"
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

TEST(ArenaTest, AlignedStableAndReplayable) {
  Arena<float> arena(256);
  float* a = arena.Allocate(3);
  float* b = arena.Allocate(300);  // larger than a block: its own block
  float* c = arena.Allocate(10);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(a) % 64, 0u);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(b) % 64, 0u);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(c) % 64, 0u);
  const std::size_t blocks = arena.num_blocks();
  arena.Reset();
  EXPECT_EQ(arena.Allocate(3), a);
  EXPECT_EQ(arena.Allocate(300), b);
  EXPECT_EQ(arena.Allocate(10), c);
  EXPECT_EQ(arena.num_blocks(), blocks);
}

}  // namespace
}  // namespace dynid::ad
