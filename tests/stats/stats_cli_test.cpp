// End-to-end tests of `dynid stats` (apps/dynid/stats.cpp) through the built program.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <string>

#include "common/cli.h"
#include "stats/temp_file.h"

namespace dynid::stats {
namespace {

using test_support::CliRun;
using testing::TempFile;

// Runs the dynid program with `arguments`; stderr joins stdout when `merge_stderr`.
test_support::CliRun RunCli(const std::string& arguments, bool merge_stderr) {
  return test_support::RunShell(std::string("'") + DYNID_CLI_PATH + "' " + arguments +
                                (merge_stderr ? " 2>&1" : " 2>/dev/null"));
}

std::string Quote(const std::string& path) { return "'" + path + "'"; }

// Reference numbers: algorithms.md §2 (F, p, MSE, the four Tukey–Kramer p, letters) and
// scipy 1.10.1 (/usr/bin/python3):
//   scipy.stats.f_oneway(A, B, C, D); t = scipy.stats.tukey_hsd(A, B, C, D);
//   ci = t.confidence_interval(0.95)   (diff, ci.low, ci.high, pvalue per pair)
//   numpy: SSB = Σ n_i (ȳ_i − ȳ)² = 5.658578947368421, SSW = 0.7930000000000004,
//   np.std(A, ddof=1) = 0.2588435821108958.
TEST(StatsCliTest, AnovaJsonMatchesReference) {
  const TempFile csv("anova.csv", testing::UnequalExampleCsv());
  const CliRun run = RunCli(
      "stats anova --results " + Quote(csv.path()) + " --group model --metric rmse --json", false);
  ASSERT_EQ(run.exit_code, 0) << run.out;
  const nlohmann::json j = nlohmann::json::parse(run.out);  // exactly one JSON value
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j.size(), 4u);
  const auto& a = j.at("anova");
  EXPECT_NEAR(a.at("F").get<double>(), 35.6783035773545, 1e-12);
  EXPECT_EQ(a.at("df_between").get<int>(), 3);
  EXPECT_EQ(a.at("df_within").get<int>(), 15);
  EXPECT_NEAR(a.at("p").get<double>() / 4.548788705251582e-07, 1.0, 1e-12);
  EXPECT_NEAR(a.at("ss_between").get<double>(), 5.658578947368421, 1e-14);
  EXPECT_NEAR(a.at("ss_within").get<double>(), 0.7930000000000004, 1e-14);
  EXPECT_NEAR(a.at("ss_within").get<double>() / 15, 0.0528666666666667, 1e-15);  // MSE

