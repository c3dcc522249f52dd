#include "dynid/core/table_number.h"

#include <limits>

#include <gtest/gtest.h>

namespace dynid {
namespace {

// Reference strings: C's printf("%.4g") of the same values (fmt's g follows it).
TEST(TableNumberTest, FourSignificantDigits) {
  EXPECT_EQ(TableNumber(0.0), "0");
  EXPECT_EQ(TableNumber(0.012345), "0.01235");
  EXPECT_EQ(TableNumber(1.0), "1");
  EXPECT_EQ(TableNumber(-2.5), "-2.5");
  EXPECT_EQ(TableNumber(12346.0), "1.235e+04");
  EXPECT_EQ(TableNumber(1e-5), "1e-05");
}

TEST(TableNumberTest, NotFiniteIsADash) {
  EXPECT_EQ(TableNumber(std::numeric_limits<double>::quiet_NaN()), "–");
  EXPECT_EQ(TableNumber(std::numeric_limits<double>::infinity()), "–");
  EXPECT_EQ(TableNumber(-std::numeric_limits<double>::infinity()), "–");
}

}  // namespace
}  // namespace dynid
