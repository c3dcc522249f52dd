#include "dynid/sim/hexapod_baseline.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "common/error_message.h"
#include "common/temp_dir.h"
#include "dynid/data/columns.h"
#include "dynid/data/reader.h"
#include "dynid/rbd/algorithms.h"
#include "dynid/rbd/data.h"
#include "dynid/sim/common.h"

namespace dynid::sim {
namespace {

namespace fs = std::filesystem;
using test_support::ErrorMessage;
using ::testing::HasSubstr;

// Samples on a quadratic in time fix the fitted state exactly; from it, the prediction is the
// Euler integration of the leg and its servos written out here on its own (no dry friction:
// static_friction = 0), to rounding.
TEST(HexapodBaselineTest, PredictionIsTheEulerIntegrationFromTheFittedState) {
  HexapodLegOptions leg;
  leg.servo.static_friction = 0.0;
  const double dt = 0.01;
  HexapodBaseline baseline(leg, 4, 2, dt);
  ASSERT_EQ(baseline.steps(), 20);
  const Eigen::Vector3d q0(0.3, -0.4, 1.2), v0(0.5, -1.0, 0.8), a(2.0, 3.0, -4.0);
  Eigen::Matrix3Xd real(3, 4);
  for (int k = 0; k < 4; ++k) {
    const double t = (k - 3) * dt;
    real.col(k) = q0 + v0 * t + 0.5 * a * t * t;
  }
  const Eigen::Vector3d des(0.35, -0.45, 1.25);

  const rbd::Model model = HexapodLegModel(leg);
  rbd::Data data(model);
  const AX12Servo& s = leg.servo;
  Eigen::Vector3d q = q0, qd = v0;
  const double h = 1e-3;
  for (int step = 0; step < 20; ++step) {
    Eigen::Vector3d tau;
    for (int i = 0; i < 3; ++i) {
      const double volts =
          std::clamp(s.kp * (des(i) - Quantize(q(i), s.resolution)), -s.max_voltage, s.max_voltage);
      tau(i) = s.torque_constant / (s.resistance * s.gear_ratio) * volts -
               (s.rotor_damping + s.torque_constant * s.torque_constant / s.resistance) /
                   (s.gear_ratio * s.gear_ratio) * qd(i);
    }
    Eigen::Matrix3d m = rbd::MassMatrix(model, data, q);
    m += Eigen::Matrix3d::Identity() * s.rotor_inertia / (s.gear_ratio * s.gear_ratio);
    const Eigen::Vector3d g = rbd::NonLinearEffects(model, data, q, qd);
    qd += h * m.inverse() * (tau - g);
    q += h * qd;
  }
  const Eigen::Vector3d predicted = baseline.Predict(real, des);
  EXPECT_LT((predicted - q).cwiseAbs().maxCoeff(), 1e-12) << predicted.transpose() << "\n"
                                                          << q.transpose();
  // The servos pull towards the command: 20 ms on, every joint is nearer to it than the
  // free motion q0 + v0 t + a t²/2 would take it.
  const double t = 0.02;
  const Eigen::Vector3d free = q0 + v0 * t + 0.5 * a * t * t;
  for (int i = 0; i < 3; ++i) EXPECT_NE(predicted(i), free(i));
}

// Simulated recordings written as `dynid simulate` writes them.
fs::path Simulate(const fs::path& dir, const std::string& preset, int samples) {
  HexapodLegOptions o;
  o.preset = StringToHexapodLegPreset(preset);
  o.ApplyPreset();
  o.samples = samples;
  const HexapodLegResult r = SimulateHexapodLeg(o);
  WriteRecordings(r.dataset, (dir / preset).string(), "hexapod_leg.h5", o.output, r.truth);
  return dir / preset;
}

// On the simulated leg the baseline predicts θ_real two samples ahead far better than holding
// the last measurement; on a leg with a rubber band, which its nominal parameters do not know,
// worse than on the vanilla leg (the study's point about non-stationary legs).
TEST(HexapodBaselineTest, PredictsTheSimulatedLegAndMissesItsModification) {
  const fs::path dir = test_support::FreshTestDir("dynid_hexapod_baseline");
  HexapodBaselineOptions o;
  o.data = {Simulate(dir, "vanilla", 3000).string()};
  const HexapodBaselineSummary s = RunHexapodBaseline(o);
  ASSERT_EQ(s.predictions, 3000 - 5);  // rows with 4 samples before and 2 after
  ASSERT_EQ(s.per_file.size(), 1u);
  EXPECT_EQ(s.outputs,
            (std::vector<std::string>{"theta_real_coxa", "theta_real_femur", "theta_real_tibia"}));
  // Holding the last measurement, on the same samples.
  const data::Dataset d = data::ReadDataset(o.data, {}, nullptr);
  const Eigen::MatrixXd real =
      data::JointColumns(d.trajectories[0], "theta_real_{joint}", {"coxa", "femur", "tibia"});
  const double hold =
      (real.bottomRows(2995) - real.middleRows(3, 2995)).cwiseAbs().colwise().mean().sum();
  EXPECT_LT(s.overall.mae_cumulative, 0.3 * hold) << s.Report();
  EXPECT_NEAR(s.overall.mae_cumulative, s.overall.mae[0] + s.overall.mae[1] + s.overall.mae[2],
              1e-15);
  EXPECT_GT(s.microseconds_per_prediction, 0.0);
  const nlohmann::ordered_json j = s.ToJson();
  EXPECT_EQ(j["predictions"], 2995);
  EXPECT_DOUBLE_EQ(j["mae_cumulative"].get<double>(), s.overall.mae_cumulative);

  o.data = {Simulate(dir, "rubber_t", 3000).string()};
  const HexapodBaselineSummary rubber = RunHexapodBaseline(o);
  EXPECT_GT(rubber.overall.mae_cumulative, 1.2 * s.overall.mae_cumulative) << rubber.Report();
  // The same keys as `dynid simulate` set the model's parameters: the band, given, helps.
  o.overrides = {"preset=\"rubber_t\""};
  const HexapodBaselineSummary told = RunHexapodBaseline(o);
  EXPECT_LT(told.overall.mae_cumulative, rubber.overall.mae_cumulative) << told.Report();
  fs::remove_all(dir);
}

// A still leg commanded 1 rad away: the saturated coxa servo moves it 0.035 rad in the 20 ms
// predicted (armature and damping limit it), so a threshold below that detects the first
// predicted row and one above it never does.
TEST(HexapodBaselineTest, ThresholdGivesTheFirstRowWhoseErrorExceedsIt) {
  const fs::path dir = test_support::FreshTestDir("dynid_hexapod_baseline_rest");
  {
    std::ofstream f(dir / "rest.csv");
    f << "t,theta_des_coxa,theta_des_femur,theta_des_tibia,theta_real_coxa,theta_real_femur,"
         "theta_real_tibia\n";
    for (int k = 0; k < 10; ++k) f << k * 0.01 << ",1,0,1.5,0,0,1.5\n";
  }
  HexapodBaselineOptions o;
  o.data = {(dir / "rest.csv").string()};
  o.threshold = 0.03;
  const HexapodBaselineSummary low = RunHexapodBaseline(o);
  ASSERT_EQ(low.exceeds_row.size(), 1u);
  EXPECT_EQ(low.exceeds_row[0], 5);  // rows 0-3 measured, row 5 the first predicted
  EXPECT_NEAR(low.overall.mae[0], 0.035, 0.002);
  o.threshold = 0.04;
  EXPECT_EQ(RunHexapodBaseline(o).exceeds_row[0], -1);
  EXPECT_EQ(RunHexapodBaseline(o).ToJson()["per_file"]["rest.csv"]["exceeds_row"], -1);
  fs::remove_all(dir);
}

TEST(HexapodBaselineTest, BadInputNamesTheProblem) {
  const fs::path dir = test_support::FreshTestDir("dynid_hexapod_baseline_bad");
  HexapodBaselineOptions o;
  o.data = {Simulate(dir, "vanilla", 200).string()};
  o.history = 1;
  EXPECT_EQ(ErrorMessage([&] { RunHexapodBaseline(o); }), "--history must be >= 2, got 1");
  o.history = 4;
  o.real = "theta_{joint}_measured";
  EXPECT_THAT(ErrorMessage([&] { RunHexapodBaseline(o); }), HasSubstr("theta_coxa_measured"));
  o.real = "theta_real_{joint}";
  o.overrides = {"leg.tibia_lenght=0.1"};
  EXPECT_THAT(ErrorMessage([&] { RunHexapodBaseline(o); }), HasSubstr("tibia_lenght"));
  o.overrides = {};
  o.horizon = 300;
  EXPECT_THAT(ErrorMessage([&] { RunHexapodBaseline(o); }),
              HasSubstr("200 rows; the baseline needs more than history + horizon = 303"));
  fs::remove_all(dir);
}

// --on-bad-row (HexapodBaselineOptions::on_bad_row, a data::OnBadRow): a short row stops the
// baseline with its line (kError) or is dropped (kSkip), which leaves the threshold test's
// numbers: 10 rows, 5 predictions, coxa MAE 0.035.
TEST(HexapodBaselineTest, OnBadRowErrorStopsAndSkipDropsAShortRow) {
  const fs::path dir = test_support::FreshTestDir("dynid_hexapod_baseline_bad_row");
  {
    std::ofstream f(dir / "rest.csv");
    f << "t,theta_des_coxa,theta_des_femur,theta_des_tibia,theta_real_coxa,theta_real_femur,"
         "theta_real_tibia\n";
    for (int k = 0; k < 10; ++k) f << k * 0.01 << ",1,0,1.5,0,0,1.5\n";
    f << "0.1,1,0\n";
  }
  HexapodBaselineOptions o;
  o.data = {(dir / "rest.csv").string()};
  EXPECT_EQ(o.on_bad_row, data::OnBadRow::kError);
  EXPECT_THAT(ErrorMessage([&] { RunHexapodBaseline(o); }),
              HasSubstr("rest.csv:12: expected 7 fields, found 3"));
  o.on_bad_row = data::OnBadRow::kSkip;
  const HexapodBaselineSummary s = RunHexapodBaseline(o);
  EXPECT_EQ(s.predictions, 5);
  EXPECT_NEAR(s.overall.mae[0], 0.035, 0.002);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace dynid::sim
