#include "dynid/ident/identify.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <unistd.h>
#include "common/temp_dir.h"

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>

#include "common/cli.h"
#include "common/error_message.h"
#include "dynid/core/error.h"
#include "dynid/ident/excitation.h"
#include "dynid/rbd/algorithms.h"
#include "dynid/rbd/data.h"
#include "dynid/rbd/urdf.h"
#include "ident/excitation_internal.h"
#include "test_signals.h"

namespace dynid::ident {
namespace {

namespace fs = std::filesystem;

// A temporary folder with a synthetic joint recording: τ from known parameters
// (I = 0.05, f_c = 0.1, f_v = 0.02, offset = 0.03) plus σ = 0.005 Gaussian noise.
class IdentifyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test_support::FreshTestDir("dynid_identify_test");
    fs::create_directories(dir_ / "data");
    WriteRecording(dir_ / "data" / "train.csv", 0.0, 1);
    WriteRecording(dir_ / "data" / "valid.csv", 0.9, 2);
  }
  void TearDown() override { fs::remove_all(dir_); }

  void WriteRecording(const fs::path& path, double phase, unsigned seed) {
    const testing::JointSignal s = testing::SumOfSines(10.0, 200.0, phase);
    JointModuleOptions options;
    options.offset = true;
    Eigen::VectorXd truth(4);
    truth << 0.05, 0.1, 0.02, 0.03;
    const Eigen::VectorXd tau = PredictJointModule(options, truth, s.qd, s.qdd) +
                                testing::GaussianNoise(s.qd.size(), 0.005, seed);
    std::ofstream out(path);
    out << "t,q,qd,qdd,current\n";
    for (Eigen::Index i = 0; i < s.t.size(); ++i) {
      out << fmt::format("{:.17g},{:.17g},{:.17g},{:.17g},{:.17g}\n", s.t(i), s.q(i), s.qd(i),
                         s.qdd(i), tau(i));
    }
  }
  std::string WriteConfig(const std::string& text) {
    const fs::path path = dir_ / "identify.toml";
    std::ofstream(path) << text;
    return path.string();
  }

  fs::path dir_;
};

constexpr const char* kConfig = R"([model]
kind = "single_joint"
friction = "coulomb_viscous"
offset = true
[data]
dir = "data"
files = ["train.csv"]
tau = "current"
[validation]
dir = "data"
files = ["valid.csv"]
)";

TEST_F(IdentifyTest, IdentifiesFromConfiguredFiles) {
  const IdentifyConfig config = LoadIdentifyConfig(WriteConfig(kConfig));
  EXPECT_EQ(config.files, std::vector<std::string>{(dir_ / "data" / "train.csv").string()});
  const IdentifyResult result = RunIdentify(config);
  const nlohmann::json& p = result.json["parameters"];
  // Truth within 4 standard errors, and the standard errors are those of the summary.
  for (const auto& [name, truth] : std::vector<std::pair<std::string, double>>{
           {"I", 0.05}, {"f_c", 0.1}, {"f_v", 0.02}, {"offset", 0.03}}) {
    const double value = p[name]["value"], se = p[name]["std_error"];
    EXPECT_LT(std::abs(value - truth), 4 * se) << name;
    EXPECT_GT(se, 0.0);
  }
  EXPECT_NEAR(result.json["rmse"].get<double>(), 0.005, 5e-4);
  EXPECT_GT(result.json["r2"].get<double>(), 0.99);
  EXPECT_NEAR(result.json["validation"]["rmse"].get<double>(), 0.005, 5e-4);
  EXPECT_NE(result.report.find("Ceres Solver Report"), std::string::npos);
}

