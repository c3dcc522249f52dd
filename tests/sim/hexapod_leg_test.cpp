#include "dynid/sim/hexapod_leg.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <cmath>
#include <cstring>

#include "common/error_message.h"
#include "dynid/io/config.h"
#include "dynid/rbd/algorithms.h"
#include "dynid/rbd/data.h"
#include "dynid/sim/common.h"

namespace dynid::sim {
namespace {

HexapodLegOptions Preset(const std::string& name, int samples) {
  HexapodLegOptions o;
  o.preset = StringToHexapodLegPreset(name);
  o.ApplyPreset();
  o.samples = samples;
  return o;
}

// Mean of θ_real − θ_des of one joint over a recording.
double MeanError(const data::Trajectory& t, int joint) {
  return (t.values.col(4 + joint) - t.values.col(1 + joint)).mean();
}

TEST(HexapodLegSimTest, RneaAgreesWithMujocoInverseDynamicsOnTheModifiedLeg) {
  // The same chain in dynid's rbd and in MuJoCo (MJCF written from it, without servos):
  // mj_inverse = RNEA on random states, for the vanilla and the weight(t) legs.
  for (const char* preset : {"vanilla", "weight_t", "halved_t"}) {
    const HexapodLegOptions o = Preset(preset, 0);
    const rbd::Model model = HexapodLegModel(o);
    rbd::Data data(model);
    MujocoSim sim(MjcfFromModel(model, MjcfOptions()));
    Random rng(7);
    double worst = 0.0;
    for (int trial = 0; trial < 50; ++trial) {
      Eigen::Vector3d q, qd, qdd;
      for (int j = 0; j < 3; ++j) {
        q(j) = rng.Uniform(-2, 2);
        qd(j) = rng.Uniform(-3, 3);
        qdd(j) = rng.Uniform(-10, 10);
      }
      const Eigen::VectorXd& tau = rbd::Rnea(model, data, q, qd, qdd);
      mjData* d = sim.data();
      for (int j = 0; j < 3; ++j) {
        d->qpos[j] = q(j);
        d->qvel[j] = qd(j);
        d->qacc[j] = qdd(j);
      }
      mj_inverse(sim.model(), d);
      for (int j = 0; j < 3; ++j) {
        worst = std::max(worst, std::abs(d->qfrc_inverse[j] - tau(j)) / tau.cwiseAbs().maxCoeff());
      }
    }
    EXPECT_LT(worst, 1e-9) << preset;
  }
}

TEST(HexapodLegSimTest, WeightPresetShiftsTheGravityTorqueByMassTimesGTimesLever) {
  // With the tibia horizontal (q_femur + q_tibia = 0), the 31 g at 66 mm adds m g l at the tibia
  // and m g (a_f + l) cos q_femur at the femur; measured in MuJoCo's bias force of the servo model.
  const HexapodLegOptions vanilla = Preset("vanilla", 0), weight = Preset("weight_t", 0);
  const double q[3] = {0.3, 0.4, -0.4};
  double bias[2][3];
  int k = 0;
  for (const HexapodLegOptions* o : {&vanilla, &weight}) {
    MujocoSim sim(HexapodLegMjcf(*o, 0));
    for (int j = 0; j < 3; ++j) sim.data()->qpos[j] = q[j];
    mj_forward(sim.model(), sim.data());
    for (int j = 0; j < 3; ++j) bias[k][j] = sim.data()->qfrc_bias[j];
    ++k;
  }
  const double m = 0.031, g = 9.81, lever = 0.066;
  // Gravity pulls −z; a positive pitch lowers the link, so holding it needs a negative torque.
  EXPECT_NEAR(bias[1][2] - bias[0][2], -m * g * lever, 1e-12);
  EXPECT_NEAR(bias[1][1] - bias[0][1], -m * g * (0.066 * std::cos(0.4) + lever), 1e-12);
  EXPECT_NEAR(bias[1][0] - bias[0][0], 0.0, 1e-12);
}

TEST(HexapodLegSimTest, InverseKinematicsInvertsTheKinematics) {
  const HexapodLegOptions o;
  Random rng(3);
  for (int trial = 0; trial < 200; ++trial) {
    Eigen::Vector3d q;
    for (int j = 0; j < 3; ++j) {
      q(j) =
          rng.Uniform(o.target_min[static_cast<size_t>(j)], o.target_max[static_cast<size_t>(j)]);
    }
    Eigen::Vector3d back;
    ASSERT_TRUE(HexapodLegIk(o, HexapodLegFoot(o, q), &back));
    EXPECT_LT((back - q).cwiseAbs().maxCoeff(), 1e-12);
    // And the rbd model's tip is the same foot.
    const rbd::Model model = HexapodLegModel(o);
    rbd::Data data(model);
    EXPECT_LT((rbd::ForwardKinematics(model, data, q).p - HexapodLegFoot(o, q)).norm(), 1e-15);
  }
}

TEST(HexapodLegSimTest, ServosTrackTheirPathsAndPresetsChangeWhatTheyShould) {
  const HexapodLegResult vanilla = SimulateHexapodLeg(Preset("vanilla", 2000));
  const data::Trajectory& v = vanilla.dataset.trajectories[0];
  ASSERT_EQ(v.rows(), 2000);
  // The P servos follow within a few encoder steps on average, never beyond 0.1 rad.
  for (int j = 0; j < 3; ++j) {
    const double mae = (v.values.col(4 + j) - v.values.col(1 + j)).cwiseAbs().mean();
    const double worst = (v.values.col(4 + j) - v.values.col(1 + j)).cwiseAbs().maxCoeff();
    EXPECT_LT(mae, 0.06) << j;
    EXPECT_GT(mae, 1e-3) << j;
    EXPECT_LT(worst, 0.25) << j;
  }
  // Successive commands at 100 Hz move the foot by at most ceil(command_rate/100) path steps of
  // at most 0.4 mm each.
  const HexapodLegOptions o;
  const double steps_per_row = std::ceil(o.command_rate / o.log_rate);
  for (Eigen::Index k = 1; k < v.rows(); ++k) {
    const Eigen::Vector3d a = v.values.row(k - 1).segment(1, 3).transpose();
    const Eigen::Vector3d b = v.values.row(k).segment(1, 3).transpose();
    EXPECT_LE((HexapodLegFoot(o, b) - HexapodLegFoot(o, a)).norm(), steps_per_row * o.step + 1e-12)
        << k;
  }
  // Positions are multiples of the servo's resolution.
  const double r = o.servo.resolution;
  EXPECT_NEAR(std::remainder(v.values(100, 6), r), 0.0, 1e-12);

  // rubber(t) pulls the tibia towards its slack angle 0 (below the workspace): it lags behind
  // by about k (q − q_rest)/(k_P · torque per volt) more than the vanilla tibia.
  const HexapodLegResult rubber = SimulateHexapodLeg(Preset("rubber_t", 2000));
  const double shift = MeanError(rubber.dataset.trajectories[0], 2) - MeanError(v, 2);
  const double expected = -0.25 * v.values.col(3).mean() / (o.servo.kp * o.servo.TorquePerVolt());
  EXPECT_NEAR(shift, expected, 0.3 * std::abs(expected));
  // loosen(t): the tibia link swings away from its servo (the same joint otherwise).
  const HexapodLegResult loose = SimulateHexapodLeg(Preset("loosen_t", 2000));
  EXPECT_GT(loose.truth["recordings"][0]["tibia_link_minus_servo_rms"].get<double>(), 0.1);
  EXPECT_EQ(vanilla.truth["recordings"][0]["tibia_link_minus_servo_rms"].get<double>(), 0.0);
}

TEST(HexapodLegSimTest, CollisionTrialsTouchWithFootOrTibiaAndExceedTheThreshold) {
  // The same commanded circle in every trial: T1 touches nothing; in T2–T6 the obstacle stops the
  // leg, so θ_real departs from T1's by more than the study's detection threshold (0.052 rad).
  const HexapodLegOptions o = Preset("collision", 0);
  const HexapodLegResult r = SimulateHexapodLeg(o);
  ASSERT_EQ(r.dataset.trajectories.size(), 6u);
  const nlohmann::json& runs = r.truth["recordings"];
  const Eigen::MatrixXd free = r.dataset.trajectories[0].values.middleCols(4, 3);
  EXPECT_EQ(runs[0]["contact_steps"], 0);
  for (size_t trial = 0; trial < 6; ++trial) {
    const data::Trajectory& t = r.dataset.trajectories[trial];
    ASSERT_EQ(t.rows(), 100);  // Table 3: 100 samples, the circle's 100 points in 1 s
    EXPECT_EQ(t.values.middleCols(1, 3), r.dataset.trajectories[0].values.middleCols(1, 3));
    if (trial == 0) continue;
    EXPECT_GT(runs[trial]["contact_steps"].get<int>(), 0) << trial;
    EXPECT_EQ(runs[trial]["first_contact_geom"].get<std::string>(),
              trial <= 3 ? std::string("foot") : std::string("tibia"))
        << trial;
    const double departure = (t.values.middleCols(4, 3) - free).cwiseAbs().maxCoeff();
    EXPECT_GT(departure, 0.052) << trial;
  }
}

TEST(HexapodLegSimTest, UndampedUnforcedLegConservesEnergy) {
  // MuJoCo RK4, no servo, no friction: the total energy of a 1 s swing stays within the
  // integrator's error (halving the step cuts the drift by about 2⁴).
  const HexapodLegOptions o;
  double drift[2];
  for (int pass = 0; pass < 2; ++pass) {
    MjcfOptions mj;
    mj.integrator = "RK4";
    mj.timestep = pass == 0 ? 1e-3 : 5e-4;
    MujocoSim sim(MjcfFromModel(HexapodLegModel(o), mj));
    mjModel* m = sim.model();
    mjData* d = sim.data();
    m->opt.enableflags |= mjENBL_ENERGY;
    d->qpos[0] = 0.2;
    d->qpos[1] = -0.8;
    d->qpos[2] = 0.3;
    d->qvel[0] = 2.0;
    mj_forward(m, d);
    const double e0 = d->energy[0] + d->energy[1];
    double worst = 0.0;
    const int steps = static_cast<int>(std::lround(1.0 / mj.timestep));
    for (int k = 0; k < steps; ++k) {
      mj_step(m, d);
      worst = std::max(worst, std::abs(d->energy[0] + d->energy[1] - e0));
    }
    drift[pass] = worst;
  }
  EXPECT_LT(drift[0], 1e-6);
  EXPECT_GT(drift[0] / drift[1], 6.0);  // 4th order: 16 in the limit
}

// The preset's spellings are the configuration's (`preset = "rubber_ft"`): each reads back to
// its value, an unknown one is refused with the list, and each sets Table 3's modification.
TEST(HexapodLegSimTest, PresetSpellingsRoundTripAndSetTheirModifications) {
  const std::vector<std::string>& names = HexapodLegPresets();
  ASSERT_EQ(names.size(), 9u);
  for (const std::string& name : names) {
    EXPECT_EQ(HexapodLegPresetToString(StringToHexapodLegPreset(name)), name);
  }
  EXPECT_EQ(StringToHexapodLegPreset("rubber_ft"), HexapodLegPreset::kRubberFemurTibia);
  EXPECT_EQ(test_support::ErrorMessage([] { StringToHexapodLegPreset("rubber_tf"); }),
            "unknown hexapod preset 'rubber_tf', expected one of: vanilla, halved_t, weight_t, "
            "weight_f, loosen_t, rubber_t, rubber_f, rubber_ft, collision");
  // Table 3's sizes.
  EXPECT_EQ(HexapodLegPresetSize(HexapodLegPreset::kVanilla), 55333);
  EXPECT_EQ(HexapodLegPresetSize(HexapodLegPreset::kRubberFemurTibia), 27493);
  EXPECT_EQ(HexapodLegPresetSize(HexapodLegPreset::kCollision), 100);

  const HexapodLegOptions halved = Preset("halved_t", 0);
  EXPECT_EQ(halved.modification.tibia_added_mass, -0.012);
  EXPECT_EQ(halved.modification.tibia_mass_lever, 0.75 * 0.132);
  const HexapodLegOptions femur = Preset("weight_f", 0);
  EXPECT_EQ(femur.modification.femur_added_mass, 0.031);
  EXPECT_EQ(femur.modification.femur_mass_lever, 0.5 * 0.066);
  EXPECT_TRUE(Preset("loosen_t", 0).modification.loosen_tibia);
  EXPECT_EQ(Preset("rubber_t", 0).modification.rubber_stiffness,
            (std::array<double, 3>{0.0, 0.0, 0.25}));
  EXPECT_EQ(Preset("rubber_f", 0).modification.rubber_stiffness,
            (std::array<double, 3>{0.0, 0.25, 0.0}));
  EXPECT_EQ(Preset("rubber_ft", 0).modification.rubber_stiffness,
            (std::array<double, 3>{0.0, 0.25, 0.25}));
  EXPECT_EQ(Preset("collision", 0).modification.rubber_stiffness,
            (std::array<double, 3>{0.0, 0.0, 0.0}));

  // Read from a configuration: the key is parsed once into the enum, and the modification
  // follows it; a wrong spelling names the file, line and the choices.
  io::Config config = io::Config::FromString("preset = \"rubber_ft\"\n", "leg.toml", ".");
  Keys keys(&config, nullptr);
  HexapodLegOptions o;
  o.Bind(&keys);
  EXPECT_EQ(o.preset, HexapodLegPreset::kRubberFemurTibia);
  EXPECT_EQ(o.modification.rubber_stiffness, (std::array<double, 3>{0.0, 0.25, 0.25}));
  io::Config bad = io::Config::FromString("preset = \"rubber\"\n", "leg.toml", ".");
  Keys bad_keys(&bad, nullptr);
  HexapodLegOptions b;
  EXPECT_THAT(
      test_support::ErrorMessage([&] { b.Bind(&bad_keys); }),
      ::testing::AllOf(::testing::HasSubstr("leg.toml:1:"), ::testing::HasSubstr("rubber_ft")));
}

}  // namespace
}  // namespace dynid::sim
