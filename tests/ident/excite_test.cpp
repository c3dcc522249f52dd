#include "dynid/ident/excite.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "common/cli.h"
#include "common/error_message.h"
#include "common/temp_dir.h"
#include "dynid/core/error.h"
#include "dynid/data/reader.h"
#include "ident/excitation_internal.h"

namespace dynid::ident {
namespace {

namespace fs = std::filesystem;

constexpr const char* kExciteConfig = R"([trajectory]
harmonics = 4
period = 5.0
rate = 50.0
[joints]
names = ["a", "b"]
q_min = [-1.0, -0.5]
q_max = 1.0
qd_max = 2.0
qdd_max = [4.0, 3.0]
[model]
kind = "single_joint"
friction = "coulomb_viscous"
offset = true
[optimizer]
criterion = "cond"
seed = 3
global = "multistart"
local = "LN_COBYLA"
multistart_points = 2
local_evaluations = 300
random_starts = 10
)";

class ExciteTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = test_support::FreshTestDir("dynid_excite_test"); }
  void TearDown() override { fs::remove_all(dir_); }
  std::string WriteConfig(const std::string& text) {
    const fs::path path = dir_ / "excite.toml";
    std::ofstream(path) << text;
    return path.string();
  }
  // The message of the error LoadExciteConfig throws for `text` (written to *path); "" if none.
  std::string LoadError(const std::string& text, std::string* path) {
    *path = WriteConfig(text);
    try {
      LoadExciteConfig(*path);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  }
  fs::path dir_;
};

