#include "dynid/rbd/regressor.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "dynid/core/error.h"
#include "rbd_test_util.h"

namespace dynid::rbd {
namespace {

using testing::BaxterLeftArm;
using testing::RandomStates;

// A chain with every joint type and skewed axes, COMs off the axes and full inertias: the
// regressor must not rely on Baxter's z axes.
Model MixedChain() {
  std::vector<Body> bodies(4);
  const JointType types[4] = {JointType::kRevolute, JointType::kPrismatic, JointType::kContinuous,
                              JointType::kRevolute};
  for (int i = 0; i < 4; ++i) {
    Body& b = bodies[i];
    b.joint_name = std::string("j").append(std::to_string(i));
    b.type = types[i];
    b.axis = Eigen::Vector3d(0.3 * i - 0.2, 1.0, 0.5 - 0.1 * i).normalized();
    b.placement.R = RotationFromRpy(0.3 * i, -0.2 + 0.1 * i, 0.7 - 0.25 * i);
    b.placement.p = Eigen::Vector3d(0.1 + 0.05 * i, -0.04 * i, 0.2);
    Eigen::Matrix3d I_c;
    I_c << 0.03 + 0.01 * i, 0.002, -0.001, 0.002, 0.04, 0.003 * i, -0.001, 0.003 * i, 0.05;
    b.inertia = SpatialInertiaTpl<double>::FromCom(
        1.0 + 0.5 * i, Eigen::Vector3d(0.05 * i, 0.1, -0.03 + 0.02 * i), I_c);
  }
  return Model(bodies, Eigen::Vector3d(0.5, -1.0, -9.7), PoseTpl<double>(), "base", "tip", "mixed");
}

void ExpectRegressorTimesParametersEqualsRnea(const Model& model, std::uint64_t seed) {
  Data data(model);
  RandomStates random(seed);
  const Eigen::VectorXd pi = model.InertialParameters();
  for (int k = 0; k < 25; ++k) {
    const Eigen::VectorXd q = random.Position(model), qd = random.Uniform(model.nq(), 2.0),
                          qdd = random.Uniform(model.nq(), 3.0);
    const Eigen::VectorXd tau = Rnea(model, data, q, qd, qdd);
    const Eigen::VectorXd y_pi = InertialRegressor(model, data, q, qd, qdd) * pi;
    EXPECT_LT((y_pi - tau).cwiseAbs().maxCoeff(), 1e-12 * (1 + tau.cwiseAbs().maxCoeff()));
  }
}

TEST(RegressorTest, RegressorTimesParametersEqualsRneaOnBaxter) {
  ExpectRegressorTimesParametersEqualsRnea(BaxterLeftArm(), 43);
}

TEST(RegressorTest, RegressorTimesParametersEqualsRneaOnAMixedChain) {
  ExpectRegressorTimesParametersEqualsRnea(MixedChain(), 47);
}

TEST(RegressorTest, BodyRegressorMatchesSpatialInertia) {
  RandomStates random(53);
  const Eigen::VectorXd pi = random.Uniform(10, 1.0);
  const auto I = SpatialInertiaTpl<double>::FromParameters(pi);
  const Vector6T<double> v = random.Uniform(6, 2.0), a = random.Uniform(6, 2.0);
  const Vector6T<double> f = I * a + CrossForce<double>(v, I * v);
  EXPECT_LT((BodyRegressor<double>(v, a) * pi - f).norm(), 1e-14);
}

TEST(RegressorTest, JetRegressorAgreesWithDouble) {
  using Jet = ceres::Jet<double, 2>;
  const Model& model = BaxterLeftArm();
  const ModelTpl<Jet> jet_model = model.cast<Jet>();
  Data data(model);
  DataTpl<Jet> jet_data(jet_model);
  RandomStates random(59);
  const Eigen::VectorXd q = random.Position(model), qd = random.Uniform(7, 1.0),
                        qdd = random.Uniform(7, 1.0);
  const Eigen::MatrixXd Y = InertialRegressor(model, data, q, qd, qdd);
  const MatrixXT<Jet> Yj =
      InertialRegressor<Jet>(jet_model, jet_data, q.cast<Jet>(), qd.cast<Jet>(), qdd.cast<Jet>());
  for (int i = 0; i < Y.rows(); ++i) {
    for (int j = 0; j < Y.cols(); ++j)
      EXPECT_NEAR(Yj(i, j).a, Y(i, j), 1e-13 * (1 + std::abs(Y(i, j))));
  }
}

TEST(RegressorTest, FrictionAndSpringColumns) {
  const Model& model = BaxterLeftArm();
  RegressorOptions options;
  options.coulomb = options.viscous = options.offset = options.stribeck = true;
  options.stribeck_velocity = 0.2;
  options.stribeck_exponent = 1.5;
  options.spring_joints = {"left_s1"};
  const RegressorLayout layout(model, options);
  EXPECT_EQ(layout.num_parameters(), 70 + 28 + 1);
  EXPECT_EQ(layout.names()[0], "left_s0.m");
  EXPECT_EQ(layout.names()[9], "left_s0.I_zz");
  EXPECT_EQ(layout.names()[13], "left_s1.mc_z");
  EXPECT_EQ(layout.names()[70], "left_s0.fc");
  EXPECT_EQ(layout.names()[73], "left_s0.fs");
  EXPECT_EQ(layout.names()[74], "left_s1.fc");
  EXPECT_EQ(layout.names()[98], "left_s1.k");
  EXPECT_EQ(layout.Find("left_e1.offset"), 70 + 3 * 4 + 2);
  EXPECT_EQ(layout.Find("left_e1.k"), -1);
  Data data(model);
  Eigen::MatrixXd Y(7, layout.num_parameters());
  Eigen::VectorXd q = Eigen::VectorXd::Constant(7, 0.3), qd(7), qdd = Eigen::VectorXd::Zero(7);
  qd << 0.1, -0.4, 0.0, 1.0, -1.0, 0.05, 2.0;
  Regressor(model, data, layout, q, qd, qdd, Y);
  EXPECT_EQ(Y.leftCols(70), InertialRegressor(model, data, q, qd, qdd));
  // Joint 1 (left_s1): q̇ = −0.4.
  const double e = std::exp(-std::pow(0.4 / 0.2, 1.5));
  EXPECT_EQ(Y(1, 74), -1.0);
  EXPECT_EQ(Y(1, 75), -0.4);
  EXPECT_EQ(Y(1, 76), 1.0);
  EXPECT_DOUBLE_EQ(Y(1, 77), -e);
  EXPECT_EQ(Y(1, 98), 0.3);
  EXPECT_EQ(Y(0, 98), 0.0);
  EXPECT_EQ(Y(0, 74), 0.0);  // friction of joint 1 acts on joint 1 only
  // sgn(0) = 0 at joint 2.
  EXPECT_EQ(Y(2, 78), 0.0);
  EXPECT_EQ(Y(2, 81), 0.0);
  // τ = Y π with friction coefficients added.
  Eigen::VectorXd pi = DefaultParameters(model, layout);
  pi[layout.Find("left_s1.fc")] = 2.0;
  pi[layout.Find("left_s1.k")] = -5.0;
  const Eigen::VectorXd tau = Rnea(model, data, q, qd, qdd);
  EXPECT_NEAR((Y * pi)[1], tau[1] - 2.0 - 5.0 * 0.3, 1e-12);
  EXPECT_NEAR((Y * pi)[0], tau[0], 1e-12);
}

TEST(RegressorTest, RegressorWritesIntoAStackedBlock) {
  const Model& model = BaxterLeftArm();
  const RegressorLayout layout(model);
  Data data(model);
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(21, 70);
  const Eigen::VectorXd q = Eigen::VectorXd::Constant(7, 0.2), z = Eigen::VectorXd::Zero(7);
  Regressor(model, data, layout, q, z, z, W.middleRows(7, 7));
  EXPECT_EQ(W.topRows(7).norm(), 0.0);
  EXPECT_EQ(Eigen::MatrixXd(W.middleRows(7, 7)), InertialRegressor(model, data, q, z, z));
}

TEST(RegressorTest, BadInputsAreNamed) {
  const Model& model = BaxterLeftArm();
  RegressorOptions options;
  options.spring_joints = {"left_s9"};
  try {
    RegressorLayout layout(model, options);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "RegressorOptions: spring joint 'left_s9' is not in the model");
  }
  options.spring_joints.clear();
  options.stribeck = true;
  options.stribeck_velocity = 0.0;
  try {
    RegressorLayout layout(model, options);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "RegressorOptions: stribeck_velocity and stribeck_exponent must be positive");
  }
  const RegressorLayout layout(model);
  Data data(model);
  Eigen::MatrixXd Y(7, 69);
  const Eigen::VectorXd z = Eigen::VectorXd::Zero(7);
  try {
    Regressor(model, data, layout, z, z, z, Y);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "regressor matrix is 7 × 69, the layout needs 7 × 70");
  }
  const Eigen::VectorXd defaults = DefaultParameters(model, layout);
  try {
    ParametersFromNames(layout, defaults, {{"left_s0.mass", 1.0}}, "p.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "p.json: unknown parameter 'left_s0.mass' (the model's are like 'left_s0.m')");
  }
  try {
    ParametersFromNames(layout, defaults, {{"left_s0.m", 1.0}, {"left_s0.m", 2.0}}, "p.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "p.json: parameter 'left_s0.m' given twice");
  }
  const Eigen::VectorXd pi =
      ParametersFromNames(layout, defaults, {{"left_w2.I_zz", 0.5}}, "p.json");
  EXPECT_EQ(pi[69], 0.5);
  EXPECT_EQ(pi.head(69), defaults.head(69));
}

}  // namespace
}  // namespace dynid::rbd
