#include "ident/csv_table.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "dynid/core/error.h"

namespace dynid::ident::internal {
namespace {

std::string Write(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("dynid_csv_table_" + std::to_string(getpid()) + "_" + name);
  std::ofstream(path) << text;
  return path.string();
}

TEST(ReadCsvTable, ReadsHeaderAndRows) {
  const std::string path = Write("ok.csv", "t, q ,qd\n0,1.5,-2e-3\n\n0.01,1.25,4\n");
  const data::Trajectory t = ReadCsvTable(path);
  EXPECT_EQ(t.columns, (std::vector<std::string>{"t", "q", "qd"}));
  ASSERT_EQ(t.rows(), 2);
  EXPECT_EQ(t.values(0, 2), -2e-3);
  EXPECT_EQ(t.values(1, 1), 1.25);
  EXPECT_EQ(t.name, std::filesystem::path(path).filename().string());
  std::filesystem::remove(path);
}

TEST(ReadCsvTable, ErrorsNameFileAndLine) {
  const std::string fields = Write("fields.csv", "a,b\n1,2\n3\n");
  try {
    ReadCsvTable(fields);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), fields + ":3: 1 fields, the header has 2");
  }
  const std::string number = Write("number.csv", "a,b\n1,x2\n");
  try {
    ReadCsvTable(number);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), number + ":2: column 'b': 'x2' is not a number");
  }
  try {
    ReadCsvTable("/nonexistent/file.csv");
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/file.csv: cannot open file");
  }
  std::filesystem::remove(fields);
  std::filesystem::remove(number);
}

}  // namespace
}  // namespace dynid::ident::internal
