#include "dynid/physics/rigid_body_torques.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <functional>

#include "common/temp_dir.h"
#include "dynid/core/error.h"
#include "dynid/data/columns.h"
#include "dynid/data/filters.h"
#include "dynid/data/text_io.h"
#include "dynid/rbd/algorithms.h"
#include "dynid/rbd/data.h"
#include "dynid/rbd/parameter_file.h"
#include "dynid/rbd/urdf.h"

namespace dynid::physics {
namespace {

using ::testing::HasSubstr;

std::string BaxterUrdf() {
  const char* env = std::getenv("DYNID_SHARED_DIR");
  return (env != nullptr ? std::string(env) : std::string(DYNID_SHARED_DIR)) +
         "/robots/baxter/baxter.urdf";
}

// Baxter's left arm on q_j = a_j sin(ω_j t) + c_j at 100 Hz, with the analytic q̇ and q̈ as
// columns ang_/vel_/acc_<joint>.
data::Trajectory SineTrajectory(const std::vector<std::string>& joints, int rows) {
  data::Trajectory t;
  t.name = "sine.csv";
  t.source = "sine.csv";
  t.dt = 0.01;
  const auto n = static_cast<Eigen::Index>(joints.size());
  t.values.resize(rows, 3 * n);
  for (const char* prefix : {"ang_", "vel_", "acc_"}) {
    for (const std::string& j : joints) t.columns.push_back(prefix + j);
  }
  for (Eigen::Index j = 0; j < n; ++j) {
    const double a = 0.3 + 0.05 * static_cast<double>(j), w = 1.0 + 0.4 * static_cast<double>(j);
    const double c = 0.1 * static_cast<double>(j);
    for (int k = 0; k < rows; ++k) {
      const double s = k * t.dt;
      t.values(k, j) = a * std::sin(w * s) + c;
      t.values(k, n + j) = a * w * std::cos(w * s);
      t.values(k, 2 * n + j) = -a * w * w * std::sin(w * s);
    }
  }
  return t;
}

PhysicsOptions Baxter() {
  PhysicsOptions o;
  o.urdf = BaxterUrdf();
  return LoadPhysicsFiles(o);
}

TEST(JointColumnNameTest, ReplacesEveryOccurrenceAndNeedsThePlaceholder) {
  EXPECT_EQ(data::JointColumnName("ang_{joint}", "left_s0"), "ang_left_s0");
  EXPECT_EQ(data::JointColumnName("{joint}/q_{joint}", "j1"), "j1/q_j1");
  try {
    data::JointColumnName("angle", "j1");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "column pattern 'angle' has no {joint}");
  }
}

TEST(EstimateAccelerationTest, IsTheCentralDifferenceOfTheFilteredVelocity) {
  Eigen::MatrixXd qd(200, 2);
  for (int k = 0; k < 200; ++k) {
    qd(k, 0) = std::sin(0.05 * k) + 0.01 * ((k * 7919) % 13 - 6);
    qd(k, 1) = std::cos(0.03 * k);
  }
  EXPECT_EQ(data::EstimateAcceleration(qd, 0.01, 0.0), data::CentralDifference(qd, 0.01));
  EXPECT_EQ(
      data::EstimateAcceleration(qd, 0.01, 10.0),
      data::CentralDifference(data::FiltFilt(data::ButterworthLowPass2(10.0, 100.0), qd), 0.01));
  EXPECT_THAT(data::DescribeAccelerationEstimate("vel_{joint}", 10.0),
              HasSubstr("Butterworth low-pass at 10 Hz"));
  EXPECT_THROW(data::EstimateAcceleration(qd, 0.01, 60.0), Error);  // above Nyquist
}

// With measured q̈ columns the torques are RNEA's, sample by sample; with estimated q̈ they
// differ by the O(dt²) error of the central difference.
TEST(RigidBodyTorquesTest, AreRneaOfTheColumns) {
  PhysicsOptions o = Baxter();
  o.qdd = "acc_{joint}";
  const RigidBodyTorques torques(o);
  ASSERT_EQ(torques.joints().size(), 7u);
  EXPECT_EQ(torques.ColumnNames().front(), "tau_rbd_left_s0");
  const data::Trajectory t = SineTrajectory(torques.joints(), 300);
  const Eigen::MatrixXd tau = torques.Compute(t);
  ASSERT_EQ(tau.rows(), 300);
  rbd::Data d(torques.model());
  double worst = 0.0;
  for (int k = 0; k < 300; ++k) {
    const Eigen::VectorXd q = t.values.row(k).segment(0, 7).transpose();
    const Eigen::VectorXd qd = t.values.row(k).segment(7, 7).transpose();
    const Eigen::VectorXd qdd = t.values.row(k).segment(14, 7).transpose();
    worst = std::max(
        worst,
        (tau.row(k).transpose() - rbd::Rnea(torques.model(), d, q, qd, qdd)).cwiseAbs().maxCoeff());
  }
  EXPECT_EQ(worst, 0.0);
  PhysicsOptions estimated = Baxter();
  const Eigen::MatrixXd tau_est = RigidBodyTorques(estimated).Compute(t);
  const double error = (tau_est - tau).middleRows(1, 298).cwiseAbs().maxCoeff();
  EXPECT_GT(error, 0.0);
  EXPECT_LT(error, 0.05);  // Nm; |q⃛| ≤ 0.6·3.4³ rad/s³ → q̈ error ≤ 4e-3 rad/s² inside
}

TEST(RigidBodyTorquesTest, ParameterFileAddsFrictionAndSprings) {
  const std::filesystem::path dir = test_support::FreshTestDir("dynid_physics");
  std::ofstream(dir / "p.json") << R"({"parameters": {"left_e0.fv": {"value": 2.0},
      "left_s1.k": {"value": 30.0}, "left_w2.offset": {"value": -0.5}}, "rmse": 1.0})";
  PhysicsOptions o = Baxter();
  o.qdd = "acc_{joint}";
  o.parameters = (dir / "p.json").string();
  o = LoadPhysicsFiles(o);
  const RigidBodyTorques torques(o);
  EXPECT_THAT(torques.ModelDescription(), HasSubstr("3 parameters from " + o.parameters));
  const data::Trajectory t = SineTrajectory(torques.joints(), 100);
  o.parameters.clear();
  const Eigen::MatrixXd base = RigidBodyTorques(o).Compute(t);
  const Eigen::MatrixXd with = torques.Compute(t);
  Eigen::MatrixXd expected = base;
  expected.col(2) += 2.0 * t.values.col(7 + 2);
  expected.col(1) += 30.0 * t.values.col(1);
  expected.col(6).array() -= 0.5;
  EXPECT_LT((with - expected).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(RigidBodyTorquesTest, AddColumnsReplacesColumnsOfTheSameName) {
  PhysicsOptions o = Baxter();
  const RigidBodyTorques torques(o);
  data::Dataset d;
  d.trajectories.push_back(SineTrajectory(torques.joints(), 50));
  d.trajectories.front().AddColumn("tau_rbd_left_e1", Eigen::VectorXd::Constant(50, 99.0));
  torques.AddColumns(&d);
  const data::Trajectory& t = d.trajectories.front();
  EXPECT_EQ(t.columns.size(), 21u + 7u);
  const Eigen::MatrixXd tau = torques.Compute(t);
  for (size_t j = 0; j < 7; ++j) {
    EXPECT_EQ(t.Column(torques.ColumnNames()[j]), tau.col(static_cast<Eigen::Index>(j)));
  }
}

// kinematics_delay: τ_RBD of row k is computed from the kinematics of row k + delay/dt (whole
// rows for 0.02 s at 100 Hz, the mean of two rows for 0.005 s; the last rows hold the last).
TEST(RigidBodyTorquesTest, KinematicsDelayReadsTheKinematicsLater) {
  PhysicsOptions o = Baxter();
  o.qdd = "acc_{joint}";
  const RigidBodyTorques aligned(o);
  const data::Trajectory t = SineTrajectory(aligned.joints(), 50);
  const Eigen::MatrixXd tau = aligned.Compute(t);
  o.kinematics_delay = 0.02;
  const RigidBodyTorques late(o);
  const Eigen::MatrixXd two_rows = late.Compute(t);
  EXPECT_EQ(two_rows.topRows(48), tau.bottomRows(48));
  EXPECT_EQ(two_rows.row(48), tau.row(49));
  EXPECT_EQ(two_rows.row(49), tau.row(49));
  EXPECT_THAT(late.AccelerationDescription(),
              HasSubstr("; kinematics read 0.02 s later than the torques"));
  o.kinematics_delay = -0.005;
  const Eigen::MatrixXd half_back = RigidBodyTorques(o).Compute(t);
  rbd::Data d(aligned.model());
  const Eigen::VectorXd x = 0.5 * (t.values.row(9) + t.values.row(10)).transpose();
  EXPECT_LT((half_back.row(10).transpose() -
             rbd::Rnea(aligned.model(), d, x.segment(0, 7), x.segment(7, 7), x.segment(14, 7)))
                .cwiseAbs()
                .maxCoeff(),
            1e-12);
  EXPECT_EQ(half_back.row(0), tau.row(0));
  // Estimated q̈ is differentiated before the shift, from the recording's own rows.
  PhysicsOptions e = Baxter();
  e.filter_hz = 10.0;
  const Eigen::MatrixXd estimated = RigidBodyTorques(e).Compute(t);
  e.kinematics_delay = 0.01;
  EXPECT_EQ(RigidBodyTorques(e).Compute(t).topRows(49), estimated.bottomRows(49));
  data::Trajectory unknown = t;
  unknown.dt = 0.0;
  try {
    late.Compute(unknown);
    ADD_FAILURE() << "no error";
  } catch (const Error& error) {
    EXPECT_THAT(std::string(error.what()),
                HasSubstr("sine.csv: the sampling period is unknown, so the kinematics delay "
                          "cannot be applied"));
  }
}

TEST(RigidBodyTorquesTest, ErrorsNameTheFileAndTheProblem) {
  const std::filesystem::path dir = test_support::FreshTestDir("dynid_physics");
  auto expect_error = [](const std::function<void()>& f, const std::string& message) {
    try {
      f();
      ADD_FAILURE() << "no error, expected " << message;
    } catch (const Error& e) {
      EXPECT_THAT(std::string(e.what()), HasSubstr(message));
    }
  };
  PhysicsOptions o;
  o.urdf = (dir / "absent.urdf").string();
  expect_error([&] { LoadPhysicsFiles(o); }, o.urdf + ": cannot open the URDF file");
  o = Baxter();
  o.tip = "right_hand";
  expect_error([&] { (void)RigidBodyTorques(o); }, "tip link 'right_hand' is not below base link");
  o = Baxter();
  o.qd = "velocity";
  expect_error([&] { (void)RigidBodyTorques(o); },
               "column pattern 'velocity' has no {joint} (physics qd)");
  std::ofstream(dir / "other.json") << R"({"parameters": {"right_s0.fv": {"value": 1.0}}})";
  std::ofstream(dir / "notjson.json") << "{parameters";
  std::ofstream(dir / "nan.json") << R"({"parameters": {"left_s0.fv": {"value": "x"}}})";
  for (const auto& [file, message] : std::vector<std::pair<std::string, std::string>>{
           {"other.json", ": unknown parameter 'right_s0.fv'"},
           {"notjson.json", ": not a parameter file ("},
           {"nan.json", ": parameter 'left_s0.fv' has no numeric \"value\""}}) {
    o = Baxter();
    o.parameters = (dir / file).string();
    expect_error([&] { (void)RigidBodyTorques(LoadPhysicsFiles(o)); }, o.parameters + message);
  }
  o = Baxter();
  const RigidBodyTorques torques(o);
  data::Trajectory t = SineTrajectory(torques.joints(), 20);
  t.dt = 0.0;
  expect_error([&] { torques.Compute(t); }, "sine.csv: the sampling period is unknown");
  o = Baxter();
  o.dt = 0.02;
  t = SineTrajectory(torques.joints(), 20);
  expect_error([&] { RigidBodyTorques(o).Compute(t); },
               "sine.csv: sampled every 0.01 s; the model's rigid-body part was made for 0.02 s");
  o.dt = 0.0105;  // within 10%: the model's period is used, whatever the recording's estimate
  t.dt = 0.0;
  const Eigen::MatrixXd at_model_rate = RigidBodyTorques(o).Compute(t);
  t.dt = 0.0105;
  o.dt = 0.0;
  EXPECT_EQ(RigidBodyTorques(o).Compute(t), at_model_rate);
  t = SineTrajectory({"left_s0"}, 20);
  expect_error([&] { torques.Compute(t); }, "sine.csv: no column named 'ang_left_s1'");
}

}  // namespace
}  // namespace dynid::physics