// Issue 18 item 10: the report and the JSON give the same iteration count; the per-sample CSV
// gives back the RMSE and the residual mean by hand; a missing offset and a negative friction
// coefficient are warned about, a sound fit is not.
TEST_F(IdentifyTest, ResidualsIterationsAndPlausibilityWarnings) {
  const IdentifyResult good = RunIdentify(LoadIdentifyConfig(WriteConfig(kConfig)));
  EXPECT_NE(good.report.find(fmt::format("Iterations: {} (after the initial evaluation)",
                                         good.json["iterations"].get<int>())),
            std::string::npos)
      << good.report;
  EXPECT_TRUE(good.warnings.empty()) << ::testing::PrintToString(good.warnings);
  const std::string csv = ResidualsCsv(good);
  std::istringstream rows(csv);
  std::string line;
  std::getline(rows, line);
  EXPECT_EQ(line, "sample,validation,measured,fitted,residual");
  int n = 0, n_val = 0;
  double sum = 0, sum_sq = 0;
  while (std::getline(rows, line)) {
    std::array<double, 5> v{};
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf,%lf", &v[0], &v[1], &v[2], &v[3], &v[4]),
              5)
        << line;
    EXPECT_DOUBLE_EQ(v[4], v[2] - v[3]);
    if (v[1] == 1.0) {
      ++n_val;
      continue;
    }
    EXPECT_EQ(v[0], n);
    ++n;
    sum += v[4];
    sum_sq += v[4] * v[4];
  }
  EXPECT_EQ(n, good.json["num_samples"].get<int>());
  EXPECT_EQ(n_val, good.json["validation"]["num_samples"].get<int>());
  EXPECT_NEAR(std::sqrt(sum_sq / n), good.json["rmse"].get<double>(), 1e-12);
  EXPECT_NEAR(sum / n, good.json["residual_mean"].get<double>(), 1e-12);

  // dynid plot identify (item 11): the figure holds the CSV's columns, drawn by the program.
  const fs::path csv_path = dir_ / "residuals.csv";
  std::ofstream(csv_path) << csv;
  const std::vector<plot::Figure> figures = IdentifyFigures(csv_path.string());
  ASSERT_EQ(figures.size(), 1u);
  ASSERT_EQ(figures[0].panels.size(), 4u);
  EXPECT_EQ(figures[0].panels[0].title, "fit (identification)");
  EXPECT_EQ(figures[0].panels[3].title, "residuals (validation)");
  ASSERT_EQ(figures[0].panels[0].series.size(), 2u);
  EXPECT_EQ(figures[0].panels[0].series[1].y.size(), static_cast<size_t>(n));
  EXPECT_EQ(figures[0].panels[2].series[0].y.size(), static_cast<size_t>(n_val));
  for (Eigen::Index i = 0; i < n; ++i) {
    EXPECT_EQ(figures[0].panels[0].series[0].y[static_cast<size_t>(i)], good.measured(i));
    EXPECT_EQ(figures[0].panels[0].series[1].y[static_cast<size_t>(i)], good.fitted(i));
  }
  // A row is exactly 5 numbers (blanks and a CRLF line end allowed); trailing text is refused.
  const std::string header = "sample,validation,measured,fitted,residual\n";
  std::ofstream(dir_ / "crlf.csv") << header << "0, 0,1.5,1.25,0.25\r\n";
  EXPECT_EQ(IdentifyFigures((dir_ / "crlf.csv").string())[0].panels[0].series[0].y.at(0), 1.5);
  std::ofstream(dir_ / "junk.csv") << header << "0,0,1.5,1.25,0.25x\n";
  const std::string junk =
      test_support::ErrorMessage([&] { IdentifyFigures((dir_ / "junk.csv").string()); });
  EXPECT_NE(junk.find("junk.csv:2: expected 5 numbers"), std::string::npos) << junk;
  const std::string cmd = std::string("'") + DYNID_CLI_PATH + "' plot identify '" +
                          csv_path.string() + "' --out '" + (dir_ / "figs").string() + "' 2>&1";
  const test_support::CliRun plotted = test_support::RunShell(cmd);
  ASSERT_EQ(plotted.exit_code, 0) << plotted.out;
  std::ifstream svg_in(dir_ / "figs" / "identification.svg");
  const std::string svg((std::istreambuf_iterator<char>(svg_in)), std::istreambuf_iterator<char>());
  for (const char* id : {"panel-3", "series-0-1", "series-3-0"}) {
    EXPECT_NE(svg.find(std::string("id=\"") + id + "\""), std::string::npos) << id;
  }

  // The recording has offset 0.03 (noise σ = 0.005): without it the residuals keep the bias.
  std::string text = kConfig;
  text.replace(text.find("offset = true"), 13, "offset = false");
  const IdentifyResult biased = RunIdentify(LoadIdentifyConfig(WriteConfig(text)));
  ASSERT_EQ(biased.warnings.size(), 1u) << ::testing::PrintToString(biased.warnings);
  EXPECT_EQ(biased.warnings[0].rfind("the residual mean 0.0", 0), 0u) << biased.warnings[0];
  EXPECT_NE(biased.warnings[0].find("a constant bias the model lacks; set [model] offset = true"),
            std::string::npos)
      << biased.warnings[0];
  EXPECT_GT(std::abs(biased.json["residual_mean"].get<double>()), 0.01);

  // f_v = -0.02 in the data: the estimate is negative and is flagged.
  {
    const testing::JointSignal sig = testing::SumOfSines(10.0, 200.0, 0.0);
    JointModuleOptions options;
    options.offset = true;
    Eigen::VectorXd truth(4);
    truth << 0.05, 0.1, -0.02, 0.03;
    const Eigen::VectorXd tau = PredictJointModule(options, truth, sig.qd, sig.qdd) +
                                testing::GaussianNoise(sig.qd.size(), 0.005, 3);
    std::ofstream out(dir_ / "data" / "odd.csv");
    out << "t,q,qd,qdd,current\n";
    for (Eigen::Index i = 0; i < sig.t.size(); ++i) {
      out << fmt::format("{:.17g},{:.17g},{:.17g},{:.17g},{:.17g}\n", sig.t(i), sig.q(i), sig.qd(i),
                         sig.qdd(i), tau(i));
    }
  }
  text = kConfig;
  text.replace(text.find("files = [\"train.csv\"]"), 21, "files = [\"odd.csv\"]");
  const IdentifyResult odd = RunIdentify(LoadIdentifyConfig(WriteConfig(text)));
  ASSERT_EQ(odd.warnings.size(), 1u) << ::testing::PrintToString(odd.warnings);
  EXPECT_EQ(odd.warnings[0].rfind("f_v = -0.0", 0), 0u) << odd.warnings[0];
  EXPECT_NE(odd.warnings[0].find("is negative (std error "), std::string::npos) << odd.warnings[0];
  EXPECT_EQ(odd.json["warnings"].size(), 1u);
}

// Without a qdd column q̈ comes from central differences of qd over t; at 200 Hz on these
// smooth signals the error is O(h²) ≈ 1e-4 relative, so I stays within 1%.
TEST_F(IdentifyTest, DifferentiatesQdWhenQddIsAbsent) {
  std::string text = kConfig;
  text.replace(text.find("tau = \"current\""), 15, "tau = \"current\"\nqdd = \"qdd\"");
  const IdentifyResult exact = RunIdentify(LoadIdentifyConfig(WriteConfig(text)));
  text.replace(text.find("qdd = \"qdd\""), 11, "qdd = \"acc\"");
  try {
    RunIdentify(LoadIdentifyConfig(WriteConfig(text)));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), (dir_ / "data" / "train.csv").string() +
                                         ": no column named 'acc' (columns: t q qd qdd current)");
  }
  // Remove the qdd column from the files: the default name is then differentiated.
  for (const char* name : {"train.csv", "valid.csv"}) {
    const fs::path path = dir_ / "data" / name;
    std::ifstream in(path);
    std::string line, out;
    while (std::getline(in, line)) {
      const size_t a = line.find(',', line.find(',', line.find(',') + 1) + 1);
      const size_t b = line.find(',', a + 1);
      out += line.substr(0, a) + line.substr(b) + "\n";
    }
    in.close();
    std::ofstream(path) << out;
  }
  const IdentifyResult differentiated = RunIdentify(LoadIdentifyConfig(WriteConfig(kConfig)));
  const double I_exact = exact.json["parameters"]["I"]["value"];
  const double I_diff = differentiated.json["parameters"]["I"]["value"];
  EXPECT_NEAR(I_diff, I_exact, 0.01 * I_exact);
}

