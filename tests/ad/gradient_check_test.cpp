// The gradient checker itself: it passes correct gradients, catches a wrong one, reports
// the worst entry, and rejects bad options and non-scalar functions with exact messages.
#include "dynid/ad/gradient_check.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "ad/tape_internal.h"
#include "dynid/ad/ops.h"
#include "dynid/core/error.h"

namespace dynid::ad {
namespace {

using V = Var<double>;
using internal::Node;
using internal::OpTape;

// A deliberately wrong op: forward x^2, backward claims 3x (instead of 2x) for entry 1.
void WrongSquareBackward(OpTape<double>& t, const Node<double>& n) {
  auto dx = Eigen::Map<Eigen::MatrixXd>(t.input_grad(n, 0), n.rows, n.cols);
  const auto x = t.operand(n, 0).map();
  auto g = Eigen::Map<const Eigen::MatrixXd>(n.grad, n.rows, n.cols);
  dx.array() += 2.0 * g.array() * x.array();
  dx(1, 0) += g(1, 0) * x(1, 0);
}

V WrongSquare(const V& a) {
  OpTape<double> t(*a.tape());
  V out = t.NewValue(a.rows(), a.cols());
  out.mutable_value() = a.value().array().square().matrix();
  if (t.ShouldRecord({a})) t.Record("WrongSquare", &WrongSquareBackward, &out, {a});
  return out;
}

TEST(GradientCheckTest, PassesCorrectGradient) {
  Eigen::MatrixXd x(3, 1);
  x << 0.5, -1.0, 2.0;
  const GradientCheckSummary s = CheckGradients(
      [](Tape<double>&, const std::vector<V>& in) { return Sum(Square(in[0])); }, {x});
  EXPECT_TRUE(s.passed) << s.BriefReport();
  EXPECT_EQ(s.num_entries, 3);
  EXPECT_LT(s.max_error, 1e-9);
}

TEST(GradientCheckTest, FindsTheWrongEntry) {
  Eigen::MatrixXd x(3, 1);
  x << 0.5, -1.0, 2.0;
  const GradientCheckSummary s = CheckGradients(
      [](Tape<double>&, const std::vector<V>& in) { return Sum(WrongSquare(in[0])); }, {x});
  EXPECT_FALSE(s.passed);
  EXPECT_EQ(s.worst_input, 0);
  EXPECT_EQ(s.worst_row, 1);
  EXPECT_EQ(s.worst_col, 0);
  // d/dx x^2 at -1 is -2; the wrong backward says -3: error 1/3.
  EXPECT_NEAR(s.worst_analytic, -3.0, 1e-12);
  EXPECT_NEAR(s.worst_numeric, -2.0, 1e-8);
  EXPECT_NEAR(s.max_error, 1.0 / 3.0, 1e-8);
  EXPECT_THAT(s.BriefReport(),
              ::testing::StartsWith("FAILED: max error 0.333 over 3 entries at input 0 (1, 0)"));
}

TEST(GradientCheckTest, RejectsBadOptionsAndShapes) {
  GradientCheckOptions options;
  options.relative_step = 0.0;
  std::string error;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "relative_step must be positive");
  const Eigen::MatrixXd x = Eigen::MatrixXd::Ones(2, 2);
  EXPECT_THAT(
      [&] {
        CheckGradients([](Tape<double>&, const std::vector<V>& in) { return in[0]; }, {x}, options);
      },
      ::testing::ThrowsMessage<Error>(
          "CheckGradients: invalid options: relative_step must be positive"));
  EXPECT_THAT(
      [&] { CheckGradients([](Tape<double>&, const std::vector<V>& in) { return in[0]; }, {x}); },
      ::testing::ThrowsMessage<Error>(
          "CheckGradients: the function must return a 1x1 value, got 2x2"));
}

}  // namespace
}  // namespace dynid::ad
