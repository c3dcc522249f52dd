// End-to-end tests of `dynid rbd` (apps/dynid/rbd.cpp) through the built program.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "common/cli.h"
#include "common/temp_dir.h"
#include "dynid/data/reader.h"
#include "dynid/data/text_io.h"

namespace {

namespace fs = std::filesystem;
using dynid::test_support::CliRun;
using ::testing::HasSubstr;

// A planar 2R arm (Spong et al. 2006, §7.3.1) whose base is tilted by 90° about x under the
// URDF root, so that gravity −z of the root is −y in the plane of motion.
constexpr double kM1 = 1.3, kM2 = 0.8, kL1 = 0.6, kLc1 = 0.25, kLc2 = 0.3, kI1 = 0.05, kI2 = 0.02;
constexpr double kG = 9.81;

const char* const kTwoLinkUrdf = R"(<robot name="two_link">
  <link name="world"/><link name="base"/>
  <link name="link1"><inertial><origin xyz="0.25 0 0" rpy="0 0 0"/><mass value="1.3"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.05"/></inertial></link>
  <link name="link2"><inertial><origin xyz="0.3 0 0" rpy="0 0 0"/><mass value="0.8"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.02"/></inertial></link>
  <joint name="tilt" type="fixed"><parent link="world"/><child link="base"/>
    <origin xyz="0 0 1" rpy="1.5707963267948966 0 0"/></joint>
  <joint name="j1" type="revolute"><parent link="base"/><child link="link1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="5" effort="50"/></joint>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0.6 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" velocity="5" effort="50"/></joint>
</robot>)";

// Closed-form τ = M q̈ + C q̇ + g of the 2R arm.
std::array<double, 2> TwoLinkTorque(const double q[2], const double qd[2], const double qdd[2]) {
  const double c2 = std::cos(q[1]), h = -kM2 * kL1 * kLc2 * std::sin(q[1]);
  const double m11 =
      kM1 * kLc1 * kLc1 + kM2 * (kL1 * kL1 + kLc2 * kLc2 + 2 * kL1 * kLc2 * c2) + kI1 + kI2;
  const double m12 = kM2 * (kLc2 * kLc2 + kL1 * kLc2 * c2) + kI2, m22 = kM2 * kLc2 * kLc2 + kI2;
  const double g1 =
      (kM1 * kLc1 + kM2 * kL1) * kG * std::cos(q[0]) + kM2 * kLc2 * kG * std::cos(q[0] + q[1]);
  const double g2 = kM2 * kLc2 * kG * std::cos(q[0] + q[1]);
  return {m11 * qdd[0] + m12 * qdd[1] + h * qd[1] * qd[0] + h * (qd[0] + qd[1]) * qd[1] + g1,
          m12 * qdd[0] + m22 * qdd[1] - h * qd[0] * qd[0] + g2};
}

CliRun RunCli(const std::string& args) {
  return dynid::test_support::RunShell(std::string(DYNID_CLI_PATH) + " rbd " + args + " 2>&1");
}

class RbdCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = dynid::test_support::FreshTestDir("dynid_rbd_cli");
    fs::create_directories(dir_ / "in");
    std::ofstream(dir_ / "arm.urdf") << kTwoLinkUrdf;
    // q1 = 0.5 sin(ω1 t), q2 = 0.8 cos(ω2 t) + 0.2, sampled at 200 Hz; q̇ and q̈ analytic.
    std::ofstream data(dir_ / "in" / "swing.txt");
    data << "ang_j1 ang_j2 vel_j1 vel_j2 torq_j1 torq_j2\n";
    const double w1 = 2 * M_PI * 0.5, w2 = 2 * M_PI * 0.7, dt = 0.005;
    char line[512];
    for (int k = 0; k < 400; ++k) {
      const double t = k * dt;
      const double q[2] = {0.5 * std::sin(w1 * t), 0.8 * std::cos(w2 * t) + 0.2};
      const double qd[2] = {0.5 * w1 * std::cos(w1 * t), -0.8 * w2 * std::sin(w2 * t)};
      const double qdd[2] = {-0.5 * w1 * w1 * std::sin(w1 * t), -0.8 * w2 * w2 * std::cos(w2 * t)};
      const auto tau = TwoLinkTorque(q, qd, qdd);
      std::snprintf(line, sizeof(line), "%.17g %.17g %.17g %.17g %.17g %.17g\n", q[0], q[1], qd[0],
                    qd[1], tau[0], tau[1]);
      data << line;
    }
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string Base(const std::string& tip = "link2") const {
    return "--urdf " + (dir_ / "arm.urdf").string() + " --base world --tip " + tip + " --data " +
           (dir_ / "in").string() + " --dt 0.005";
  }

  fs::path dir_;
};