TEST_F(IdentifyTest, ErrorsNameKeyFileAndColumn) {
  std::string text = kConfig;
  text.replace(text.find("offset = true"), 13, "ofset = true");
  const std::string path = WriteConfig(text);
  try {
    LoadIdentifyConfig(path);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              path +
                  ":4:9: unknown key 'model.ofset' (known in [model]: delta_initial, friction, "
                  "kind, offset, sign, sign_epsilon, v_s_initial)");
  }
  text = kConfig;
  text.replace(text.find("tau = \"current\""), 15, "tau = \"torque\"");
  try {
    RunIdentify(LoadIdentifyConfig(WriteConfig(text)));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              (dir_ / "data" / "train.csv").string() +
                  ": no column named 'torque' (columns: t q qd qdd current)");
  }
  text = kConfig;
  text.replace(text.find("friction = \"coulomb_viscous\""), 28, "friction = \"lugre\"");
  const std::string bad_choice = WriteConfig(text);
  try {
    LoadIdentifyConfig(bad_choice);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              bad_choice +
                  ":3:12: key 'model.friction' is 'lugre', expected one of: coulomb_viscous, "
                  "stribeck");
  }
}

// The program end to end: `dynid identify --config … --json --out …`.
TEST_F(IdentifyTest, CommandLinePrintsAndWritesJson) {
  const std::string config = WriteConfig(kConfig);
  const fs::path out = dir_ / "params.json";
  const std::string command = fmt::format("'{}' identify --config '{}' --json --out '{}' 2>&1",
                                          DYNID_CLI_PATH, config, out.string());
  const test_support::CliRun run = test_support::RunShell(command);
  ASSERT_EQ(run.exit_code, 0) << run.out;
  const nlohmann::json printed = nlohmann::json::parse(run.out);
  std::ifstream in(out);
  const nlohmann::json written = nlohmann::json::parse(in);
  EXPECT_EQ(printed, written);
  EXPECT_NEAR(printed["parameters"]["I"]["value"].get<double>(), 0.05, 0.001);
  EXPECT_TRUE(printed.contains("validation"));
  // A bad key: one line on stderr, exit code 1.
  std::string bad = kConfig;
  bad += "[solver]\nloss = \"l1\"\n";
  const std::string bad_config = WriteConfig(bad);
  const test_support::CliRun refused = test_support::RunShell(
      fmt::format("'{}' identify --config '{}' 2>&1", DYNID_CLI_PATH, bad_config));
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_EQ(refused.out,
            "dynid: error: " + bad_config +
                ":13:8: key 'solver.loss' is 'l1', expected one of: none, huber, cauchy\n");
}

// The shipped experiment configuration parses (its data files are recordings not in the repo).
TEST(IdentifyExperimentConfig, JointModuleConfigLoads) {
  const IdentifyConfig config =
      LoadIdentifyConfig(std::string(DYNID_SOURCE_DIR) + "/experiments/joint_module/identify.toml");
  EXPECT_EQ(config.joint.friction, FrictionKind::kStribeck);
  EXPECT_EQ(config.joint.loss, LossKind::kHuber);
  EXPECT_EQ(config.tau, "current");
  EXPECT_FALSE(config.qdd_required);
  ASSERT_EQ(config.validation_files.size(), 1u);
}

// kind = "chain": a 3-joint arm with a welded tool, recordings simulated by RNEA from known
// parameters (URDF inertias perturbed, friction, offsets, a spring on j2), 1 kHz, 8 s each.

constexpr const char* kArmUrdf = R"(<?xml version="1.0"?>
<robot name="arm3">
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" velocity="1.5" effort="50"/>
  </joint>
  <link name="l1">
    <inertial>
      <origin xyz="0.02 0.01 0.1" rpy="0 0 0"/><mass value="3.0"/>
      <inertia ixx="0.03" ixy="0.001" ixz="0.0" iyy="0.03" iyz="0.0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.2" rpy="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" velocity="1.5" effort="50"/>
  </joint>
  <link name="l2">
    <inertial>
      <origin xyz="0.15 0.0 0.01" rpy="0 0.2 0"/><mass value="2.0"/>
      <inertia ixx="0.004" ixy="0.0" ixz="0.0" iyy="0.02" iyz="0.0" izz="0.02"/>
    </inertial>
  </link>
  <joint name="j3" type="revolute">
    <parent link="l2"/><child link="l3"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" velocity="2.0" effort="20"/>
  </joint>
  <link name="l3">
    <inertial>
      <origin xyz="0.1 0.0 0.0" rpy="0 0 0"/><mass value="1.0"/>
      <inertia ixx="0.001" ixy="0.0" ixz="0.0" iyy="0.005" iyz="0.0" izz="0.005"/>
    </inertial>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="l3"/><child link="tool"/><origin xyz="0.2 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool">
    <inertial>
      <origin xyz="0.02 0 0" rpy="0 0 0"/><mass value="0.5"/>
      <inertia ixx="0.0005" ixy="0.0" ixz="0.0" iyy="0.0005" iyz="0.0" izz="0.0005"/>
    </inertial>
  </link>
</robot>
)";

class ChainIdentifyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test_support::FreshTestDir("dynid_chain_identify_test");
    fs::create_directories(dir_ / "data");
    std::ofstream(dir_ / "arm3.urdf") << kArmUrdf;
    model_ = rbd::LoadUrdfChain((dir_ / "arm3.urdf").string(), "base", "tool");
    // The true robot: heavier l2 with its COM moved, lighter l3.
    Eigen::VectorXd pi = model_.InertialParameters();
    pi.segment<10>(10) *= 1.2;
    pi(11) += 0.05;
    pi.segment<10>(20) *= 0.9;
    truth_ = model_.WithInertialParameters(pi);
    WriteRecording(dir_ / "data" / "run_a.csv", 1);
    WriteRecording(dir_ / "data" / "run_b.csv", 2);
    WriteRecording(dir_ / "data" / "valid.csv", 3);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // fc, fv, offset per joint and the spring k of j2 (q_j2 in rad).
  static constexpr double kFc[3] = {0.4, 0.3, 0.2}, kFv[3] = {0.5, 0.4, 0.1},
                          kOffset[3] = {0.1, -0.2, 0.05}, kSpring = 15.0;

  // torque_lead > 0: the kinematics are recorded torque_lead ms later than the torques, i.e.
  // row k holds the torque of sample k + torque_lead (kinematics_delay = torque_lead ms).
  void WriteRecording(const fs::path& path, unsigned seed, int torque_lead = 0) {
    JointLimits limits;
    limits.q_min = model_.LowerLimits();
    limits.q_max = model_.UpperLimits();
    limits.qd_max = Eigen::Vector3d(1.5, 1.5, 2.0);
    limits.qdd_max = Eigen::Vector3d::Constant(4.0);
    ExcitationOptions options;
    options.period = 8.0;
    std::mt19937 rng(seed);
    const FourierTrajectory f =
        RandomFeasibleTrajectory(options, limits, Eigen::Vector3d(0.1, 0.2, -0.1), &rng);
    const TrajectorySamples s = f.SampleAtRate(1000.0);
    rbd::Data data(truth_);
    std::ofstream out(path);
    out << "t,ang_j1,ang_j2,ang_j3,vel_j1,vel_j2,vel_j3,torq_j1,torq_j2,torq_j3\n";
    for (Eigen::Index k = 0; k + torque_lead < s.t.size(); ++k) {
      const Eigen::VectorXd q = s.q.row(k).transpose(), qd = s.qd.row(k).transpose();
      const Eigen::Index at = k + torque_lead;  // the sample whose torque row k holds
      const Eigen::VectorXd q_at = s.q.row(at).transpose(), qd_at = s.qd.row(at).transpose(),
                            qdd_at = s.qdd.row(at).transpose();
      Eigen::VectorXd tau = rbd::Rnea(truth_, data, q_at, qd_at, qdd_at);
      for (int j = 0; j < 3; ++j) {
        tau(j) += kFc[j] * (qd_at(j) > 0 ? 1.0 : (qd_at(j) < 0 ? -1.0 : 0.0)) + kFv[j] * qd_at(j) +
                  kOffset[j];
      }
      tau(1) += kSpring * q_at(1);
      out << fmt::format("{:.17g}", s.t(k));
      for (const Eigen::VectorXd* v : {&q, &qd, static_cast<const Eigen::VectorXd*>(&tau)}) {
        for (int j = 0; j < 3; ++j) out << fmt::format(",{:.17g}", (*v)(j));
      }
      out << "\n";
    }
  }
  std::string WriteConfig(const std::string& text) {
    const fs::path path = dir_ / "identify.toml";
    std::ofstream(path) << text;
    return path.string();
  }
  static std::string Run(const std::string& command, int* status) {
    const test_support::CliRun r = test_support::RunShell(command);
    *status = r.exit_code;
    return r.out;
  }
  // `dynid rbd --params params.json` on the training files gives `identified`'s per-joint MAE.
  void ExpectRbdReplays(const nlohmann::json& identified) const {
    int status = 0;
    const std::string rbd = Run(
        fmt::format("'{}' rbd --urdf '{}' --base base --tip tool --data '{}' '{}' --params '{}' "
                    "--json 2>/dev/null",
                    DYNID_CLI_PATH, (dir_ / "arm3.urdf").string(),
                    (dir_ / "data" / "run_a.csv").string(), (dir_ / "data" / "run_b.csv").string(),
                    (dir_ / "params.json").string()),
        &status);
    ASSERT_EQ(status, 0) << rbd;
    ASSERT_EQ(rbd.substr(0, 1), "{") << rbd;
    const nlohmann::json r = nlohmann::json::parse(rbd);
    for (int k = 0; k < 3; ++k) {
      const double mae = identified["joint_mae"][k], replayed = r["mae"][k];
      EXPECT_NEAR(replayed, mae, 1e-9 + 1e-6 * mae) << k;
    }
  }
  // arm3_identified.urdf holds params.json's inertias, except body `unchanged` (−1: none),
  // which keeps the URDF's.
  void ExpectWrittenUrdfHoldsParameters(int unchanged) const {
    const rbd::Model written =
        rbd::LoadUrdfChain((dir_ / "arm3_identified.urdf").string(), "base", "tool");
    std::ifstream params(dir_ / "params.json");
    const nlohmann::json p = nlohmann::json::parse(params);
    const Eigen::VectorXd pi = written.InertialParameters(), pi_urdf = model_.InertialParameters();
    for (int b = 0; b < 3; ++b) {
      for (int k = 0; k < 10; ++k) {
        const std::string name =
            model_.JointNames()[static_cast<size_t>(b)] + "." + rbd::kInertialParameterSuffixes[k];
        const double expected =
            b == unchanged ? pi_urdf(10 * b + k) : p["parameters"][name]["value"].get<double>();
        EXPECT_NEAR(pi(10 * b + k), expected, 1e-12 * (1.0 + std::abs(expected))) << name;
      }
    }
  }

  fs::path dir_;
  rbd::Model model_, truth_;
};

