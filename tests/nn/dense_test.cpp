#include "dynid/nn/dense.h"

#include <gtest/gtest.h>

#include "dynid/ad/gradient_check.h"
#include "dynid/ad/ops.h"

namespace dynid::nn {
namespace {

// Gradient of sum(Dense(x)²) with respect to x, W and b, for every activation.
TEST(DenseTest, GradientsMatchFiniteDifferences) {
  for (Activation act : {Activation::kLinear, Activation::kTanh, Activation::kSigmoid,
                         Activation::kRelu, Activation::kLeakyRelu}) {
    Rng rng(11);
    ParameterStore<double> store;
    Dense<double> layer(store, "d", 4, 3, act, 0.1, rng);
    store.Get("d/b").mutable_value() << 0.1, -0.2, 0.3;
    Eigen::MatrixXd x = Eigen::MatrixXd::Random(4, 5);
    auto f = [&](ad::Tape<double>& /*tape*/, const std::vector<ad::Var<double>>& in) {
      ad::Var<double> z = ad::Add(ad::MatMul(in[1], in[0]), in[2]);
      ad::Var<double> y = Activate(z, act, 0.1);
      return ad::Sum(ad::Square(y));
    };
    ad::GradientCheckSummary s =
        ad::CheckGradients(f, {x, store.Get("d/W").value(), store.Get("d/b").value()});
    EXPECT_TRUE(s.passed) << ActivationToString(act) << ": " << s.BriefReport();

    // The layer's own forward gives the same value as the composition above.
    ad::Tape<double> tape;
    ad::Var<double> y = layer.Forward(tape, tape.Constant(x));
    Eigen::MatrixXd expected = store.Get("d/W").value() * x;
    expected.colwise() += store.Get("d/b").value().col(0);
    if (act == Activation::kTanh) expected = expected.array().tanh();
    if (act == Activation::kRelu) expected = expected.cwiseMax(0.0);
    if (act == Activation::kLinear || act == Activation::kTanh || act == Activation::kRelu) {
      EXPECT_LT((y.value() - expected).cwiseAbs().maxCoeff(), 1e-14);
    }
  }
}

// Gradients reach the layer's parameters through tape.Param.
TEST(DenseTest, ParameterGradientsAccumulate) {
  Rng rng(2);
  ParameterStore<double> store;
  Dense<double> layer(store, "d", 2, 1, Activation::kLinear, 0.0, rng);
  ad::Tape<double> tape;
  Eigen::MatrixXd x(2, 1);
  x << 3, -4;
  ad::Var<double> loss = ad::Sum(layer.Forward(tape, tape.Constant(x)));
  tape.Backward(loss);
  EXPECT_EQ(store.Get("d/W").grad(), x.transpose());
  EXPECT_EQ(store.Get("d/b").grad()(0, 0), 1.0);
}

}  // namespace
}  // namespace dynid::nn
