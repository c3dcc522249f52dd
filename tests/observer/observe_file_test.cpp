#include "dynid/observer/observe_file.h"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>

#include "common/cli.h"
#include "common/error_message.h"
#include "common/temp_dir.h"

namespace dynid::observer {
namespace {

namespace fs = std::filesystem;
using test_support::ErrorMessage;
using ::testing::HasSubstr;

// τ̂_f = [f_c + (f_s − f_c) exp(−|q̇/v_s|^δ)] tanh(q̇/ε) + f_v q̇ + offset, by hand at
// q̇ = 0.1: exp(−(0.1/0.05)^2) = exp(−4) = 0.018315639, tanh(10) = 0.99999999587.
TEST(StribeckJointModel, FrictionByHand) {
  StribeckJointModel::Parameters p{.inertia = 0.05,
                                   .f_c = 0.3,
                                   .f_v = 0.6,
                                   .f_s = 0.4,
                                   .v_s = 0.05,
                                   .delta = 2.0,
                                   .sign_epsilon = 0.01,
                                   .offset = 0.02};
  const StribeckJointModel m(p);
  Eigen::VectorXd tau_f;
  m.Friction(Eigen::VectorXd::Zero(1), Eigen::VectorXd::Constant(1, 0.1), &tau_f);
  EXPECT_NEAR(tau_f(0), (0.3 + 0.1 * 0.018315638888734) * 0.99999999587769 + 0.06 + 0.02, 1e-12);
  p.sign_epsilon = 0.0;  // sgn
  p.f_s = p.f_c;         // Coulomb–viscous
  p.offset = 0.0;
  StribeckJointModel(p).Friction(Eigen::VectorXd::Zero(1), Eigen::VectorXd::Constant(1, -0.1),
                                 &tau_f);
  EXPECT_NEAR(tau_f(0), -0.3 - 0.06, 1e-15);
}

class ObserveFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // A joint on a sinusoid, τ = I q̈ + τ_f(q̇) − τ_ext with a 0.5 step of τ_ext at t = 1 s
    // (M q̈ + τ_f = τ + τ_ext), 1 kHz for 3 s.
    std::ofstream f(dir_ / "rec.csv");
    f << "t,q_joint,qd_joint,current,brake\n";
    const double I = 0.05, fc = 0.3, fv = 0.6, w = 2.0;
    for (int k = 0; k < 3000; ++k) {
      const double t = k * 1e-3;
      const double q = std::sin(w * t), qd = w * std::cos(w * t), qdd = -w * w * std::sin(w * t);
      const double ext = t >= 1.0 ? 0.5 : 0.0;
      const double sgn = qd > 0 ? 1.0 : (qd < 0 ? -1.0 : 0.0);
      const double tau = I * qdd + fc * sgn + fv * qd - ext;
      f << fmt::format("{:.17g},{:.17g},{:.17g},{:.17g},{:.17g}\n", t, q, qd, tau, ext);
    }
    std::ofstream(dir_ / "id.json")
        << R"({"parameters": {"I": {"value": 0.05}, "f_c": {"value": 0.3}, "f_v": {"value": 0.6}}})";
  }
  test_support::TempDir temp_{"dynid_observe"};  // removed after the test
  fs::path dir_ = temp_.path();
};

// The residual follows τ_ext through ṙ = K_O (τ_ext − r): 1 − exp(−K_O (t − 1)) after the
// step. With K_O = 50, 5 time constants after the step r is within exp(−5) of 0.5.
TEST_F(ObserveFileTest, ResidualFollowsTheExternalTorque) {
  ObserveFileOptions o;
  o.data = (dir_ / "rec.csv").string();
  o.external = "brake";
  ReadIdentifiedParameters((dir_ / "id.json").string(), &o.model);
  EXPECT_EQ(o.model.f_s, 0.3);  // Coulomb–viscous: f_s = f_c
  o.gain = 50.0;
  o.threshold = 0.25;
  o.out = (dir_ / "r.csv").string();
  const ObserveFileSummary s = ObserveFile(o);
  EXPECT_EQ(s.samples, 3000);
  EXPECT_NEAR(s.dt, 1e-3, 1e-12);
  EXPECT_TRUE(s.contact);
  // |r| crosses 0.25 when 1 − exp(−50 (t − 1)) = 0.5: t = 1 + ln 2 / 50 = 1.01386 (±2 samples
  // for the discrete filter and the Euler sum).
  EXPECT_NEAR(s.contact_time, 1.0 + std::log(2.0) / 50.0, 2.5e-3);
  EXPECT_GT(s.r2, 0.9);
  std::ifstream in(dir_ / "r.csv");
  std::string header, line;
  std::getline(in, header);
  EXPECT_EQ(header, "t,r,r_scaled,brake");
  for (int k = 0; k <= 1100; ++k) std::getline(in, line);  // t = 1.100 s: 5 time constants
  std::stringstream ss(line);
  std::string t, r;
  std::getline(ss, t, ',');
  std::getline(ss, r, ',');
  EXPECT_NEAR(std::stod(t), 1.1, 1e-12);
  EXPECT_NEAR(std::stod(r), 0.5 * (1.0 - std::exp(-5.0)), 0.02);
}

