// End-to-end tests of `dynid data` (apps/dynid/data.cpp) through the built program.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/cli.h"
#include "common/temp_dir.h"
#include "dynid/data/reader.h"

namespace dynid::data {
namespace {

using test_support::TempDir;

const std::string kCliBaxter = std::string(DYNID_SHARED_DIR) + "/datasets/baxter/train";
const std::string kCliTruncated = kCliBaxter + "/sin_XYZ_8s_T2_Tz_4T_r5_ang_vel_torq.csv";

using test_support::CliRun;

CliRun Dynid(const std::string& args) { return test_support::RunDynid(args); }

TEST(DataCliTest, InfoOnBaxterFile) {
  const CliRun r = Dynid("data info " + kCliBaxter + "/Random_ang_vel_torq.csv");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(
      r.out.find("columns: 21  ang_left_{s0,s1,e0,e1,w0,w1,w2} vel_left_{s0,s1,e0,e1,w0,w1,w2} "
                 "torq_left_{s0,s1,e0,e1,w0,w1,w2}"),
      std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("rows: 5661"), std::string::npos);
  // One file alone: its own Δq/q̇ estimate (0.00989152 s, see reader_test for the pooled one).
  EXPECT_NE(r.out.find("dt: 0.00989152 s  (median of central dq/qd over"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("torq_left_s1         -30.7 .. 1.936"), std::string::npos) << r.out;
}

TEST(DataCliTest, InfoOnBaxterFolderFailsOnTruncatedRow) {
  const CliRun r = Dynid("data info " + kCliBaxter);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.out, "dynid: error: " + kCliTruncated + ":5625: expected 21 fields, found 10\n");
}

TEST(DataCliTest, InfoSkipListsLine5625AndJson) {
  CliRun r = Dynid("data info --on-bad-row=skip " + kCliBaxter);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("  bad rows: 1 dropped\n    line 5625: " + kCliTruncated +
                       ":5625: expected 21 fields, found 10\n"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("dt: 0.0100301 s  (median of central dq/qd pooled over 12 files"),
            std::string::npos);
  EXPECT_NE(r.out.find("12 trajectories, 67858 rows, 1 bad rows dropped"), std::string::npos);

  r = Dynid("data info --json --on-bad-row=skip --columns 'ang_left_*,torq_left_s0' " + kCliBaxter);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["trajectories"].size(), 12u);
  const nlohmann::json& last = j["trajectories"][11];
  EXPECT_EQ(last["columns"].size(), 8u);
  EXPECT_EQ(last["file_columns"], 21);
  EXPECT_EQ(last["rows"], 5623);
  EXPECT_EQ(last["dropped"][0]["line"], 5625);
  EXPECT_EQ(last["dt_source"], "position-velocity");
  EXPECT_GE(last["dt"].get<double>(), 0.0100);
  EXPECT_LE(last["dt"].get<double>(), 0.0101);
  EXPECT_EQ(j["dropped_rows"], 1);
}

TEST(DataCliTest, ConvertRoundTrip) {
  TempDir dir;
  const std::string h5 = dir.path() + "/b.h5";
  CliRun r = Dynid("data convert --on-bad-row=skip " + kCliTruncated + " " + kCliBaxter +
                   "/Random_ang_vel_torq.csv --out " + h5);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("wrote 2 trajectories (11284 rows) to 1 file: " + h5), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("dropped: " + kCliTruncated + ":5625"), std::string::npos);
  r = Dynid("data convert " + h5 + " --out " + dir.path() + "/csv");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  ReadOptions skip;
  skip.on_bad_row = OnBadRow::kSkip;
  const Dataset a =
      ReadDataset({kCliTruncated, kCliBaxter + "/Random_ang_vel_torq.csv"}, skip, nullptr);
  const Dataset b = ReadDataset({dir.path() + "/csv/sin_XYZ_8s_T2_Tz_4T_r5_ang_vel_torq.csv",
                                 dir.path() + "/csv/Random_ang_vel_torq.csv"},
                                {}, nullptr);
  ASSERT_EQ(b.trajectories.size(), 2u);
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(a.trajectories[k].columns, b.trajectories[k].columns);
    EXPECT_TRUE((a.trajectories[k].values.array() == b.trajectories[k].values.array()).all());
  }
  r = Dynid("data info " + dir.path() + "/nope.csv");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.out, "dynid: error: " + dir.path() + "/nope.csv: no such file or directory\n");
  r = Dynid("data info --on-bad-row=maybe " + h5);
  EXPECT_EQ(r.exit_code, 2);
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

std::vector<std::string> FilesIn(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    names.push_back(e.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

// Issue 19: `data convert --out` set to the input's own folder replaced the recording with the
// selected columns and exited 0. Outputs are checked against inputs by file identity.
TEST(DataCliTest, ConvertNeverOverwritesItsInput) {
  TempDir dir;
  const std::string csv = dir.Write("run.csv", "q,qd,tau\n1,2,3\n4,5,6\n");
  CliRun r = Dynid("data convert " + csv + " --columns q --out " + dir.path());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.out, "dynid: error: " + csv + ": refusing to overwrite an input file (" + csv +
                       "); choose another --out\n");
  EXPECT_EQ(Slurp(csv), "q,qd,tau\n1,2,3\n4,5,6\n");
  // The same folder through another spelling is the same file.
  r = Dynid("data convert " + csv + " --out " + dir.path() + "/./");
  EXPECT_EQ(r.exit_code, 1) << r.out;
  const std::string h5 = dir.path() + "/run.h5";
  ASSERT_EQ(Dynid("data convert " + csv + " --out " + h5).exit_code, 0);
  const std::string before = Slurp(h5);
  r = Dynid("data convert " + h5 + " --columns q --out " + h5);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("refusing to overwrite an input file"), std::string::npos) << r.out;
  EXPECT_EQ(Slurp(h5), before);
  EXPECT_EQ(FilesIn(dir.path()), (std::vector<std::string>{"run.csv", "run.h5"}));
}

// Issue 19: a full disk left half-written CSVs that read back as valid, shorter recordings.
// Every output now goes through a temporary and a rename: the old file stays, nothing else.
TEST(DataCliTest, ConvertOnAFullDiskLeavesNoPartialFile) {
  TempDir dir;
  const std::string out = dir.path() + "/out";
  ASSERT_EQ(Dynid("data convert " + kCliBaxter + "/Random_ang_vel_torq.csv --out " + out).exit_code,
            0);
  const std::string file = out + "/Random_ang_vel_torq.csv";
  const std::string before = Slurp(file);
  ASSERT_GT(before.size(), 100000u);
  CliRun r = test_support::RunDynidOnFullDisk(
      65536,
      "data convert " + kCliBaxter + "/Random_ang_vel_torq.csv --columns 'ang_*' --out " + out);
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_EQ(r.out, "dynid: error: " + file + ": cannot write: File too large\n");
  EXPECT_EQ(Slurp(file), before);
  EXPECT_EQ(FilesIn(out), (std::vector<std::string>{"Random_ang_vel_torq.csv"}));
}

TEST(DataCliTest, HelpDescribesCommands) {
  const CliRun r = Dynid("data info --help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("--on-bad-row"), std::string::npos);
  EXPECT_NE(r.out.find("sampling period"), std::string::npos);
}

}  // namespace
}  // namespace dynid::data