TEST_F(ExciteTest, LoadsConfigAndDesignsWithinLimits) {
  const ExciteConfig config = LoadExciteConfig(WriteConfig(kExciteConfig));
  EXPECT_EQ(config.joint_names, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(config.limits.q_max(1), 1.0);
  EXPECT_EQ(config.limits.qdd_max(1), 3.0);
  EXPECT_EQ(config.q_start(1), 0.25);  // middle of [-0.5, 1]
  const ExciteResult result = RunExcite(config);
  EXPECT_LT(result.summary.final_criterion, result.summary.start_criterion) << result.report;
  const data::Trajectory& s = result.samples;
  EXPECT_EQ(s.columns,
            (std::vector<std::string>{"t", "q_a", "q_b", "qd_a", "qd_b", "qdd_a", "qdd_b"}));
  ASSERT_EQ(s.rows(), 251);  // 5 s at 50 Hz, both ends
  for (const char* c : {"qd_a", "qd_b", "qdd_a", "qdd_b"}) {
    EXPECT_NEAR(s.Column(c)(0), 0.0, 1e-12) << c;
    EXPECT_NEAR(s.Column(c)(250), 0.0, 1e-12) << c;
    EXPECT_LE(s.Column(c).cwiseAbs().maxCoeff(), c[2] == 'd' ? 4.0 : 2.0) << c;
  }
  EXPECT_NEAR(s.Column("q_b")(0), 0.25, 1e-12);
  EXPECT_GE(s.Column("q_b").minCoeff(), -0.5);
  EXPECT_LE(s.Column("q_b").maxCoeff(), 1.0);
  EXPECT_LE(s.Column("qdd_b").cwiseAbs().maxCoeff(), 3.0);
}

TEST_F(ExciteTest, ErrorsNameTheKey) {
  std::string text = kExciteConfig;
  text.replace(text.find("seed = 3"), 8, "sed = 3");
  std::string path = WriteConfig(text);
  EXPECT_EQ(test_support::ErrorMessage([&] { (void)LoadExciteConfig(path); }),
            path + ":17:7: unknown key 'optimizer.sed'");
  text = kExciteConfig;
  text.replace(text.find("q_min = [-1.0, -0.5]"), 20, "q_min = [-1.0]");
  path = WriteConfig(text);
  EXPECT_EQ(test_support::ErrorMessage([&] { (void)LoadExciteConfig(path); }),
            path + ": key 'joints.q_min' has 1 entries for 2 joints");
  text = kExciteConfig;
  text.replace(text.find("local = \"LN_COBYLA\""), 19, "local = \"LN_PRAXIS\"");
  path = WriteConfig(text);
  EXPECT_EQ(test_support::ErrorMessage([&] { (void)LoadExciteConfig(path); }),
            path +
                ":19:9: key 'optimizer.local' is 'LN_PRAXIS', expected one of: LN_COBYLA, "
                "LD_SLSQP, LD_MMA, LN_BOBYQA, LN_SBPLX, LN_NELDERMEAD, none");
}

// The free-offset and continuation keys: read, and their errors name the key.
TEST_F(ExciteTest, FreeOffsetsAndContinuationKeys) {
  std::string text = kExciteConfig;
  text.replace(text.find("rate = 50.0"), 11, "rate = 50.0\nfree_offsets = true");
  text += "continuation = [4, 16.0]\npolish_evaluations = 200\npolish = \"LN_SBPLX\"\n";
  text +=
      "hops = 7\nhop_size = 0.25\nhop_continuation = [64]\nhop_round = 3\nthreads = 2\nhop_joints "
      "= 2\n";
  std::string path = WriteConfig(text);
  const ExciteConfig config = LoadExciteConfig(path);
  EXPECT_EQ(config.optimizer.polish_evaluations, 200);
  EXPECT_EQ(config.optimizer.polish_algorithm, LocalAlgorithm::kSbplx);
  EXPECT_EQ(config.optimizer.hops, 7);
  EXPECT_EQ(config.optimizer.hop_size, 0.25);
  EXPECT_EQ(config.optimizer.hop_continuation, (std::vector<double>{64.0}));
  EXPECT_EQ(config.optimizer.hop_round, 3);
  EXPECT_EQ(config.optimizer.threads, 2);
  EXPECT_EQ(config.optimizer.hop_joints, 2);
  EXPECT_TRUE(config.optimizer.free_offsets);
  EXPECT_EQ(config.optimizer.continuation, (std::vector<double>{4.0, 16.0}));
  text.replace(text.find("free_offsets = true"), 19, "free_offsets = true\nstart = 0.1");
  path = WriteConfig(text);
  try {
    LoadExciteConfig(path);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(
        std::string(e.what()),
        path + ": key 'trajectory.start' cannot be given with trajectory.free_offsets = true");
  }
  text = kExciteConfig + std::string("continuation = 4.0\n");
  path = WriteConfig(text);
  EXPECT_EQ(test_support::ErrorMessage([&] { (void)LoadExciteConfig(path); }),
            path + ":23:16: key 'optimizer.continuation' must be an array of numbers");
  // coulomb_smoothing smooths the chain regressor's Jacobian: not for independent joints.
  for (const char* key : {"coulomb_smoothing", "polish_smoothing"}) {
    EXPECT_EQ(LoadError(kExciteConfig + fmt::format("{} = 0.02\n", key), &path),
              path + fmt::format(": key 'optimizer.{}' needs [model] kind = \"chain\" and "
                                 "optimizer.formulation = \"linear\" (it smooths the regressor "
                                 "Jacobian's Coulomb columns)",
                                 key));
  }
  // A direct-search polish uses no Jacobian: a polish ε for it is a mistake, said so.
  EXPECT_EQ(
      LoadError(kExciteConfig + std::string("polish = \"LN_SBPLX\"\npolish_smoothing = 0.0\n"),
                &path),
      path +
          ":24:20: key 'optimizer.polish_smoothing' has no effect with optimizer.polish = "
          "\"LN_SBPLX\" (a direct search of the exact criterion, without the smoothed "
          "Jacobian)");
  // Algorithm and formulation names are checked where they are read, with line and column.
  EXPECT_EQ(LoadError(kExciteConfig + std::string("polish = \"GN_ISRES\"\n"), &path),
            path +
                ":23:10: key 'optimizer.polish' is 'GN_ISRES', expected one of: LN_COBYLA, "
                "LD_SLSQP, LD_MMA, LN_BOBYQA, LN_SBPLX, LN_NELDERMEAD");
  {
    std::string bad = kExciteConfig;
    const std::string global = "global = \"multistart\"";
    bad.replace(bad.find(global), global.size(), "global = \"GN_DIRECT\"");
    EXPECT_EQ(LoadError(bad, &path),
              path +
                  ":18:10: key 'optimizer.global' is 'GN_DIRECT', expected one of: GN_ISRES, "
                  "multistart, none");
    EXPECT_EQ(LoadError(kExciteConfig + std::string("formulation = \"penalty\"\n"), &path),
              path +
                  ":23:15: key 'optimizer.formulation' is 'penalty', expected one of: "
                  "constrained, linear, scaled");
  }
  EXPECT_EQ(LoadError(kExciteConfig + std::string("coulomb_smoothing = -0.1\n"), &path),
            path + ": key 'optimizer.coulomb_smoothing' must be finite and non-negative, got -0.1");
  text = kExciteConfig + std::string("continuation = [0.5]\n");
  path = WriteConfig(text);
  EXPECT_EQ(test_support::ErrorMessage([&] { (void)LoadExciteConfig(path); }),
            path + ": continuation powers must be finite and at least 1, got 0.5");
}

// `dynid excite --config … --out …` end to end: the CSV reads back with the data module.
TEST_F(ExciteTest, CommandLineWritesTheTrajectory) {
  const std::string config = WriteConfig(kExciteConfig);
  const fs::path out = dir_ / "traj.csv";
  const test_support::CliRun run = test_support::RunShell(fmt::format(
      "'{}' excite --config '{}' --out '{}' 2>&1", DYNID_CLI_PATH, config, out.string()));
  ASSERT_EQ(run.exit_code, 0) << run.out;
  const std::string& text = run.out;
  EXPECT_NE(text.find("random feasible starts: "), std::string::npos) << text;
  EXPECT_NE(text.find("wrote 251 samples"), std::string::npos) << text;
  const std::vector<data::Trajectory> read =
      data::ReadFile(out.string(), data::ReadOptions(), nullptr);
  ASSERT_EQ(read.size(), 1u);
  EXPECT_EQ(read[0].rows(), 251);
  EXPECT_EQ(read[0].columns.size(), 7u);
  EXPECT_DOUBLE_EQ(read[0].Column("t")(250), 5.0);
}

// --json: the study's position form q = a + Σ b_n sin(n ω t) + c_n cos(n ω t) (its Eq. 7)
// rebuilt from the JSON must give the CSV's q at every sample, and the peaks must be the CSV's;
// the condition number is the criterion the optimiser minimised (criterion "cond").
TEST_F(ExciteTest, JsonHoldsThePositionFormAndThePeaks) {
  const ExciteConfig config = LoadExciteConfig(WriteConfig(kExciteConfig));
  const ExciteResult result = RunExcite(config);
  const nlohmann::json j = ExciteJson(config, result);
  EXPECT_EQ(j["criterion"], "cond");
  EXPECT_EQ(j["harmonics"], 4);
  EXPECT_DOUBLE_EQ(j["omega"].get<double>(), 2 * M_PI / 5.0);
  EXPECT_NEAR(j["condition_number"].get<double>(), result.summary.final_criterion,
              1e-6 * result.summary.final_criterion);
  ASSERT_EQ(j["joints"].size(), 2u);
  const data::Trajectory& s = result.samples;
  const double w = j["omega"].get<double>();
  for (int i = 0; i < 2; ++i) {
    const nlohmann::json& joint = j["joints"][i];
    const std::string name = joint["name"];
    const Eigen::VectorXd t = s.Column("t"), q = s.Column("q_" + name);
    const double a = joint["position_series"]["a"];
    const auto b = joint["position_series"]["b"].get<std::vector<double>>();
    const auto c = joint["position_series"]["c"].get<std::vector<double>>();
    ASSERT_EQ(b.size(), 4u);
    double worst = 0.0;
    for (Eigen::Index k = 0; k < t.size(); ++k) {
      double x = a;
      for (size_t n = 0; n < b.size(); ++n) {
        const double arg = static_cast<double>(n + 1) * w * t(k);
        x += b[n] * std::sin(arg) + c[n] * std::cos(arg);
      }
      worst = std::max(worst, std::abs(x - q(k)));
    }
    EXPECT_LT(worst, 1e-12) << name;
    EXPECT_EQ(joint["reached"]["qd_max"].get<double>(),
              s.Column("qd_" + name).cwiseAbs().maxCoeff());
    EXPECT_EQ(joint["reached"]["q_min"].get<double>(), q.minCoeff());
    EXPECT_LE(joint["reached"]["qd_max"].get<double>(), joint["limits"]["qd_max"].get<double>());
  }
  EXPECT_EQ(j["joints"][1]["limits"]["qdd_max"], 3.0);
}

// `dynid excite --json` and `dynid plot excite` end to end; the figure has one series per file
// in each of its q, q̇, q̈ panels, and a CSV without t is refused by name.
TEST_F(ExciteTest, CommandLineWritesJsonAndTheFigure) {
  const std::string config = WriteConfig(kExciteConfig);
  const fs::path out = dir_ / "traj.csv", json = dir_ / "traj.json";
  auto run = [](const std::string& command, std::string* text) {
    const test_support::CliRun r = test_support::RunShell(command + " 2>&1");
    *text += r.out;
    return r.exit_code;
  };
  std::string text;
  ASSERT_EQ(run(fmt::format("'{}' excite --config '{}' --out '{}' --json '{}'", DYNID_CLI_PATH,
                            config, out.string(), json.string()),
                &text),
            0)
      << text;
  std::ifstream in(json);
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["joints"][0]["name"], "a");
  EXPECT_GT(j["condition_number"].get<double>(), 1.0);

  text.clear();
  EXPECT_NE(run(fmt::format("'{}' excite --config '{}' --out '{}' --json '{}'", DYNID_CLI_PATH,
                            config, out.string(), out.string()),
                &text),
            0);
  EXPECT_NE(text.find("the same file"), std::string::npos) << text;

  const std::vector<plot::Figure> figures =
      ExcitationFigures({{"first", out.string()}, {"second", out.string()}});
  ASSERT_EQ(figures.size(), 1u);
  ASSERT_EQ(figures[0].panels.size(), 3u);
  for (const plot::Panel& p : figures[0].panels) {
    ASSERT_EQ(p.series.size(), 4u);  // 2 files × 2 joints
    EXPECT_EQ(p.series[0].label, "first: a");
    EXPECT_EQ(p.series[0].x.size(), 251u);
  }
  EXPECT_NEAR(figures[0].panels[1].series[1].y.back(), 0.0, 1e-12);  // q̇_b at rest at T_f

  const fs::path bad = dir_ / "bad.csv";
  std::ofstream(bad) << "time,q_a\n0,1\n1,2\n";
  try {
    ExcitationFigures({{"bad", bad.string()}});
    ADD_FAILURE() << "a CSV without t was drawn";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.csv: no column t"), std::string::npos) << e.what();
  }
}

