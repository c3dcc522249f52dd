#include "dynid/data/writer.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "common/temp_dir.h"
#include "dynid/core/error.h"
#include "dynid/data/reader.h"

namespace dynid::data {
namespace {

using test_support::TempDir;

const std::string kWriterBaxter = std::string(DYNID_SHARED_DIR) + "/datasets/baxter/train";

void ExpectSameNumbers(const Dataset& a, const Dataset& b) {
  ASSERT_EQ(a.trajectories.size(), b.trajectories.size());
  for (std::size_t i = 0; i < a.trajectories.size(); ++i) {
    const Trajectory& x = a.trajectories[i];
    const Trajectory& y = b.trajectories[i];
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.columns, y.columns);
    ASSERT_EQ(x.values.rows(), y.values.rows());
    ASSERT_EQ(x.values.cols(), y.values.cols());
    // Bitwise equal doubles, not approximately equal.
    EXPECT_TRUE((x.values.array() == y.values.array()).all()) << x.name;
  }
}

// CSV -> HDF5 -> CSV on three real Baxter files (one with the truncated row, skipped).
TEST(WriterTest, BaxterRoundTripIsLossless) {
  TempDir dir;
  ReadOptions o;
  o.on_bad_row = OnBadRow::kSkip;
  const std::vector<std::string> inputs = {
      kWriterBaxter + "/Random_ang_vel_torq.csv",
      kWriterBaxter + "/sin_XYZ_12s_T2_Tz_6T_r5_ang_vel_torq.csv",
      kWriterBaxter + "/sin_XYZ_8s_T2_Tz_4T_r5_ang_vel_torq.csv"};
  const Dataset original = ReadDataset(inputs, o, nullptr);
  const std::string h5 = dir.path() + "/baxter.h5";
  EXPECT_EQ(WriteDataset(original, h5), std::vector<std::string>{h5});
  ReadSummary hs;
  const Dataset from_h5 = ReadDataset({h5}, {}, &hs);
  ExpectSameNumbers(original, from_h5);
  // dt travels as the group attribute.
  EXPECT_EQ(from_h5.trajectories[0].dt, original.trajectories[0].dt);
  EXPECT_EQ(hs.trajectories[0].dt_source, DtSource::kFile);

  const std::string out = dir.path() + "/csv";
  const std::vector<std::string> files = WriteDataset(from_h5, out);
  ASSERT_EQ(files.size(), 3u);
  EXPECT_EQ(files[0], out + "/Random_ang_vel_torq.csv");
  const Dataset back = ReadDataset({out}, {}, nullptr);
  ExpectSameNumbers(original, back);
  // Same dt: re-estimated from the same numbers.
  EXPECT_EQ(back.trajectories[2].dt, original.trajectories[2].dt);
}

TEST(WriterTest, NamesAndErrors) {
  TempDir dir;
  Dataset d;
  Trajectory t;
  t.name = "run1";
  t.AddColumn("x", Eigen::Vector2d(1, 2));
  d.trajectories = {t, t};
  d.trajectories[1].name = "run1.csv";
  try {
    WriteDataset(d, dir.path() + "/o");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              dir.path() + "/o: two trajectories would be written to 'run1.csv'");
  }
  d.trajectories.pop_back();
  WriteOptions w;
  w.delimiter = ' ';
  const std::vector<std::string> f = WriteDataset(d, dir.path() + "/o", w);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0], dir.path() + "/o/run1.csv");
  TrajectorySummary s;
  std::vector<TrajectorySummary> ss;
  ReadFile(f[0], {}, &ss);
  EXPECT_EQ(ss[0].delimiter, Delimiter::kWhitespace);
  EXPECT_THROW(WriteDataset(Dataset{}, dir.path() + "/e.h5"), Error);
}

}  // namespace
}  // namespace dynid::data
