#include "dynid/nn/mlp.h"

#include <gtest/gtest.h>

#include "dynid/ad/gradient_check.h"
#include "dynid/ad/ops.h"
#include "dynid/core/error.h"

namespace dynid::nn {
namespace {

ModelConfig SmallConfig() {
  ModelConfig c;
  c.kind = ModelKind::kMlp;
  c.num_inputs = 2;
  c.num_outputs = 2;
  c.past = 1;
  c.future = 1;
  c.hidden = {4, 3};
  c.activation = Activation::kTanh;
  c.seed = 9;
  return c;
}

// d loss / d every parameter equals central differences of the model's own Forward.
TEST(MlpTest, ParameterGradientsMatchFiniteDifferences) {
  Mlp<double> mlp(SmallConfig());
  EXPECT_EQ(mlp.parameters().size(), 6);
  EXPECT_EQ(mlp.parameters().NumScalars(), 6 * 4 + 4 + 4 * 3 + 3 + 3 * 2 + 2);
  Eigen::MatrixXd x = Eigen::MatrixXd::Random(6, 5);
  Eigen::MatrixXd t = Eigen::MatrixXd::Random(2, 5);
  auto loss = [&]() {
    ad::Tape<double> tape;
    ad::NoGradGuard guard;
    return ad::MseLoss(mlp.Forward(tape, tape.Constant(x), 5, {}), tape.Constant(t)).value()(0, 0);
  };
  ad::Tape<double> tape;
  mlp.parameters().ZeroGrad();
  tape.Backward(ad::MseLoss(mlp.Forward(tape, tape.Constant(x), 5, {}), tape.Constant(t)));
  VectorX<double> w, g;
  mlp.parameters().GetValues(&w);
  mlp.parameters().GetGradients(&g);
  double worst = 0;
  for (Eigen::Index i = 0; i < w.size(); ++i) {
    const double h = 1e-6;
    VectorX<double> wp = w, wm = w;
    wp(i) += h;
    wm(i) -= h;
    mlp.parameters().SetValues(wp);
    const double fp = loss();
    mlp.parameters().SetValues(wm);
    const double fm = loss();
    const double numeric = (fp - fm) / (2 * h);
    worst = std::max(worst, std::abs(numeric - g(i)) / std::max(1.0, std::abs(g(i))));
  }
  mlp.parameters().SetValues(w);
  EXPECT_LT(worst, 1e-8);
}

TEST(MlpTest, WrongInputShapeIsNamed) {
  Mlp<float> mlp(SmallConfig());
  ad::Tape<float> tape;
  try {
    mlp.Forward(tape, tape.Constant(Eigen::MatrixXf::Zero(5, 3)), 3, {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "mlp: input is 5x3, expected 6x3");
  }
}

// Dropout only in training, and reproducible for the same seed.
TEST(MlpTest, DropoutOnlyWhenTraining) {
  ModelConfig c = SmallConfig();
  c.dropout = 0.5;
  Mlp<double> mlp(c);
  ad::Tape<double> tape;
  Eigen::MatrixXd x = Eigen::MatrixXd::Random(6, 8);
  Eigen::MatrixXd eval1 = mlp.Forward(tape, tape.Constant(x), 8, {}).value();
  Eigen::MatrixXd eval2 = mlp.Forward(tape, tape.Constant(x), 8, {}).value();
  Eigen::MatrixXd train1 = mlp.Forward(tape, tape.Constant(x), 8, {true, 5}).value();
  Eigen::MatrixXd train2 = mlp.Forward(tape, tape.Constant(x), 8, {true, 5}).value();
  EXPECT_EQ(eval1, eval2);
  EXPECT_EQ(train1, train2);
  EXPECT_GT((train1 - eval1).cwiseAbs().maxCoeff(), 1e-3);
}

}  // namespace
}  // namespace dynid::nn
