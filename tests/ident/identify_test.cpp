#include "dynid/ident/identify.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "dynid/core/error.h"
#include "test_signals.h"

namespace dynid::ident {
namespace {

namespace fs = std::filesystem;

// A temporary folder with a synthetic joint recording: τ from known parameters
// (I = 0.05, f_c = 0.1, f_v = 0.02, offset = 0.03) plus σ = 0.005 Gaussian noise.
class IdentifyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           fmt::format("dynid_identify_test_{}_{}", getpid(),
                       ::testing::UnitTest::GetInstance()->current_test_info()->name());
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
    EXPECT_EQ(std::string(e.what()),
              (dir_ / "data" / "train.csv").string() + ": no column named 'acc'");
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
                  ": unknown key 'model.ofset' (known in [model]: delta_initial, friction, "
                  "kind, offset, sign, sign_epsilon, v_s_initial)");
  }
  text = kConfig;
  text.replace(text.find("tau = \"current\""), 15, "tau = \"torque\"");
  try {
    RunIdentify(LoadIdentifyConfig(WriteConfig(text)));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              (dir_ / "data" / "train.csv").string() + ": no column named 'torque'");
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
                  ": key 'model.friction' is 'lugre', expected one of: coulomb_viscous, stribeck");
  }
}

// The program end to end: `dynid identify --config … --json --out …`.
TEST_F(IdentifyTest, CommandLinePrintsAndWritesJson) {
  const std::string config = WriteConfig(kConfig);
  const fs::path out = dir_ / "params.json";
  const std::string command = fmt::format("'{}' identify --config '{}' --json --out '{}' 2>&1",
                                          DYNID_CLI_PATH, config, out.string());
  FILE* pipe = popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string text;
  std::array<char, 4096> buffer;
  while (size_t n = fread(buffer.data(), 1, buffer.size(), pipe)) text.append(buffer.data(), n);
  ASSERT_EQ(pclose(pipe), 0) << text;
  const nlohmann::json printed = nlohmann::json::parse(text);
  std::ifstream in(out);
  const nlohmann::json written = nlohmann::json::parse(in);
  EXPECT_EQ(printed, written);
  EXPECT_NEAR(printed["parameters"]["I"]["value"].get<double>(), 0.05, 0.001);
  EXPECT_TRUE(printed.contains("validation"));
  // A bad key: one line on stderr, exit code 1.
  std::string bad = kConfig;
  bad += "[solver]\nloss = \"l1\"\n";
  const std::string bad_config = WriteConfig(bad);
  pipe = popen(fmt::format("'{}' identify --config '{}' 2>&1", DYNID_CLI_PATH, bad_config).c_str(),
               "r");
  text.clear();
  while (size_t n = fread(buffer.data(), 1, buffer.size(), pipe)) text.append(buffer.data(), n);
  const int status = pclose(pipe);
  EXPECT_EQ(WEXITSTATUS(status), 1);
  EXPECT_EQ(text, "dynid: error: " + bad_config +
                      ": key 'solver.loss' is 'l1', expected one of: none, huber, cauchy\n");
}

// The formula by hand on x = t² at uneven times.
TEST(DifferentiateCentral, FollowsTheFormula) {
  Eigen::VectorXd t(5), x(5);
  t << 0.0, 0.1, 0.3, 0.4, 0.6;
  x = t.array().square();
  const Eigen::VectorXd d = DifferentiateCentral(x, t);
  // t = 0.3: neighbours 0.1 and 0.4 give (0.16 − 0.01)/0.3 = 0.5.
  EXPECT_NEAR(d(2), 0.5, 1e-14);
  EXPECT_NEAR(d(0), 0.1, 1e-14);  // forward difference (0.01 − 0)/0.1
  t(3) = 0.3;
  try {
    DifferentiateCentral(x, t);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "time is not strictly increasing at sample 3 (0.3 after 0.3)");
  }
}

}  // namespace
}  // namespace dynid::ident

namespace dynid::ident {
namespace {

// The shipped experiment configuration parses (its data files are recordings not in the repo).
TEST(IdentifyExperimentConfig, JointModuleConfigLoads) {
  const IdentifyConfig config = LoadIdentifyConfig(std::string(DYNID_SOURCE_DIR) +
                                                   "/experiments/joint_module/identify.toml");
  EXPECT_EQ(config.joint.friction, FrictionKind::kStribeck);
  EXPECT_EQ(config.joint.loss, LossKind::kHuber);
  EXPECT_EQ(config.tau, "current");
  EXPECT_FALSE(config.qdd_required);
  ASSERT_EQ(config.validation_files.size(), 1u);
}

}  // namespace
}  // namespace dynid::ident
