// nn::Activate against the closed forms f(x) (tanh, 1/(1+e^-x), max(x, 0), the leaky slope) at
// fixed points, its gradients against central differences (ad::CheckGradients), and
// ActivationFromString with its error listing the allowed names.
#include "dynid/nn/activation.h"

#include <cmath>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "dynid/ad/gradient_check.h"
#include "dynid/ad/ops.h"
#include "dynid/core/error.h"

namespace dynid::nn {
namespace {

// Points away from the kink of the ReLUs at 0, where the derivative jumps.
Eigen::MatrixXd Points() {
  Eigen::MatrixXd x(2, 3);
  x << -2.5, -0.75, -0.1, 0.2, 1.0, 3.0;
  return x;
}

double Closed(Activation a, double x, double slope) {
  switch (a) {
    case Activation::kLinear:
      return x;
    case Activation::kTanh:
      return std::tanh(x);
    case Activation::kSigmoid:
      return 1.0 / (1.0 + std::exp(-x));
    case Activation::kRelu:
      return x > 0 ? x : 0.0;
    case Activation::kLeakyRelu:
      return x > 0 ? x : slope * x;
  }
  return NAN;
}

constexpr Activation kAll[] = {Activation::kLinear, Activation::kTanh, Activation::kSigmoid,
                               Activation::kRelu, Activation::kLeakyRelu};

TEST(ActivateTest, ValuesMatchClosedForms) {
  const double slope = 0.01;
  const Eigen::MatrixXd x = Points();
  for (Activation a : kAll) {
    ad::Tape<double> tape;
    const Eigen::MatrixXd y = Activate(tape.Constant(x), a, slope).value();
    ASSERT_EQ(y.rows(), 2);
    ASSERT_EQ(y.cols(), 3);
    for (Eigen::Index i = 0; i < x.size(); ++i) {
      EXPECT_NEAR(y(i), Closed(a, x(i), slope), 1e-15) << ActivationToString(a) << " at " << x(i);
    }
  }
  // Spot values: tanh(1) = 0.7615941559557649, sigmoid(-0.75) = 1/(1+e^0.75) =
  // 0.320821300824607, leaky(-2.5) = -0.025.
  ad::Tape<double> tape;
  const ad::Var<double> v = tape.Constant(Points());
  EXPECT_NEAR(Activate(v, Activation::kTanh, 0.0).value()(1, 1), 0.7615941559557649, 1e-15);
  EXPECT_NEAR(Activate(v, Activation::kSigmoid, 0.0).value()(0, 1), 0.320821300824607, 1e-15);
  EXPECT_DOUBLE_EQ(Activate(v, Activation::kLeakyRelu, 0.01).value()(0, 0), -0.025);
}

TEST(ActivateTest, LinearIsTheInputItself) {
  ad::Tape<double> tape;
  const ad::Var<double> x = tape.Variable(Points());
  const std::size_t nodes = tape.num_nodes();
  const ad::Var<double> y = Activate(x, Activation::kLinear, 0.0);
  EXPECT_EQ(y.data(), x.data());
  EXPECT_EQ(y.node(), x.node());
  EXPECT_EQ(tape.num_nodes(), nodes);  // nothing recorded
}

TEST(ActivateTest, GradientsMatchCentralDifferences) {
  for (Activation a : kAll) {
    for (double slope : {0.01, 0.3}) {
      const ad::GradientCheckSummary s = ad::CheckGradients(
          [&](ad::Tape<double>&, const std::vector<ad::Var<double>>& in) {
            // Weights make every entry's gradient distinct.
            return ad::Sum(ad::Mul(Activate(in[0], a, slope), in[1]));
          },
          {Points(), Eigen::MatrixXd(Eigen::VectorXd::LinSpaced(6, 0.5, 3.0).reshaped(2, 3))});
      EXPECT_TRUE(s.passed) << ActivationToString(a) << " slope " << slope << ": "
                            << s.BriefReport();
      EXPECT_EQ(s.num_entries, 12);
      EXPECT_LT(s.max_error, 1e-8) << ActivationToString(a);
    }
  }
}

TEST(ActivationFromStringTest, ParsesEveryNameAndListsThemOnError) {
  for (Activation a : kAll) EXPECT_EQ(ActivationFromString(ActivationToString(a)), a);
  try {
    ActivationFromString("softplus");
    FAIL() << "expected dynid::Error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "unknown activation 'softplus' (expected linear, tanh, sigmoid, relu or "
                 "leaky_relu)");
  }
  EXPECT_THROW(ActivationFromString("Tanh"), Error);
}

}  // namespace
}  // namespace dynid::nn
