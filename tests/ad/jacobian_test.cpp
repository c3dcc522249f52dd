// Per-sample MLP Jacobian (Hagan & Menhaj): equals central differences of the network
// outputs and rows computed by the tape one backward pass at a time; documented parameter
// order; the algorithms.md section 3 network's initial error; spec errors by message.
#include "dynid/ad/jacobian.h"

#include <cmath>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/central_difference.h"
#include "dynid/ad/ops.h"
#include "dynid/core/error.h"
#include "test_seed.h"

namespace dynid::ad {
namespace {

using testing_util::RandomMatrix;

FeedForwardSpec<double> RandomSpec(std::mt19937_64& rng) {
  FeedForwardSpec<double> spec;
  const int sizes[] = {3, 5, 4, 2};
  const Activation acts[] = {Activation::kTanh, Activation::kSigmoid, Activation::kLinear};
  for (int m = 0; m < 3; ++m) {
    spec.layers.push_back(
        {RandomMatrix(rng, sizes[m + 1], sizes[m]), RandomMatrix(rng, sizes[m + 1], 1), acts[m]});
  }
  return spec;
}

TEST(JacobianTest, EqualsCentralDifferences) {
  std::mt19937_64 rng(testing_util::TestSeed());
  for (Activation hidden : {Activation::kTanh, Activation::kRelu, Activation::kLeakyRelu}) {
    FeedForwardSpec<double> spec = RandomSpec(rng);
    spec.layers[0].activation = hidden;
    spec.layers[0].leaky_slope = 0.07;
    const Eigen::MatrixXd X = RandomMatrix(rng, 3, 7);
    Eigen::MatrixXd Y, J;
    PerSampleJacobian(spec, X, &Y, &J);
    ASSERT_EQ(J.rows(), 7 * 2);
    ASSERT_EQ(J.cols(), spec.num_parameters());
    EXPECT_LT((Y - FeedForward(spec, X)).cwiseAbs().maxCoeff(), 1e-15);
    const Eigen::VectorXd w = PackParameters(spec);
    FeedForwardSpec<double> probe = spec;
    double worst = 0;
    for (Eigen::Index p = 0; p < w.size(); ++p) {
      const Eigen::MatrixXd difference = test_support::CentralDifference(
          [&](const Eigen::VectorXd& at) -> Eigen::MatrixXd {
            UnpackParameters(at, &probe);
            return FeedForward(probe, X);
          },
          w, p, 1e-6);
      // Rows q * n_out + h: the column-major flattening of the n_out x N outputs.
      const Eigen::VectorXd numeric = difference.reshaped();
      worst = std::max(worst, (J.col(p) - numeric).cwiseAbs().maxCoeff());
    }
    EXPECT_LT(worst, 1e-8) << ActivationToString(hidden);
  }
}

TEST(JacobianTest, RowsEqualTapeBackward) {
  std::mt19937_64 rng(testing_util::TestSeed() + 1);
  FeedForwardSpec<double> spec = RandomSpec(rng);
  spec.layers[1].activation = Activation::kLeakyRelu;
  spec.layers[1].leaky_slope = 0.2;
  const Eigen::MatrixXd X = RandomMatrix(rng, 3, 4);
  Eigen::MatrixXd Y, J;
  PerSampleJacobian(spec, X, &Y, &J);
  for (int q = 0; q < 4; ++q) {
    for (int h = 0; h < 2; ++h) {
      Tape<double> t;
      std::vector<Var<double>> params;
      Var<double> a = t.Constant(X.col(q));
      for (const auto& l : spec.layers) {
        params.push_back(t.Variable(l.W));
        params.push_back(t.Variable(l.b));
        const Var<double> n = Add(MatMul(params[params.size() - 2], a), params.back());
        a = l.activation == Activation::kTanh        ? Tanh(n)
            : l.activation == Activation::kSigmoid   ? Sigmoid(n)
            : l.activation == Activation::kRelu      ? Relu(n)
            : l.activation == Activation::kLeakyRelu ? LeakyRelu(n, l.leaky_slope)
                                                     : n;
      }
      t.Backward(SliceRows(a, h, 1));
      Eigen::VectorXd row(spec.num_parameters());
      Eigen::Index off = 0;
      for (const Var<double>& p : params) {
        row.segment(off, p.size()) = Eigen::MatrixXd(t.grad(p)).reshaped();
        off += p.size();
      }
      EXPECT_LT((J.row(q * 2 + h).transpose() - row).cwiseAbs().maxCoeff(), 1e-14);
    }
  }
}

TEST(JacobianTest, ParameterOrderIsW1ColumnMajorThenB1) {
  FeedForwardSpec<double> spec;
  Eigen::MatrixXd W1(2, 2), b1(2, 1), W2(1, 2), b2(1, 1);
  W1 << 1, 2, 3, 4;
  b1 << 5, 6;
  W2 << 7, 8;
  b2 << 9;
  spec.layers = {{W1, b1, Activation::kLinear}, {W2, b2, Activation::kLinear}};
  Eigen::VectorXd expected(9);
  expected << 1, 3, 2, 4, 5, 6, 7, 8, 9;
  EXPECT_EQ(PackParameters(spec), expected);
  // Linear network y = W2 (W1 x + b1) + b2: dy/dW1(1, 0) = W2(1) x(0) = 8 * x0; column 1.
  Eigen::MatrixXd X(2, 1), Y, J;
  X << 0.5, -2;
  PerSampleJacobian(spec, X, &Y, &J);
  EXPECT_DOUBLE_EQ(J(0, 1), 8 * 0.5);
  EXPECT_DOUBLE_EQ(J(0, 5), 8.0);                   // dy/db1(1) = W2(1)
  EXPECT_DOUBLE_EQ(J(0, 8), 1.0);                   // dy/db2
  EXPECT_DOUBLE_EQ(J(0, 6), 1 * 0.5 + 2 * -2 + 5);  // dy/dW2(0) = hidden 0
}

TEST(JacobianTest, TrainlmTestVectorInitialError) {
  // algorithms.md section 3: 1-2-1 MLP, tanh hidden, linear output, t = sin(2x); MSE at
  // epoch 0 = 2.984908471812090e-01 (reference computed with scipy 1.10 per that page).
  FeedForwardSpec<double> spec;
  Eigen::MatrixXd W1(2, 1), b1(2, 1), W2(1, 2), b2(1, 1);
  W1 << .5, -.3;
  b1 << .1, .2;
  W2 << .4, -.6;
  b2 << .05;
  spec.layers = {{W1, b1, Activation::kTanh}, {W2, b2, Activation::kLinear}};
  Eigen::MatrixXd x(1, 5);
  x << -1, -.5, 0, .5, 1;
  Eigen::MatrixXd Y, J;
  PerSampleJacobian(spec, x, &Y, &J);
  const Eigen::ArrayXXd e = (2 * x.array()).sin() - Y.array();
  EXPECT_NEAR(e.square().mean(), 2.984908471812090e-01, 1e-15);
  EXPECT_EQ(J.rows(), 5);
  EXPECT_EQ(J.cols(), 7);
}

TEST(JacobianTest, FloatInstantiation) {
  std::mt19937_64 rng(testing_util::TestSeed() + 2);
  const FeedForwardSpec<double> spec = RandomSpec(rng);
  FeedForwardSpec<float> spec_f;
  for (const auto& l : spec.layers)
    spec_f.layers.push_back({l.W.cast<float>(), l.b.cast<float>(), l.activation});
  const Eigen::MatrixXd X = RandomMatrix(rng, 3, 5);
  Eigen::MatrixXd Y, J;
  Eigen::MatrixXf Yf, Jf;
  PerSampleJacobian(spec, X, &Y, &J);
  PerSampleJacobian<float>(spec_f, X.cast<float>(), &Yf, &Jf);
  EXPECT_LT((Jf.cast<double>() - J).cwiseAbs().maxCoeff(), 1e-5);
}

TEST(JacobianTest, BadSpecsAreRejected) {
  FeedForwardSpec<double> spec;
  Eigen::MatrixXd Y, J;
  EXPECT_THAT([&] { PerSampleJacobian<double>(spec, Eigen::MatrixXd::Zero(1, 1), &Y, &J); },
              ::testing::ThrowsMessage<Error>("ad: feed-forward spec has no layers"));
  spec.layers = {{Eigen::MatrixXd::Zero(3, 2), Eigen::MatrixXd::Zero(2, 1), Activation::kTanh}};
  EXPECT_THAT([&] { PerSampleJacobian<double>(spec, Eigen::MatrixXd::Zero(2, 1), &Y, &J); },
              ::testing::ThrowsMessage<Error>("ad: layer 1: b must be 3x1, got 2x1"));
  spec.layers[0].b = Eigen::MatrixXd::Zero(3, 1);
  spec.layers.push_back(
      {Eigen::MatrixXd::Zero(1, 4), Eigen::MatrixXd::Zero(1, 1), Activation::kLinear});
  EXPECT_THAT(
      [&] { PerSampleJacobian<double>(spec, Eigen::MatrixXd::Zero(2, 1), &Y, &J); },
      ::testing::ThrowsMessage<Error>("ad: layer 2: W has 4 columns but layer 1 has 3 outputs"));
  spec.layers[1].W = Eigen::MatrixXd::Zero(1, 3);
  EXPECT_THAT([&] { PerSampleJacobian<double>(spec, Eigen::MatrixXd::Zero(5, 1), &Y, &J); },
              ::testing::ThrowsMessage<Error>(
                  "ad: feed-forward inputs have 5 rows but the network takes 2"));
  Activation a;
  EXPECT_TRUE(StringToActivation("relu", &a));
  EXPECT_EQ(a, Activation::kRelu);
  EXPECT_TRUE(StringToActivation("leaky_relu", &a));
  EXPECT_EQ(a, Activation::kLeakyRelu);
  EXPECT_FALSE(StringToActivation("softmax", &a));
}

}  // namespace
}  // namespace dynid::ad
