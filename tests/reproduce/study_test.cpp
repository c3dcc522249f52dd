#include "dynid/reproduce/study.h"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "common/cli.h"
#include "common/error_message.h"
#include "common/temp_dir.h"

namespace dynid::reproduce {
namespace {

namespace fs = std::filesystem;
using test_support::ErrorMessage;
using test_support::RunDynid;
using ::testing::HasSubstr;
using ::testing::Not;

std::string Q(const fs::path& p) { return "'" + p.string() + "'"; }

void Write(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

std::string Read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t pos = text.find(what); pos != std::string::npos; pos = text.find(what, pos + 1)) ++n;
  return n;
}

class ReproduceTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = test_support::FreshTestDir("dynid_reproduce"); }
  void TearDown() override { fs::remove_all(dir_); }
  std::string LoadError(const std::string& text) {
    Write(dir_ / "s" / "reproduce.toml", text);
    return ErrorMessage([&] { Study::FromFile(dir_ / "s" / "reproduce.toml"); });
  }
  fs::path dir_;
};

constexpr const char* kHead = "study = \"s\"\ntitle = \"T\"\n";

TEST_F(ReproduceTest, ManifestErrorsNameTheLine) {
  EXPECT_THAT(LoadError(std::string(kHead) + "colour = 1\n[[item]]\nid = \"a\"\ntitle = \"A\"\n"),
              HasSubstr("reproduce.toml:3:10: unknown key 'colour' in the study"));
  EXPECT_THAT(LoadError(std::string(kHead) + "[[item]]\nid = \"a\"\ntitle = \"A\"\n"),
              HasSubstr("reproduce.toml:3:1: item 'a' has neither steps nor a sweep"));
  EXPECT_THAT(LoadError(std::string(kHead) +
                        "[[item]]\nid = \"a\"\ntitle = \"A\"\n[[item.step]]\nargs = [\"x\"]\n"
                        "[[item]]\nid = \"a\"\ntitle = \"B\"\n[[item.step]]\nargs = [\"y\"]\n"),
              HasSubstr("reproduce.toml:8:1: a second item 'a'"));
  EXPECT_THAT(LoadError(std::string(kHead) +
                        "[[item]]\nid = \"a\"\ntitle = \"A\"\n[[item.step]]\nargs = [\"x\"]\n"
                        "[[item.value]]\nname = \"v\"\npaper = \"1\"\n"),
              HasSubstr(":8:1: value 'v' needs one of json + pointer, sweep_metric, or missing"));
  EXPECT_THAT(LoadError(std::string(kHead) +
                        "[[item]]\nid = \"a b\"\ntitle = \"A\"\n[[item.step]]\nargs = [\"x\"]\n"),
              HasSubstr("item id 'a b' may hold letters, digits, '-' and '_' only"));
  EXPECT_THAT(LoadError(std::string(kHead) + "[[item]]\nid = \"a\"\ntitle = \"A\"\nwhen = \"gpu\"\n"
                                             "[[item.step]]\nargs = [\"x\"]\n"),
              HasSubstr("when/unless take \"baxter_test\" only, not 'gpu'"));
  EXPECT_THAT(LoadError(std::string(kHead)), HasSubstr("the study has no [[item]]"));
  EXPECT_THAT(ErrorMessage([&] { FindStudy("nosuch", dir_); }), HasSubstr("no study 'nosuch'"));
  EXPECT_THAT(ErrorMessage([&] { FindStudy("nosuch", dir_); }),
              HasSubstr("baxter-brnn, lstm-hydraulic, hexapod-leg, joint-module, all"));
}

