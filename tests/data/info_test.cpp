#include "dynid/data/info.h"

#include <gtest/gtest.h>

#include "common/temp_dir.h"
#include "dynid/core/error.h"

namespace dynid::data {
namespace {

using test_support::TempDir;

TEST(InfoTest, DescribeAndFormat) {
  TempDir dir;
  const std::string p = dir.Write("a.csv", "t,q_a,qd_a\n0,1,-2\n0.5,3,4\n1.0,x,0\n1.5,2,0.25\n");
  ReadOptions o;
  o.on_bad_row = OnBadRow::kSkip;
  ReadSummary s;
  const Dataset d = ReadDataset({p}, o, &s);
  const std::vector<TrajectoryInfo> info = DescribeDataset(d, s);
  // The dropped row leaves t = {0, 0.5, 1.5}: steps {0.5, 1.0}, median 0.75.
  ASSERT_EQ(info.size(), 1u);
  EXPECT_EQ(info[0].min, (std::vector<double>{0, 1, -2}));
  EXPECT_EQ(info[0].max, (std::vector<double>{1.5, 3, 4}));
  EXPECT_EQ(FormatInfo(info), p +
                                  "\n"
                                  "  columns: 3  t q_a qd_a\n"
                                  "  rows: 3 (text, comma-separated, header line)\n"
                                  "  dt: 0.75 s  (median step of time column 't')\n"
                                  "  ranges:\n"
                                  "    t                0 .. 1.5\n"
                                  "    q_a              1 .. 3\n"
                                  "    qd_a            -2 .. 4\n"
                                  "  bad rows: 1 dropped\n"
                                  "    line 4: " +
                                  p + ":4:2: non-numeric value 'x' (column 'q_a')\n");
  ReadSummary wrong;
  EXPECT_THROW(DescribeDataset(d, wrong), Error);
}

}  // namespace
}  // namespace dynid::data