  struct Pair {
    const char* a;
    const char* b;
    double diff, lower, upper, p;
  };
  const Pair expected[] = {
      {"B", "A", 0.67, 0.22545717999451093, 1.114542820005489, 2.896193432327e-03},
      {"C", "A", 1.37, 0.9687241175300263, 1.771275882469974, 3.3912176022887763e-07},
      {"D", "A", 0.32, -0.12454282000548872, 0.7645428200054893, 0.2058342988390},
      {"C", "B", 0.70, 0.2722384720058595, 1.1277615279941409, 1.404059587337e-03},
      {"D", "B", -0.35, -0.8185892762305366, 0.11858927623053728, 0.1815901942573},
      {"D", "C", -1.05, -1.4777615279941405, -0.6222384720058591, 2.0329958961173844e-05},
  };
  const auto& tukey = j.at("tukey");
  ASSERT_EQ(tukey.size(), 6u);
  for (std::size_t i = 0; i < 6; ++i) {
    const auto& t = tukey[i];
    const Pair& e = expected[i];
    SCOPED_TRACE(std::string(e.a) + "-" + e.b);
    EXPECT_EQ(t.at("a").get<std::string>(), e.a);
    EXPECT_EQ(t.at("b").get<std::string>(), e.b);
    EXPECT_NEAR(t.at("diff").get<double>(), e.diff, 1e-14);
    EXPECT_NEAR(t.at("lower").get<double>(), e.lower, 1e-9);
    EXPECT_NEAR(t.at("upper").get<double>(), e.upper, 1e-9);
    // algorithms.md's 13-digit p carry R's ~3e-12; p < 1e-5 to 1e-4 relative (R vs scipy).
    EXPECT_NEAR(t.at("p").get<double>(), e.p, e.p < 1e-5 ? 1e-4 * e.p : 5e-12);
  }
  const auto& letters = j.at("letters");
  EXPECT_EQ(letters.at("A").get<std::string>(), "a");
  EXPECT_EQ(letters.at("B").get<std::string>(), "b");
  EXPECT_EQ(letters.at("C").get<std::string>(), "c");
  EXPECT_EQ(letters.at("D").get<std::string>(), "ab");
  const auto& groups = j.at("groups");
  EXPECT_EQ(groups.at("C").at("n").get<int>(), 6);
  EXPECT_NEAR(groups.at("A").at("mean").get<double>(), 4.18, 1e-15);
  EXPECT_NEAR(groups.at("A").at("std").get<double>(), 0.2588435821108958, 1e-15);
}

// --letters mean: by decreasing mean, 'a' on the highest (C); same partition as the default.
TEST(StatsCliTest, AnovaMeanOrderLettersMarkHighestMean) {
  const TempFile csv("letters.csv", testing::UnequalExampleCsv());
  const CliRun run = RunCli("stats anova --results " + Quote(csv.path()) +
                                " --group model --metric rmse --json --letters mean",
                            false);
  ASSERT_EQ(run.exit_code, 0) << run.out;
  const auto letters = nlohmann::json::parse(run.out).at("letters");
  EXPECT_EQ(letters.at("C").get<std::string>(), "a");
  EXPECT_EQ(letters.at("B").get<std::string>(), "b");
  EXPECT_EQ(letters.at("D").get<std::string>(), "bc");
  EXPECT_EQ(letters.at("A").get<std::string>(), "c");
}

TEST(StatsCliTest, AnovaTextAndAlpha) {
  const TempFile csv("text.csv", testing::UnequalExampleCsv());
  const CliRun run = RunCli(
      "stats anova --results " + Quote(csv.path()) + " --group model --metric rmse --alpha 0.01",
      true);
  ASSERT_EQ(run.exit_code, 0) << run.out;
  EXPECT_NE(run.out.find("Tukey HSD (Tukey–Kramer), 99% family-wise confidence"), std::string::npos)
      << run.out;
  EXPECT_NE(run.out.find("B - A         0.67"), std::string::npos) << run.out;
}

// numpy 1.24: np.quantile(A, [0, .25, .5, .75, 1]) = [3.9, 4.0, 4.1, 4.4, 4.5].
TEST(StatsCliTest, SummaryJson) {
  const TempFile csv("summary.csv", testing::UnequalExampleCsv());
  const CliRun run =
      RunCli("stats summary --results " + Quote(csv.path()) + " --group model --metric rmse --json",
             false);
  ASSERT_EQ(run.exit_code, 0) << run.out;
  const auto a = nlohmann::json::parse(run.out).at("groups").at("A");
  EXPECT_EQ(a.at("n").get<int>(), 5);
  EXPECT_NEAR(a.at("mean").get<double>(), 4.18, 1e-15);
  EXPECT_NEAR(a.at("std").get<double>(), 0.2588435821108958, 1e-15);
  EXPECT_NEAR(a.at("min").get<double>(), 3.9, 1e-15);
  EXPECT_NEAR(a.at("q1").get<double>(), 4.0, 1e-15);
  EXPECT_NEAR(a.at("median").get<double>(), 4.1, 1e-15);
  EXPECT_NEAR(a.at("q3").get<double>(), 4.4, 1e-15);
  EXPECT_NEAR(a.at("max").get<double>(), 4.5, 1e-15);
}

TEST(StatsCliTest, SummaryText) {
  const TempFile csv("summary_text.csv", testing::UnequalExampleCsv());
  const CliRun run =
      RunCli("stats summary --results " + Quote(csv.path()) + " --group model --metric rmse", true);
  ASSERT_EQ(run.exit_code, 0) << run.out;
  EXPECT_NE(run.out.find("A          5           4.18 ± 0.258844          3.9            4  "),
            std::string::npos)
      << run.out;
}

// Bad input: exit code 1 and one line "dynid: error: <message>".
TEST(StatsCliTest, BadInputMessages) {
  const auto expect_error = [](const std::string& arguments, const std::string& message) {
    const CliRun run = RunCli(arguments, true);
    EXPECT_EQ(run.exit_code, 1) << arguments;
    EXPECT_EQ(run.out, "dynid: error: " + message + "\n") << arguments;
  };
  expect_error("stats anova --results /nonexistent/r.csv --group model --metric rmse",
               "/nonexistent/r.csv: cannot open file");
  const TempFile ok("cli_ok.csv", testing::UnequalExampleCsv());
  expect_error("stats anova --results " + Quote(ok.path()) + " --group net --metric rmse",
               ok.path() + ": no column named 'net' (available: model, seed, rmse)");
  const TempFile text("cli_text.csv", "model,seed,rmse\nA,1,4.1\nA,2,x\n");
  expect_error("stats summary --results " + Quote(text.path()) + " --group model --metric rmse",
               text.path() + ":3: column 'rmse' is not a finite number: 'x'");
  const TempFile small("cli_small.csv", "model,seed,rmse\nA,1,4.1\nA,2,4.3\nB,1,5\n");
  expect_error("stats anova --results " + Quote(small.path()) + " --group model --metric rmse",
               small.path() + ": group 'B' has 1 value of 'rmse' (at least 2 needed)");
  const TempFile one("cli_one.csv", "model,seed,rmse\nA,1,4.1\nA,2,4.3\n");
  expect_error("stats anova --results " + Quote(one.path()) + " --group model --metric rmse",
               one.path() + ": column 'model' has 1 group (at least 2 needed)");
}

TEST(StatsCliTest, HelpDescribesInputsAndOutputs) {
  const CliRun run = RunCli("stats anova --help", true);
  EXPECT_EQ(run.exit_code, 0);
  EXPECT_NE(run.out.find("--results"), std::string::npos);
  EXPECT_NE(run.out.find("\"tukey\""), std::string::npos) << run.out;
  const CliRun missing = RunCli("stats", true);
  EXPECT_NE(missing.exit_code, 0);
}

}  // namespace
}  // namespace dynid::stats