constexpr const char* kChainConfig = R"([model]
kind = "chain"
urdf = "arm3.urdf"
base = "base"
tip = "tool"
spring_joints = ["j2"]
[data]
dir = "data"
files = ["run_*.csv"]
[validation]
dir = "data"
files = ["valid.csv"]
[solver]
method = "ols"
)";

// Exact data: the base parameters are K π_true; the friction, offsets and the spring are
// base parameters of their own and come out as simulated.
TEST_F(ChainIdentifyTest, RecoversBaseParametersFrictionAndSpring) {
  std::string text = kChainConfig;
  const IdentifyConfig config = LoadIdentifyConfig(WriteConfig(text));
  ASSERT_EQ(config.files.size(), 2u);
  EXPECT_EQ(config.q, "ang_{joint}");
  EXPECT_EQ(config.tau, "torq_{joint}");
  const IdentifyResult result = RunIdentify(config);
  const ChainModel& chain = *config.chain;
  Eigen::VectorXd pi_true = rbd::DefaultParameters(truth_, chain.layout);
  for (int j = 0; j < 3; ++j) {
    const std::string name = model_.JointNames()[static_cast<size_t>(j)];
    pi_true(chain.layout.Find(name + ".fc")) = kFc[j];
    pi_true(chain.layout.Find(name + ".fv")) = kFv[j];
    pi_true(chain.layout.Find(name + ".offset")) = kOffset[j];
  }
  pi_true(chain.layout.Find("j2.k")) = kSpring;
  const Eigen::VectorXd base_true = chain.base.BaseFromFull(pi_true);
  // q̈ by central differences at 1 kHz: O(h²) errors, about 1e-5 relative on these signals.
  const ChainIdentificationSummary& s = result.chain;
  for (Eigen::Index i = 0; i < base_true.size(); ++i) {
    EXPECT_NEAR(s.values(i), base_true(i), 2e-3 * std::abs(base_true(i)) + 2e-3)
        << s.descriptions[static_cast<size_t>(i)];
  }
  EXPECT_GT(result.json["r2"].get<double>(), 0.99999);
  EXPECT_GT(result.json["validation"]["r2"].get<double>(), 0.99999);
  ASSERT_EQ(result.json["validation"]["joint_mae"].size(), 3u);
  EXPECT_NE(result.report.find("ols: "), std::string::npos);
  EXPECT_NE(result.report.find("validation: "), std::string::npos);
  // The closest full solution has the identified base parameters.
  EXPECT_LT((chain.base.BaseFromFull(result.full_parameters) - s.values).norm(),
            1e-9 * s.values.norm());
}

// The program end to end: identify, write the parameter file and the URDF, and check that
// `dynid rbd --params` (and RNEA on the written URDF) reproduce the identified model's torques.
TEST_F(ChainIdentifyTest, CommandLineWritesParametersTheRbdCommandReads) {
  std::string text = kChainConfig;
  text += "[output]\nparams = \"params.json\"\nurdf = \"arm3_identified.urdf\"\n";
  const std::string config = WriteConfig(text);
  int status = 0;
  const std::string printed =
      Run(fmt::format("'{}' identify --config '{}' --json 2>'{}'", DYNID_CLI_PATH, config,
                      (dir_ / "stderr.txt").string()),
          &status);
  ASSERT_EQ(status, 0) << printed;
  ASSERT_EQ(printed.substr(0, 1), "{") << printed;
  const nlohmann::json j = nlohmann::json::parse(printed);
  ASSERT_TRUE(j.contains("parameters"));
  EXPECT_TRUE(j["parameters"]["base_0"].contains("std_error"));
  // The closest full solution moves l2's inertia out of the consistent set (the data see only
  // combinations of it with l3's), so l2 keeps its URDF inertial and is named on stderr.
  EXPECT_EQ(j["urdf_updated"], nlohmann::json({"l1", "l3"}));
  const std::string prefix =
      "link 'l2' left unchanged: its identified parameters are not physically consistent "
      "(inertia about the COM is not positive definite (smallest eigenvalue -";
  ASSERT_EQ(j["warnings"].size(), 1u);
  EXPECT_EQ(j["warnings"][0].get<std::string>().substr(0, prefix.size()), prefix);
  std::ifstream err_file(dir_ / "stderr.txt");
  std::string err_line;
  std::getline(err_file, err_line);
  EXPECT_EQ(err_line.substr(0, 25 + prefix.size()), "dynid identify: warning: " + prefix);
  // rbd with the parameter file on the training files: the same per-joint MAE as identify.
  ExpectRbdReplays(j);
  // The written URDF carries the full parameters' inertias (tool welded to l3 as before); l2
  // keeps the URDF's.
  ExpectWrittenUrdfHoldsParameters(1);
}

// solver.method = "consistent" on the same data: all three links written (l2 too, which the
// closest full solution leaves inconsistent above), the written URDF reproduces the parameter
// file's inertias, and `dynid rbd --params` replays the identified torques.
TEST_F(ChainIdentifyTest, ConsistentSolverWritesEveryLink) {
  std::string text = kChainConfig;
  text.replace(text.find("method = \"ols\""), 14, "method = \"consistent\"\nprior_weight = 1.0");
  text += "[output]\nparams = \"params.json\"\nurdf = \"arm3_identified.urdf\"\n";
  const std::string config = WriteConfig(text);
  int status = 0;
  const std::string printed =
      Run(fmt::format("'{}' identify --config '{}' --json 2>'{}'", DYNID_CLI_PATH, config,
                      (dir_ / "stderr.txt").string()),
          &status);
  ASSERT_EQ(status, 0) << printed;
  const nlohmann::json j = nlohmann::json::parse(printed);
  EXPECT_EQ(j["urdf_updated"], nlohmann::json({"l1", "l2", "l3"}));
  EXPECT_TRUE(j["warnings"].empty()) << j["warnings"];
  EXPECT_NE(j["solver"].get<std::string>().find("consistent:"), std::string::npos);
  EXPECT_NE(j["solver"].get<std::string>().find(", converged"), std::string::npos) << j["solver"];
  // Noise-free data of a consistent truth: the fit stays exact to the q̈ differences' error.
  EXPECT_GT(j["r2"].get<double>(), 1.0 - 1e-6);
  ExpectRbdReplays(j);
  ExpectWrittenUrdfHoldsParameters(-1);
}

