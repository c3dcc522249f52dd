#include "dynid/rbd/data.h"

#include <gtest/gtest.h>

#include "rbd_test_util.h"

namespace dynid::rbd {
namespace {

TEST(DataTest, WorkspaceIsSizedForTheModel) {
  const Model& model = testing::BaxterLeftArm();
  const Data data(model);
  EXPECT_EQ(data.nq, 7);
  EXPECT_EQ(data.X.size(), 7u);
  EXPECT_EQ(data.A.size(), 7u);
  EXPECT_EQ(data.M.rows(), 7);
  EXPECT_EQ(data.C.cols(), 7);
  EXPECT_EQ(data.Y.rows(), 7);
  EXPECT_EQ(data.Y.cols(), 70);
  EXPECT_EQ(data.tau.size(), 7);
  // Baxter's joints all turn about their z axis: S = [0 0 1 0 0 0].
  for (const auto& s : data.S) EXPECT_EQ(s, (Vector6T<double>() << 0, 0, 1, 0, 0, 0).finished());
}

TEST(DataTest, PrismaticMotionSubspaceIsLinear) {
  std::vector<Body> bodies(1);
  bodies[0].joint_name = "slide";
  bodies[0].type = JointType::kPrismatic;
  bodies[0].axis = Eigen::Vector3d::UnitY();
  const Model model(bodies, Eigen::Vector3d::Zero(), PoseTpl<double>(), "a", "b", "test");
  const Data data(model);
  EXPECT_EQ(data.S[0], (Vector6T<double>() << 0, 0, 0, 0, 1, 0).finished());
}

}  // namespace
}  // namespace dynid::rbd
