#include "dynid/nn/parameters.h"

#include <gtest/gtest.h>

#include "dynid/core/error.h"

namespace dynid::nn {
namespace {

TEST(ParameterStoreTest, FlattenOrderIsAddOrderColumnMajor) {
  ParameterStore<double> s;
  Eigen::MatrixXd a(2, 2);
  a << 1, 2, 3, 4;
  s.Add("a", a);
  s.Add("b", Eigen::MatrixXd::Constant(1, 1, 5.0));
  EXPECT_EQ(s.NumScalars(), 5);
  VectorX<double> v;
  s.GetValues(&v);
  EXPECT_EQ(v, (Eigen::VectorXd(5) << 1, 3, 2, 4, 5).finished());
  v(4) = -1;
  v(1) = 9;
  s.SetValues(v);
  EXPECT_EQ(s.Get("a").value()(1, 0), 9.0);
  EXPECT_EQ(s.Get("b").value()(0, 0), -1.0);
  s.at(0).mutable_grad().setConstant(2.0);
  VectorX<double> g;
  s.GetGradients(&g);
  EXPECT_EQ(g.head(4), Eigen::Vector4d::Constant(2.0));
  s.ZeroGrad();
  EXPECT_EQ(s.Get("a").grad().squaredNorm(), 0.0);
}

TEST(ParameterStoreTest, ErrorsNameTheParameter) {
  ParameterStore<float> s;
  s.Add("w", Eigen::MatrixXf::Zero(2, 2));
  try {
    s.Add("w", Eigen::MatrixXf::Zero(1, 1));
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "parameter 'w' defined twice");
  }
  try {
    s.Get("v");
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "no parameter named 'v'");
  }
  try {
    s.SetValues(Eigen::VectorXf::Zero(3));
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "parameter vector has 3 entries, the model has 4");
  }
}

}  // namespace
}  // namespace dynid::nn