// filter_hz_choices: on exact 1-kHz data the unfiltered central differences fit best, a 1 Hz
// low-pass (which bends these signals' q̈) worst; the fit then runs at the chosen cut-off, as
// with filter_hz set to it, and --loto chooses per fold.
TEST_F(ChainIdentifyTest, FilterChoicesKeepTheCutOffOfTheBestLeastSquaresFit) {
  std::string text = kChainConfig;
  text.replace(text.find("files = [\"run_*.csv\"]"), 21,
               "files = [\"run_*.csv\"]\nfilter_hz_choices = [1.0, 0.0, 100.0]");
  const IdentifyConfig config = LoadIdentifyConfig(WriteConfig(text));
  EXPECT_EQ(config.filter_hz_choices, (std::vector<double>{1.0, 0.0, 100.0}));
  const IdentifyResult chosen = RunIdentify(config);
  EXPECT_EQ(chosen.json["filter_hz"], 0.0);
  const nlohmann::json& rmse = chosen.json["filter_selection"]["ols_rmse"];
  EXPECT_GT(rmse["1"].get<double>(), 10.0 * rmse["0"].get<double>());
  EXPECT_GT(rmse["100"].get<double>(), rmse["0"].get<double>());
  EXPECT_NE(chosen.report.find("filter_hz 0 chosen (OLS training RMSE per cut-off: 1 Hz "),
            std::string::npos)
      << chosen.report;
  const IdentifyResult fixed = RunIdentify(LoadIdentifyConfig(WriteConfig(kChainConfig)));
  EXPECT_EQ(chosen.chain.values, fixed.chain.values);
  EXPECT_FALSE(fixed.json.contains("filter_selection"));

  text.replace(text.find("files = [\"run_*.csv\"]"), 21, "files = [\"*.csv\"]");
  const LotoResult loto = RunIdentifyLoto(LoadIdentifyConfig(WriteConfig(text)));
  ASSERT_EQ(loto.folds.size(), 3u);
  for (const LotoFold& f : loto.folds) EXPECT_EQ(f.filter_hz, 0.0) << f.file;
  EXPECT_NE(loto.report.find("cut-off chosen per fold among 1, 0, 100 Hz"), std::string::npos)
      << loto.report;
  EXPECT_NE(loto.report.find("run_a.csv: filter_hz 0 chosen"), std::string::npos);
}

// kinematics_delay_choices: recordings whose kinematics come 3 ms after their torques fit
// exactly at 0.003 s and not at 0 or the other candidates; the validation file and each LOTO fold
// are read with the delay, and `dynid rbd --kinematics-delay` replays the fit.
TEST_F(ChainIdentifyTest, KinematicsDelayChoiceFindsTheRecordingsLag) {
  for (const auto& [name, seed] :
       {std::pair<const char*, unsigned>{"run_a.csv", 1}, {"run_b.csv", 2}, {"valid.csv", 3}}) {
    WriteRecording(dir_ / "data" / name, seed, /*torque_lead=*/3);
  }
  std::string text = kChainConfig;
  text.replace(text.find("files = [\"run_*.csv\"]"), 21,
               "files = [\"run_*.csv\"]\nkinematics_delay_choices = [0, 0.003, -0.003, 0.006]");
  text += "[output]\nparams = \"params.json\"\n";
  const IdentifyConfig config = LoadIdentifyConfig(WriteConfig(text));
  EXPECT_EQ(config.kinematics_delay_choices, (std::vector<double>{0, 0.003, -0.003, 0.006}));
  const IdentifyResult chosen = RunIdentify(config);
  EXPECT_EQ(chosen.json["kinematics_delay"], 0.003);
  const nlohmann::json& rmse = chosen.json["delay_selection"]["ols_rmse"];
  for (const char* other : {"0", "-0.003", "0.006"}) {
    EXPECT_GT(rmse[other].get<double>(), 100.0 * rmse["0.003"].get<double>()) << other;
  }
  EXPECT_NE(chosen.report.find("kinematics_delay 0.003 s chosen (OLS training RMSE per delay: "
                               "0 s "),
            std::string::npos)
      << chosen.report;
  EXPECT_GT(chosen.json["r2"].get<double>(), 1.0 - 1e-6);
  EXPECT_GT(chosen.chain.validation_metrics.r2_global, 1.0 - 1e-6);

  int status = 0;
  auto rbd_mae = [&](double delay) {
    const std::string out = Run(
        fmt::format("'{}' rbd --urdf '{}' --base base --tip tool --data '{}' --params '{}' "
                    "--kinematics-delay {} --json 2>/dev/null",
                    DYNID_CLI_PATH, (dir_ / "arm3.urdf").string(),
                    (dir_ / "data" / "valid.csv").string(), (dir_ / "params.json").string(), delay),
        &status);
    EXPECT_EQ(status, 0) << out;
    return nlohmann::json::parse(out)["mae_mean"].get<double>();
  };
  const double replayed = rbd_mae(0.003), aligned = rbd_mae(0.0);
  EXPECT_GT(aligned, 20.0 * replayed) << replayed << " " << aligned;

  text.replace(text.find("files = [\"run_*.csv\"]"), 21, "files = [\"*.csv\"]");
  const LotoResult loto = RunIdentifyLoto(LoadIdentifyConfig(WriteConfig(text)));
  ASSERT_EQ(loto.folds.size(), 3u);
  for (const LotoFold& f : loto.folds) {
    EXPECT_EQ(f.kinematics_delay, 0.003) << f.file;
    EXPECT_GT(f.identified.r2_global, 1.0 - 1e-6) << f.file;
  }
  EXPECT_NE(loto.report.find("run_b.csv: kinematics_delay 0.003 s chosen"), std::string::npos)
      << loto.report;
  EXPECT_EQ(loto.json["folds"][0]["kinematics_delay"], 0.003);
}