TEST(ExciteExperimentConfig, JointModuleConfigLoads) {
  const ExciteConfig config =
      LoadExciteConfig(std::string(DYNID_SOURCE_DIR) + "/experiments/joint_module/excite.toml");
  EXPECT_EQ(config.optimizer.harmonics, 5);
  EXPECT_EQ(config.optimizer.random_starts, 100);
  EXPECT_EQ(config.limits.qdd_max(0), 15.0);
  // The study's Table II trajectories: third order, π/3 and π/6 rad/s (its Section 5.1).
  const std::string dir = std::string(DYNID_SOURCE_DIR) + "/experiments/joint_module/";
  const ExciteConfig ident = LoadExciteConfig(dir + "excite_identification.toml");
  const ExciteConfig valid = LoadExciteConfig(dir + "excite_validation.toml");
  EXPECT_EQ(ident.optimizer.harmonics, 3);
  EXPECT_EQ(valid.optimizer.harmonics, 3);
  EXPECT_DOUBLE_EQ(ident.limits.qd_max(0), M_PI / 3);
  EXPECT_DOUBLE_EQ(valid.limits.qd_max(0), M_PI / 6);
}

// Baxter's left arm from the shared URDF, small and fast: 3 harmonics, 40 criterion samples,
// 10 random starts, SLSQP with analytic gradients and linear constraints. The full design is
// experiments/baxter/excite.toml.
TEST(ExciteChain, BaxterLeftArmSmallDesignImprovesWithinUrdfLimits) {
#if defined(__SANITIZE_ADDRESS__)
  // 36 s in the release suite, minutes under the sanitizers (CI time); the two-link designs
  // of excitation_test.cpp take the same code paths there.
  GTEST_SKIP() << "runs in the release suite";
#endif
  setenv("DYNID_SHARED_DIR", DYNID_SHARED_DIR, 0);
  const fs::path dir = fs::temp_directory_path() / fmt::format("dynid_excite_chain_{}", getpid());
  fs::create_directories(dir);
  const fs::path path = dir / "excite.toml";
  std::ofstream(path) << R"([trajectory]
harmonics = 3
period = 10.0
rate = 20.0
[model]
kind = "chain"
urdf = "${DYNID_SHARED_DIR}/robots/baxter/baxter.urdf"
base = "left_arm_mount"
tip = "left_hand"
spring_joints = ["left_s1"]
[joints]
qdd_max = 3.0
[optimizer]
criterion_samples = 40
global = "none"
formulation = "linear"
local = "LD_SLSQP"
local_evaluations = 60
log_criterion = true
random_starts = 10
coulomb_smoothing = 0.02
)";
  const ExciteConfig config = LoadExciteConfig(path.string());
  ASSERT_NE(config.chain, nullptr);
  EXPECT_EQ(config.coulomb_smoothing, 0.02);
  EXPECT_EQ(config.polish_smoothing, 0.02);  // default: coulomb_smoothing
  EXPECT_EQ(config.joint_names.front(), "left_s0");
  EXPECT_EQ(config.joint_names.size(), 7u);
  EXPECT_DOUBLE_EQ(config.limits.qd_max(0), 1.5);   // URDF velocity limit of left_s0
  EXPECT_DOUBLE_EQ(config.limits.q_max(1), 1.047);  // URDF upper limit of left_s1
  const ExciteResult result = RunExcite(config);
  EXPECT_LT(result.summary.final_criterion, 0.8 * result.summary.start_criterion) << result.report;
  EXPECT_LE(ExcitationConstraints(result.summary.trajectory, config.limits, 4000).maxCoeff(), 0.0);
  EXPECT_NE(result.report.find("base parameters of"), std::string::npos);
  EXPECT_NE(result.report.find("least excited (eigenvalue "), std::string::npos) << result.report;
  EXPECT_NE(result.report.find("most excited (eigenvalue "), std::string::npos) << result.report;
  fs::remove_all(dir);
}

