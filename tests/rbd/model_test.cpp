#include "dynid/rbd/model.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include "dynid/core/error.h"
#include "rbd_test_util.h"

namespace dynid::rbd {
namespace {

using testing::BaxterLeftArm;

TEST(ModelTest, ParametersRoundTripAndCast) {
  const Model& model = BaxterLeftArm();
  const Eigen::VectorXd pi = model.InertialParameters();
  ASSERT_EQ(pi.size(), 70);
  EXPECT_EQ(pi[0], model.body(0).inertia.m);
  EXPECT_EQ(pi.segment<3>(1), model.body(0).inertia.h);
  EXPECT_EQ(pi[5], model.body(0).inertia.I(0, 1));  // I_xy
  EXPECT_EQ(pi[7], model.body(0).inertia.I(0, 2));  // I_xz
  const Model copy = model.WithInertialParameters(2.0 * pi);
  EXPECT_EQ(copy.InertialParameters(), 2.0 * pi);
  EXPECT_EQ(model.InertialParameters(), pi);  // the original is unchanged
  using Jet = ceres::Jet<double, 3>;
  const ModelTpl<Jet> jet = model.cast<Jet>();
  EXPECT_EQ(jet.nq(), 7);
  EXPECT_EQ(jet.JointNames(), model.JointNames());
  EXPECT_EQ(jet.body(3).limits.upper, model.body(3).limits.upper);
  EXPECT_EQ(jet.InertialParameters()[12].a, pi[12]);
  EXPECT_EQ(jet.gravity().z().a, -9.81);
  EXPECT_EQ(model.JointIndex("left_e1"), 3);
  EXPECT_EQ(model.JointIndex("left_e9"), -1);
  EXPECT_EQ(model.WithGravity(Eigen::Vector3d::Zero()).gravity(), Eigen::Vector3d::Zero());
  EXPECT_EQ(model.LowerLimits()[1], -2.147);
  EXPECT_EQ(model.UpperLimits()[1], 1.047);
  EXPECT_STREQ(JointTypeToString(JointType::kContinuous), "continuous");
}

TEST(ModelTest, BadInputsAreNamed) {
  try {
    BaxterLeftArm().WithInertialParameters(Eigen::VectorXd::Zero(69));
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "inertial parameter vector has 69 entries, the model needs 70 (10 per joint)");
  }
  std::vector<Body> bodies(1);
  bodies[0].joint_name = std::string("j");
  bodies[0].axis = Eigen::Vector3d(0, 0, 2);
  try {
    Model(bodies, Eigen::Vector3d::Zero(), PoseTpl<double>(), "a", "b", "m.urdf");
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "m.urdf: joint 'j' has an axis that is not of unit length");
  }
  try {
    Model({}, Eigen::Vector3d::Zero(), PoseTpl<double>(), "a", "b", "m.urdf");
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "m.urdf: the chain from 'a' to 'b' has no moving joint");
  }
  try {
    CheckJointVectorSize("qd", 6, 7);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "qd has 6 entries, the model has 7 joints");
  }
}

}  // namespace
}  // namespace dynid::rbd
