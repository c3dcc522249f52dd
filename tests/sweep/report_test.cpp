#include "dynid/sweep/report.h"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <unistd.h>

#include <fstream>
#include <regex>

#include "common/cli.h"
#include "common/temp_dir.h"
#include "dynid/core/error.h"
#include "dynid/stats/group_comparison.h"
#include "dynid/stats/results_csv.h"
#include "sweep/sweep_test_util.h"

namespace dynid::sweep {
namespace {

namespace fs = std::filesystem;
using sweep_test::Read;
using sweep_test::WriteText;
using test_support::RunDynid;
using ::testing::HasSubstr;

int Count(const std::string& text, const std::string& pattern) {
  const std::regex re(pattern);
  return static_cast<int>(
      std::distance(std::sregex_iterator(text.begin(), text.end(), re), std::sregex_iterator()));
}

// A 3 x 2 grid of OLS runs with 3 repeats of a random segment each (repeats change the
// segment's seed, so the groups have spread), evaluated on Random.
class SweepReportTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // FreshTestDir names folders after the running test; a suite set-up has none.
    dir_ = new fs::path(fs::temp_directory_path() / ("dynid_report_" + std::to_string(getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_);
    WriteText(*dir_ / "base.toml", sweep_test::OlsBase() + "\n");
    WriteText(
        *dir_ / "spec.toml",
        "base = \"base.toml\"\nrepeats = 3\n[set]\n\"data.segment_samples\" = 400\n"
        "[axes]\n\"data.past\" = [0, 1, 4]\n\"model.ridge\" = { none = 0.0, strong = 100.0 }\n"
        "[evaluate]\ndata = [\"" +
            (sweep_test::BaxterDir() / "Random_ang_vel_torq.csv").string() +
            "\"]\non_bad_row = \"skip\"\n");
    const auto r = RunDynid("sweep run --quiet --spec '" + (*dir_ / "spec.toml").string() +
                            "' --out '" + (*dir_ / "out").string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.out;
  }
  static void TearDownTestSuite() { delete dir_; }
  static fs::path* dir_;
};
fs::path* SweepReportTest::dir_ = nullptr;

TEST_F(SweepReportTest, TablesAndLettersEqualTheStatisticsOfTheResultsTable) {
  const fs::path out = *dir_ / "out";
  ReportOptions o;
  o.group = "data.past";
  o.figures = false;
  const ReportSummary s = WriteReport(out, o);
  EXPECT_EQ(s.eval, "Random_ang_vel_torq.csv");
  EXPECT_EQ(s.rows, 18);
  const std::string md = Read(s.markdown);
  // The pooled comparison over ridge, recomputed from results.csv by the stats module.
  stats::GroupedColumnOptions ro;
  ro.where = {{"eval", "Random_ang_vel_torq.csv"}};
  const auto groups =
      stats::ReadGroupedColumn((out / "results.csv").string(), "data.past", "mae_mean", ro);
  ASSERT_EQ(groups.size(), 3u);
  ASSERT_EQ(groups[0].values.size(), 6u);
  stats::GroupComparisonOptions co;
  co.letter_order = stats::LetterOrder::kGroupOrder;
  const stats::GroupComparison c = stats::CompareGroups(groups, co);
  EXPECT_THAT(md, HasSubstr("**pooled over the other axes**"));
  EXPECT_THAT(
      md, HasSubstr(fmt::format("One-way ANOVA: F({}, {}) = {:.4g}, p = {:.4g}", c.anova.df_between,
                                c.anova.df_within, c.anova.f, c.anova.p)));
  for (size_t g = 0; g < groups.size(); ++g) {
    EXPECT_THAT(md, HasSubstr(fmt::format("| {} | 6 | {:.4g} ± {:.4g} |", groups[g].name,
                                          c.summaries[g].mean, c.summaries[g].std)));
  }
  // Within each ridge slice: 3 values of 3 runs each.
  EXPECT_THAT(md, HasSubstr("**model.ridge = none**"));
  EXPECT_THAT(md, HasSubstr("**model.ridge = strong**"));
  EXPECT_EQ(Count(md, "One-way ANOVA"), 3);
}

TEST_F(SweepReportTest, FiguresHaveTheirPanelsSeriesBoxesAndLetters) {
  const fs::path out = *dir_ / "out";
  ReportOptions o;
  o.out_dir = *dir_ / "report";
  const ReportSummary s = WriteReport(out, o);
  // past: error bars and boxes; ridge (not numeric): boxes; curves; predicted. PNG + SVG each.
  EXPECT_EQ(s.figures.size(), 2u * 5u);
  // Error bars against the numeric axis: one panel, one series per ridge value, 3 points.
  const std::string ev = Read(o.out_dir / "mae_mean_vs_data_past.svg");
  EXPECT_EQ(Count(ev, "id=\"panel-0\""), 1);
  EXPECT_EQ(Count(ev, "id=\"panel-1\""), 0);
  EXPECT_EQ(Count(ev, "id=\"series-0-[0-9]+\""), 2);
  // Box plots: a panel per ridge slice, three boxes each, letters above every box.
  const std::string box = Read(o.out_dir / "box_data_past.svg");
  EXPECT_EQ(Count(box, "id=\"panel-[0-9]+\""), 2);
  EXPECT_EQ(Count(box, "id=\"box-[0-9]+-[0-9]+\""), 6);
  EXPECT_EQ(Count(box, "id=\"letters-[0-9]+-[0-9]+\""), 6);
  // The non-numeric axis has no error-bar figure, only boxes (a panel per past value).
  EXPECT_FALSE(fs::exists(o.out_dir / "mae_mean_vs_model_ridge.svg"));
  EXPECT_EQ(Count(Read(o.out_dir / "box_model_ridge.svg"), "id=\"box-[0-9]+-[0-9]+\""), 6);
  // Predicted against measured: one panel per joint, two series each.
  const std::string pred = Read(o.out_dir / "predicted.svg");
  EXPECT_EQ(Count(pred, "id=\"panel-[0-9]+\""), 7);
  EXPECT_EQ(Count(pred, "id=\"series-[0-9]+-[0-9]+\""), 14);
  // Every PNG decodes (matplotlib's reader) with a plausible size.
  for (const fs::path& f : s.figures) {
    if (f.extension() != ".png") continue;
    const test_support::CliRun decoded = test_support::RunShell(
        "/usr/bin/python3 -c \"import matplotlib.image as m; a = m.imread('" + f.string() +
        "'); print(a.shape[0] > 200 and a.shape[1] > 300)\"");
    EXPECT_EQ(decoded.out, "True\n") << f;
  }
  EXPECT_THAT(Read(s.markdown), HasSubstr("![mae_mean (Random_ang_vel_torq.csv) per data.past]"
                                          "(box_data_past.png)"));
}

TEST_F(SweepReportTest, UnknownMetricAxisOrSetIsRefusedWithWhatThereIs) {
  const fs::path out = *dir_ / "out";
  ReportOptions o;
  o.figures = false;
  o.metric = "mae";
  EXPECT_THROW(
      {
        try {
          WriteReport(out, o);
        } catch (const Error& e) {
          EXPECT_THAT(e.what(), HasSubstr("no column 'mae' (columns: run, point"));
          throw;
        }
      },
      Error);
  o.metric = "mae_mean";
  o.group = "data.future";
  EXPECT_THAT(
      RunDynid("sweep report '" + out.string() + "' --no-figures --group data.future").out,
      HasSubstr("'data.future' is not an axis of this sweep (axes: data.past, model.ridge)"));
  EXPECT_THAT(RunDynid("sweep report '" + out.string() + "' --no-figures --eval test").out,
              HasSubstr("no evaluation set 'test' (sets: validation, Random_ang_vel_torq.csv)"));
  // dynid stats reads the same table, one evaluation set at a time.
  const auto anova = RunDynid("stats anova --results '" + (out / "results.csv").string() +
                              "' --group data.past --metric mae_mean");
  EXPECT_THAT(anova.out, HasSubstr("--where eval=validation"));
  const auto ok = RunDynid("stats anova --results '" + (out / "results.csv").string() +
                           "' --group data.past --metric mae_mean --where eval=validation");
  EXPECT_EQ(ok.exit_code, 0) << ok.out;
}

}  // namespace
}  // namespace dynid::sweep