// The extreme eigenvalues and the three largest entries of their eigenvectors, by magnitude,
// with names (base_<j> past the names given).
TEST(SpectrumReport, NamesTheLargestEntries) {
  InformationSpectrum spectrum;
  spectrum.lambda = Eigen::Vector4d(0.25, 0.75, 1.0, 2.0);
  spectrum.V = Eigen::MatrixXd::Identity(4, 4);
  spectrum.V.col(0) << 0.1, -0.7, 0.0, 0.7071;
  spectrum.V.col(3) << 0.9, 0.3, -0.3, 0.1;
  EXPECT_EQ(SpectrumReport(spectrum, {"a", "b", "c"}),
            "scaled information matrix of the result, largest entries of its extreme "
            "eigenvectors:\n"
            "  least excited (eigenvalue 0.25 of mean 1): +0.71 [base_3] -0.70 [b] +0.10 [a]\n"
            "  most excited (eigenvalue 2 of mean 1): +0.90 [a] +0.30 [b] -0.30 [c]\n");
}

TEST(ExciteChain, ChainNeedsUrdfBaseAndTip) {
  const fs::path path =
      fs::temp_directory_path() / fmt::format("dynid_excite_chain_bad_{}.toml", getpid());
  std::ofstream(path) << "[model]\nkind = \"chain\"\nurdf = \"x.urdf\"\n[joints]\nqdd_max = 1.0\n";
  try {
    LoadExciteConfig(path.string());
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              path.string() + ": [model] kind = \"chain\" needs the key 'model.base'");
  }
  fs::remove(path);
}

