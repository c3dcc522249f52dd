#include "dynid/rbd/base_parameters.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "dynid/core/error.h"
#include "rbd_test_util.h"

namespace dynid::rbd {
namespace {

using testing::BaxterLeftArm;
using testing::RandomStates;

// Stacks the full regressor over `count` random states of a fresh seed.
Eigen::MatrixXd Stack(const Model& model, const RegressorLayout& layout, int count,
                      std::uint64_t seed) {
  Data data(model);
  RandomStates random(seed);
  Eigen::MatrixXd W(count * model.nq(), layout.num_parameters());
  for (int k = 0; k < count; ++k) {
    const Eigen::VectorXd q = random.Position(model), qd = random.Uniform(model.nq(), 2.0),
                          qdd = random.Uniform(model.nq(), 3.0);
    Regressor(model, data, layout, q, qd, qdd, W.middleRows(k * model.nq(), model.nq()));
  }
  return W;
}

TEST(BaseParametersTest, BaseRegressorReproducesTorquesOnNewStates) {
  const Model& model = BaxterLeftArm();
  RegressorOptions options;
  options.coulomb = options.viscous = options.offset = true;
  options.spring_joints = {"left_s1"};
  const RegressorLayout layout(model, options);
  const BaseParameters base = ComputeBaseParameters(model, layout);
  std::printf("[ rbd ] Baxter left arm: %d base parameters of %d\n", base.rank,
              base.num_parameters);
  EXPECT_EQ(base.num_parameters, 70 + 21 + 1);
  EXPECT_EQ(static_cast<int>(base.independent.size()), base.rank);
  EXPECT_EQ(static_cast<int>(base.dependent.size()), base.num_parameters - base.rank);
  Eigen::VectorXd pi = DefaultParameters(model, layout);
  pi.tail(22).setLinSpaced(22, -1.0, 2.0);  // some friction and spring
  const Eigen::VectorXd pi_b = base.BaseFromFull(pi);
  const Eigen::MatrixXd W = Stack(model, layout, 30, 101);
  Eigen::MatrixXd W_b(W.rows(), base.rank);
  base.SelectColumns(W, W_b);
  const Eigen::VectorXd tau = W * pi;
  EXPECT_LT((W_b * pi_b - tau).cwiseAbs().maxCoeff(), 1e-10 * tau.cwiseAbs().maxCoeff());
  // A full vector rebuilt from the base parameters gives the same torques.
  EXPECT_LT((W * base.FullFromBase(pi_b) - tau).cwiseAbs().maxCoeff(),
            1e-10 * tau.cwiseAbs().maxCoeff());
  // The base columns are independent: W_b has full column rank.
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(W_b);
  EXPECT_EQ(qr.rank(), base.rank);
  // Friction and spring columns are all identifiable.
  for (int k = 70; k < base.num_parameters; ++k) {
    EXPECT_NE(std::find(base.independent.begin(), base.independent.end(), k),
              base.independent.end())
        << layout.names()[k];
  }
  // The 21 friction columns and the spring add 22 independent columns to the inertial ones.
  const BaseParameters inertial = ComputeBaseParameters(model, RegressorLayout(model));
  std::printf("[ rbd ] Baxter left arm: %d inertial base parameters of 70\n", inertial.rank);
  EXPECT_EQ(base.rank, inertial.rank + 22);
  // s0 turns about the vertical: only the z-inertia about its axis of body 0 survives alone.
  for (int k = 0; k < 9; ++k) {
    EXPECT_EQ(std::find(base.independent.begin(), base.independent.end(), k),
              base.independent.end())
        << layout.names()[k];
  }
}

TEST(BaseParametersTest, PlanarTwoLinkArmHasSixBaseParameters) {
  // 2R arm in a vertical plane (z axes, gravity along −y): ZZ1R, MX1R, MY1, ZZ2, MX2, MY2
  // (Khalil & Dombre 2002, Example 12.1 for gravity in the plane).
  std::vector<Body> bodies(2);
  for (int i = 0; i < 2; ++i) {
    bodies[i].joint_name = std::string("j").append(std::to_string(i + 1));
    bodies[i].axis = Eigen::Vector3d::UnitZ();
    bodies[i].inertia = SpatialInertiaTpl<double>::FromCom(1.0, Eigen::Vector3d(0.2, 0.01, 0.0),
                                                           Eigen::Matrix3d::Identity() * 0.01);
  }
  bodies[1].placement.p = Eigen::Vector3d(0.5, 0, 0);
  for (auto& b : bodies) b.limits = {-3.0, 3.0, 1.0, 1.0};
  const Model model(bodies, Eigen::Vector3d(0, -9.81, 0), PoseTpl<double>(), "b", "t", "2R");
  const BaseParameters base = ComputeBaseParameters(model, RegressorLayout(model));
  EXPECT_EQ(base.rank, 6);
  // ZZ1R = I_zz1 + 0.25 (m2 + ...): body 2's mass enters joint 1 through l1² = 0.25.
  bool found = false;
  for (const auto& name : base.names) {
    found = found || name.find("j2.m") != std::string::npos;
  }
  EXPECT_TRUE(found);
}

TEST(BaseParametersTest, OptionsAreChecked) {
  BaseParameterOptions options;
  options.num_samples = 10;
  std::string error;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "num_samples must be at least 25, got 10");
  try {
    ComputeBaseParameters(BaxterLeftArm(), RegressorLayout(BaxterLeftArm()), options);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "BaseParameterOptions: num_samples must be at least 25, got 10");
  }
  const BaseParameters base =
      ComputeBaseParameters(BaxterLeftArm(), RegressorLayout(BaxterLeftArm()));
  try {
    base.FullFromBase(Eigen::VectorXd::Zero(3));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "base parameter vector has 3 entries, expected " + std::to_string(base.rank));
  }
}

}  // namespace
}  // namespace dynid::rbd
