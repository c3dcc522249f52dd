#include "dynid/sweep/spec.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "common/temp_dir.h"
#include "dynid/core/error.h"
#include "dynid/io/config.h"
#include "dynid/train/train_config.h"
#include "sweep/sweep_test_util.h"

namespace dynid::sweep {
namespace {

namespace fs = std::filesystem;
using sweep_test::OlsBase;
using sweep_test::WriteText;
using ::testing::HasSubstr;

class SweepSpecTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test_support::FreshTestDir("dynid_spec");
    WriteText(dir_ / "base.toml", OlsBase());
  }
  fs::path Spec(const std::string& body) {
    WriteText(dir_ / "spec.toml", "base = \"base.toml\"\n" + body);
    return dir_ / "spec.toml";
  }
  // The message of the error FromFile + ExpandRuns give for `body`.
  std::string ErrorOf(const std::string& body, const std::vector<std::string>& sets = {}) {
    try {
      ExpandRuns(SweepSpec::FromFile(Spec(body), sets));
    } catch (const Error& e) {
      return e.what();
    }
    return "no error";
  }
  fs::path dir_;
};

TEST_F(SweepSpecTest, GridVariesTheLastAxisFastestAndRepeatsChangeBothSeeds) {
  const SweepSpec spec = SweepSpec::FromFile(
      Spec("repeats = 2\n[set]\n\"split.seed\" = 10\n[axes]\n\"data.past\" = [1, 3]\n"
           "\"model.ridge\" = [0.0, 0.5, 2.0]\n"));
  EXPECT_EQ(spec.NumPoints(), 6);
  const std::vector<RunSpec> runs = ExpandRuns(spec);
  ASSERT_EQ(runs.size(), 12u);
  // point 4 = (past 3, ridge 0.5); repeat 1.
  const RunSpec& r = runs[9];
  EXPECT_EQ(r.id(), "r0009");
  EXPECT_EQ(r.point, 4);
  EXPECT_EQ(r.repeat, 1);
  EXPECT_EQ(r.labels, (std::vector<std::string>{"3", "0.5"}));
  EXPECT_EQ(r.train_seed, 2u);   // training.seed defaults to 1; repeat 1 adds 1
  EXPECT_EQ(r.split_seed, 11u);  // split.seed = 10 from [set]
  io::Config c = io::Config::FromString(r.config_toml, "resolved", dir_);
  const train::TrainConfig tc = train::TrainConfig::FromConfig(c);
  EXPECT_EQ(tc.data.past, 3);
  EXPECT_DOUBLE_EQ(tc.model.ridge, 0.5);
  EXPECT_EQ(tc.training.seed, 2u);
  EXPECT_EQ(tc.split.seed, 11u);
}

TEST_F(SweepSpecTest, ZipPairsValuesAndTiesFollowTheirAxis) {
  const std::vector<RunSpec> runs = ExpandRuns(SweepSpec::FromFile(
      Spec("mode = \"zip\"\n[axes]\n\"data.past\" = [1, 4]\n\"model.ridge\" = [0.1, 0.2]\n"
           "[tie]\n\"data.future\" = \"data.past\"\n")));
  ASSERT_EQ(runs.size(), 2u);
  io::Config c = io::Config::FromString(runs[1].config_toml, "resolved", dir_);
  const train::TrainConfig tc = train::TrainConfig::FromConfig(c);
  EXPECT_EQ(tc.data.past, 4);
  EXPECT_EQ(tc.data.future, 4);
  EXPECT_DOUBLE_EQ(tc.model.ridge, 0.2);
  EXPECT_EQ(runs[1].labels, (std::vector<std::string>{"4", "0.2", "4"}));
}

TEST_F(SweepSpecTest, LabelledValuesKeepTheirWrittenOrder) {
  // toml++ sorts table keys; the spec's order (zeta before alpha) must survive.
  const SweepSpec spec = SweepSpec::FromFile(
      Spec("[axes]\n\"data.inputs\" = { zeta = [\"ang_left_*\"], alpha = [\"ang_left_*\", "
           "\"vel_left_*\"] }\n"));
  ASSERT_EQ(spec.axes.size(), 1u);
  ASSERT_EQ(spec.axes[0].values.size(), 2u);
  EXPECT_EQ(spec.axes[0].values[0].label, "zeta");
  EXPECT_EQ(spec.axes[0].values[1].label, "alpha");
  const std::vector<RunSpec> runs = ExpandRuns(spec);
  io::Config c = io::Config::FromString(runs[1].config_toml, "resolved", dir_);
  EXPECT_EQ(train::TrainConfig::FromConfig(c).data.inputs,
            (std::vector<std::string>{"ang_left_*", "vel_left_*"}));
}

