// FromName, the loop behind the StringToX functions (include/dynid/core/enum_names.h).
#include "dynid/core/enum_names.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace dynid {
namespace {

enum class Color { kRed, kGreen, kBlue };

const char* ColorName(Color c) {
  switch (c) {
    case Color::kRed:
      return "red";
    case Color::kGreen:
      return "green";
    case Color::kBlue:
      return "blue";
  }
  return "unknown";
}

TEST(FromNameTest, FindsTheValueOfASpelling) {
  Color c = Color::kRed;
  EXPECT_TRUE(FromName("blue", {Color::kRed, Color::kGreen, Color::kBlue}, ColorName, &c));
  EXPECT_EQ(c, Color::kBlue);
  EXPECT_TRUE(FromName(std::string("green"), {Color::kRed, Color::kGreen}, ColorName, &c));
  EXPECT_EQ(c, Color::kGreen);
}

TEST(FromNameTest, LeavesTheValueAloneForAnUnknownOrUnlistedSpelling) {
  Color c = Color::kGreen;
  EXPECT_FALSE(FromName("Blue", {Color::kRed, Color::kGreen, Color::kBlue}, ColorName, &c));
  EXPECT_FALSE(FromName("blue", {Color::kRed, Color::kGreen}, ColorName, &c));  // not listed
  EXPECT_FALSE(FromName("", {Color::kRed}, ColorName, &c));
  EXPECT_EQ(c, Color::kGreen);
}

TEST(NamesOfTest, ListsTheNamesInTheOrderGiven) {
  constexpr Color kAll[] = {Color::kRed, Color::kGreen, Color::kBlue};
  EXPECT_EQ(NamesOf(kAll, ColorName), (std::vector<std::string>{"red", "green", "blue"}));
  EXPECT_EQ(NamesOf({Color::kBlue, Color::kRed}, ColorName),
            (std::vector<std::string>{"blue", "red"}));
  EXPECT_EQ(JoinedNamesOf(kAll, ColorName, ", "), "red, green, blue");
  EXPECT_EQ(JoinedNamesOf({Color::kGreen}, ColorName, " | "), "green");
}

}  // namespace
}  // namespace dynid
