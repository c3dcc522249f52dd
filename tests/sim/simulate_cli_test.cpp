// End to end: `dynid simulate <robot>` writes files that `dynid data info` loads and `dynid
// train` trains on, bit for bit the same for the same seed.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/cli.h"
#include "common/temp_dir.h"
#include "dynid/data/reader.h"
#include "dynid/sim/simulate.h"

namespace dynid::sim {
namespace {

namespace fs = std::filesystem;
using test_support::FreshTestDir;
using test_support::RunDynid;

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Case {
  const char* robot;
  const char* sets;     // extra --set arguments for a short run
  const char* inputs;   // train inputs
  const char* outputs;  // train outputs
  int past, offset;
};

class SimulateCliTest : public ::testing::TestWithParam<Case> {};

TEST_P(SimulateCliTest, SimulatesLoadsAndTrainsDeterministically) {
  const Case c = GetParam();
  const fs::path dir = FreshTestDir(std::string("sim_cli_") + c.robot);
  std::string outs[2];
  for (int k = 0; k < 2; ++k) {
    outs[k] = (dir / ("run" + std::to_string(k))).string();
    const auto r = RunDynid(std::string("simulate ") + c.robot + " --quick --quiet --out '" +
                            outs[k] + "' --set output.format=both " + c.sets);
    ASSERT_EQ(r.exit_code, 0) << r.out;
    EXPECT_NE(r.out.find("x real time"), std::string::npos) << r.out;
  }
  // Bitwise the same files for the same seed (the configuration echo in truth.json names the
  // output folder nowhere, so it is equal too).
  size_t files = 0;
  for (const auto& e : fs::directory_iterator(outs[0])) {
    const fs::path other = fs::path(outs[1]) / e.path().filename();
    ASSERT_TRUE(fs::exists(other)) << other;
    if (e.path().extension() == ".h5") {
      // HDF5 files carry creation times; their values are the same to the bit.
      const auto a = data::ReadFile(e.path().string(), data::ReadOptions(), nullptr);
      const auto b = data::ReadFile(other.string(), data::ReadOptions(), nullptr);
      ASSERT_EQ(a.size(), b.size());
      for (size_t i = 0; i < a.size(); ++i) {
        ASSERT_EQ(a[i].values.size(), b[i].values.size());
        EXPECT_EQ(std::memcmp(a[i].values.data(), b[i].values.data(),
                              sizeof(double) * static_cast<size_t>(a[i].values.size())),
                  0);
      }
      continue;
    }
    EXPECT_EQ(Slurp(e.path()), Slurp(other)) << e.path().filename();
    ++files;
  }
  EXPECT_GE(files, 2u);
  ASSERT_TRUE(fs::exists(fs::path(outs[0]) / "truth.json"));
  // dynid data info reads the text files and the HDF5 file alike.
  const auto info = RunDynid("data info --json '" + outs[0] + "'");
  ASSERT_EQ(info.exit_code, 0) << info.out.substr(0, 2000);
  const nlohmann::json j = nlohmann::json::parse(info.out);
  const size_t n = j["trajectories"].size();
  ASSERT_GE(n, 2u);
  EXPECT_EQ(n % 2, 0u);  // each recording once as text, once in the HDF5 file
  // dynid train (least squares on windows of the recordings) on the text files.
  std::ofstream(dir / "train.toml")
      << "[model]\nkind = \"ols\"\n[data]\ndir = \"run0\"\nfiles = [\"*.csv\"]\ninputs = ["
      << c.inputs << "]\noutputs = [" << c.outputs << "]\npast = " << c.past
      << "\nfuture = 0\noffset = " << c.offset << "\n[split]\nkind = \"shuffle\"\n"
      << "[training]\nepochs = 1\n";
  const auto train = RunDynid("train --config '" + (dir / "train.toml").string() + "' --out '" +
                              (dir / "model").string() + "'");
  ASSERT_EQ(train.exit_code, 0) << train.out;
  std::ifstream metrics_in(dir / "model" / "metrics.json");
  ASSERT_TRUE(metrics_in.good());
  const nlohmann::json metrics = nlohmann::json::parse(metrics_in);
  EXPECT_FALSE(metrics.empty());
}

INSTANTIATE_TEST_SUITE_P(
    Robots, SimulateCliTest,
    ::testing::Values(Case{"joint_module", "--set recordings.duration=3",
                           "\"qd_joint\", \"qdd_joint\", \"brake_torque\"", "\"current\"", 0, 0},
                      Case{"hydraulic_arm", "--set recordings.series=8",
                           "\"q_*\", \"qd_*\", \"qdd_*\"", "\"tau_*\"", 0, 0},
                      Case{"hexapod_leg", "--set recordings.samples=600",
                           "\"theta_des_*\", \"theta_real_*\"", "\"target_theta_*\"", 3, 2},
                      Case{"elastic_baxter",
                           "--set paths.duration=3 --set robot.urdf=" DYNID_SHARED_DIR
                           "/robots/baxter/baxter.urdf",
                           "\"ang_left_*\", \"vel_left_*\"", "\"torq_left_*\"", 2, 0}),
    [](const ::testing::TestParamInfo<Case>& p) { return std::string(p.param.robot); });

TEST(SimulateHelpTest, HelpListsEveryRobotAndItsKeys) {
  const auto r = RunDynid("simulate --help");
  EXPECT_EQ(r.exit_code, 0);
  for (const RobotInfo& robot : Robots()) {
    EXPECT_NE(r.out.find(robot.name + ": "), std::string::npos) << robot.name;
    for (const KeyDoc& k : RobotKeys(robot.name)) {
      EXPECT_NE(r.out.find("  " + k.key + " = "), std::string::npos) << k.key;
    }
  }
  EXPECT_NE(r.out.find("plant.coulomb = 1.5"), std::string::npos);
}

}  // namespace
}  // namespace dynid::sim