TEST_F(SweepSpecTest, ResolvedConfigurationRunsFromAnyFolder) {
  // The base names its data folder relative to itself; the resolved copy holds the absolute
  // path, so runs/rNNNN/config.toml works wherever it lies.
  WriteText(dir_ / "sub" / "base.toml",
            "[model]\nkind = \"ols\"\n[data]\ndir = \"" +
                fs::relative(sweep_test::BaxterDir(), dir_ / "sub").string() + "\"\n");
  WriteText(dir_ / "spec.toml", "base = \"sub/base.toml\"\n");
  const std::vector<RunSpec> runs = ExpandRuns(SweepSpec::FromFile(dir_ / "spec.toml"));
  io::Config c = io::Config::FromString(runs[0].config_toml, "resolved", "/");
  EXPECT_EQ(fs::canonical(train::TrainConfig::FromConfig(c).data.dir),
            fs::canonical(sweep_test::BaxterDir()));
}

TEST_F(SweepSpecTest, SetOverridesReachSetAxesAndTopLevelKeys) {
  const SweepSpec spec = SweepSpec::FromFile(
      Spec("repeats = 3\n[set]\n\"model.ridge\" = 1.0\n[axes]\n\"data.past\" = [1, 2, 3]\n"),
      {"repeats=1", "set.model.ridge=0.25", "axes.data.past=[5]"});
  EXPECT_EQ(spec.repeats, 1);
  const std::vector<RunSpec> runs = ExpandRuns(spec);
  ASSERT_EQ(runs.size(), 1u);
  io::Config c = io::Config::FromString(runs[0].config_toml, "resolved", dir_);
  const train::TrainConfig tc = train::TrainConfig::FromConfig(c);
  EXPECT_DOUBLE_EQ(tc.model.ridge, 0.25);
  EXPECT_EQ(tc.data.past, 5);
}

TEST_F(SweepSpecTest, LeaveOneTrajectoryOutHoldsOutEachFileAndValidatesOnTheNext) {
  WriteText(dir_ / "base.toml", "[model]\nkind = \"ols\"\n[data]\ndir = \"" +
                                    sweep_test::BaxterDir().string() +
                                    "\"\nfiles = [\"*_ang_vel_torq.csv\"]\n");
  const std::vector<RunSpec> runs =
      ExpandRuns(SweepSpec::FromFile(Spec("repeats = 2\n[folds]\nkind = \"loto\"\n")));
  ASSERT_EQ(runs.size(), 24u);  // 12 files x 2 repeats
  EXPECT_EQ(runs[0].fold, "Random_ang_vel_torq.csv");
  EXPECT_EQ(runs[13].fold, "sin_XYZ_10s_T2_5_Tz_4T_r15_ang_vel_torq.csv");
  io::Config c = io::Config::FromString(runs[0].config_toml, "resolved", dir_);
  const train::TrainConfig tc = train::TrainConfig::FromConfig(c);
  EXPECT_EQ(tc.data.files.size(), 11u);
  EXPECT_THAT(tc.data.files, ::testing::Not(::testing::Contains("Random_ang_vel_torq.csv")));
  EXPECT_EQ(tc.split.kind, train::SplitKind::kTrajectory);
  EXPECT_EQ(tc.split.validation_files,
            (std::vector<std::string>{"sin_XYZ_10s_T2_5_Tz_4T_r15_ang_vel_torq.csv"}));
  ASSERT_EQ(runs[0].evaluate.size(), 1u);
  EXPECT_EQ(runs[0].evaluate[0].name, "test");
  EXPECT_EQ(runs[0].evaluate[0].path.filename(), "Random_ang_vel_torq.csv");
}

