#include "dynid/data/windows.h"

#include <gtest/gtest.h>

#include "dynid/core/error.h"

namespace dynid::data {
namespace {

// Two trajectories with values(i, j) = 1000 * trajectory + 10 * i + j.
Dataset MakeDataset(Eigen::Index rows0, Eigen::Index rows1) {
  Dataset d;
  for (int t = 0; t < 2; ++t) {
    Trajectory tr;
    tr.columns = {"a", "b", "c"};
    const Eigen::Index rows = t == 0 ? rows0 : rows1;
    tr.values.resize(rows, 3);
    for (Eigen::Index i = 0; i < rows; ++i) {
      for (int j = 0; j < 3; ++j) tr.values(i, j) = 1000.0 * t + 10.0 * i + j;
    }
    d.trajectories.push_back(tr);
  }
  return d;
}

TEST(WindowsTest, CausalWithOffset) {
  // P = 3, F = 0, m = 2 (hexapod study): inputs rows a-3..a, target a+2.
  WindowOptions o;
  o.past = 3;
  o.target_offset = 2;
  // 10 rows: anchors 3..7 -> 5 windows.
  EXPECT_EQ(CountWindows(10, o), 5);
  const Dataset d = MakeDataset(10, 6);
  const std::vector<WindowIndex> w = MakeWindows(d, o);
  ASSERT_EQ(w.size(), 5u + 1u);  // 6 rows: anchor 3 only
  EXPECT_EQ(w[0].trajectory, 0);
  EXPECT_EQ(w[0].start, 0);
  EXPECT_EQ(w[0].target, 5);
  EXPECT_EQ(w[4].start, 4);
  EXPECT_EQ(w[4].target, 9);  // last row of trajectory 0: never beyond
  EXPECT_EQ(w[5].trajectory, 1);
  EXPECT_EQ(w[5].start, 0);
  EXPECT_EQ(w[5].target, 5);
}

TEST(WindowsTest, CentredStrideAndShort) {
  WindowOptions o;
  o.past = 2;
  o.future = 2;
  o.stride = 3;
  // 11 rows: anchors 2, 5, 8 (8 + 2 = 10 is the last row).
  EXPECT_EQ(CountWindows(11, o), 3);
  EXPECT_EQ(CountWindows(5, o), 1);
  EXPECT_EQ(CountWindows(4, o), 0);
  o.target_offset = -4;               // target before the window: anchors need a - 4 >= 0
  EXPECT_EQ(CountWindows(11, o), 2);  // anchors 4, 7
  const std::vector<WindowIndex> w = MakeWindows(MakeDataset(11, 4), o);
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(w[0].start, 2);
  EXPECT_EQ(w[0].target, 0);
  EXPECT_EQ(w[1].start, 5);
}

TEST(WindowsTest, InvalidOptions) {
  WindowOptions o;
  o.stride = 0;
  try {
    MakeWindows(MakeDataset(3, 3), o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "window stride must be >= 1, got 0");
  }
  o.stride = 1;
  o.past = -1;
  EXPECT_THROW(MakeWindows(MakeDataset(3, 3), o), Error);
}

TEST(WindowsTest, GatherBatchLayout) {
  WindowOptions o;
  o.past = 1;
  o.future = 1;
  o.target_offset = 0;
  const Dataset d = MakeDataset(5, 4);
  const std::vector<WindowIndex> w = MakeWindows(d, o);
  ASSERT_EQ(w.size(), 3u + 2u);
  const std::vector<Eigen::Index> in = {2, 0};
  const std::vector<Eigen::Index> out = {1};
  const std::vector<WindowIndex> batch = {w[4], w[0]};
  Eigen::MatrixXf x(3 * 2, 2), y(1, 2);
  GatherBatch<float>(d, o, batch, in, out, &x, &y);
  // Window w[4]: trajectory 1, rows 1..3, target 2.
  for (int s = 0; s < 3; ++s) {
    EXPECT_EQ(x(s * 2 + 0, 0), 1000 + 10 * (1 + s) + 2);
    EXPECT_EQ(x(s * 2 + 1, 0), 1000 + 10 * (1 + s) + 0);
    EXPECT_EQ(x(s * 2 + 0, 1), 10 * s + 2);
  }
  EXPECT_EQ(y(0, 0), 1000 + 20 + 1);
  EXPECT_EQ(y(0, 1), 10 + 1);
  Eigen::MatrixXd wrong(5, 2);
  try {
    GatherBatch<double>(d, o, batch, in, out, &wrong, nullptr);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "GatherBatch: inputs must be 6x2, got 5x2");
  }
  const std::vector<WindowIndex> outside = {{0, 3, 4}};
  Eigen::MatrixXd x1(6, 1);
  EXPECT_THROW(GatherBatch<double>(d, o, outside, in, out, &x1, nullptr), Error);
}

}  // namespace
}  // namespace dynid::data
