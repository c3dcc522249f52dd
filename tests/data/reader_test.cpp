#include "dynid/data/reader.h"

#include <gtest/gtest.h>

#include <map>

#include "common/error_message.h"
#include "common/temp_dir.h"
#include "dynid/core/error.h"
#include "dynid/data/hdf5_io.h"

namespace dynid::data {
namespace {

using test_support::ErrorMessage;
using test_support::TempDir;

const std::string kBaxter = std::string(DYNID_SHARED_DIR) + "/datasets/baxter/train";
const std::string kTruncated = "sin_XYZ_8s_T2_Tz_4T_r5_ang_vel_torq.csv";

// Data rows per file: `wc -l` (GNU coreutils 9.1) minus the header line; every file ends in a
// newline except the truncated one, whose 5,624 lines are the header and 5,623 full rows
// followed by the 10-field line 5625 (field counts checked with awk '{print NF}').
const std::map<std::string, Eigen::Index> kBaxterRows = {
    {"Random_ang_vel_torq.csv", 5661},
    {"sin_XYZ_10s_T2_5_Tz_4T_r15_ang_vel_torq.csv", 5662},
    {"sin_XYZ_10s_T2_5_Tz_4T_r18_ang_vel_torq.csv", 5651},
    {"sin_XYZ_10s_T2_Tz_5T_r10_ang_vel_torq.csv", 5665},
    {"sin_XYZ_10s_T2_Tz_5T_r5_ang_vel_torq.csv", 5657},
    {"sin_XYZ_12_5s_T2_5_Tz_5T_r15_ang_vel_torq.csv", 5654},
    {"sin_XYZ_12s_T2_Tz_6T_r10_ang_vel_torq.csv", 5654},
    {"sin_XYZ_12s_T2_Tz_6T_r5_ang_vel_torq.csv", 5659},
    {"sin_XYZ_15s_T2_5_Tz_6T_r15_ang_vel_torq.csv", 5660},
    {"sin_XYZ_15s_T2_5_Tz_6T_r18_ang_vel_torq.csv", 5657},
    {"sin_XYZ_8s_T2_Tz_4T_r10_ang_vel_torq.csv", 5655},
    {kTruncated, 5623},
};

std::string ReadError(const std::vector<std::string>& paths, const ReadOptions& o = {}) {
  try {
    ReadDataset(paths, o, nullptr);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(ReaderTest, BaxterTruncatedRowIsAnError) {
  EXPECT_EQ(ReadError({kBaxter}),
            kBaxter + "/" + kTruncated + ":5625: expected 21 fields, found 10");
}

TEST(ReaderTest, BaxterAllFilesWithSkip) {
  ReadOptions o;
  o.on_bad_row = OnBadRow::kSkip;
  ReadSummary s;
  Dataset d = ReadDataset({kBaxter}, o, &s);
  ASSERT_EQ(d.trajectories.size(), 12u);
  ASSERT_EQ(s.trajectories.size(), 12u);
  Eigen::Index total = 0;
  for (std::size_t i = 0; i < 12; ++i) {
    const Trajectory& t = d.trajectories[i];
    SCOPED_TRACE(t.name);
    ASSERT_EQ(kBaxterRows.count(t.name), 1u);
    EXPECT_EQ(t.rows(), kBaxterRows.at(t.name));
    ASSERT_EQ(t.columns.size(), 21u);
    EXPECT_EQ(t.columns[0], "ang_left_s0");
    EXPECT_EQ(t.columns[13], "vel_left_w2");
    EXPECT_EQ(t.columns[20], "torq_left_w2");
    // The README's range for the Δq/q̇ estimate.
    EXPECT_GE(t.dt, 0.0100);
    EXPECT_LE(t.dt, 0.0101);
    EXPECT_EQ(s.trajectories[i].dt_source, DtSource::kPositionVelocity);
    EXPECT_EQ(s.trajectories[i].delimiter, Delimiter::kWhitespace);
    EXPECT_TRUE(s.trajectories[i].header);
    // Each file's own estimate is near 10 ms too (not used: the pooled one is).
    EXPECT_NEAR(s.trajectories[i].dt_file_estimate, 0.01, 2e-4);
    total += t.rows();
    if (t.name == kTruncated) {
      ASSERT_EQ(s.trajectories[i].dropped.size(), 1u);
      EXPECT_EQ(s.trajectories[i].dropped[0].line, 5625);
      EXPECT_EQ(s.trajectories[i].dropped[0].message,
                kBaxter + "/" + kTruncated + ":5625: expected 21 fields, found 10");
    } else {
      EXPECT_TRUE(s.trajectories[i].dropped.empty());
    }
  }
  EXPECT_EQ(d.trajectories.front().name, "Random_ang_vel_torq.csv");  // sorted by name
  EXPECT_EQ(s.rows, total);
  EXPECT_EQ(s.dropped_rows, 1);
  // First data row of Random_ang_vel_torq.csv, as printed in the file.
  EXPECT_EQ(d.trajectories[0].values(0, 0), -0.9004467224887379);
  EXPECT_EQ(d.trajectories[0].values(0, 15), -11.936);
  EXPECT_NE(s.Report().find(":5625: expected 21 fields, found 10"), std::string::npos);
}

TEST(ReaderTest, BaxterSelectionPerFileDtAndThreads) {
  ReadOptions o;
  o.columns = {"ang_left_*", "torq_left_s?"};
  o.dt_pooled = false;
  o.threads = 1;
  ReadSummary s1;
  Dataset one = ReadDataset(
      {kBaxter + "/Random_ang_vel_torq.csv", kBaxter + "/sin_XYZ_10s_T2_Tz_5T_r5_ang_vel_torq.csv"},
      o, &s1);
  ASSERT_EQ(one.trajectories.size(), 2u);
  EXPECT_EQ(one.trajectories[0].columns.size(), 9u);
  EXPECT_EQ(one.trajectories[0].columns[8], "torq_left_s1");
  // Per-file: the estimate of the file alone.
  EXPECT_EQ(one.trajectories[0].dt, s1.trajectories[0].dt_file_estimate);
  o.threads = 2;
  Dataset two = ReadDataset(
      {kBaxter + "/Random_ang_vel_torq.csv", kBaxter + "/sin_XYZ_10s_T2_Tz_5T_r5_ang_vel_torq.csv"},
      o, nullptr);
  for (int k = 0; k < 2; ++k) {
    EXPECT_TRUE((one.trajectories[k].values.array() == two.trajectories[k].values.array()).all());
  }
}

TEST(ReaderTest, DtGivenTimeAndUnknown) {
  TempDir dir;
  dir.Write("a.csv", "t,x\n0,1\n0.5,2\n1.0,3\n");
  dir.Write("b.txt", "t x\n0 1\n0.5 2\n1.5 3\n");
  dir.Write("ignored.dat", "junk");
  ReadSummary s;
  Dataset d = ReadDataset({dir.path()}, {}, &s);
  ASSERT_EQ(d.trajectories.size(), 2u);
  EXPECT_EQ(d.trajectories[0].dt, 0.5);
  EXPECT_EQ(d.trajectories[1].dt, 0.75);  // median of the steps {0.5, 1.0}
  EXPECT_EQ(s.trajectories[0].dt_source, DtSource::kTimeColumn);
  EXPECT_EQ(s.trajectories[0].dt_method, "median step of time column 't'");
  ReadOptions o;
  o.dt = 0.25;
  d = ReadDataset({dir.path()}, o, &s);
  EXPECT_EQ(d.trajectories[1].dt, 0.25);
  EXPECT_EQ(s.trajectories[1].dt_method, "given");
  dir.Write("c.csv", "x,y\n1,2\n");
  d = ReadDataset({dir.path() + "/c.csv"}, {}, &s);
  EXPECT_EQ(d.trajectories[0].dt, 0.0);
  EXPECT_EQ(s.trajectories[0].dt_source, DtSource::kUnknown);
}

TEST(ReaderTest, Errors) {
  TempDir dir;
  EXPECT_EQ(ReadError({dir.path() + "/nope"}), dir.path() + "/nope: no such file or directory");
  EXPECT_EQ(ReadError({dir.path()}),
            dir.path() + ": directory holds no *.csv, *.txt, *.h5 or *.hdf5 file");
  const std::string a = dir.Write("a.csv", "x,y\n1,2\n");
  const std::string b = dir.Write("b.csv", "x,z\n1,2\n");
  EXPECT_EQ(ReadError({a, b}), b + ": columns differ from " + a +
                                   " (2 vs 2 columns; first difference at column 2: 'z' vs 'y')");
  ReadOptions o;
  o.columns = {"y"};
  EXPECT_EQ(ReadError({a, b}, o), b + ": no column named 'y' (columns: x z)");
  o.columns = {"x"};
  EXPECT_EQ(ReadDataset({a, b}, o, nullptr).trajectories.size(), 2u);
  o.dt = -1;
  EXPECT_EQ(ReadError({a}, o), "read options: dt must be >= 0, got -1");
  EXPECT_EQ(ReadError({}), "no input files given");
  // Errors of the files themselves come before cross-file checks; the first failing file in
  // order is reported, whatever the thread schedule.
  const std::string e = dir.Write("e.csv", "");
  const std::string f = dir.Write("f.csv", "x\nnan\n");
  EXPECT_EQ(ReadError({dir.path()}), e + ": empty file");
  EXPECT_EQ(ReadError({f, e}), f + ":2:1: non-finite value 'nan' (column 'x')");
}

TEST(ReaderTest, Hdf5InDirectory) {
  TempDir dir;
  Dataset d;
  Trajectory t;
  t.name = "g";
  t.dt = 0.002;
  t.AddColumn("q", Eigen::Vector3d(1, 2, 3));
  d.trajectories = {t};
  WriteHdf5File(dir.path() + "/x.h5", d);
  ReadSummary s;
  Dataset r = ReadDataset({dir.path()}, {}, &s);
  ASSERT_EQ(r.trajectories.size(), 1u);
  EXPECT_EQ(r.trajectories[0].dt, 0.002);
  EXPECT_EQ(s.trajectories[0].dt_source, DtSource::kFile);
}

// The spellings of the reading options and of TrajectorySummary::format are the CLI's and
// docs/data.md's: each reads back to its value, and an unknown one names the allowed ones.
TEST(ReaderTest, EnumSpellingsRoundTrip) {
  for (Delimiter d : {Delimiter::kAuto, Delimiter::kWhitespace, Delimiter::kComma}) {
    EXPECT_EQ(StringToDelimiter(DelimiterToString(d)), d);
  }
  EXPECT_EQ(DelimiterToString(Delimiter::kComma), "comma");
  EXPECT_EQ(ErrorMessage([] { StringToDelimiter("tab"); }),
            "unknown delimiter 'tab' (expected auto, whitespace or comma)");
  for (HeaderMode h : {HeaderMode::kAuto, HeaderMode::kYes, HeaderMode::kNo}) {
    EXPECT_EQ(StringToHeaderMode(HeaderModeToString(h)), h);
  }
  EXPECT_EQ(ErrorMessage([] { StringToHeaderMode("maybe"); }),
            "unknown header mode 'maybe' (expected auto, yes or no)");
  for (OnBadRow p : {OnBadRow::kError, OnBadRow::kSkip}) {
    EXPECT_EQ(StringToOnBadRow(OnBadRowToString(p)), p);
    OnBadRow q = p == OnBadRow::kSkip ? OnBadRow::kError : OnBadRow::kSkip;
    EXPECT_TRUE(TryStringToOnBadRow(OnBadRowToString(p), &q));
    EXPECT_EQ(q, p);
  }
  EXPECT_EQ(OnBadRowToString(OnBadRow::kSkip), "skip");
  EXPECT_EQ(ErrorMessage([] { StringToOnBadRow("drop"); }),
            "unknown bad-row policy 'drop' (expected error or skip)");
  OnBadRow kept = OnBadRow::kSkip;
  EXPECT_FALSE(TryStringToOnBadRow("drop", &kept));
  EXPECT_EQ(kept, OnBadRow::kSkip);  // left alone
  for (FileFormat f : {FileFormat::kText, FileFormat::kHdf5}) {
    EXPECT_EQ(StringToFileFormat(FileFormatToString(f)), f);
  }
  EXPECT_EQ(FileFormatToString(FileFormat::kText), "text");
  EXPECT_EQ(FileFormatToString(FileFormat::kHdf5), "hdf5");
  EXPECT_EQ(ErrorMessage([] { StringToFileFormat("csv"); }),
            "unknown file format 'csv' (expected text or hdf5)");
}

// TrajectorySummary carries the file's kind and the delimiter found as enums: a comma file
// read with kAuto says kComma, an HDF5 group says kHdf5 and no delimiter (kAuto).
TEST(ReaderTest, SummaryFormatAndDelimiter) {
  TempDir dir;
  const std::string c = dir.Write("c.csv", "x,y\n1,2\n");
  const std::string w = dir.Write("w.txt", "x y\n1 2\n");
  Dataset d;
  Trajectory t;
  t.name = "g";
  t.AddColumn("x", Eigen::Vector2d(1, 2));
  d.trajectories = {t};
  WriteHdf5File(dir.path() + "/h.h5", d);
  std::vector<TrajectorySummary> s;
  ReadFile(c, {}, &s);
  ReadFile(w, {}, &s);
  ReadFile(dir.path() + "/h.h5", {}, &s);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[0].format, FileFormat::kText);
  EXPECT_EQ(s[0].delimiter, Delimiter::kComma);
  EXPECT_EQ(s[1].format, FileFormat::kText);
  EXPECT_EQ(s[1].delimiter, Delimiter::kWhitespace);
  EXPECT_EQ(s[2].format, FileFormat::kHdf5);
  EXPECT_EQ(s[2].delimiter, Delimiter::kAuto);
}

}  // namespace
}  // namespace dynid::data