TEST_F(RbdCliTest, AppendsTorquesThatMatchTheClosedForm) {
  const CliRun run = RunCli(Base() + " --out " + (dir_ / "out").string() + " --json");
  ASSERT_EQ(run.exit_code, 0) << run.out;
  const dynid::data::Trajectory t =
      dynid::data::ReadTextFile((dir_ / "out" / "swing.txt").string(), {}, nullptr);
  ASSERT_EQ(t.columns.size(), 8u);
  EXPECT_EQ(t.columns[6], "tau_rbd_j1");
  EXPECT_EQ(t.columns[7], "tau_rbd_j2");
  ASSERT_EQ(t.rows(), 400);
  // q̈ by central differences: O(dt²) error, ~1e-4 Nm here (second-order one-sided at the ends).
  const Eigen::MatrixXd error = t.values.middleCols(6, 2) - t.values.middleCols(4, 2);
  EXPECT_LT(error.cwiseAbs().maxCoeff(), 2e-3);
  EXPECT_GT(error.cwiseAbs().maxCoeff(), 0.0);  // the differences are not exact
  const std::string json_text = run.out.substr(run.out.find("{\n"));
  const nlohmann::json json = nlohmann::json::parse(json_text);
  EXPECT_EQ(json["outputs"], nlohmann::json({"j1", "j2"}));
  EXPECT_GT(json["r2_global"].get<double>(), 0.99999);
  EXPECT_LT(json["mae_mean"].get<double>(), 1e-3);
  EXPECT_EQ(json["per_file"]["swing.txt"]["mae"].size(), 2u);
  EXPECT_THAT(json["qdd"].get<std::string>(), HasSubstr("central differences of vel_{joint}"));
}

// Issue 18 item 12: with --report and --json, stdout is the JSON document alone (it parses
// whole) and the text report goes to stderr.
TEST_F(RbdCliTest, JsonWithReportKeepsStdoutOneDocument) {
  const dynid::test_support::CliSplitRun run =
      dynid::test_support::RunDynidSplit("rbd " + Base() + " --report --json");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  ASSERT_EQ(run.out.front(), '{') << run.out;
  const nlohmann::json json = nlohmann::json::parse(run.out);
  EXPECT_EQ(json["samples"], 400);
  EXPECT_EQ(json["outputs"], nlohmann::json({"j1", "j2"}));
  EXPECT_THAT(run.err, HasSubstr("swing.txt\n  joint          MAE [Nm]  RMSE [Nm]         r2\n"));
  EXPECT_THAT(run.err, HasSubstr("all 1 files (400 samples)\n"));
  // Without --json the report is on stdout.
  const dynid::test_support::CliSplitRun text =
      dynid::test_support::RunDynidSplit("rbd " + Base() + " --report");
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_THAT(text.out, HasSubstr("all 1 files (400 samples)\n"));
  EXPECT_THAT(text.err, ::testing::Not(HasSubstr("MAE [Nm]")));
}

TEST_F(RbdCliTest, ParameterFileAddsViscousFriction) {
  std::ofstream(dir_ / "p.json") << R"({"parameters": {"j1.fv": {"value": 2.0}}})";
  const CliRun run = RunCli(Base() + " --out " + (dir_ / "out").string() + " --params " +
                            (dir_ / "p.json").string());
  ASSERT_EQ(run.exit_code, 0) << run.out;
  EXPECT_THAT(run.out, HasSubstr("1 parameters from"));
  const dynid::data::Trajectory t =
      dynid::data::ReadTextFile((dir_ / "out" / "swing.txt").string(), {}, nullptr);
  // τ_1 gains 2 q̇_1; τ_2 is unchanged.
  const Eigen::VectorXd extra = t.values.col(6) - t.values.col(4) - 2.0 * t.values.col(2);
  EXPECT_LT(extra.cwiseAbs().maxCoeff(), 2e-3);
  EXPECT_LT((t.values.col(7) - t.values.col(5)).cwiseAbs().maxCoeff(), 2e-3);
}

TEST_F(RbdCliTest, BadInputsAreNamed) {
  std::ofstream(dir_ / "bad.json") << R"({"parameters": {"j1.mass": {"value": 2.0}}})";
  CliRun run = RunCli(Base() + " --json --params " + (dir_ / "bad.json").string());
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.out, HasSubstr("dynid: error: " + (dir_ / "bad.json").string() +
                                 ": unknown parameter 'j1.mass' (the model's are like 'j1.m')"));
  run = RunCli(Base() + " --json --tau effort_{joint}");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.out, HasSubstr("effort_j1"));
  run = RunCli(Base() + " --json --q angle");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.out, HasSubstr("dynid: error: column pattern 'angle' has no {joint}"));
  run = RunCli(Base("nowhere") + " --json");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.out, HasSubstr("tip link 'nowhere' is not in the URDF (robot 'two_link')"));
  run = RunCli(Base() + " --out " + (dir_ / "in").string());
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.out, HasSubstr("refusing to overwrite an input file"));
}

}  // namespace
