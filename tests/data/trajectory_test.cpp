#include "dynid/data/trajectory.h"

#include <gtest/gtest.h>

#include "dynid/core/error.h"

namespace dynid::data {
namespace {

TEST(TrajectoryTest, ColumnsByName) {
  Trajectory t;
  t.name = "a.csv";
  t.source = "/tmp/a.csv";
  t.AddColumn("q", Eigen::Vector3d(1, 2, 3));
  t.AddColumn("qd", Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(t.rows(), 3);
  EXPECT_EQ(t.ColumnIndex("qd"), 1);
  EXPECT_EQ(t.Column("qd")(2), 6.0);
  EXPECT_EQ(t.FindColumn("tau"), -1);
  try {
    t.ColumnIndex("tau");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "/tmp/a.csv: no column named 'tau' (columns: q qd)");
  }
  EXPECT_THROW(t.AddColumn("q", Eigen::Vector3d::Zero()), Error);
  EXPECT_THROW(t.AddColumn("x", Eigen::Vector2d::Zero()), Error);
}

}  // namespace
}  // namespace dynid::data