// when / unless are read once into ItemCondition; --backend's spellings into SweepBackend.
TEST_F(ReproduceTest, ConditionsAndBackendAreParsedOnce) {
  Write(dir_ / "s" / "reproduce.toml",
        std::string(kHead) +
            "[[item]]\nid = \"a\"\ntitle = \"A\"\nwhen = \"baxter_test\"\n"
            "[[item.step]]\nargs = [\"x\"]\n"
            "[[item]]\nid = \"b\"\ntitle = \"B\"\nunless = \"baxter_test\"\n"
            "[[item.step]]\nargs = [\"x\"]\n"
            "[[item]]\nid = \"c\"\ntitle = \"C\"\n[[item.step]]\nargs = [\"x\"]\n");
  const Study s = Study::FromFile(dir_ / "s" / "reproduce.toml");
  ASSERT_EQ(s.items.size(), 3U);
  EXPECT_EQ(s.items[0].when, ItemCondition::kBaxterTest);
  EXPECT_EQ(s.items[0].unless, ItemCondition::kNone);
  EXPECT_EQ(s.items[1].when, ItemCondition::kNone);
  EXPECT_EQ(s.items[1].unless, ItemCondition::kBaxterTest);
  EXPECT_EQ(s.items[2].when, ItemCondition::kNone);
  EXPECT_EQ(s.items[2].unless, ItemCondition::kNone);

  EXPECT_EQ(StringToSweepBackend("local"), SweepBackend::kLocal);
  EXPECT_EQ(StringToSweepBackend("slurm"), SweepBackend::kSlurm);
  EXPECT_STREQ(SweepBackendToString(SweepBackend::kSlurm), "slurm");
  EXPECT_STREQ(SweepBackendToString(SweepBackend::kLocal), "local");
  EXPECT_THAT(ErrorMessage([] { StringToSweepBackend("lsf"); }),
              HasSubstr("--backend must be local or slurm, not 'lsf'"));
}

// Every shipped manifest loads, and every study name has one.
TEST(ShippedStudies, EveryManifestLoads) {
  for (const std::string& name : StudyNames()) {
    const Study s = Study::FromFile(FindStudy(name, fs::path(DYNID_SOURCE_DIR) / "experiments"));
    EXPECT_EQ(s.name, name);
    EXPECT_FALSE(s.items.empty()) << name;
    for (const Item& item : s.items)
      EXPECT_FALSE(item.deviations.empty()) << name << " " << item.id;
  }
}

// A study of two steps: the table lays the paper's figure beside the JSON value the steps
// wrote and the truth; a second invocation runs nothing again; a changed step reruns.
TEST_F(ReproduceTest, StepsRunOnceAndTheTableReadsTheirOutputs) {
  Write(dir_ / "s" / "reproduce.toml", std::string(kHead) + R"(paper = "p.txt"
[[item]]
id = "jm"
title = "Table X: friction"
deviations = ["simulated"]
[[item.step]]
args = ["simulate", "joint_module", "--quick", "--out", "sim", "--quiet"]
[[item.step]]
args = ["identify", "--config", "{study}/identify.toml", "--set", "data.dir={item}/sim", "--json"]
stdout = "id.json"
[[item.value]]
name = "f_v"
paper = "0.61"
json = "id.json"
pointer = "/parameters/f_v/value"
truth_json = "sim/truth.json"
truth_pointer = "/identify_current_units/f_v"
[[item.value]]
name = "baseline"
paper = "0.017"
missing = "not yet"
)");
  Write(dir_ / "s" / "identify.toml", R"([model]
kind = "single_joint"
friction = "stribeck"
sign = "tanh"
sign_epsilon = 0.01
[data]
dir = "."
files = ["identification.csv"]
q = "q_joint"
qd = "qd_joint"
qdd = "qdd_joint"
tau = "current"
)");
  const std::string cmd = "reproduce " + Q(dir_ / "s") + " --quiet --out " + Q(dir_ / "out");
  const auto r = RunDynid(cmd);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const fs::path item = dir_ / "out" / "s" / "jm";
  const nlohmann::json id = nlohmann::json::parse(Read(item / "id.json"));
  const nlohmann::json truth = nlohmann::json::parse(Read(item / "sim" / "truth.json"));
  const std::string md = Read(dir_ / "out" / "s" / "README.md");
  EXPECT_THAT(md, HasSubstr(fmt::format("| f_v | 0.61 | {:.4g} | {:.4g} |",
                                        id["parameters"]["f_v"]["value"].get<double>(),
                                        truth["identify_current_units"]["f_v"].get<double>())));
  EXPECT_THAT(md, HasSubstr("| baseline | 0.017 | – (not yet) | – |"));
  EXPECT_THAT(md, HasSubstr("- simulated\n"));
  EXPECT_THAT(md, HasSubstr("    cd $ITEM    # DIR/s/jm\n"
                            "    dynid simulate joint_module --quick --out sim --quiet\n"));
  EXPECT_THAT(md, HasSubstr("--set data.dir=$ITEM/sim --json > id.json\n"));
  EXPECT_THAT(md, HasSubstr("| Table X: friction | done ("));
  EXPECT_EQ(Count(Read(item / "log.txt"), "$ dynid simulate"), 1);

  const auto again = RunDynid(cmd);
  ASSERT_EQ(again.exit_code, 0) << again.out;
  EXPECT_EQ(Count(Read(item / "log.txt"), "$ dynid "), 2);  // nothing rerun
  // The README keeps the steps' recorded time, not the resumed invocation's.
  const std::string again_md = Read(dir_ / "out" / "s" / "README.md");
  EXPECT_THAT(again_md, HasSubstr("Wall time: steps "));
  EXPECT_THAT(again_md, Not(HasSubstr("Wall time: steps 0.0 s")));

  // A failing item is reported in the README and by the exit code; the table says where.
  Write(dir_ / "s" / "identify.toml", "[model]\nkind = \"nonsense\"\n");
  fs::remove(item / ".steps" / "1.done");
  const auto failed = RunDynid(cmd);
  EXPECT_EQ(failed.exit_code, 1) << failed.out;
  const std::string md2 = Read(dir_ / "out" / "s" / "README.md");
  EXPECT_THAT(md2, HasSubstr("**Failed:** step 2 ("));
  EXPECT_THAT(md2, HasSubstr("nonsense"));
  EXPECT_THAT(md2, HasSubstr("| Table X: friction | **failed** |"));
  EXPECT_EQ(Count(Read(item / "log.txt"), "$ dynid simulate"), 1);  // step 1 kept
}

