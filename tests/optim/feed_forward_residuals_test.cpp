// FeedForwardResiduals: residual and Jacobian conventions (e = t − y, row q·n_out + h,
// J = ∂e/∂w) against central differences, the algorithms.md section 3 trainlm test vector
// reproduced through it, and shape errors by message.
#include "dynid/optim/feed_forward_residuals.h"

#include <gtest/gtest.h>

#include <cmath>

#include "dynid/core/error.h"
#include "dynid/optim/levenberg_marquardt.h"

namespace dynid::optim {
namespace {

TEST(FeedForwardResidualsTest, ResidualsAndJacobianConventions) {
  ad::FeedForwardSpec<double> spec;
  spec.layers.push_back({Eigen::MatrixXd::Random(4, 3), Eigen::MatrixXd::Random(4, 1),
                         ad::Activation::kLeakyRelu, 0.1});
  spec.layers.push_back(
      {Eigen::MatrixXd::Random(2, 4), Eigen::MatrixXd::Random(2, 1), ad::Activation::kLinear});
  const Eigen::MatrixXd X = Eigen::MatrixXd::Random(3, 6), T = Eigen::MatrixXd::Random(2, 6);
  const FeedForwardResiduals f(spec, X, T);
  ASSERT_EQ(f.NumResiduals(), 12);
  ASSERT_EQ(f.NumParameters(), 4 * 3 + 4 + 2 * 4 + 2);
  const Eigen::VectorXd w = ad::PackParameters(spec);
  Eigen::VectorXd e(12), ep(12), em(12);
  Eigen::MatrixXd J(12, f.NumParameters());
  ASSERT_TRUE(f.Evaluate(w, &e, &J));
  const Eigen::MatrixXd Y = ad::FeedForward(spec, X);
  for (int q = 0; q < 6; ++q) {
    for (int h = 0; h < 2; ++h) EXPECT_DOUBLE_EQ(e(q * 2 + h), T(h, q) - Y(h, q));
  }
  for (int j = 0; j < f.NumParameters(); ++j) {
    const double step = 1e-6;
    Eigen::VectorXd wp = w, wm = w;
    wp(j) += step;
    wm(j) -= step;
    ASSERT_TRUE(f.Evaluate(wp, &ep, nullptr));
    ASSERT_TRUE(f.Evaluate(wm, &em, nullptr));
    EXPECT_LT(((ep - em) / (2 * step) - J.col(j)).cwiseAbs().maxCoeff(), 1e-8) << "weight " << j;
  }
}

// The 1-2-1 tanh network of algorithms.md section 3 (x = −1, −0.5, 0, 0.5, 1, t = sin 2x,
// W1 = [0.5; −0.3], b1 = [0.1; 0.2], W2 = [0.4 −0.6], b2 = 0.05): trainlm's MSE after epochs
// 0..3 (reference values computed with scipy 1.10 / numpy 1.24, as in
// levenberg_marquardt_test.cpp).
TEST(FeedForwardResidualsTest, TrainlmTestVector) {
  ad::FeedForwardSpec<double> spec;
  Eigen::MatrixXd W1(2, 1), b1(2, 1), W2(1, 2), b2(1, 1);
  W1 << 0.5, -0.3;
  b1 << 0.1, 0.2;
  W2 << 0.4, -0.6;
  b2 << 0.05;
  spec.layers.push_back({W1, b1, ad::Activation::kTanh});
  spec.layers.push_back({W2, b2, ad::Activation::kLinear});
  Eigen::MatrixXd X(1, 5), T(1, 5);
  X << -1.0, -0.5, 0.0, 0.5, 1.0;
  T = (2.0 * X.array()).sin().matrix();
  const FeedForwardResiduals f(spec, X, T);
  Eigen::VectorXd w = ad::PackParameters(spec);
  LevenbergMarquardtOptions options;
  options.epochs = 3;
  LevenbergMarquardtSummary summary;
  Solve(options, {&f, nullptr}, &w, &summary);
  ASSERT_EQ(summary.history.size(), 4u) << summary.FullReport();
  const double mse[] = {2.984908471812090e-01, 2.029868946423319e-02, 3.450346065269789e-03,
                        1.614575334560843e-05};
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(summary.history[k].performance, mse[k], 1e-10 * mse[k]) << "epoch " << k;
  }
}

TEST(FeedForwardResidualsTest, ShapeErrors) {
  ad::FeedForwardSpec<double> spec;
  spec.layers.push_back(
      {Eigen::MatrixXd::Zero(2, 3), Eigen::MatrixXd::Zero(2, 1), ad::Activation::kTanh});
  const Eigen::MatrixXd X = Eigen::MatrixXd::Zero(4, 5), T = Eigen::MatrixXd::Zero(2, 5);
  try {
    FeedForwardResiduals f(spec, X, T);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "feed-forward residuals: inputs 4x5 and targets 2x5 do not fit a network of 3 "
                 "inputs and 2 outputs");
  }
}

}  // namespace
}  // namespace dynid::optim
