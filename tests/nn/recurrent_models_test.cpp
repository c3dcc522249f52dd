#include "dynid/nn/recurrent_models.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/counting_allocator.h"
#include "dynid/core/error.h"
#include "model_gradient.h"

namespace dynid::nn {
namespace {

ModelConfig Config(const std::string& kind) {
  ModelConfig c;
  c.kind = kind;
  c.num_inputs = 3;
  c.num_outputs = 2;
  c.past = 2;
  c.future = 2;
  c.units = kind == "lstm" ? std::vector<int>{4, 3} : std::vector<int>{4};
  c.hidden = kind == "lstm" ? std::vector<int>{5} : std::vector<int>{};
  c.seed = 21;
  return c;
}

Eigen::ArrayXXd Sig(const Eigen::ArrayXXd& a) { return 1.0 / (1.0 + (-a).exp()); }

// Independent GRU in plain Eigen (algorithms.md section 1), one sample column at a time.
Eigen::VectorXd GruReference(const Eigen::MatrixXd& W, const Eigen::MatrixXd& U,
                             const Eigen::VectorXd& b, const std::vector<Eigen::VectorXd>& u) {
  const Eigen::Index n = U.cols();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  for (const Eigen::VectorXd& ut : u) {
    Eigen::ArrayXd z = Sig(W.topRows(n) * ut + U.topRows(n) * x + b.head(n));
    Eigen::ArrayXd r = Sig(W.middleRows(n, n) * ut + U.middleRows(n, n) * x + b.segment(n, n));
    Eigen::ArrayXd hc =
        (W.bottomRows(n) * ut + U.bottomRows(n) * (r * x.array()).matrix() + b.tail(n))
            .array()
            .tanh();
    x = (z * x.array() + (1 - z) * hc).matrix();
  }
  return x;
}

// The BRNN output equals the reference: forward GRU over samples 0..past, backward GRU over
// samples steps−1 down to past, dense on [h_f; h_b].
TEST(BrnnTest, ForwardMatchesIndependentGru) {
  ModelConfig c = Config("brnn");
  Brnn<double> model(c);
  const int B = 3, T = c.steps();
  Eigen::MatrixXd x = Eigen::MatrixXd::Random(c.num_inputs, T * B);
  ad::Tape<double> tape;
  Eigen::MatrixXd y = model.Forward(tape, tape.Constant(x), B, {}).value();
  const auto& p = model.parameters();
  for (int s = 0; s < B; ++s) {
    std::vector<Eigen::VectorXd> past, future;
    for (int k = 0; k <= c.past; ++k) past.push_back(x.col(k * B + s));
    for (int k = T - 1; k >= c.past; --k) future.push_back(x.col(k * B + s));
    Eigen::VectorXd hf = GruReference(p.Get("gru_fwd/W").value(), p.Get("gru_fwd/U").value(),
                                      p.Get("gru_fwd/b").value(), past);
    Eigen::VectorXd hb = GruReference(p.Get("gru_bwd/W").value(), p.Get("gru_bwd/U").value(),
                                      p.Get("gru_bwd/b").value(), future);
    Eigen::VectorXd h(8);
    h << hf, hb;
    Eigen::VectorXd expected = p.Get("output/W").value() * h + p.Get("output/b").value();
    EXPECT_LT((y.col(s) - expected).cwiseAbs().maxCoeff(), 1e-13) << "sample " << s;
  }
}

// Two threads (the directions in parallel) give bitwise the same outputs and gradients as one,
// above and below the batch size where the hand-off starts.
TEST(BrnnTest, TwoThreadsEqualOneBitwise) {
  for (int B : {kMinParallelBatch - 1, 2 * kMinParallelBatch}) {
    ModelConfig c = Config("brnn");
    Brnn<float> one(c);
    c.threads = 2;
    Brnn<float> two(c);
    const Eigen::MatrixXf x = Eigen::MatrixXf::Random(c.num_inputs, c.steps() * B);
    Eigen::VectorXf y[2], g[2];
    int i = 0;
    for (Brnn<float>* m : {&one, &two}) {
      ad::Tape<float> tape;
      m->parameters().ZeroGrad();
      const ad::Var<float> out = m->Forward(tape, tape.Constant(x), B, {});
      tape.Backward(ad::Sum(ad::Square(out)));
      y[i] = Eigen::MatrixXf(out.value()).reshaped();
      m->parameters().GetGradients(&g[i]);
      ++i;
    }
    EXPECT_EQ(y[0], y[1]) << "batch " << B;
    EXPECT_EQ(g[0], g[1]) << "batch " << B;
  }
}

// After warm-up, a training step (forward, loss, backward; batch 16, two threads) and a
// single-window inference allocate no heap memory, for every model kind.
TEST(RecurrentModelsTest, SteadyStateAllocatesNothing) {
  for (const char* kind : {"brnn", "gru", "brnn_lstm", "lstm", "mlp"}) {
    ModelConfig c = Config(kind);
    c.threads = 2;
    c.hidden = {5};
    std::unique_ptr<Model<float>> model = CreateModel<float>(c);
    const int B = 16;
    const Eigen::MatrixXf x = Eigen::MatrixXf::Random(c.num_inputs * c.steps(), B);
    const Eigen::MatrixXf y = Eigen::MatrixXf::Random(c.num_outputs, B);
    const int rows =
        model->layout() == InputLayout::kFlat ? c.num_inputs * c.steps() : c.num_inputs;
    const int cols = model->layout() == InputLayout::kFlat ? B : c.steps() * B;
    ad::Tape<float> tape;
    auto train_step = [&] {
      tape.Reset();
      model->parameters().ZeroGrad();
      const ad::Var<float> out =
          model->Forward(tape, tape.ConstantView(x.data(), rows, cols), B, {true, 3});
      tape.Backward(ad::MseLoss(out, tape.ConstantView(y.data(), c.num_outputs, B)));
    };
    auto infer = [&] {
      ad::NoGradGuard no_grad;
      tape.Reset();
      const int r1 = model->layout() == InputLayout::kFlat ? rows : c.num_inputs;
      const int c1 = model->layout() == InputLayout::kFlat ? 1 : c.steps();
      return model->Forward(tape, tape.ConstantView(x.data(), r1, c1), 1, {}).value()(0, 0);
    };
    for (int i = 0; i < 3; ++i) train_step();
    for (int i = 0; i < 3; ++i) infer();
    const long before = test_support::AllocationCount();
    for (int i = 0; i < 5; ++i) train_step();
    const long after_training = test_support::AllocationCount();
    float sum = 0;
    for (int i = 0; i < 5; ++i) sum += infer();
    EXPECT_EQ(after_training - before, 0) << kind << " training step";
    EXPECT_EQ(test_support::AllocationCount() - after_training, 0) << kind << " inference";
    EXPECT_TRUE(std::isfinite(sum));
  }
}

TEST(RecurrentModelsTest, ParameterGradientsMatchFiniteDifferences) {
  for (const std::string kind : {"brnn", "brnn_lstm", "gru", "lstm"}) {
    ModelConfig c = Config(kind);
    std::unique_ptr<Model<double>> model = CreateModel<double>(c);
    const int B = 2;
    Eigen::MatrixXd x = Eigen::MatrixXd::Random(c.num_inputs, c.steps() * B);
    Eigen::MatrixXd t = Eigen::MatrixXd::Random(c.num_outputs, B);
    EXPECT_LT(WorstParameterGradientError(*model, x, t, B), 1e-7) << kind;
  }
}

// The stability penalty's gradient reaches the GRU parameters correctly.
TEST(RecurrentModelsTest, StabilityPenaltyGradient) {
  ModelConfig c = Config("brnn");
  Brnn<double> model(c);
  // Scale recurrent weights up so that the δISS residual is positive and the penalty active.
  for (const char* name : {"gru_fwd/U", "gru_bwd/U"})
    model.parameters().Get(name).mutable_value() *= 3;
  std::vector<GruStability> s = model.Stability();
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].layer, "gru_fwd");
  EXPECT_GT(s[0].nu_diss, 0.0);
  const int B = 2;
  Eigen::MatrixXd x = Eigen::MatrixXd::Random(c.num_inputs, c.steps() * B);
  Eigen::MatrixXd t = Eigen::MatrixXd::Random(c.num_outputs, B);
  EXPECT_LT(WorstParameterGradientError(model, x, t, B, 0.5), 1e-7);
}

TEST(RecurrentModelsTest, LstmForgetBiasAndShapes) {
  LstmStack<float> model(Config("lstm"));
  const auto& b = model.parameters().Get("lstm0/b").value();
  ASSERT_EQ(b.rows(), 16);
  EXPECT_EQ(b.col(0).segment(4, 4), Eigen::VectorXf::Ones(4));
  EXPECT_EQ(b.col(0).head(4), Eigen::VectorXf::Zero(4));
  ad::Tape<float> tape;
  try {
    model.Forward(tape, tape.Constant(Eigen::MatrixXf::Zero(3, 9)), 2, {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "lstm: input is 3x9, expected 3x10 (5 steps of 2 windows)");
  }
}

}  // namespace
}  // namespace dynid::nn