// An item's figures are the steps' images; one that no step wrote fails the item, by name.
TEST_F(ReproduceTest, ItemFiguresMustBeWrittenByTheSteps) {
  Write(dir_ / "s" / "reproduce.toml", std::string(kHead) + R"(
[[item]]
id = "f"
title = "Fig. X"
figures = ["sim/truth.json", "missing.png"]
[[item.step]]
args = ["simulate", "joint_module", "--quick", "--out", "sim", "--quiet"]
)");
  const auto r = RunDynid("reproduce " + Q(dir_ / "s") + " --quiet --out " + Q(dir_ / "out"));
  EXPECT_EQ(r.exit_code, 1) << r.out;
  const std::string md = Read(dir_ / "out" / "s" / "README.md");
  EXPECT_THAT(md, HasSubstr("**Failed:** item 'f': figure "));
  EXPECT_THAT(md, HasSubstr("missing.png was not written by its steps"));
}

TEST_F(ReproduceTest, BadOptionsAreRefusedBeforeAnythingRuns) {
  EXPECT_THAT(RunDynid("reproduce nosuch --out " + Q(dir_ / "o")).out,
              HasSubstr("no study 'nosuch'"));
  EXPECT_THAT(
      RunDynid("reproduce joint-module --only tableZ --out " + Q(dir_ / "o")).out,
      HasSubstr(
          "--only tableZ: joint-module has no such item (its items: table2, table3, table6)"));
  EXPECT_THAT(RunDynid("reproduce baxter-brnn --baxter-test /no/such --out " + Q(dir_ / "o")).out,
              HasSubstr("--baxter-test /no/such: no such folder"));
  EXPECT_FALSE(fs::exists(dir_ / "o"));
}

#if defined(__SANITIZE_ADDRESS__)
#define DYNID_SKIP_UNDER_SANITIZERS() GTEST_SKIP() << "runs in the release suite"
#else
#define DYNID_SKIP_UNDER_SANITIZERS() (void)0
#endif