TEST_F(ObserveFileTest, CommandLineWritesOneJsonDocument) {
  const auto r = test_support::RunDynid("observe --data '" + (dir_ / "rec.csv").string() +
                                        "' --params '" + (dir_ / "id.json").string() +
                                        "' --external brake --scale 2 --json 2>/dev/null");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["samples"], 3000);
  EXPECT_LT(j["r2"].get<double>(), 0.0);  // scaled by 2, the estimate is twice the truth
}

TEST_F(ObserveFileTest, ErrorsNameTheFileAndKey) {
  ObserveFileOptions o;
  o.data = (dir_ / "rec.csv").string();
  o.model.inertia = 0.05;
  o.tau = "torque";
  EXPECT_THAT(ErrorMessage([&] { ObserveFile(o); }), HasSubstr("torque"));
  EXPECT_THAT(ErrorMessage([&] { ObserveFile(o); }), HasSubstr("rec.csv"));
  o.tau = "current";
  o.gain = 2000.0;  // K_O dt = 2
  EXPECT_THAT(ErrorMessage([&] { ObserveFile(o); }), HasSubstr("K_O·dt < 1"));
  o.model.inertia = 0.0;
  EXPECT_THAT(ErrorMessage([&] { ObserveFile(o); }), HasSubstr("the inertia must be positive"));
  std::ofstream(dir_ / "bad.json") << R"({"parameters": {"I": {"value": 1}}})";
  StribeckJointModel::Parameters p;
  EXPECT_THAT(ErrorMessage([&] { ReadIdentifiedParameters((dir_ / "bad.json").string(), &p); }),
              HasSubstr("bad.json: parameters.f_c missing"));
}

// The figure of Figs. 12–13: the estimates on the residual file's time axis (a predict CSV's
// rows are its samples), their errors against the measured torque, every k-th sample drawn.
TEST_F(ObserveFileTest, FigureDrawsTheEstimatesAndTheirErrors) {
  ObserveFileOptions o;
  o.data = (dir_ / "rec.csv").string();
  o.external = "brake";
  ReadIdentifiedParameters((dir_ / "id.json").string(), &o.model);
  o.out = (dir_ / "r.csv").string();
  ObserveFile(o);
  {
    std::ofstream p(dir_ / "pred.csv");
    p << "row,brake_pred,brake\n";
    for (int k = 2; k < 2998; ++k) p << k << "," << (k >= 1000 ? 0.4 : 0.1) << ",0\n";
  }
  const std::vector<plot::Figure> f =
      ObserverFigures((dir_ / "r.csv").string(), {{"net", (dir_ / "pred.csv").string()}});
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].file, "external_torque");
  ASSERT_EQ(f[0].panels.size(), 2u);
  const auto& values = f[0].panels[0].series;
  ASSERT_EQ(values.size(), 3u);  // measured, MOB, net
  EXPECT_EQ(values[0].label, "measured");
  EXPECT_EQ(values[1].label, "MOB");
  EXPECT_EQ(values[2].label, "net");
  EXPECT_EQ(values[0].x.size(), 3000u);  // under 5,000 points: every sample
  EXPECT_EQ(values[2].x.size(), 2996u);  // the rows the estimate has
  EXPECT_DOUBLE_EQ(values[2].x.front(), 0.002);
  // The errors: the net's estimate minus the measured 0 / 0.5 step.
  const auto& net_error = f[0].panels[1].series[1];
  EXPECT_EQ(net_error.label, "net");
  EXPECT_NEAR(net_error.y.front(), 0.1, 1e-12);
  EXPECT_NEAR(net_error.y.back(), 0.4 - 0.5, 1e-12);

  std::ofstream(dir_ / "bad.csv") << "row,brake\n1,2\n";
  EXPECT_THAT(ErrorMessage([&] {
                ObserverFigures((dir_ / "r.csv").string(), {{"net", (dir_ / "bad.csv").string()}});
              }),
              HasSubstr("expected the columns row and <output>_pred"));
  std::ofstream(dir_ / "far.csv") << "row,y_pred\n5000,1\n";
  EXPECT_THAT(ErrorMessage([&] {
                ObserverFigures((dir_ / "r.csv").string(), {{"net", (dir_ / "far.csv").string()}});
              }),
              HasSubstr("row 5000 is outside the 3000 samples"));
}

}  // namespace
}  // namespace dynid::observer