// The shipped Baxter configuration loads (with the shared folder from the environment).
TEST(ExciteExperimentConfig, BaxterConfigLoads) {
  setenv("DYNID_SHARED_DIR", DYNID_SHARED_DIR, 0);
  const ExciteConfig config =
      LoadExciteConfig(std::string(DYNID_SOURCE_DIR) + "/experiments/baxter/excite.toml");
  ASSERT_NE(config.chain, nullptr);
  EXPECT_EQ(config.optimizer.random_starts, 100);
  EXPECT_EQ(config.optimizer.harmonics, 5);
  EXPECT_DOUBLE_EQ(config.optimizer.period, 10.0);
  EXPECT_TRUE(config.optimizer.free_offsets);
  EXPECT_EQ(config.optimizer.continuation, (std::vector<double>{4.0, 16.0, 64.0}));
  EXPECT_EQ(config.optimizer.hops, 40);
  EXPECT_EQ(config.optimizer.hop_joints, 2);
  EXPECT_EQ(config.coulomb_smoothing, 0.02);
  EXPECT_EQ(config.optimizer.polish_algorithm, LocalAlgorithm::kSbplx);
  EXPECT_EQ(config.optimizer.polish_evaluations, 3000);
}

}  // namespace
}  // namespace dynid::ident