// The whole pipeline at quick size: every study's README has every item done, the paper's
// numbers and ours, and no failure.
TEST_F(ReproduceTest, AllStudiesQuick) {
  DYNID_SKIP_UNDER_SANITIZERS();
  const auto r = RunDynid("reproduce all --quick --quiet --out " + Q(dir_ / "all"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  for (const std::string& name : StudyNames()) {
    const std::string md = Read(dir_ / "all" / name / "README.md");
    EXPECT_THAT(md, Not(HasSubstr("**Failed:**"))) << name << "\n" << md;
    EXPECT_THAT(md, HasSubstr("Deviations from the paper:")) << name;
    EXPECT_THAT(md, HasSubstr("dynid reproduce " + name + " --quick")) << name;
  }
  const std::string jm = Read(dir_ / "all" / "joint-module" / "README.md");
  EXPECT_THAT(jm, HasSubstr("| f_c [A] | image only |"));
  EXPECT_THAT(jm, HasSubstr("![identification](table3/figures/identification.png)"));
  EXPECT_TRUE(
      fs::exists(dir_ / "all" / "joint-module" / "table3" / "figures" / "identification.png"));
  const std::string hex = Read(dir_ / "all" / "hexapod-leg" / "README.md");
  EXPECT_THAT(hex, HasSubstr("| Linear regressor [rad] | 0.0069 |"));
  const std::string baxter = Read(dir_ / "all" / "baxter-brnn" / "README.md");
  EXPECT_THAT(baxter, HasSubstr("| RBD mean MAE [Nm] | 3.83 |"));
  EXPECT_THAT(baxter, HasSubstr("![")) << baxter;  // the sweep figures
  const std::string lstm = Read(dir_ / "all" / "lstm-hydraulic" / "README.md");
  EXPECT_THAT(lstm, HasSubstr("| 100 | 0.0348 |"));

  // Table 2 without --baxter-test: leave one trajectory out, a row per model, the RBD beside.
  EXPECT_THAT(baxter, HasSubstr("`mae_mean` on test, per `model.kind`:"));
  for (const char* row : {"| MLP | 1.88 (", "| RNN | 0.435 (", "| NID | 0.2025 (",
                          "| SID | 0.175 (", "| ESID | 0.19 ("}) {
    EXPECT_THAT(baxter, HasSubstr(row));
  }
  EXPECT_THAT(baxter, HasSubstr("| Table 2: MAE and r² of RBD, MLP, RNN, NID, SID, ESID on the "
                                "released test trajectories | needs --baxter-test |"));
  const nlohmann::json rbd =
      nlohmann::json::parse(Read(dir_ / "all" / "baxter-brnn" / "table2" / "rbd.json"));
  EXPECT_EQ(rbd["per_file"].size(), 12u);
  EXPECT_THAT(baxter, HasSubstr(fmt::format("| RBD: MAE [Nm], the 12 files' samples pooled | 3.66 "
                                            "(3.83, 3.27, 3.17, 4.37) | {:.4g} |",
                                            rbd["mae_mean"].get<double>())));
  // Table 4: the exported NID in the simulated arm's control loop, beside the factory PID.
  const nlohmann::json nid_pd = nlohmann::json::parse(
      Read(dir_ / "all" / "baxter-brnn" / "table4" / "nid_pd" / "truth.json"));
  EXPECT_THAT(baxter,
              HasSubstr(fmt::format("| End-effector MAE [m]: NID + PD | 0.007 | {:.4g} |",
                                    nid_pd["recordings"][0]["hand_error_mean"].get<double>())));
  EXPECT_GT(nid_pd["recordings"][0]["hand_error_mean"].get<double>(), 0.0);
  // Table 3: ν per direction and the losses, read from the two models' metrics.json.
  const nlohmann::json iss = nlohmann::json::parse(
      Read(dir_ / "all" / "baxter-brnn" / "table3" / "nid_iss" / "metrics.json"));
  ASSERT_EQ(iss["stability"].size(), 2u);
  EXPECT_THAT(baxter, HasSubstr(fmt::format("| NID_sb: ν_ISS, forward GRU | v_sb = 0.17 | {:.4g} |",
                                            iss["stability"][0]["nu_iss"].get<double>())));
  EXPECT_THAT(baxter, HasSubstr(fmt::format("| NID_sb: MSE validation | 2.26e-5 | {:.4g} |",
                                            iss["val_loss"].get<double>())));
  // The joint module's LM-trained network on the 4 V set beside the observer.
  const nlohmann::json bpnn = nlohmann::json::parse(
      Read(dir_ / "all" / "joint-module" / "table6" / "bpnn" / "metrics.json"));
  EXPECT_THAT(jm, HasSubstr(fmt::format("| BPNN (LM-trained network): RMSE [Nm], 4 V | image only "
                                        "| {:.4g} |",
                                        bpnn["test"]["rmse_mean"].get<double>())));
  EXPECT_EQ(bpnn["test"]["files"].size(), 1u);
  // The hexapod's training-length sweep: a column per regressor, a second metric's table, and
  // log axes where the lengths and errors span decades (Figs. 5–6).
  EXPECT_THAT(hex, HasSubstr("| `data.segment_seconds` | paper (Fig. 5: a plot, no numbers in the "
                             "text) | ours: mae_cumulative, linear | ours: mae_cumulative, "
                             "polynomial | ours: mae_cumulative, relu |"));
  EXPECT_THAT(hex, HasSubstr("| `data.segment_seconds` | ours: train_seconds, linear |"));
  EXPECT_THAT(hex,
              HasSubstr("(fig5/report-train_seconds/train_seconds_vs_data_segment_seconds.png)"));
  EXPECT_EQ(Count(hex, "(fig5/report/curves.png)"), 1);
  EXPECT_EQ(Count(hex, "report-train_seconds/curves.png"), 0);
  EXPECT_THAT(hex, HasSubstr("| Linear regressor: prediction time [µs] | 0.5 | "));
  // Table 4's cumulative MAE is the three joints' MAE summed.
  const nlohmann::json ols =
      nlohmann::json::parse(Read(dir_ / "all" / "hexapod-leg" / "table4" / "ols" / "metrics.json"));
  ASSERT_EQ(ols["val_mae"].size(), 3u);
  double cumulative = 0.0;
  for (const auto& v : ols["val_mae"]) cumulative += v.get<double>();
  EXPECT_NEAR(ols["val_mae_cumulative"].get<double>(), cumulative, 1e-12);
  EXPECT_THAT(hex,
              HasSubstr(fmt::format("| Linear regressor [rad] | 0.0069 | {:.4g} |", cumulative)));
  // The analytic baseline beside them (dynid baseline hexapod_leg).
  const nlohmann::json baseline =
      nlohmann::json::parse(Read(dir_ / "all" / "hexapod-leg" / "table4" / "baseline.json"));
  EXPECT_THAT(hex, HasSubstr(fmt::format("| Baseline dynamic model [rad] | 0.0170 | {:.4g} |",
                                         baseline["mae_cumulative"].get<double>())));
  EXPECT_THAT(hex, HasSubstr("| Baseline dynamic model on rubber_ft [rad] | Fig. 4: a plot | "));
  EXPECT_THAT(hex, Not(HasSubstr("not yet")));
  // Fig. 7: each model's first row above 0.052 rad per trial, beside the simulated contact.
  const nlohmann::json collision = nlohmann::json::parse(
      Read(dir_ / "all" / "hexapod-leg" / "fig7" / "collision" / "truth.json"));
  const nlohmann::json ols7 =
      nlohmann::json::parse(Read(dir_ / "all" / "hexapod-leg" / "fig7" / "ols_collision.json"));
  EXPECT_THAT(hex, HasSubstr(fmt::format(
                       "| T2 (plate, foot): linear regressor, first row above 0.052 rad | detects, "
                       "near the baseline | {} | {} |",
                       ols7["per_file"]["collision_T2.csv"]["exceeds_row"].get<int>(),
                       collision["recordings"][1]["first_contact_row"].get<int>())));
  EXPECT_GT(collision["recordings"][1]["first_contact_row"].get<int>(), 0);
  const nlohmann::json fig5 = nlohmann::json::parse(
      Read(dir_ / "all" / "hexapod-leg" / "fig5" / "report" / "figures.json"));
  bool found = false;
  for (const auto& f : fig5["figures"]) {
    if (f["file"] != "mae_cumulative_vs_data_segment_seconds") continue;
    found = true;
    EXPECT_TRUE(f["panels"][0]["logx"].get<bool>());
    EXPECT_TRUE(f["panels"][0]["logy"].get<bool>());
  }
  EXPECT_TRUE(found) << fig5.dump();
  const nlohmann::json fig4 = nlohmann::json::parse(
      Read(dir_ / "all" / "baxter-brnn" / "fig4" / "report" / "figures.json"));
  for (const auto& f : fig4["figures"]) {
    if (f["file"] == "mae_mean_vs_data_past") {
      EXPECT_FALSE(f["panels"][0]["logx"].get<bool>());
    }
  }
}

// With the released test trajectories (as datasets/fetch_baxter.sh lays them out), Table 2 trains
// once on the training files and evaluates on DIR/test; the leave-one-out item stands aside.
TEST_F(ReproduceTest, BaxterTable2TakesTheTestTrajectoriesAsAPath) {
  DYNID_SKIP_UNDER_SANITIZERS();
  const char* shared = std::getenv("DYNID_SHARED_DIR");
  ASSERT_NE(shared, nullptr);
  const fs::path train = fs::path(shared) / "datasets" / "baxter" / "train";
  fs::create_directories(dir_ / "bt" / "test");
  fs::copy_file(train / "sin_XYZ_8s_T2_Tz_4T_r5_ang_vel_torq.csv", dir_ / "bt" / "test" / "a.csv");
  fs::copy_file(train / "Random_ang_vel_torq.csv", dir_ / "bt" / "test" / "b.csv");
  const auto r =
      RunDynid("reproduce baxter-brnn --quick --quiet --only table2-test --baxter-test " +
               Q(dir_ / "bt") + " --out " + Q(dir_ / "o"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const fs::path item = dir_ / "o" / "baxter-brnn" / "table2-test";
  const std::string md = Read(dir_ / "o" / "baxter-brnn" / "README.md");
  EXPECT_THAT(md, HasSubstr("`mae_mean` on test_rbd, per `model.kind`:"));
  const nlohmann::json rbd = nlohmann::json::parse(Read(item / "rbd.json"));
  EXPECT_EQ(rbd["per_file"].size(), 2u);
  EXPECT_THAT(md, HasSubstr(fmt::format("| RBD: MAE [Nm], all test files | 3.66 (3.83, 3.27, "
                                        "3.17, 4.37) | {:.4g} |",
                                        rbd["mae_mean"].get<double>())));
  // Five models, each evaluated on the two test files with their τ_RBD columns.
  int evaluated = 0;
  for (const auto& run : fs::directory_iterator(item / "sweep-quick" / "runs")) {
    const nlohmann::json e = nlohmann::json::parse(Read(run.path() / "eval-test_rbd.json"));
    EXPECT_EQ(e["per_file"].size(), 2u) << run.path();
    ++evaluated;
  }
  EXPECT_EQ(evaluated, 5);
  EXPECT_FALSE(fs::exists(dir_ / "o" / "baxter-brnn" / "table2"));

  // Fig. 5 needs the test trajectories too: the subsets, each evaluated on DIR/test.
  const auto f5 = RunDynid("reproduce baxter-brnn --quick --quiet --only fig5 --baxter-test " +
                           Q(dir_ / "bt") + " --out " + Q(dir_ / "o"));
  ASSERT_EQ(f5.exit_code, 0) << f5.out;
  const std::string md5 = Read(dir_ / "o" / "baxter-brnn" / "README.md");
  EXPECT_THAT(md5, HasSubstr("`mae_mean` on test_trajectories, per `data.files`:"));
  for (const char* row : {"| random | (i): ", "| helical | (ii): ", "| helical_random | (iii): "}) {
    EXPECT_THAT(md5, HasSubstr(row)) << md5;
  }
  // Without --baxter-test it is not run, and says why.
  const auto none =
      RunDynid("reproduce baxter-brnn --quick --quiet --only fig5 --out " + Q(dir_ / "o2"));
  ASSERT_EQ(none.exit_code, 0) << none.out;
  EXPECT_THAT(Read(dir_ / "o2" / "baxter-brnn" / "README.md"),
              HasSubstr("| Fig. 5: NID trained on trajectory subsets, on the released test "
                        "trajectories (ANOVA, Tukey letters) | needs --baxter-test |"));
}

}  // namespace
}  // namespace dynid::reproduce
