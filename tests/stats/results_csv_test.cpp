#include "dynid/stats/results_csv.h"

#include <gtest/gtest.h>

#include <string>

#include "dynid/core/error.h"
#include "stats/temp_file.h"

namespace dynid::stats {
namespace {

using testing::TempFile;

std::string ErrorOf(const std::string& path, const std::string& group, const std::string& metric,
                    const GroupedColumnOptions& options = {}) {
  try {
    ReadGroupedColumn(path, group, metric, options);
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

TEST(ResultsCsvTest, ReadsGroupsInFileOrder) {
  const TempFile file("order.csv",
                      "config, seed ,rmse\r\n"
                      "\"b, wide\",1,0.5\r\n"
                      "a,1,1e-3\r\n"
                      "\r\n"
                      "\"b, wide\",2, 0.25 \r\n"
                      "a,2,-2\r\n");
  const auto groups = ReadGroupedColumn(file.path(), "config", "rmse");
  ASSERT_EQ(groups.size(), 2u);
  EXPECT_EQ(groups[0].name, "b, wide");
  EXPECT_EQ(groups[0].values, (std::vector<double>{0.5, 0.25}));
  EXPECT_EQ(groups[1].name, "a");
  EXPECT_EQ(groups[1].values, (std::vector<double>{1e-3, -2.0}));
  // Header names are trimmed too; the seed column works as a numeric group.
  const auto by_seed = ReadGroupedColumn(file.path(), "seed", "rmse");
  EXPECT_EQ(by_seed[0].name, "1");
}

TEST(ResultsCsvTest, SplitsQuotedFields) {
  EXPECT_EQ(SplitCsvLine(R"(a, "x ""y"" z" ,3)", "f:1"),
            (std::vector<std::string>{"a", "x \"y\" z", "3"}));
  EXPECT_EQ(SplitCsvLine("a,,b", "f:1"), (std::vector<std::string>{"a", "", "b"}));
}

TEST(ResultsCsvTest, BadInputMessages) {
  const TempFile ok("ok.csv", testing::UnequalExampleCsv());
  EXPECT_EQ(ErrorOf("/nonexistent/results.csv", "model", "rmse"),
            "/nonexistent/results.csv: cannot open file");
  const TempFile empty("empty.csv", "\n  \n");
  EXPECT_EQ(ErrorOf(empty.path(), "model", "rmse"),
            empty.path() + ": empty file (expected a header line)");
  EXPECT_EQ(ErrorOf(ok.path(), "model", "mae"),
            ok.path() + ": no column named 'mae' (available: model, seed, rmse)");
  EXPECT_EQ(ErrorOf(ok.path(), "network", "rmse"),
            ok.path() + ": no column named 'network' (available: model, seed, rmse)");
  const TempFile fields("fields.csv", "model,seed,rmse\nA,1,4.1\nA,2\n");
  EXPECT_EQ(ErrorOf(fields.path(), "model", "rmse"),
            fields.path() + ":3: expected 3 fields, found 2");
  const TempFile text("text.csv", "model,seed,rmse\nA,1,4.1\nA,2,4.2\nA,3,fast\n");
  EXPECT_EQ(ErrorOf(text.path(), "model", "rmse"),
            text.path() + ":4: column 'rmse' is not a finite number: 'fast'");
  const TempFile nan("nan.csv", "model,seed,rmse\nA,1,nan\n");
  EXPECT_EQ(ErrorOf(nan.path(), "model", "rmse"),
            nan.path() + ":2: column 'rmse' is not a finite number: 'nan'");
  const TempFile blank("blank.csv", "model,seed,rmse\nA,1,\n");
  EXPECT_EQ(ErrorOf(blank.path(), "model", "rmse"),
            blank.path() + ":2: column 'rmse' is not a finite number: ''");
  const TempFile quote("quote.csv", "model,seed,rmse\n\"A,1,4.1\n");
  EXPECT_EQ(ErrorOf(quote.path(), "model", "rmse"), quote.path() + ":2: unterminated quoted field");
  const TempFile single("single.csv", "model,seed,rmse\nA,1,4.1\nA,2,4.2\nB,1,5.0\n");
  EXPECT_EQ(ErrorOf(single.path(), "model", "rmse"),
            single.path() + ": group 'B' has 1 value of 'rmse' (at least 2 needed)");
  const TempFile one("one.csv", "model,seed,rmse\nA,1,4.1\nA,2,4.2\n");
  GroupedColumnOptions two_groups;
  two_groups.min_groups = 2;
  EXPECT_EQ(ErrorOf(one.path(), "model", "rmse", two_groups),
            one.path() + ": column 'model' has 1 group (at least 2 needed)");
  EXPECT_EQ(ErrorOf(one.path(), "model", "rmse"), "no error");
}

}  // namespace
}  // namespace dynid::stats
