// Fused GRU/LSTM steps and sequences against the same cells composed from primitive ops
// (values and gradients to 1e-10 in double), against central differences, float against
// double, the bidirectional pair (with and without a worker thread), and shape errors.
#include "dynid/ad/recurrent.h"

#include <random>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "dynid/ad/gradient_check.h"
#include "dynid/ad/ops.h"
#include "dynid/core/error.h"
#include "seeded_test.h"

namespace dynid::ad {
namespace {

using testing_util::Inputs;
using testing_util::V;
using testing_util::WeightedSum;

constexpr double kEquivalence = 1e-10;

// ---- reference cells from primitive ops -------------------------------------------------

V GruStepComposed(const V& u, const V& x, const V& W, const V& U, const V& b) {
  const int n = x.rows();
  auto gate = [&](int k) { return Add(MatMul(SliceRows(W, k * n, n), u), SliceRows(b, k * n, n)); };
  const V z = Sigmoid(Add(gate(0), MatMul(SliceRows(U, 0, n), x)));
  const V r = Sigmoid(Add(gate(1), MatMul(SliceRows(U, n, n), x)));
  const V hc = Tanh(Add(gate(2), MatMul(SliceRows(U, 2 * n, n), Mul(r, x))));
  // z .* x + (1 - z) .* h~
  return Add(Mul(z, x), Sub(hc, Mul(z, hc)));
}

V LstmStepComposed(const V& u, const V& state, const V& W, const V& U, const V& b) {
  const int n = state.rows() / 2;
  const V h = SliceRows(state, 0, n);
  const V c = SliceRows(state, n, n);
  auto pre = [&](int k) {
    return Add(Add(MatMul(SliceRows(W, k * n, n), u), MatMul(SliceRows(U, k * n, n), h)),
               SliceRows(b, k * n, n));
  };
  const V i = Sigmoid(pre(0)), f = Sigmoid(pre(1)), g = Tanh(pre(2)), o = Sigmoid(pre(3));
  const V c_next = Add(Mul(f, c), Mul(i, g));
  return ConcatRows(Mul(o, Tanh(c_next)), c_next);
}

template <typename Step>
V SequenceComposed(Step step, const V& X, const V& s0, const V& W, const V& U, const V& b,
                   int steps, const SequenceOptions& o) {
  const int B = s0.cols();
  std::vector<V> by_time(static_cast<std::size_t>(steps));
  V s = s0;
  for (int k = 0; k < steps; ++k) {
    const int t = o.reverse ? steps - 1 - k : k;
    s = step(SliceCols(X, t * B, B), s, W, U, b);
    by_time[static_cast<std::size_t>(t)] = s;
  }
  if (o.output == SequenceOutput::kFinal) return s;
  V all = by_time[0];
  for (int t = 1; t < steps; ++t) all = ConcatCols(all, by_time[static_cast<std::size_t>(t)]);
  return all;
}

// ---- fixture ------------------------------------------------------------------------------

struct Problem {
  int n_in, n_h, B, T, gates, state_rows;
  std::vector<Eigen::MatrixXd> inputs;  // X, s0, W, U, b
};

class RecurrentTest : public testing_util::SeededTest {
 protected:
  Problem Make(int gates, int state_per_unit, int T) {
    Problem p;
    p.n_in = RandomInt(1, 5);
    p.n_h = RandomInt(1, 5);
    p.B = RandomInt(1, 4);
    p.T = T;
    p.gates = gates;
    p.state_rows = state_per_unit * p.n_h;
    p.inputs = {RandomMatrix(p.n_in, T * p.B), RandomMatrix(p.state_rows, p.B),
                RandomMatrix(gates * p.n_h, p.n_in), RandomMatrix(gates * p.n_h, p.n_h),
                RandomMatrix(gates * p.n_h, 1)};
    return p;
  }

