// Every op: forward values against plain Eigen, gradients against central differences
// (ad::CheckGradients, double, error below 1e-6) on random shapes; shape errors by message.
#include "dynid/ad/ops.h"

#include <random>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "dynid/ad/gradient_check.h"
#include "dynid/core/error.h"
#include "seeded_test.h"

namespace dynid::ad {
namespace {

using testing_util::Inputs;
using testing_util::V;
using testing_util::WeightedSum;

constexpr double kTolerance = 1e-6;

class OpsTest : public testing_util::SeededTest {
 protected:
  // Checks an op with inputs of the given shapes; `make` applies the op.
  template <typename F>
  void Check(const std::vector<std::pair<int, int>>& shapes, F make, double lo = -1.0,
             double hi = 1.0) {
    std::vector<Eigen::MatrixXd> inputs;
    for (auto [r, c] : shapes) inputs.push_back(RandomMatrix(r, c, lo, hi));
    // Probe the output shape once to build the weights.
    Tape<double> probe;
    Inputs pv;
    for (const auto& x : inputs) pv.push_back(probe.Constant(x));
    const V py = make(pv);
    const Eigen::MatrixXd weights = RandomMatrix(py.rows(), py.cols());
    const GradientCheckSummary s = CheckGradients(
        [&](Tape<double>& tape, const Inputs& in) { return WeightedSum(tape, make(in), weights); },
        inputs);
    EXPECT_TRUE(s.passed) << s.BriefReport();
    EXPECT_LT(s.max_error, kTolerance) << s.BriefReport();
    EXPECT_GT(s.num_entries, 0);
  }

