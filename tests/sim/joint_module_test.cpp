#include "dynid/sim/joint_module.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstring>
#include <fstream>
#include <numbers>
#include <sstream>

#include "common/cli.h"
#include "common/error_message.h"
#include "common/temp_dir.h"
#include "dynid/data/reader.h"
#include "dynid/ident/fourier_trajectory.h"
#include "dynid/ident/friction.h"
#include "dynid/sim/simulate.h"

namespace dynid::sim {
namespace {

using test_support::ErrorMessage;
using test_support::FreshTestDir;
using test_support::RunDynid;

JointModuleOptions Short(double duration) {
  JointModuleOptions o;
  o.duration = duration;
  o.brake_voltages = {};
  o.write_validation = false;
  return o;
}

void WriteText(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path) << text;
}

TEST(JointModuleSimTest, SameSeedSameBitsOtherSeedOtherNoise) {
  JointModuleOptions o = Short(1.0);
  o.brake_voltages = {3.0};
  const JointModuleResult a = SimulateJointModule(o);
  const JointModuleResult b = SimulateJointModule(o);
  ASSERT_EQ(a.dataset.trajectories.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    const Eigen::MatrixXd& x = a.dataset.trajectories[i].values;
    const Eigen::MatrixXd& y = b.dataset.trajectories[i].values;
    ASSERT_EQ(x.rows(), 1001);
    EXPECT_EQ(std::memcmp(x.data(), y.data(), sizeof(double) * static_cast<size_t>(x.size())), 0);
  }
  o.seed = 2;
  const JointModuleResult c = SimulateJointModule(o);
  EXPECT_NE(a.dataset.trajectories[0].Column("current")(10),
            c.dataset.trajectories[0].Column("current")(10));
}

TEST(JointModuleSimTest, DefaultExcitationsReachTheStudysVelocityLimits) {
  // The study's identification and validation trajectories reach π/3 and π/6 rad/s (Section 5.1).
  const JointModuleOptions o;
  for (const auto& [e, limit] : {std::pair{&o.identification, std::numbers::pi / 3},
                                 {&o.validation, std::numbers::pi / 6}}) {
    const ExcitationSignal s(*e);
    double peak = 0.0, q, qd, qdd;
    for (int k = 0; k <= 10000; ++k) {
      s.Evaluate(k * 1e-3, &q, &qd, &qdd);
      peak = std::max(peak, std::abs(qd));
    }
    EXPECT_NEAR(peak, limit, 2e-4);
    s.Evaluate(0.0, &q, &qd, &qdd);
    EXPECT_NEAR(qd, 0.0, 1e-12);
    EXPECT_NEAR(qdd, 0.0, 1e-12);
  }
}

TEST(JointModuleSimTest, ControllerTracksWithinTwoMilliradians) {
  const JointModuleResult r = SimulateJointModule(Short(10.0));
  const data::Trajectory& t = r.dataset.trajectories[0];
  const ExcitationSignal s(JointModuleOptions().identification);
  double worst = 0.0;
  for (Eigen::Index k = 0; k < t.rows(); ++k) {
    double q, qd, qdd;
    s.Evaluate(t.values(k, 0), &q, &qd, &qdd);
    worst = std::max(worst, std::abs(t.values(k, 1) - q));
  }
  EXPECT_LT(worst, 2e-3);
  EXPECT_GT(worst, 1e-6);  // the encoder quantisation alone is 3.1e-6 rad
}

TEST(JointModuleSimTest, BrakeTorqueFollowsItsVoltage) {
  // Once the brake has settled (5 T_b) and the joint slides (|q̇| ≫ ε_b), |τ_b| = k_b V.
  JointModuleOptions o = Short(6.0);
  o.brake_voltages = {2.0, 5.0};
  o.sensors.torque_noise = 0.0;
  const JointModuleResult r = SimulateJointModule(o);
  for (size_t i = 1; i < 3; ++i) {
    const data::Trajectory& t = r.dataset.trajectories[i];
    const double v = o.brake_voltages[i - 1];
    int checked = 0;
    for (Eigen::Index k = 500; k < t.rows(); ++k) {
      if (std::abs(t.values(k, 2)) < 0.2) continue;
      EXPECT_NEAR(std::abs(t.values(k, 5)), o.plant.brake_torque_per_volt * v, 1e-3 * v) << k;
      EXPECT_LT(t.values(k, 5) * t.values(k, 2), 0.0);  // opposes the motion
      ++checked;
    }
    EXPECT_GT(checked, 1000);
  }
}

TEST(JointModuleSimTest, LoggedSignalsSatisfyThePlantEquation) {
  // Without noise K_t i = I q̈ + τ_f(q̇) − τ_b at every sample, with the load-dependent friction.
  JointModuleOptions o = Short(2.0);
  o.brake_voltages = {4.0};
  o.plant.load_friction = 0.1;
  o.sensors = {1e12, 0.0, 0.0, 0.0, 0.0};
  const JointModuleResult r = SimulateJointModule(o);
  const JointModulePlant& p = o.plant;
  const data::Trajectory& t = r.dataset.trajectories[1];
  ident::SignOptions sign{ident::SignMode::kTanh, p.sign_epsilon};
  for (Eigen::Index k = 0; k < t.rows(); k += 7) {
    const double qd = t.values(k, 2), qdd = t.values(k, 3), i = t.values(k, 4), tb = t.values(k, 5);
    const double load = p.load_friction * std::abs(tb);
    const double decay = ident::StribeckDecay(qd, p.stribeck_velocity, p.stribeck_exponent);
    const double friction =
        (p.coulomb + load + (p.static_friction - p.coulomb) * decay) * ident::Sign(qd, sign) +
        p.viscous * qd;
    EXPECT_NEAR(p.torque_constant * i, p.Inertia() * qdd + friction - tb, 1e-9) << k;
  }
}

TEST(JointModuleSimTest, ExciteCsvIsInterpolatedAndRepeated) {
  // A `dynid excite`-style file sampled at 100 Hz from a known series: the Hermite interpolation
  // reproduces the series between the samples to O(h⁴) and repeats it after one period.
  const std::filesystem::path dir = FreshTestDir("sim_excite");
  const JointModuleExcitation e = JointModuleOptions().identification;
  const ident::FourierTrajectory f(e.period, Eigen::Map<const Eigen::MatrixXd>(e.a.data(), 1, 3),
                                   Eigen::Map<const Eigen::MatrixXd>(e.b.data(), 1, 3),
                                   Eigen::VectorXd::Constant(1, 0.2));
  std::ostringstream csv;
  csv.precision(17);
  csv << "t,q_joint,qd_joint,qdd_joint\n";
  const ident::TrajectorySamples s = f.SampleAtRate(100.0);
  for (Eigen::Index k = 0; k < s.t.size(); ++k) {
    csv << s.t(k) << "," << s.q(k, 0) << "," << s.qd(k, 0) << "," << s.qdd(k, 0) << "\n";
  }
  WriteText(dir / "excite.csv", csv.str());
  JointModuleExcitation from_file;
  from_file.file = (dir / "excite.csv").string();
  const ExcitationSignal sig(from_file);
  EXPECT_DOUBLE_EQ(sig.period(), 10.0);
  for (double t : {0.0123, 3.4567, 9.999}) {
    double q, qd, qdd;
    sig.Evaluate(t + 10.0, &q, &qd, &qdd);
    Eigen::VectorXd vq(1), vqd(1), vqdd(1);
    f.Evaluate(t, &vq, &vqd, &vqdd);
    EXPECT_NEAR(q, vq(0), 1e-7);
    EXPECT_NEAR(qd, vqd(0), 1e-6);
    EXPECT_NEAR(qdd, vqdd(0), 1e-3);
  }
}

// `dynid simulate joint_module` then `dynid identify` on its output: the identified Stribeck
// parameters (current units) lie within 3 of their reported standard errors of the truth.
TEST(JointModuleSimTest, IdentifyRecoversTheTruthWithinThreeSigma) {
  const std::filesystem::path dir = FreshTestDir("sim_jm_ident");
  const std::string out = (dir / "run").string();
  const auto sim = RunDynid("simulate joint_module --quiet --out '" + out +
                            "' --set recordings.duration=20 --set 'brake.voltages=[]' --set "
                            "recordings.seed=3");
  ASSERT_EQ(sim.exit_code, 0) << sim.out;
  std::ifstream truth_in(dir / "run" / "truth.json");
  const nlohmann::json truth = nlohmann::json::parse(truth_in)["identify_current_units"];
  WriteText(dir / "identify.toml",
            "[model]\nkind = \"single_joint\"\nfriction = \"stribeck\"\nsign = \"tanh\"\n"
            "sign_epsilon = 0.01\n[data]\ndir = \"run\"\nfiles = [\"identification.csv\"]\n"
            "q = \"q_joint\"\nqd = \"qd_joint\"\nqdd = \"qdd_joint\"\ntau = \"current\"\n"
            "[validation]\ndir = \"run\"\nfiles = [\"validation.csv\"]\n");
  const auto id = RunDynid("identify --json --config '" + (dir / "identify.toml").string() + "'");
  ASSERT_EQ(id.exit_code, 0) << id.out;
  const nlohmann::json result = nlohmann::json::parse(id.out);
  for (const char* name : {"I", "f_c", "f_s", "f_v", "v_s", "delta"}) {
    const double value = result["parameters"][name]["value"];
    const double se = result["parameters"][name]["std_error"];
    const double z = (value - truth[name].get<double>()) / se;
    EXPECT_LT(std::abs(z), 3.0) << name << " = " << value << " ± " << se << ", truth "
                                << truth[name];
    EXPECT_LT(se, 0.05 * std::abs(truth[name].get<double>())) << name;
  }
  EXPECT_GT(result["validation"]["r2"].get<double>(), 0.99);
}

TEST(JointModuleSimTest, BadConfigurationsGiveOneClearError) {
  const std::filesystem::path dir = FreshTestDir("sim_jm_bad");
  WriteText(dir / "a.toml", "[plant]\ninertia = 0.3\n");
  SimulateRequest r{"joint_module", (dir / "a.toml").string(), {}, (dir / "out").string(), false};
  const std::string unknown = ErrorMessage([&] { RunSimulate(r); });
  EXPECT_EQ(unknown.rfind((dir / "a.toml").string() + ":2:11: unknown key 'plant.inertia'", 0), 0u)
      << unknown;
  WriteText(dir / "b.toml", "[plant]\nviscous = -1.0\n");
  r.config = (dir / "b.toml").string();
  EXPECT_EQ(ErrorMessage([&] { RunSimulate(r); }),
            (dir / "b.toml").string() +
                ":2:11: key 'plant.viscous' must be finite and in [0, inf], got -1");
  WriteText(dir / "c.toml", "[identification]\na = [0.1, -0.1]\n");
  r.config = (dir / "c.toml").string();
  EXPECT_EQ(ErrorMessage([&] { RunSimulate(r); }),
            (dir / "c.toml").string() +
                ": an excitation needs as many a as b coefficients (got 2 and 3)");
  r.robot = "crane";
  EXPECT_EQ(ErrorMessage([&] { RunSimulate(r); }).rfind("unknown robot 'crane' (robots: ", 0), 0u);
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
}

}  // namespace
}  // namespace dynid::sim