TEST_F(SweepSpecTest, FingerprintChangesWithAnyResolvedSetting) {
  const std::string body = "[axes]\n\"data.past\" = [1, 2]\n";
  const std::string a = Fingerprint(ExpandRuns(SweepSpec::FromFile(Spec(body))));
  EXPECT_EQ(a, Fingerprint(ExpandRuns(SweepSpec::FromFile(Spec(body)))));
  EXPECT_NE(a, Fingerprint(ExpandRuns(SweepSpec::FromFile(Spec(body), {"set.model.ridge=1"}))));
  EXPECT_EQ(a.size(), 16u);
}

// Every defect is refused before anything runs, naming the spec's line and column.
TEST_F(SweepSpecTest, UnknownAxisKeyNamesTheSpecLine) {
  EXPECT_THAT(ErrorOf("[axes]\n\"data.pst\" = [1, 2]\n"),
              HasSubstr("spec.toml:3:1 (axis 'data.pst' = 1): unknown key 'data.pst'"));
}

TEST_F(SweepSpecTest, WrongTypeOnAnAxisNamesTheSpecLine) {
  EXPECT_THAT(ErrorOf("\n[axes]\n\"data.past\" = [\"five\"]\n"),
              HasSubstr("spec.toml:4:1 (axis 'data.past' = five): key 'data.past' must be an "
                        "integer, found a string"));
}

TEST_F(SweepSpecTest, InvalidValueOnAnAxisNamesTheSpecLine) {
  EXPECT_THAT(ErrorOf("[axes]\n\"model.ridge\" = [1.0, -2.0]\n"),
              HasSubstr("spec.toml:3:1 (axis 'model.ridge' = -2.0): model.ridge must be >= 0"));
}

TEST_F(SweepSpecTest, EmptyAxisIsRefused) {
  EXPECT_THAT(ErrorOf("[axes]\n\"data.past\" = []\n"),
              HasSubstr("spec.toml:3:1: axis 'data.past' has no values"));
}

TEST_F(SweepSpecTest, TwoEntriesOnOneKeyAreRefused) {
  EXPECT_THAT(ErrorOf("[set]\n\"data.past\" = 2\n[axes]\n\"data.past\" = [1, 2]\n"),
              HasSubstr("spec.toml:5:1: axis 'data.past' sets the same key as the [set] "
                        "'data.past' at"));
  EXPECT_THAT(ErrorOf("[axes]\n\"data\" = [1]\n"),
              HasSubstr("axis 'data' is not a configuration key (section.key)"));
  // The same quoted key twice is already a TOML error, with its line.
  EXPECT_THAT(ErrorOf("[axes]\n\"data.past\" = [1]\n\"data.past\" = [2]\n"),
              HasSubstr("spec.toml:4:"));
}

TEST_F(SweepSpecTest, BadTopLevelKeysModesAndTiesAreRefused) {
  EXPECT_THAT(ErrorOf("repeat = 3\n"), HasSubstr("spec.toml:2:1: unknown key 'repeat' (known: "));
  EXPECT_THAT(ErrorOf("mode = \"cross\"\n"),
              HasSubstr("spec.toml:2:8: mode is 'cross', expected grid or zip"));
  EXPECT_THAT(ErrorOf("repeats = 0\n"), HasSubstr("'repeats' = 0 is outside [1, 1000]"));
  EXPECT_THAT(ErrorOf("[axes]\n\"data.past\" = [1]\n[tie]\n\"data.future\" = \"data.pst\"\n"),
              HasSubstr("spec.toml:5:1: tie 'data.future' = 'data.pst' is not an axis (axes: "
                        "data.past)"));
  EXPECT_THAT(ErrorOf("mode = \"zip\"\n[axes]\n\"data.past\" = [1, 2]\n\"model.ridge\" = [1.0]\n"),
              HasSubstr("mode = \"zip\" pairs the axes' values, but 'model.ridge' has 1"));
  EXPECT_THAT(ErrorOf("[evaluate]\ndata = [\"nothing.csv\"]\n"),
              HasSubstr("evaluate.data 'nothing.csv': no such file or folder"));
  EXPECT_THAT(ErrorOf("[folds]\nkind = \"loto\"\n[set]\n\"split.kind\" = \"shuffle\"\n"),
              HasSubstr("[folds] kind = \"loto\" sets it for every fold"));
}

