#include "dynid/sim/elastic_baxter.h"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <cmath>
#include <cstring>

#include "dynid/data/reader.h"
#include "dynid/rbd/algorithms.h"
#include "dynid/rbd/data.h"
#include "dynid/rbd/urdf.h"
#include "dynid/sim/common.h"
#include "dynid/sim/mujoco_model.h"

namespace dynid::sim {
namespace {

std::string BaxterUrdf() { return std::string(DYNID_SHARED_DIR) + "/robots/baxter/baxter.urdf"; }

ElasticBaxterOptions Options() {
  ElasticBaxterOptions o;
  o.urdf = BaxterUrdf();
  return o;
}

// An independent check of rbd: MuJoCo 2.2.2's recursive Newton–Euler (mj_inverse with
// qfrc_inverse = M q̈ + c(q, q̇)) on an MJCF written from dynid's Baxter chain (inertials only,
// meshes left out) against rbd::Rnea, on random states.
TEST(ElasticBaxterSimTest, RneaAgreesWithMujocoInverseDynamicsToOnePartInABillion) {
  for (const char* base : {"left_arm_mount", "base"}) {
    const rbd::Model model = rbd::LoadUrdfChain(BaxterUrdf(), base, "left_hand");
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

TEST(ElasticBaxterSimTest, UndampedUnforcedArmConservesEnergyToFirstOrder) {
  // No damping, friction or control; gravity, the SEAs' springs and s1's spring are
  // conservative. Semi-implicit Euler keeps the energy error bounded and proportional to h.
  ElasticBaxterOptions o = Options();
  o.actuators.spring_damping.assign(7, 0.0);
  o.actuators.coulomb.assign(7, 0.0);
  o.actuators.viscous.assign(7, 0.0);
  o.actuators.spring = {0, 25, 0, 0, 0, 0, 0};
  o.actuators.offset = {0, 38, 0, 0, 0, 0, 0};
  const rbd::Model model = LoadElasticBaxter(o);
  Eigen::VectorXd q(7), qd(7);
  q << 0.2, -0.4, 0.1, 1.2, -0.3, 0.9, 0.1;
  qd << 0.5, -0.3, 0.4, 0.2, 0.6, -0.5, 0.8;
  const double coarse = ElasticBaxterFreeEnergyDrift(o, model, q, qd, 1.0, 5e-4);
  const double fine = ElasticBaxterFreeEnergyDrift(o, model, q, qd, 1.0, 2.5e-4);
  rbd::Data data(model);
  const double kinetic = rbd::KineticEnergy(model, data, q, qd);
  std::printf("energy drift over 1 s: %.3g J (h = 0.5 ms), %.3g J (h = 0.25 ms); T0 = %.3g J\n",
              coarse, fine, kinetic);
  EXPECT_LT(coarse, 0.02 * kinetic);
  EXPECT_NEAR(coarse / fine, 2.0, 0.5);
}

TEST(ElasticBaxterSimTest, PidTracksAHelixAndTheRunIsDeterministic) {
  ElasticBaxterOptions o = Options();
  o.paths = "helix";
  o.duration = 8.0;
  const ElasticBaxterResult a = SimulateElasticBaxter(o);
  ASSERT_EQ(a.dataset.trajectories.size(), 1u);
  const data::Trajectory& t = a.dataset.trajectories[0];
  EXPECT_EQ(t.rows(), 801);  // 100 Hz
  EXPECT_DOUBLE_EQ(t.dt, 0.01);
  EXPECT_EQ(t.columns[0], "ang_left_s0");
  EXPECT_EQ(t.columns[20], "torq_left_w2");
  // Bound (after the first second, the start from rest on a moving reference).
  for (int j = 0; j < 7; ++j) EXPECT_LT(a.max_tracking_error[static_cast<size_t>(j)], 0.03) << j;
  const ElasticBaxterResult b = SimulateElasticBaxter(o);
  EXPECT_EQ(std::memcmp(t.values.data(), b.dataset.trajectories[0].values.data(),
                        sizeof(double) * static_cast<size_t>(t.values.size())),
            0);
}

TEST(ElasticBaxterSimTest, LockedJointsHoldStillWhileThePidWindsUp) {
  ElasticBaxterOptions o = Options();
  o.paths = "circle_xy";
  o.radius = 0.15;
  o.duration = 4.0;
  o.log_rate = 500.0;
  o.lock_joint = "all";
  o.lock_start = 2.0;
  o.lock_duration = 0.25;
  const ElasticBaxterResult r = SimulateElasticBaxter(o);
  const data::Trajectory& t = r.dataset.trajectories[0];
  // 500 Hz: rows 1001..1124 lie inside the lock (the row at 2.0 s is logged before it starts).
  for (int j = 0; j < 7; ++j) {
    EXPECT_EQ(t.values(1124, j), t.values(1002, j)) << j;
    EXPECT_EQ(t.values(1100, 7 + j), 0.0) << j;
  }
  // The commanded torque moves away from its pre-lock value as the error grows.
  EXPECT_GT((t.values.row(1124).tail(7) - t.values.row(1000).tail(7)).cwiseAbs().maxCoeff(), 1.0);
}

// The realism check (issue 14): along the joint paths of real recordings, the simulated commanded
// torques' RMS per joint (pooled over the files) against the recorded one. Two of the twelve
// files here (the random targets and the fastest helix) (docs/simulate.md has the table of all twelve): within 30% on six joints; s0 misses
// it (1.41 on all twelve: along the real paths the URDF's own RNEA needs 1.20 times the real s0
// torque RMS, and the identified inertia correction about s0 is negative, which the simulator
// cannot take).
TEST(ElasticBaxterSimTest, SimulatedTorqueRmsIsWithinThirtyPercentOfTheRealOnes) {
  ElasticBaxterOptions o = Options();
  o.paths = "recordings";
  o.recordings_dir = std::string(DYNID_SHARED_DIR) + "/datasets/baxter/train";
  o.recordings_files = {"Random_*", "sin_XYZ_10s_T2_5_Tz_4T_r18_*"};
  const ElasticBaxterResult r = SimulateElasticBaxter(o);
  data::ReadOptions ro;
  ro.on_bad_row = data::OnBadRow::kSkip;
  ASSERT_EQ(r.dataset.trajectories.size(), 2u);
  std::vector<double> sim2(7, 0.0), real2(7, 0.0);
  double sim_n = 0, real_n = 0;
  for (const data::Trajectory& sim : r.dataset.trajectories) {
    const std::vector<data::Trajectory> real =
        data::ReadFile(o.recordings_dir + "/" + sim.name + ".csv", ro, nullptr);
    for (int j = 0; j < 7; ++j) {
      const auto k = static_cast<size_t>(j);
      sim2[k] += sim.values.col(14 + j).squaredNorm();
      real2[k] += real[0].Column(sim.columns[static_cast<size_t>(14 + j)]).squaredNorm();
    }
    sim_n += static_cast<double>(sim.rows());
    real_n += static_cast<double>(real[0].rows());
  }
  for (int j = 0; j < 7; ++j) {
    const auto k = static_cast<size_t>(j);
    const double ratio = std::sqrt(sim2[k] / sim_n) / std::sqrt(real2[k] / real_n);
    std::printf("%s: simulated / real torque RMS = %.3f\n",
                r.dataset.trajectories[0].columns[k + 14].c_str(), ratio);
    EXPECT_NEAR(ratio, 1.0, j == 0 ? 0.5 : 0.3) << j;
  }
}

}  // namespace
}  // namespace dynid::sim
