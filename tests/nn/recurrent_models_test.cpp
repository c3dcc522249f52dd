#include "dynid/nn/recurrent_models.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/counting_allocator.h"
#include "dynid/core/error.h"
#include "model_gradient.h"
#include "test_config.h"

namespace dynid::nn {
namespace {

using testing_util::Config;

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
      Workspace workspace(*m);
      m->parameters().ZeroGrad();
      const ad::Var<float> out = m->Forward(tape, tape.Constant(x), B, {false, 0, &workspace});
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
    Workspace workspace(*model);
    auto train_step = [&] {
      tape.Reset();
      model->parameters().ZeroGrad();
      const ad::Var<float> out =
          model->Forward(tape, tape.ConstantView(x.data(), rows, cols), B, {true, 3, &workspace});
      tape.Backward(ad::MseLoss(out, tape.ConstantView(y.data(), c.num_outputs, B)));
    };
    auto infer = [&] {
      ad::NoGradGuard no_grad;
      tape.Reset();
      const int r1 = model->layout() == InputLayout::kFlat ? rows : c.num_inputs;
      const int c1 = model->layout() == InputLayout::kFlat ? 1 : c.steps();
      return model->Forward(tape, tape.ConstantView(x.data(), r1, c1), 1, {false, 0, &workspace})
          .value()(0, 0);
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

// data.sequence = "series": an lstm over whole series (past = future = 0), output per step.
ModelConfig SeriesConfig() {
  ModelConfig c = Config("lstm");
  c.past = c.future = 0;
  c.series = true;
  return c;
}

// Series b of a padded batch of B: its first `length` columns of block layout t·B + b.
Eigen::MatrixXd Column(const Eigen::MatrixXd& m, int B, int b, int length) {
  Eigen::MatrixXd out(m.rows(), length);
  for (int k = 0; k < length; ++k) out.col(k) = m.col(k * B + b);
  return out;
}

// Two series of 6 and 3 steps in one batch, the shorter right-padded with junk: the outputs
// at the real steps are those of each series run alone (the padding comes after the real
// steps of a causal LSTM, so it cannot reach them).
TEST(LstmSeriesTest, PaddedBatchEqualsEachSeriesAlone) {
  LstmStack<double> model(SeriesConfig());
  const int B = 2, T = 6, short_length = 3;
  Eigen::MatrixXd x = Eigen::MatrixXd::Random(3, T * B);
  for (int k = short_length; k < T; ++k) x.col(k * B + 1).setConstant(1e3);  // padding
  ad::Tape<double> tape;
  const Eigen::MatrixXd y = model.Forward(tape, tape.Constant(x), B, {}).value();
  ASSERT_EQ(y.rows(), 2);
  ASSERT_EQ(y.cols(), T * B);
  const int lengths[] = {T, short_length};
  for (int b = 0; b < B; ++b) {
    const Eigen::MatrixXd alone_x = Column(x, B, b, lengths[b]);
    ad::Tape<double> t1;
    const Eigen::MatrixXd alone = model.Forward(t1, t1.Constant(alone_x), 1, {}).value();
    EXPECT_LT((Column(y, B, b, lengths[b]) - alone).cwiseAbs().maxCoeff(), 1e-14) << b;
  }
  // A series of one step is the window model with past = future = 0 (same weights).
  ModelConfig window = Config("lstm");
  window.past = window.future = 0;
  LstmStack<double> w(window);
  ad::Tape<double> t2;
  const Eigen::MatrixXd first_step = x.leftCols(B);
  EXPECT_LT(
      (w.Forward(t2, t2.Constant(first_step), B, {}).value() - y.leftCols(B)).cwiseAbs().maxCoeff(),
      1e-14);
  ad::Tape<double> t3;
  EXPECT_THROW(model.Forward(t3, t3.Constant(Eigen::MatrixXd::Zero(3, 7)), 2, {}), Error);
}

// The masked loss of a padded batch is the sample-weighted mean of each series' own MSE, and
// so is its parameter gradient: padding adds no gradient. And the gradient matches central
// differences.
TEST(LstmSeriesTest, MaskedLossGradientIgnoresPadding) {
  LstmStack<double> model(SeriesConfig());
  const int B = 2, T = 5, short_length = 2;
  Eigen::MatrixXd x = Eigen::MatrixXd::Random(3, T * B);
  Eigen::MatrixXd y = Eigen::MatrixXd::Random(2, T * B);
  Eigen::MatrixXd mask = Eigen::MatrixXd::Ones(1, T * B);
  for (int k = short_length; k < T; ++k) {
    x.col(k * B + 1).setConstant(5.0);
    y.col(k * B + 1).setConstant(1e3);
    mask(0, k * B + 1) = 0.0;
  }
  auto loss_of = [&](ad::Tape<double>& tape, const Eigen::MatrixXd& xs, const Eigen::MatrixXd& ys,
                     const Eigen::MatrixXd& ms, int batch) {
    return ad::MaskedMseLoss(model.Forward(tape, tape.Constant(xs), batch, {}), tape.Constant(ys),
                             tape.Constant(ms));
  };
  auto gradient = [&](const Eigen::MatrixXd& xs, const Eigen::MatrixXd& ys,
                      const Eigen::MatrixXd& ms, int batch, double* value) {
    ad::Tape<double> tape;
    model.parameters().ZeroGrad();
    const ad::Var<double> l = loss_of(tape, xs, ys, ms, batch);
    *value = l.value()(0, 0);
    tape.Backward(l);
    VectorX<double> g;
    model.parameters().GetGradients(&g);
    return g;
  };
  double batched = 0, first = 0, second = 0;
  const VectorX<double> g = gradient(x, y, mask, B, &batched);
  const int lengths[] = {T, short_length};
  const VectorX<double> g0 =
      gradient(Column(x, B, 0, T), Column(y, B, 0, T), Eigen::MatrixXd::Ones(1, T), 1, &first);
  const VectorX<double> g1 = gradient(Column(x, B, 1, short_length), Column(y, B, 1, short_length),
                                      Eigen::MatrixXd::Ones(1, short_length), 1, &second);
  const double n = lengths[0] + lengths[1];
  EXPECT_NEAR(batched, (lengths[0] * first + lengths[1] * second) / n, 1e-13);
  EXPECT_LT((g - (lengths[0] * g0 + lengths[1] * g1) / n).cwiseAbs().maxCoeff(), 1e-12);

  VectorX<double> w;
  model.parameters().GetValues(&w);
  double worst = 0;
  for (Eigen::Index i = 0; i < w.size(); ++i) {
    const double h = 1e-6 * std::max(1.0, std::abs(w(i)));
    auto at = [&](double delta) {
      VectorX<double> v = w;
      v(i) += delta;
      model.parameters().SetValues(v);
      ad::Tape<double> tape;
      ad::NoGradGuard guard;
      return loss_of(tape, x, y, mask, B).value()(0, 0);
    };
    const double numeric = (at(h) - at(-h)) / (2 * h);
    worst = std::max(worst, std::abs(numeric - g(i)) / std::max(1.0, std::abs(g(i))));
  }
  model.parameters().SetValues(w);
  EXPECT_LT(worst, 1e-7);
}

}  // namespace
}  // namespace dynid::nn