// model.spring_joints_choices: the recordings' spring is on j2 (exact data), so the set "j2" fits
// each file from the other without error and is chosen over none or a spring on j3. Its
// leave-one-file-out RMSE is that of separate OLS fits on one file scored on the other; the
// parameter file carries the chosen spring (dynid rbd replays the fit) and every LOTO fold
// chooses on its own two training files.
TEST_F(ChainIdentifyTest, SpringChoiceLeavesOneFileOutAndFindsTheSpring) {
  std::string text = kChainConfig;
  text.replace(text.find("spring_joints = [\"j2\"]"), 22,
               "spring_joints_choices = [\"none\", \"j2\", \"j3\"]");
  text += "[output]\nparams = \"params.json\"\n";
  const IdentifyConfig config = LoadIdentifyConfig(WriteConfig(text));
  ASSERT_EQ(config.spring_choices.size(), 3u);
  EXPECT_TRUE(config.spring_choices[0]->layout.options().spring_joints.empty());
  EXPECT_EQ(config.spring_choices[2]->layout.options().spring_joints,
            std::vector<std::string>{"j3"});
  const IdentifyResult result = RunIdentify(config);
  const nlohmann::json& sel = result.json["spring_selection"];
  EXPECT_EQ(sel["choice"], "j2");
  EXPECT_EQ(sel["spring_joints"], nlohmann::json::array({"j2"}));
  // Not 0: q̈ comes from central differences of q̇.
  const double right = sel["loo_rmse"]["j2"].get<double>();
  EXPECT_LT(right, 1e-3);
  EXPECT_GT(sel["loo_rmse"]["none"].get<double>(), 100.0 * right);
  EXPECT_GT(sel["loo_rmse"]["j3"].get<double>(), 100.0 * right);
  EXPECT_NE(result.report.find("spring_joints 'j2' chosen (leave-one-file-out OLS RMSE per set: "
                               "'none' "),
            std::string::npos)
      << result.report;
  ExpectRbdReplays(result.json);
  // The "j3" set's figure, by separate fits: OLS on run_a scored on run_b and the reverse.
  double sse = 0.0, count = 0.0;
  for (const auto& [fit, held] : {std::pair<const char*, const char*>{"run_a.csv", "run_b.csv"},
                                  {"run_b.csv", "run_a.csv"}}) {
    std::string one = kChainConfig;
    one.replace(one.find("spring_joints = [\"j2\"]"), 22, "spring_joints = [\"j3\"]");
    one.replace(one.find("files = [\"run_*.csv\"]"), 21, fmt::format("files = [\"{}\"]", fit));
    one.replace(one.find("files = [\"valid.csv\"]"), 21, fmt::format("files = [\"{}\"]", held));
    const IdentifyResult r = RunIdentify(LoadIdentifyConfig(WriteConfig(one)));
    const stats::RegressionMetrics& m = r.chain.validation_metrics;
    for (double e : m.rmse) sse += e * e;  // the files have the same number of samples
    count += static_cast<double>(m.rmse.size());
  }
  EXPECT_NEAR(sel["loo_rmse"]["j3"].get<double>(), std::sqrt(sse / count),
              1e-6 * std::sqrt(sse / count));

  text.replace(text.find("files = [\"run_*.csv\"]"), 21, "files = [\"*.csv\"]");
  const LotoResult loto = RunIdentifyLoto(LoadIdentifyConfig(WriteConfig(text)));
  ASSERT_EQ(loto.folds.size(), 3u);
  for (const LotoFold& f : loto.folds) {
    EXPECT_EQ(f.spring_joints, std::vector<std::string>{"j2"}) << f.file;
    EXPECT_GT(f.identified.r2_global, 1.0 - 1e-6) << f.file;
  }
  EXPECT_NE(loto.report.find("springs: chosen among 'none', 'j2', 'j3' by leaving one file out"),
            std::string::npos)
      << loto.report;
  EXPECT_EQ(loto.json["folds"][1]["spring_joints"], nlohmann::json::array({"j2"}));
}

TEST_F(ChainIdentifyTest, LeaveOneTrajectoryOutBeatsTheUrdfModel) {
  std::string text = kChainConfig;
  text.replace(text.find("files = [\"run_*.csv\"]"), 21, "files = [\"*.csv\"]");
  const IdentifyConfig config = LoadIdentifyConfig(WriteConfig(text));
  const LotoResult loto = RunIdentifyLoto(config);
  ASSERT_EQ(loto.folds.size(), 3u);
  EXPECT_EQ(loto.folds[0].file, "run_a.csv");
  for (const LotoFold& f : loto.folds) {
    // The URDF model misses friction, offsets, the spring and the inertia changes.
    EXPECT_LT(f.identified.mae_mean, 0.01 * f.urdf.mae_mean) << f.file;
  }
  EXPECT_NE(loto.report.find("mean over folds"), std::string::npos);
}