TEST_F(SweepSpecTest, ErrorsInSetOverridesNameTheArgument) {
  EXPECT_THAT(ErrorOf("[axes]\n\"data.past\" = [1]\n", {"set.model.ridge=\"x\""}),
              HasSubstr("--set 'set.model.ridge=\"x\"': key 'model.ridge' must be a number"));
  EXPECT_THAT(ErrorOf("", {"base=missing.toml"}),
              HasSubstr("--set 'base=missing.toml': base 'missing.toml': no such file"));
}

TEST_F(SweepSpecTest, MissingBaseAndSyntaxErrorsAreRefused) {
  WriteText(dir_ / "spec.toml", "mode = \"grid\"\n");
  EXPECT_THROW(
      {
        try {
          SweepSpec::FromFile(dir_ / "spec.toml");
        } catch (const Error& e) {
          EXPECT_THAT(e.what(), HasSubstr("missing key 'base'"));
          throw;
        }
      },
      Error);
  EXPECT_THAT(ErrorOf("[axes\n"), HasSubstr("spec.toml:2:"));
}

// mode, [folds] kind and [evaluate] on_bad_row are read once into their enums.
TEST_F(SweepSpecTest, ModeFoldsAndOnBadRowAreParsedIntoEnums) {
  const SweepSpec plain = SweepSpec::FromFile(Spec(""));
  EXPECT_EQ(plain.mode, SweepMode::kGrid);
  EXPECT_EQ(plain.folds, FoldScheme::kNone);
  EXPECT_EQ(plain.evaluate_on_bad_row, data::OnBadRow::kError);
  const SweepSpec spec = SweepSpec::FromFile(
      Spec("mode = \"zip\"\n[folds]\nkind = \"loto\"\n[evaluate]\non_bad_row = \"skip\"\n"));
  EXPECT_EQ(spec.mode, SweepMode::kZip);
  EXPECT_EQ(spec.folds, FoldScheme::kLeaveOneTrajectoryOut);
  EXPECT_EQ(spec.evaluate_on_bad_row, data::OnBadRow::kSkip);
  EXPECT_THAT(ErrorOf("[evaluate]\non_bad_row = \"drop\"\n"),
              HasSubstr("spec.toml:3:14: evaluate.on_bad_row is 'drop', expected error or skip"));
  EXPECT_THAT(ErrorOf("[folds]\nkind = \"lofo\"\n"),
              HasSubstr("spec.toml:3:8: folds.kind is 'lofo', expected loto or none"));
}

TEST(SweepSpecNamesTest, ModeAndFoldSchemeSpellingsRoundTrip) {
  for (SweepMode m : {SweepMode::kGrid, SweepMode::kZip}) {
    SweepMode back = m == SweepMode::kGrid ? SweepMode::kZip : SweepMode::kGrid;
    EXPECT_TRUE(StringToSweepMode(SweepModeToString(m), &back));
    EXPECT_EQ(back, m);
  }
  EXPECT_STREQ(SweepModeToString(SweepMode::kZip), "zip");
  SweepMode mode = SweepMode::kZip;
  EXPECT_FALSE(StringToSweepMode("cross", &mode));
  EXPECT_EQ(mode, SweepMode::kZip);  // left alone
  for (FoldScheme f : {FoldScheme::kNone, FoldScheme::kLeaveOneTrajectoryOut}) {
    FoldScheme back =
        f == FoldScheme::kNone ? FoldScheme::kLeaveOneTrajectoryOut : FoldScheme::kNone;
    EXPECT_TRUE(StringToFoldScheme(FoldSchemeToString(f), &back));
    EXPECT_EQ(back, f);
  }
  EXPECT_STREQ(FoldSchemeToString(FoldScheme::kLeaveOneTrajectoryOut), "loto");
  EXPECT_STREQ(FoldSchemeToString(FoldScheme::kNone), "none");
  FoldScheme scheme = FoldScheme::kNone;
  EXPECT_FALSE(StringToFoldScheme("lofo", &scheme));
  EXPECT_EQ(scheme, FoldScheme::kNone);
}

}  // namespace
}  // namespace dynid::sweep
