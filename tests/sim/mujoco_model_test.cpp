#include "dynid/sim/mujoco_model.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <string>

#include "common/error_message.h"
#include "dynid/core/error.h"
#include "dynid/rbd/algorithms.h"
#include "dynid/rbd/data.h"
#include "dynid/rbd/urdf.h"
#include "dynid/sim/common.h"

namespace dynid::sim {
namespace {

using ::testing::HasSubstr;

std::string MujocoTestUrdf() {
  return std::string(DYNID_SHARED_DIR) + "/robots/baxter/baxter.urdf";
}

const rbd::Model& BaxterArm() {
  static const rbd::Model model =
      rbd::LoadUrdfChain(MujocoTestUrdf(), "left_arm_mount", "left_hand");
  return model;
}

// An independent check of rbd: MuJoCo 2.2.2's recursive Newton–Euler (mj_inverse with
// qfrc_inverse = M q̈ + c(q, q̇)) on an MJCF written from dynid's Baxter chain (inertials only,
// meshes left out) against rbd::Rnea, on random states.
TEST(MujocoModelTest, RneaAgreesWithMujocoInverseDynamicsToOnePartInABillion) {
  for (const char* base : {"left_arm_mount", "base"}) {
    const rbd::Model model = rbd::LoadUrdfChain(MujocoTestUrdf(), base, "left_hand");
    rbd::Data data(model);
    MujocoSim sim(MjcfFromModel(model, MjcfOptions()));
    ASSERT_EQ(sim.model()->nv, 7);
    Random rng(11);
    double worst = 0.0;
    for (int trial = 0; trial < 200; ++trial) {
      Eigen::VectorXd q(7), qd(7), qdd(7);
      for (int j = 0; j < 7; ++j) {
        q(j) = rng.Uniform(model.LowerLimits()(j), model.UpperLimits()(j));
        qd(j) = rng.Uniform(-2, 2);
        qdd(j) = rng.Uniform(-5, 5);
      }
      const Eigen::VectorXd& tau = rbd::Rnea(model, data, q, qd, qdd);
      mjData* d = sim.data();
      for (int j = 0; j < 7; ++j) {
        d->qpos[j] = q(j);
        d->qvel[j] = qd(j);
        d->qacc[j] = qdd(j);
      }
      mj_inverse(sim.model(), d);
      const double scale = tau.cwiseAbs().maxCoeff();
      for (int j = 0; j < 7; ++j)
        worst = std::max(worst, std::abs(d->qfrc_inverse[j] - tau(j)) / scale);
    }
    std::printf("Baxter (%s): max |tau_mujoco - tau_rnea| / max |tau| = %.3g\n", base, worst);
    EXPECT_LT(worst, 1e-9) << base;
  }
}

// The per-joint options arrive in MuJoCo's compiled model as given.
TEST(MujocoModelTest, JointOptionsTimestepAndMotorsReachTheCompiledModel) {
  const rbd::Model& model = BaxterArm();
  MjcfOptions o;
  o.timestep = 2e-3;
  o.integrator = "RK4";
  o.armature = {0.5, 0.25, 0.125, 0.0625, 0.03125, 0.015625, 0.0078125};
  o.damping = {1, 2, 3, 4, 5, 6, 7};
  o.stiffness = {0, 40, 0, 0, 0, 0, 0};
  o.springref = {0, 0.25, 0, 0, 0, 0, 0};
  o.motors = true;
  o.motor_joints = {true, false, true, true, true, true, false};
  o.model_name = "arm";
  const std::string xml = MjcfFromModel(model, o);
  EXPECT_THAT(xml, ::testing::StartsWith("<mujoco model=\"arm\">\n"));
  EXPECT_THAT(xml, HasSubstr("<option timestep=\"0.002\" integrator=\"RK4\" gravity=\"0 0 -9.8"));
  EXPECT_THAT(xml, HasSubstr("<motor name=\"left_s0_motor\" joint=\"left_s0\" gear=\"1\"/>"));
  EXPECT_THAT(xml, ::testing::Not(HasSubstr("left_s1_motor")));
  const MujocoSim sim(xml);
  const mjModel* m = sim.model();
  ASSERT_EQ(m->nv, 7);
  EXPECT_EQ(m->opt.timestep, 2e-3);
  EXPECT_EQ(m->opt.integrator, mjINT_RK4);
  EXPECT_EQ(m->nu, 5);
  for (int j = 0; j < 7; ++j) {
    EXPECT_EQ(m->dof_armature[j], o.armature[static_cast<size_t>(j)]) << j;
    EXPECT_EQ(m->dof_damping[j], o.damping[static_cast<size_t>(j)]) << j;
    EXPECT_EQ(m->jnt_stiffness[j], o.stiffness[static_cast<size_t>(j)]) << j;
  }
  EXPECT_EQ(m->qpos_spring[1], 0.25);
  // Masses as the URDF chain has them (17 significant digits in the text).
  for (int i = 0; i < 7; ++i) EXPECT_EQ(m->body_mass[i + 1], model.body(i).inertia.m) << i;
}

TEST(MujocoModelTest, ErrorsSayWhatDoesNotFit) {
  const rbd::Model& model = BaxterArm();
  MjcfOptions o;
  o.damping = {1.0, 2.0};
  EXPECT_EQ(test_support::ErrorMessage([&] { (void)MjcfFromModel(model, o); }),
            "MJCF: a per-joint option has 2 entries, the model has 7 joints");
  o = MjcfOptions();
  o.body_geoms = {"<geom/>"};
  EXPECT_EQ(test_support::ErrorMessage([&] { (void)MjcfFromModel(model, o); }),
            "MJCF: body_geoms needs one entry per body");
  EXPECT_THAT(
      test_support::ErrorMessage([] { MujocoSim sim("<mujoco><worldbody><body></mujoco>"); }),
      ::testing::StartsWith("MuJoCo: cannot load the model: "));
}

}  // namespace
}  // namespace dynid::sim