  int Dim() { return RandomInt(1, 6); }
};

TEST_F(OpsTest, MatMulGradients) {
  const int m = Dim(), k = Dim(), n = Dim();
  Check({{m, k}, {k, n}}, [](const Inputs& x) { return MatMul(x[0], x[1]); });
  Check({{k, m}, {k, n}}, [](const Inputs& x) { return MatMulTN(x[0], x[1]); });
  Check({{m, k}, {n, k}}, [](const Inputs& x) { return MatMulNT(x[0], x[1]); });
}

TEST_F(OpsTest, MatMulValues) {
  Tape<double> t;
  const Eigen::MatrixXd a = RandomMatrix(3, 4), b = RandomMatrix(4, 2), c = RandomMatrix(3, 2),
                        d = RandomMatrix(5, 4);
  EXPECT_TRUE(MatMul(t.Constant(a), t.Constant(b)).value().isApprox(a * b, 1e-14));
  EXPECT_TRUE(MatMulTN(t.Constant(a), t.Constant(c)).value().isApprox(a.transpose() * c, 1e-14));
  EXPECT_TRUE(MatMulNT(t.Constant(a), t.Constant(d)).value().isApprox(a * d.transpose(), 1e-14));
}

TEST_F(OpsTest, AddSubGradientsWithBroadcasting) {
  const int m = Dim(), n = Dim();
  for (auto shape : {std::pair{m, n}, std::pair{1, n}, std::pair{m, 1}}) {
    Check({{m, n}, shape}, [](const Inputs& x) { return Add(x[0], x[1]); });
    Check({{m, n}, shape}, [](const Inputs& x) { return Sub(x[0], x[1]); });
  }
}

TEST_F(OpsTest, BroadcastValues) {
  Tape<double> t;
  const Eigen::MatrixXd a = RandomMatrix(3, 4), row = RandomMatrix(1, 4), col = RandomMatrix(3, 1);
  const Eigen::MatrixXd by_row = a.rowwise() + row.row(0);
  const Eigen::MatrixXd by_col = a.colwise() - col.col(0);
  EXPECT_TRUE(Add(t.Constant(a), t.Constant(row)).value().isApprox(by_row, 1e-15));
  EXPECT_TRUE(Sub(t.Constant(a), t.Constant(col)).value().isApprox(by_col, 1e-15));
}

TEST_F(OpsTest, MulAndScaleGradients) {
  const int m = Dim(), n = Dim();
  Check({{m, n}, {m, n}}, [](const Inputs& x) { return Mul(x[0], x[1]); });
  Check({{m, n}}, [](const Inputs& x) { return Scale(x[0], -2.5); });
}

TEST_F(OpsTest, ElementwiseGradients) {
  const int m = Dim(), n = Dim();
  Check(
      {{m, n}}, [](const Inputs& x) { return Sigmoid(x[0]); }, -3, 3);
  Check(
      {{m, n}}, [](const Inputs& x) { return Tanh(x[0]); }, -3, 3);
  Check({{m, n}}, [](const Inputs& x) { return Relu(x[0]); });
  Check({{m, n}}, [](const Inputs& x) { return LeakyRelu(x[0], 0.1); });
  Check({{m, n}}, [](const Inputs& x) { return Exp(x[0]); });
  Check(
      {{m, n}}, [](const Inputs& x) { return Log(x[0]); }, 0.2, 3.0);
  Check({{m, n}}, [](const Inputs& x) { return Square(x[0]); });
  Check({{m, n}}, [](const Inputs& x) { return Abs(x[0]); });
}

TEST_F(OpsTest, ElementwiseValues) {
  Tape<double> t;
  const Eigen::MatrixXd a = RandomMatrix(4, 3, -3, 3);
  const V x = t.Constant(a);
  const Eigen::ArrayXXd ax = a.array();
  EXPECT_TRUE(Sigmoid(x).value().array().isApprox(1.0 / (1.0 + (-ax).exp()), 1e-14));
  EXPECT_TRUE(Tanh(x).value().array().isApprox(ax.tanh(), 1e-14));
  EXPECT_TRUE(Relu(x).value().array().isApprox(ax.max(0.0), 1e-15));
  EXPECT_TRUE(LeakyRelu(x, 0.2).value().array().isApprox((ax > 0).select(ax, 0.2 * ax), 1e-15));
  EXPECT_TRUE(Exp(x).value().array().isApprox(ax.exp(), 1e-15));
  EXPECT_TRUE(Log(Exp(x)).value().array().isApprox(ax, 1e-14));
  EXPECT_TRUE(Square(x).value().array().isApprox(ax.square(), 1e-15));
  EXPECT_TRUE(Abs(x).value().array().isApprox(ax.abs(), 1e-15));
}

TEST_F(OpsTest, ConcatAndSliceGradients) {
  const int m1 = Dim(), m2 = Dim(), n = Dim();
  Check({{m1, n}, {m2, n}}, [](const Inputs& x) { return ConcatRows(x[0], x[1]); });
  Check({{n, m1}, {n, m2}}, [](const Inputs& x) { return ConcatCols(x[0], x[1]); });
  const int rows = m1 + 2, cols = m2 + 2;
  Check({{rows, cols}}, [](const Inputs& x) { return SliceRows(x[0], 1, x[0].rows() - 2); });
  Check({{rows, cols}}, [](const Inputs& x) { return SliceCols(x[0], 2, x[0].cols() - 2); });
}

TEST_F(OpsTest, ConcatSliceValues) {
  Tape<double> t;
  const Eigen::MatrixXd a = RandomMatrix(2, 3), b = RandomMatrix(4, 3);
  Eigen::MatrixXd ab(6, 3);
  ab << a, b;
  const V cat = ConcatRows(t.Constant(a), t.Constant(b));
  EXPECT_EQ(cat.value(), ab);
  EXPECT_EQ(SliceRows(cat, 2, 4).value(), b);
  EXPECT_EQ(SliceCols(cat, 1, 2).value(), ab.middleCols(1, 2));
  const V cc = ConcatCols(t.Constant(a.transpose()), t.Constant(b.transpose()));
  EXPECT_EQ(cc.value(), ab.transpose());
}

TEST_F(OpsTest, ReductionGradients) {
  const int m = Dim(), n = Dim();
  Check({{m, n}}, [](const Inputs& x) { return Sum(x[0]); });
  Check({{m, n}}, [](const Inputs& x) { return RowSum(x[0]); });
  Check({{m, n}}, [](const Inputs& x) { return ColSum(x[0]); });
  Check({{m, n}}, [](const Inputs& x) { return Mean(x[0]); });
  Check({{m, n}}, [](const Inputs& x) { return RowMean(x[0]); });
  Check({{m, n}}, [](const Inputs& x) { return ColMean(x[0]); });
}

TEST_F(OpsTest, ReductionValues) {
  Tape<double> t;
  const Eigen::MatrixXd a = RandomMatrix(3, 5);
  const V x = t.Constant(a);
  EXPECT_NEAR(Sum(x).value()(0, 0), a.sum(), 1e-14);
  EXPECT_NEAR(Mean(x).value()(0, 0), a.mean(), 1e-14);
  EXPECT_TRUE(RowSum(x).value().isApprox(a.rowwise().sum(), 1e-14));
  EXPECT_TRUE(ColMean(x).value().isApprox(a.colwise().mean(), 1e-14));
  EXPECT_EQ(RowMean(x).rows(), 3);
  EXPECT_EQ(ColSum(x).cols(), 5);
}

TEST_F(OpsTest, MseLossGradientsAndValue) {
  const int m = Dim(), n = Dim();
  Check({{m, n}, {m, n}}, [](const Inputs& x) { return MseLoss(x[0], x[1]); });
  Tape<double> t;
  const Eigen::MatrixXd p = RandomMatrix(3, 2), y = RandomMatrix(3, 2);
  EXPECT_NEAR(MseLoss(t.Constant(p), t.Constant(y)).value()(0, 0), (p - y).array().square().mean(),
              1e-15);
}

TEST_F(OpsTest, MaskedMseLossGradientsAndValue) {
  const int m = Dim(), n = Dim() + 2;
  Eigen::MatrixXd mask = Eigen::MatrixXd::Ones(1, n);
  mask(0, n - 1) = 0.0;  // padding: one column left out
  Check({{m, n}, {m, n}},
        [&](const Inputs& x) { return MaskedMseLoss(x[0], x[1], x[0].tape()->Constant(mask)); });
  // The value is the MseLoss of the kept columns, and the left-out column gets no gradient
  // whatever its entries.
  Tape<double> t;
  Eigen::MatrixXd p = RandomMatrix(m, n), y = RandomMatrix(m, n);
  p(0, n - 1) = 1e6;
  const V pv = t.Variable(p);
  const V loss = MaskedMseLoss(pv, t.Constant(y), t.Constant(mask));
  EXPECT_NEAR(loss.value()(0, 0), (p.leftCols(n - 1) - y.leftCols(n - 1)).array().square().mean(),
              1e-12);
  t.Backward(loss);
  EXPECT_TRUE(Eigen::MatrixXd(t.grad(pv)).col(n - 1).isZero(0.0));
  EXPECT_THROW(MaskedMseLoss(pv, t.Constant(y), t.Constant(Eigen::MatrixXd::Zero(1, n))), Error);
  EXPECT_THROW(MaskedMseLoss(pv, t.Constant(y), t.Constant(Eigen::MatrixXd::Ones(1, n + 1))),
               Error);
}

TEST_F(OpsTest, InfNormIsMaxAbsoluteRowSum) {
  // The section 1 test vector's update gate [W_z U_z b_z] (algorithms.md): rows
  // |.1|+|.2|+|-.1|+|-1| = 1.4 and |-.2|+|.05|+|.1|+|-.5| = 0.85, so the norm is 1.4 and
  // the max-absolute-ENTRY norm (1.0) would be wrong.
  Eigen::MatrixXd wub(2, 4);
  wub << .1, .2, -.1, -1, -.2, .05, .1, -.5;
  Tape<double> t;
  const V a = t.Variable(wub);
  const V norm = InfNorm(a);
  EXPECT_NEAR(norm.value()(0, 0), 1.4, 1e-15);
  t.Backward(norm);
  Eigen::MatrixXd expected = Eigen::MatrixXd::Zero(2, 4);
  expected.row(0) << 1, 1, -1, -1;
  EXPECT_EQ(Eigen::MatrixXd(t.grad(a)), expected);
  const int m = Dim() + 1, n = Dim();
  Check({{m, n}}, [](const Inputs& x) { return InfNorm(x[0]); });
}

TEST_F(OpsTest, DropoutIsSeededAndInvertible) {
  const int m = 20, n = 30;
  Tape<double> t;
  const Eigen::MatrixXd a = RandomMatrix(m, n, 0.5, 1.5);  // no zeros in a
  const V x = t.Variable(a);
  const V y1 = Dropout(x, 0.25, 7);
  const V y2 = Dropout(x, 0.25, 7);
  const V y3 = Dropout(x, 0.25, 8);
  EXPECT_EQ(y1.value(), y2.value());
  EXPECT_NE(y1.value(), y3.value());
  const Eigen::ArrayXXd ratio = y1.value().array() / a.array();
  int kept = 0;
  for (Eigen::Index i = 0; i < ratio.size(); ++i) {
    const double r = ratio.data()[i];
    EXPECT_TRUE(r == 0.0 || std::abs(r - 1.0 / 0.75) < 1e-15) << r;
    kept += r != 0.0;
  }
  // 600 Bernoulli(0.75) draws: mean 450, sd 10.6; 5 sd either side.
  EXPECT_GT(kept, 397);
  EXPECT_LT(kept, 503);
  // Identity in inference.
  EXPECT_EQ(Dropout(x, 0.25, 7, /*training=*/false).value(), a);
  // Gradient is the mask.
  t.Backward(Sum(y1));
  EXPECT_EQ(Eigen::MatrixXd(t.grad(x)), Eigen::MatrixXd((ratio != 0).cast<double>() / 0.75));
  Check({{3, 4}}, [](const Inputs& in) { return Dropout(in[0], 0.5, 42); });
}

TEST_F(OpsTest, ShapeErrorsNameTheOpAndShapes) {
  Tape<double> t;
  const V a = t.Constant(Eigen::MatrixXd::Zero(2, 3));
  const V b = t.Constant(Eigen::MatrixXd::Zero(2, 3));
  EXPECT_THAT([&] { MatMul(a, b); },
              ::testing::ThrowsMessage<Error>("ad: MatMul: incompatible shapes 2x3 and 2x3"));
  const V c = t.Constant(Eigen::MatrixXd::Zero(3, 2));
  EXPECT_THAT([&] { Add(a, c); },
              ::testing::ThrowsMessage<Error>("ad: Add: incompatible shapes 2x3 and 3x2"));
  EXPECT_THAT([&] { SliceRows(a, 1, 2); },
              ::testing::ThrowsMessage<Error>("ad: SliceRows: rows [1, 3) outside a 2x3 matrix"));
  EXPECT_THAT([&] { Dropout(a, 1.0, 1); },
              ::testing::ThrowsMessage<Error>("ad: Dropout: rate must be in [0, 1), got 1.000000"));
  Tape<double> other;
  const V d = other.Constant(Eigen::MatrixXd::Zero(3, 2));
  EXPECT_THAT([&] { MatMul(a, d); },
              ::testing::ThrowsMessage<Error>("ad: MatMul: inputs on different tapes"));
}

TEST_F(OpsTest, FloatInstantiationMatchesDouble) {
  Tape<float> tf;
  Tape<double> td;
  const Eigen::MatrixXd a = RandomMatrix(4, 3), b = RandomMatrix(3, 2);
  const Var<float> yf =
      Sum(Tanh(MatMul(tf.Variable(a.cast<float>()), tf.Constant(b.cast<float>()))));
  const V yd = Sum(Tanh(MatMul(td.Variable(a), td.Constant(b))));
  EXPECT_NEAR(yf.value()(0, 0), yd.value()(0, 0), 1e-5);
}

}  // namespace
}  // namespace dynid::ad
