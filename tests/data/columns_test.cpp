#include "dynid/data/columns.h"

#include <gtest/gtest.h>

#include "dynid/core/error.h"

namespace dynid::data {
namespace {

const std::vector<std::string> kColumns = {"ang_left_s0", "ang_left_s1",  "vel_left_s0",
                                           "vel_left_s1", "torq_left_s0", "t"};

std::string SelectError(const std::vector<std::string>& selectors) {
  try {
    SelectColumns(kColumns, selectors, "f.csv");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(ColumnsTest, GlobMatch) {
  EXPECT_TRUE(GlobMatch("ang_*", "ang_left_s0"));
  EXPECT_TRUE(GlobMatch("*_s?", "vel_left_s1"));
  EXPECT_TRUE(GlobMatch("*", ""));
  EXPECT_TRUE(GlobMatch("a*b*c", "aXXbYYc"));
  EXPECT_TRUE(GlobMatch("a*b*c", "abbc"));
  EXPECT_FALSE(GlobMatch("a*b*c", "aXXbYY"));
  EXPECT_FALSE(GlobMatch("?", ""));
  EXPECT_FALSE(GlobMatch("ang_*", "vel_left_s0"));
  EXPECT_FALSE(GlobMatch("Ang_*", "ang_left_s0"));  // case-sensitive
}

TEST(ColumnsTest, SelectByNameGlobAndIndex) {
  EXPECT_EQ(SelectColumns(kColumns, {}, "f"), (std::vector<Eigen::Index>{0, 1, 2, 3, 4, 5}));
  EXPECT_EQ(SelectColumns(kColumns, {"vel_*", "ang_left_s0"}, "f"),
            (std::vector<Eigen::Index>{2, 3, 0}));
  EXPECT_EQ(SelectColumns(kColumns, {"5", "*_s1"}, "f"), (std::vector<Eigen::Index>{5, 1, 3}));
}

TEST(ColumnsTest, SelectErrors) {
  const std::string columns = " (columns: ang_left_{s0,s1} vel_left_{s0,s1} torq_left_s0 t)";
  EXPECT_EQ(SelectError({"acc_*"}), "f.csv: no column matches 'acc_*'" + columns);
  EXPECT_EQ(SelectError({"tau"}), "f.csv: no column named 'tau'" + columns);
  // --set 'data.inputs=q_*,qd_*' is one string, not two patterns.
  EXPECT_EQ(SelectError({"q_*,qd_*"}),
            "f.csv: no column matches 'q_*,qd_*'" + columns +
                "; several columns are a TOML array: [\"q_*\", \"qd_*\"]");
  EXPECT_EQ(SelectError({"t,tau"}), "f.csv: no column named 't,tau'" + columns +
                                        "; several columns are a TOML array: [\"t\", \"tau\"]");
  EXPECT_EQ(SelectError({"6"}), "f.csv: column index 6 out of range (the file has 6 columns)");
  EXPECT_EQ(SelectError({"*_s0", "vel_left_s0"}),
            "f.csv: column 'vel_left_s0' selected twice (by '*_s0' and 'vel_left_s0')");
}

TEST(ColumnsTest, SelectTrajectory) {
  Trajectory t;
  t.source = "a.csv";
  t.dt = 0.5;
  t.AddColumn("x", Eigen::Vector2d(1, 2));
  t.AddColumn("y", Eigen::Vector2d(3, 4));
  Trajectory s = SelectColumns(t, {"y"});
  EXPECT_EQ(s.columns, std::vector<std::string>{"y"});
  EXPECT_EQ(s.values(1, 0), 4.0);
  EXPECT_EQ(s.dt, 0.5);
  EXPECT_THROW(SelectColumns(t, {"z"}), Error);
}

TEST(ColumnsTest, Compact) {
  EXPECT_EQ(CompactColumnNames(kColumns), "ang_left_{s0,s1} vel_left_{s0,s1} torq_left_s0 t");
  EXPECT_EQ(CompactColumnNames({"a", "b"}), "a b");
  EXPECT_EQ(CompactColumnNames({}), "");
}

}  // namespace
}  // namespace dynid::data