TEST_F(ChainIdentifyTest, BadInputMessages) {
  auto expect_error = [&](const std::string& from, const std::string& to,
                          const std::string& message) {
    std::string text = kChainConfig;
    if (!from.empty()) text.replace(text.find(from), from.size(), to);
    const std::string path = WriteConfig(text);
    try {
      RunIdentify(LoadIdentifyConfig(path));
      ADD_FAILURE() << "no error for " << to;
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()), path + message);
    }
  };
  expect_error("spring_joints = [\"j2\"]", "spring_joints = [\"s1\"]",
               ": key 'model.spring_joints': no joint 's1' in the chain (j1, j2, j3)");
  expect_error("files = [\"run_*.csv\"]", "files = [\"walk_*.csv\"]",
               ": key 'data.files': '" + (dir_ / "data" / "walk_*.csv").string() +
                   "' matches no file (files there: run_a.csv, run_b.csv, valid.csv)");
  expect_error("[data]\n", "[data]\nq = \"ang\"\n",
               ": key 'data.q': column pattern 'ang' has no {joint}");
  expect_error("[data]\n", "[data]\nfilter_hz_choices = [5.0]\n",
               ":8:21: key 'data.filter_hz_choices' needs at least 2 cut-offs");
  expect_error("[data]\n", "[data]\nfilter_hz_choices = [5.0, -1.0]\n",
               ":8:21: key 'data.filter_hz_choices': cut-offs must be finite and non-negative, "
               "got -1");
  expect_error("spring_joints = [\"j2\"]", "spring_joints_choices = [\"j2\"]",
               ":6:25: key 'model.spring_joints_choices' needs at least 2 sets of joints");
  expect_error("spring_joints = [\"j2\"]", "spring_joints_choices = [\"j2\", \"j1+s1\"]",
               ":6:25: key 'model.spring_joints_choices': 's1' names no joint of the chain (j1, "
               "j2, j3); a set is \"none\", \"all\" or joint names");
  expect_error("[data]\n", "[data]\nkinematics_delay_choices = [0.01]\n",
               ":8:28: key 'data.kinematics_delay_choices' needs at least 2 delays");
  expect_error("method = \"ols\"", "method = \"svd\"",
               ":14:10: key 'solver.method' is 'svd', expected one of: ols, wls, ceres, "
               "consistent");
  expect_error("method = \"ols\"", "method = \"ols\"\nprior_weight = 2.0",
               ":15:16: key 'solver.prior_weight' needs solver.method = \"consistent\"");
  expect_error("method = \"ols\"", "method = \"ols\"\nloss = \"huber\"",
               ": key 'solver.loss' needs solver.method = \"ceres\"");
  expect_error("urdf = \"arm3.urdf\"", "urdf = \"${DYNID_TEST_UNSET_VARIABLE}/arm3.urdf\"",
               ": key 'model.urdf': environment variable DYNID_TEST_UNSET_VARIABLE is not set");
  expect_error("urdf = \"arm3.urdf\"\n", "",
               ": [model] kind = \"chain\" needs the key 'model.urdf'");
  expect_error(
      "[solver]", "[output]\nurdf = \"arm3.urdf\"\n[solver]",
      ": key 'output.urdf' would overwrite the input URDF " + (dir_ / "arm3.urdf").string());
  // A missing column names the file and the column.
  std::string text = kChainConfig;
  text.replace(text.find("[data]\n"), 7, "[data]\ntau = \"tau_{joint}\"\n");
  try {
    RunIdentify(LoadIdentifyConfig(WriteConfig(text)));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              (dir_ / "data" / "run_a.csv").string() +
                  ": no column named 'tau_j1' (columns: t ang_{j1,j2,j3} vel_{j1,j2,j3} "
                  "torq_{j1,j2,j3})");
  }
}

// The shipped Baxter configuration loads (shared folder from the environment).
TEST(IdentifyExperimentConfig, BaxterConfigLoads) {
  setenv("DYNID_SHARED_DIR", DYNID_SHARED_DIR, 0);
  const IdentifyConfig config =
      LoadIdentifyConfig(std::string(DYNID_SOURCE_DIR) + "/experiments/baxter/identify.toml");
  ASSERT_NE(config.chain, nullptr);
  EXPECT_EQ(config.files.size(), 12u);
  EXPECT_EQ(config.chain->num_base(), 65);
  EXPECT_EQ(config.chain_options.solver, ChainSolver::kWeighted);
  EXPECT_DOUBLE_EQ(config.filter_hz, 10.0);
  EXPECT_EQ(config.on_bad_row, data::OnBadRow::kSkip);
}

// A leave-one-trajectory-out fold on real recordings where Ceres on the unscaled base regressor
// ended in "consecutive invalid steps" (the fold without r15 of these three files; before the
// fit moved to QR coordinates): every fold completes, and without a loss Ceres is ordinary
// least squares, so each fold's held-out MAE equals the QR solution's.
TEST(IdentifyExperimentConfig, CeresCompletesTheBaxterFoldItFailedOn) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "three identifications on 80,000 torque samples: the release suite runs them";
#endif
  setenv("DYNID_SHARED_DIR", DYNID_SHARED_DIR, 0);
  const std::string path = std::string(DYNID_SOURCE_DIR) + "/experiments/baxter/identify.toml";
  const std::string files =
      "data.files=[\"Random_ang_vel_torq.csv\", \"sin_XYZ_10s_T2_5_Tz_4T_r15_ang_vel_torq.csv\", "
      "\"sin_XYZ_12s_T2_Tz_6T_r5_ang_vel_torq.csv\"]";
  const LotoResult ceres =
      RunIdentifyLoto(LoadIdentifyConfig(path, {files, "solver.method=\"ceres\""}));
  const LotoResult ols =
      RunIdentifyLoto(LoadIdentifyConfig(path, {files, "solver.method=\"ols\""}));
  ASSERT_EQ(ceres.folds.size(), 3u);
  for (size_t k = 0; k < 3; ++k) {
    EXPECT_NEAR(ceres.folds[k].identified.mae_mean, ols.folds[k].identified.mae_mean,
                1e-6 * ols.folds[k].identified.mae_mean)
        << ceres.folds[k].file;
  }
}

}  // namespace
}  // namespace dynid::ident