  // Values and gradients (of a random weighting of the output) of `fused` and `composed`
  // agree to 1e-10.
  template <typename F, typename C>
  void ExpectEquivalent(const Problem& p, F fused, C composed) {
    Tape<double> t1, t2;
    Inputs v1, v2;
    for (const auto& x : p.inputs) {
      v1.push_back(t1.Variable(x));
      v2.push_back(t2.Variable(x));
    }
    const V y1 = fused(v1);
    const V y2 = composed(v2);
    ASSERT_EQ(y1.rows(), y2.rows());
    ASSERT_EQ(y1.cols(), y2.cols());
    EXPECT_LT((y1.value() - y2.value()).cwiseAbs().maxCoeff(), kEquivalence);
    const Eigen::MatrixXd w = RandomMatrix(y1.rows(), y1.cols());
    t1.Backward(WeightedSum(t1, y1, w));
    t2.Backward(WeightedSum(t2, y2, w));
    EXPECT_LT(t1.num_nodes(), 10u);  // the fused graph is a handful of nodes
    for (std::size_t i = 0; i < v1.size(); ++i) {
      const Eigen::MatrixXd g1 = t1.grad(v1[i]), g2 = t2.grad(v2[i]);
      EXPECT_LT((g1 - g2).cwiseAbs().maxCoeff(), kEquivalence) << "input " << i;
      EXPECT_GT(g1.cwiseAbs().maxCoeff(), 1e-6) << "input " << i << " got no gradient";
    }
  }
};

TEST_F(RecurrentTest, GruStepEqualsComposition) {
  const Problem p = Make(3, 1, 1);
  ExpectEquivalent(
      p, [](const Inputs& x) { return GruStep(x[0], x[1], x[2], x[3], x[4]); },
      [](const Inputs& x) { return GruStepComposed(x[0], x[1], x[2], x[3], x[4]); });
}

TEST_F(RecurrentTest, GruSequenceEqualsComposition) {
  for (bool reverse : {false, true}) {
    for (SequenceOutput out : {SequenceOutput::kFinal, SequenceOutput::kAll}) {
      const Problem p = Make(3, 1, RandomInt(2, 7));
      SequenceOptions o;
      o.reverse = reverse;
      o.output = out;
      ExpectEquivalent(
          p, [&](const Inputs& x) { return GruSequence(x[0], x[1], x[2], x[3], x[4], p.T, o); },
          [&](const Inputs& x) {
            return SequenceComposed(GruStepComposed, x[0], x[1], x[2], x[3], x[4], p.T, o);
          });
    }
  }
}

TEST_F(RecurrentTest, LstmStepEqualsComposition) {
  const Problem p = Make(4, 2, 1);
  ExpectEquivalent(
      p, [](const Inputs& x) { return LstmStep(x[0], x[1], x[2], x[3], x[4]); },
      [](const Inputs& x) { return LstmStepComposed(x[0], x[1], x[2], x[3], x[4]); });
}

TEST_F(RecurrentTest, LstmSequenceEqualsComposition) {
  for (bool reverse : {false, true}) {
    for (SequenceOutput out : {SequenceOutput::kFinal, SequenceOutput::kAll}) {
      const Problem p = Make(4, 2, RandomInt(2, 7));
      SequenceOptions o;
      o.reverse = reverse;
      o.output = out;
      ExpectEquivalent(
          p, [&](const Inputs& x) { return LstmSequence(x[0], x[1], x[2], x[3], x[4], p.T, o); },
          [&](const Inputs& x) {
            return SequenceComposed(LstmStepComposed, x[0], x[1], x[2], x[3], x[4], p.T, o);
          });
    }
  }
}

TEST_F(RecurrentTest, FusedSequencesPassGradientCheck) {
  for (int gates : {3, 4}) {
    const Problem p = Make(gates, gates == 3 ? 1 : 2, 4);
    SequenceOptions o;
    o.output = SequenceOutput::kAll;
    const Eigen::MatrixXd w = RandomMatrix(p.state_rows, p.T * p.B);
    const GradientCheckSummary s = CheckGradients(
        [&](Tape<double>& t, const Inputs& x) {
          const V y = gates == 3 ? GruSequence(x[0], x[1], x[2], x[3], x[4], p.T, o)
                                 : LstmSequence(x[0], x[1], x[2], x[3], x[4], p.T, o);
          return WeightedSum(t, y, w);
        },
        p.inputs);
    EXPECT_TRUE(s.passed) << s.BriefReport();
  }
}

TEST_F(RecurrentTest, GruPairEqualsTwoSequences) {
  const Problem a = Make(3, 1, 6);
  Problem b = Make(3, 1, 6);
  const Problem* problems[2] = {&a, &b};
  // Same batch for both directions.
  b.inputs[0] = RandomMatrix(b.n_in, 6 * a.B);
  b.inputs[1] = RandomMatrix(b.n_h, a.B);
  ParallelWorker worker;
  for (ParallelWorker* w : {static_cast<ParallelWorker*>(nullptr), &worker}) {
    Tape<double> t1, t2;
    Inputs v1, v2;
    for (const Problem* p : problems) {
      for (const auto& x : p->inputs) {
        v1.push_back(t1.Variable(x));
        v2.push_back(t2.Variable(x));
      }
    }
    GruSequenceArgs<double> f{v1[0], v1[1], v1[2], v1[3], v1[4], 6, false};
    GruSequenceArgs<double> r{v1[5], v1[6], v1[7], v1[8], v1[9], 6, true};
    const V y1 = GruSequencePair(f, r, w);
    SequenceOptions rev;
    rev.reverse = true;
    const V y2 = ConcatRows(GruSequence(v2[0], v2[1], v2[2], v2[3], v2[4], 6),
                            GruSequence(v2[5], v2[6], v2[7], v2[8], v2[9], 6, rev));
    EXPECT_LT((y1.value() - y2.value()).cwiseAbs().maxCoeff(), 1e-14);
    const Eigen::MatrixXd wt = RandomMatrix(y1.rows(), y1.cols());
    t1.Backward(WeightedSum(t1, y1, wt));
    t2.Backward(WeightedSum(t2, y2, wt));
    for (std::size_t i = 0; i < v1.size(); ++i) {
      EXPECT_LT((Eigen::MatrixXd(t1.grad(v1[i])) - t2.grad(v2[i])).cwiseAbs().maxCoeff(), 1e-14)
          << "input " << i;
    }
  }
}

// A zero initial state takes the kernels' shortcut (no first-step recurrent products, and no
// first-step state gradient when x0 is a constant): values and the gradients of every other
// input still equal the composition, for constant and variable x0, GRU, LSTM and the pair.
TEST_F(RecurrentTest, ZeroInitialStateEqualsComposition) {
  for (int gates : {3, 4}) {
    for (bool reverse : {false, true}) {
      for (SequenceOutput out : {SequenceOutput::kFinal, SequenceOutput::kAll}) {
        for (bool x0_variable : {false, true}) {
          Problem p = Make(gates, gates == 3 ? 1 : 2, RandomInt(2, 6));
          p.inputs[1].setZero();
          SequenceOptions o;
          o.reverse = reverse;
          o.output = out;
          Tape<double> t1, t2;
          Inputs v1, v2;
          for (std::size_t i = 0; i < p.inputs.size(); ++i) {
            const bool variable = i != 1 || x0_variable;
            v1.push_back(variable ? t1.Variable(p.inputs[i]) : t1.Constant(p.inputs[i]));
            v2.push_back(variable ? t2.Variable(p.inputs[i]) : t2.Constant(p.inputs[i]));
          }
          const V y1 = gates == 3 ? GruSequence(v1[0], v1[1], v1[2], v1[3], v1[4], p.T, o)
                                  : LstmSequence(v1[0], v1[1], v1[2], v1[3], v1[4], p.T, o);
          const V y2 = SequenceComposed(gates == 3 ? GruStepComposed : LstmStepComposed, v2[0],
                                        v2[1], v2[2], v2[3], v2[4], p.T, o);
          EXPECT_LT((y1.value() - y2.value()).cwiseAbs().maxCoeff(), kEquivalence);
          const Eigen::MatrixXd w = RandomMatrix(y1.rows(), y1.cols());
          t1.Backward(WeightedSum(t1, y1, w));
          t2.Backward(WeightedSum(t2, y2, w));
          for (std::size_t i = 0; i < v1.size(); ++i) {
            if (i == 1 && !x0_variable) continue;
            const Eigen::MatrixXd g1 = t1.grad(v1[i]), g2 = t2.grad(v2[i]);
            EXPECT_LT((g1 - g2).cwiseAbs().maxCoeff(), kEquivalence)
                << "gates " << gates << " reverse " << reverse << " input " << i;
            EXPECT_GT(g1.cwiseAbs().maxCoeff(), 1e-6) << "input " << i << " got no gradient";
          }
        }
      }
    }
  }
  // The bidirectional pair with zero constant initial states, on a worker thread.
  const Problem a = Make(3, 1, 6);
  ParallelWorker worker;
  Tape<double> t1, t2;
  Inputs v1, v2;
  for (Tape<double>* t : {&t1, &t2}) {
    Inputs& v = t == &t1 ? v1 : v2;
    for (int k = 0; k < 2; ++k) {
      v.push_back(t->Variable(a.inputs[0] * (k + 1.0)));
      v.push_back(t->Constant(Eigen::MatrixXd::Zero(a.n_h, a.B)));
      for (int i = 2; i < 5; ++i) v.push_back(t->Variable(a.inputs[static_cast<std::size_t>(i)]));
    }
  }
  const V y1 =
      GruSequencePair(GruSequenceArgs<double>{v1[0], v1[1], v1[2], v1[3], v1[4], 6, false},
                      GruSequenceArgs<double>{v1[5], v1[6], v1[7], v1[8], v1[9], 6, true}, &worker);
  SequenceOptions rev;
  rev.reverse = true;
  const V y2 =
      ConcatRows(SequenceComposed(GruStepComposed, v2[0], v2[1], v2[2], v2[3], v2[4], 6, {}),
                 SequenceComposed(GruStepComposed, v2[5], v2[6], v2[7], v2[8], v2[9], 6, rev));
  EXPECT_LT((y1.value() - y2.value()).cwiseAbs().maxCoeff(), kEquivalence);
  const Eigen::MatrixXd wt = RandomMatrix(y1.rows(), y1.cols());
  t1.Backward(WeightedSum(t1, y1, wt));
  t2.Backward(WeightedSum(t2, y2, wt));
  for (std::size_t i : {0u, 2u, 3u, 4u, 5u, 7u, 8u, 9u}) {
    EXPECT_LT((Eigen::MatrixXd(t1.grad(v1[i])) - t2.grad(v2[i])).cwiseAbs().maxCoeff(),
              kEquivalence)
        << "pair input " << i;
  }
}

TEST_F(RecurrentTest, FloatMatchesDouble) {
  const Problem p = Make(3, 1, 5);
  Tape<float> tf;
  Tape<double> td;
  std::vector<Var<float>> vf;
  Inputs vd;
  for (const auto& x : p.inputs) {
    vf.push_back(tf.Variable(x.cast<float>()));
    vd.push_back(td.Variable(x));
  }
  const Var<float> yf = GruSequence(vf[0], vf[1], vf[2], vf[3], vf[4], p.T);
  const V yd = GruSequence(vd[0], vd[1], vd[2], vd[3], vd[4], p.T);
  EXPECT_LT((yf.value().cast<double>() - yd.value()).cwiseAbs().maxCoeff(), 1e-5);
  tf.Backward(Sum(yf));
  td.Backward(Sum(yd));
  EXPECT_LT((Eigen::MatrixXd(tf.grad(vf[3]).cast<double>()) - td.grad(vd[3])).cwiseAbs().maxCoeff(),
            1e-4);
}

// float kernels (AVX-512 products in release builds) against double, at the BRNN's sizes and
// at sizes that leave masked tails, for GRU and LSTM, forward values and every gradient.
TEST_F(RecurrentTest, FloatKernelsMatchDoubleAtModelSizes) {
  struct Size {
    int n_in, n_h, B, T;
  };
  for (const Size& z : {Size{14, 64, 32, 6}, Size{9, 21, 5, 4}}) {
    for (int gates : {3, 4}) {
      const int rows = gates == 3 ? z.n_h : 2 * z.n_h;
      std::vector<Eigen::MatrixXd> in = {RandomMatrix(z.n_in, z.T * z.B), RandomMatrix(rows, z.B),
                                         RandomMatrix(gates * z.n_h, z.n_in, -0.3, 0.3),
                                         RandomMatrix(gates * z.n_h, z.n_h, -0.3, 0.3),
                                         RandomMatrix(gates * z.n_h, 1)};
      Tape<float> tf;
      Tape<double> td;
      std::vector<Var<float>> vf;
      Inputs vd;
      for (const auto& x : in) {
        vf.push_back(tf.Variable(x.cast<float>()));
        vd.push_back(td.Variable(x));
      }
      const Var<float> yf = gates == 3 ? GruSequence(vf[0], vf[1], vf[2], vf[3], vf[4], z.T)
                                       : LstmSequence(vf[0], vf[1], vf[2], vf[3], vf[4], z.T);
      const V yd = gates == 3 ? GruSequence(vd[0], vd[1], vd[2], vd[3], vd[4], z.T)
                              : LstmSequence(vd[0], vd[1], vd[2], vd[3], vd[4], z.T);
      EXPECT_LT((yf.value().cast<double>() - yd.value()).cwiseAbs().maxCoeff(), 1e-5);
      tf.Backward(Sum(yf));
      td.Backward(Sum(yd));
      for (std::size_t i = 0; i < vf.size(); ++i) {
        const Eigen::MatrixXd gd = td.grad(vd[i]);
        const double err =
            (Eigen::MatrixXd(tf.grad(vf[i]).cast<double>()) - gd).cwiseAbs().maxCoeff();
        EXPECT_LT(err, 1e-4 * (1.0 + gd.cwiseAbs().maxCoeff()))
            << "gates " << gates << " n_h " << z.n_h << " input " << i;
      }
    }
  }
}

TEST_F(RecurrentTest, ShapeErrors) {
  Tape<double> t;
  const V X = t.Constant(Eigen::MatrixXd::Zero(2, 6));
  const V x0 = t.Constant(Eigen::MatrixXd::Zero(4, 3));
  const V W = t.Constant(Eigen::MatrixXd::Zero(12, 2));
  const V U = t.Constant(Eigen::MatrixXd::Zero(12, 4));
  const V b = t.Constant(Eigen::MatrixXd::Zero(12, 1));
  EXPECT_THAT([&] { GruSequence(X, x0, W, U, b, 3); },
              ::testing::ThrowsMessage<Error>(
                  "ad: GruSequence: inputs must have steps*batch = 3*3 columns, got 6"));
  const V W3 = t.Constant(Eigen::MatrixXd::Zero(12, 3));
  EXPECT_THAT([&] { GruSequence(X, x0, W3, U, b, 2); },
              ::testing::ThrowsMessage<Error>("ad: GruSequence: W must be 12x2, got 12x3"));
  const V s5 = t.Constant(Eigen::MatrixXd::Zero(5, 3));
  EXPECT_THAT([&] { LstmSequence(X, s5, W, U, b, 2); },
              ::testing::ThrowsMessage<Error>(
                  "ad: LstmSequence: initial state has 5 rows, not a multiple of 2"));
  EXPECT_THAT([&] { GruSequence(X, x0, W, U, b, 0); },
              ::testing::ThrowsMessage<Error>("ad: GruSequence: steps must be >= 1, got 0"));
}

}  // namespace
}  // namespace dynid::ad
