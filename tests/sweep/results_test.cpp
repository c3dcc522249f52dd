#include "dynid/sweep/results.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <set>

#include "common/temp_dir.h"
#include "dynid/core/error.h"
#include "sweep/sweep_test_util.h"

namespace dynid::sweep {
namespace {

namespace fs = std::filesystem;
using sweep_test::Read;

TEST(ResultsTable, FieldsWithCommasQuotesAndLineBreaksRoundTrip) {
  const Table t = TableOfRows({{{"run", "r0000"}, {"model.units", "[64, 64]"}},
                               {{"run", "r0001"}, {"error", "bad \"x\", line\nnext"}}});
  EXPECT_EQ(t.header, (std::vector<std::string>{"run", "model.units", "error"}));
  const std::string csv = FormatCsv(t);
  EXPECT_EQ(csv,
            "run,model.units,error\n"
            "r0000,\"[64, 64]\",\n"
            "r0001,,\"bad \"\"x\"\", line next\"\n");
  const Table back = ParseCsv(csv, "t.csv", false);
  EXPECT_EQ(back.header, t.header);
  EXPECT_EQ(back.rows[0][1], "[64, 64]");
  EXPECT_EQ(back.rows[1][2], "bad \"x\", line next");  // line breaks become spaces
}

TEST(ResultsTable, AppendCutsATornLastLineAndExtendsTheHeader) {
  const fs::path dir = test_support::FreshTestDir("dynid_results");
  const fs::path csv = dir / "results.csv";
  AppendRows(csv, TableOfRows({{{"run", "r0000"}, {"mae_mean", "1.5"}}}));
  // A power cut in the middle of the next append leaves half a line.
  std::ofstream(csv, std::ios::app) << "r0001,2.";
  AppendRows(csv, TableOfRows({{{"run", "r0002"}, {"mae_mean", "0.5"}}}));
  EXPECT_EQ(Read(csv), "run,mae_mean\nr0000,1.5\nr0002,0.5\n");
  // A row with a new column: the file is rewritten over the union of the columns.
  AppendRows(csv, TableOfRows({{{"run", "r0003"}, {"mae_mean", "0.25"}, {"r2", "0.9"}}}));
  EXPECT_EQ(Read(csv), "run,mae_mean,r2\nr0000,1.5,\nr0002,0.5,\nr0003,0.25,0.9\n");
  // Rows missing a column get an empty field, in the file's column order.
  AppendRows(csv, TableOfRows({{{"r2", "0.1"}, {"run", "r0004"}}}));
  EXPECT_EQ(Read(csv), "run,mae_mean,r2\nr0000,1.5,\nr0002,0.5,\nr0003,0.25,0.9\nr0004,,0.1\n");
  EXPECT_THROW(ParseCsv("a,b\n1,2,3\n", "x.csv", false), Error);
}

TEST(ResultsTable, ConcurrentAppendsFromManyProcessesLoseNoRow) {
  const fs::path dir = test_support::FreshTestDir("dynid_results");
  const fs::path csv = dir / "results.csv";
  constexpr int kProcesses = 6, kRows = 40;
  std::vector<pid_t> children;
  for (int p = 0; p < kProcesses; ++p) {
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      for (int i = 0; i < kRows; ++i) {
        AppendRows(csv, TableOfRows({{{"run", std::to_string(p * 1000 + i)},
                                      {"text", std::string(200 + i, 'x')}}}));
      }
      _exit(0);
    }
    children.push_back(pid);
  }
  for (pid_t pid : children) {
    int status = 0;
    waitpid(pid, &status, 0);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  }
  const Table t = ReadCsvFile(csv, false);
  ASSERT_EQ(t.rows.size(), static_cast<size_t>(kProcesses * kRows));
  std::set<std::string> runs;
  for (const auto& r : t.rows) {
    runs.insert(r[0]);
    EXPECT_EQ(r[1].size(), 200u + static_cast<size_t>(std::stoi(r[0]) % 1000));
  }
  EXPECT_EQ(runs.size(), static_cast<size_t>(kProcesses * kRows));
}

}  // namespace
}  // namespace dynid::sweep
