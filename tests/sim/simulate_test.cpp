#include "dynid/sim/simulate.h"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "common/error_message.h"
#include "common/temp_dir.h"
#include "dynid/core/error.h"
#include "dynid/data/reader.h"
#include "dynid/data/text_io.h"

namespace dynid::sim {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

std::string SimulateReadText(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(SimulateTest, RobotsAreListedInHelpOrder) {
  std::vector<std::string> names;
  for (const RobotInfo& r : Robots()) {
    names.push_back(r.name);
    EXPECT_FALSE(r.description.empty()) << r.name;
  }
  EXPECT_EQ(names, (std::vector<std::string>{"joint_module", "hydraulic_arm", "hexapod_leg",
                                             "elastic_baxter"}));
}

TEST(SimulateTest, RobotKeysDocumentEveryKeyWithItsDefault) {
  for (const RobotInfo& r : Robots()) {
    const std::vector<KeyDoc> docs = RobotKeys(r.name);
    bool has_format = false;
    for (const KeyDoc& d : docs) {
      EXPECT_FALSE(d.help.empty()) << r.name << " " << d.key;
      if (d.key == "output.format") {
        has_format = true;
        EXPECT_EQ(d.value, "\"csv\"") << r.name;
      }
    }
    EXPECT_TRUE(has_format) << r.name;
  }
  EXPECT_THAT(test_support::ErrorMessage([] { (void)RobotKeys("crane"); }),
              ::testing::StartsWith("unknown robot 'crane' (robots: joint_module, hydraulic_arm, "
                                    "hexapod_leg, elastic_baxter)"));
}

TEST(SimulateTest, AQuickRunWritesItsRecordingsAndTheRequestIntoTheTruth) {
  const fs::path dir = test_support::FreshTestDir("dynid_simulate");
  SimulateRequest request;
  request.robot = "joint_module";
  request.out = (dir / "a").string();
  request.quick = true;
  request.overrides = {"output.format=\"csv\""};
  std::vector<double> fractions;
  const SimulateSummary summary =
      RunSimulate(request, [&](double f, const std::string&) { fractions.push_back(f); });
  ASSERT_EQ(summary.files.size(), static_cast<size_t>(summary.recordings) + 1);
  EXPECT_EQ(summary.files.back(), (dir / "a" / "truth.json").string());
  Eigen::Index rows = 0;
  for (int i = 0; i < summary.recordings; ++i) {
    const data::Trajectory t =
        data::ReadTextFile(summary.files[static_cast<size_t>(i)], data::ReadOptions(), nullptr);
    rows += t.rows();
  }
  EXPECT_EQ(rows, summary.rows);
  EXPECT_GT(summary.simulated_seconds, 0.0);
  EXPECT_THAT(summary.report,
              ::testing::StartsWith(fmt::format("joint_module: {} recording(s), {} samples, ",
                                                summary.recordings, summary.rows)));
  EXPECT_THAT(summary.report, HasSubstr(fmt::format("wrote {} file(s) to {} (truth.json beside "
                                                    "the data)\n",
                                                    summary.files.size(), request.out)));
  EXPECT_FALSE(fractions.empty());
  const nlohmann::json truth = nlohmann::json::parse(SimulateReadText(dir / "a" / "truth.json"));
  EXPECT_EQ(truth["dynid_simulate"]["robot"], "joint_module");
  EXPECT_EQ(truth["dynid_simulate"]["quick"], true);
  EXPECT_EQ(truth["dynid_simulate"]["config"], "");
  EXPECT_EQ(truth["dynid_simulate"]["overrides"], nlohmann::json({"output.format=\"csv\""}));

  // Seeded: the same request writes the same recordings.
  request.out = (dir / "b").string();
  const SimulateSummary again = RunSimulate(request);
  ASSERT_EQ(again.files.size(), summary.files.size());
  for (size_t i = 0; i + 1 < summary.files.size(); ++i) {
    EXPECT_EQ(SimulateReadText(again.files[i]), SimulateReadText(summary.files[i]))
        << summary.files[i];
  }
}

TEST(SimulateTest, KeysAreCheckedBeforeTheRunAndTheOutputFolderIsRequired) {
  const fs::path dir = test_support::FreshTestDir("dynid_simulate");
  SimulateRequest request;
  request.robot = "joint_module";
  request.out = (dir / "out").string();
  request.quick = true;
  request.overrides = {"plant.inertiaa=0.3"};
  EXPECT_THAT(test_support::ErrorMessage([&] { (void)RunSimulate(request); }),
              HasSubstr("unknown key 'plant.inertiaa'"));
  EXPECT_FALSE(fs::exists(dir / "out"));
  request.overrides.clear();
  request.out.clear();
  EXPECT_EQ(test_support::ErrorMessage([&] { (void)RunSimulate(request); }),
            "simulate: --out is required");
}

}  // namespace
}  // namespace dynid::sim
