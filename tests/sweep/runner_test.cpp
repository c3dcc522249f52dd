#include "dynid/sweep/runner.h"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "common/cli.h"
#include "common/temp_dir.h"
#include "dynid/core/error.h"
#include "dynid/sweep/results.h"
#include "dynid/sweep/spec.h"
#include "dynid/train/evaluate.h"
#include "dynid/train/model_store.h"
#include "sweep/sweep_test_util.h"

namespace dynid::sweep {
namespace {

namespace fs = std::filesystem;
using sweep_test::WriteText;
using test_support::RunDynid;
using ::testing::HasSubstr;

std::string Q(const fs::path& p) { return fmt::format("'{}'", p.string()); }

nlohmann::json ReadJson(const fs::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

class SweepRunnerTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = test_support::FreshTestDir("dynid_sweep"); }
  fs::path dir_;
};

TEST_F(SweepRunnerTest, RunOneWritesRowsThatMatchTheRunsOwnOutputs) {
  WriteText(dir_ / "base.toml", sweep_test::OlsBase());
  WriteText(dir_ / "spec.toml",
            "base = \"base.toml\"\nrepeats = 2\n[axes]\n\"model.ridge\" = [0.0, 10.0]\n"
            "[evaluate]\ndata = [\"" +
                (sweep_test::BaxterDir() / "Random_ang_vel_torq.csv").string() +
                "\"]\non_bad_row = \"skip\"\n");
  const SweepSpec spec = SweepSpec::FromFile(dir_ / "spec.toml");
  const std::vector<RunSpec> runs = ExpandRuns(spec);
  const fs::path out = dir_ / "out";
  PrepareFolder(spec, runs, out, false);
  EXPECT_EQ(CountRuns(out).pending, 4);
  // [evaluate] on_bad_row, carried as data::OnBadRow, is written back in its spelling.
  EXPECT_EQ(ReadJson(out / "runs" / "r0000" / "run.json")["on_bad_row"], "skip");
  for (const RunSpec& r : runs) EXPECT_EQ(RunOne(out, r.index, {}), RunOneOutcome::kDone);
  EXPECT_EQ(RunOne(out, 0, {}), RunOneOutcome::kAlreadyDone);
  const SweepCounts c = CountRuns(out);
  EXPECT_EQ(c.done, 4);
  EXPECT_EQ(c.left(), 0);

  const Table t = ReadCsvFile(out / "results.csv", false);
  ASSERT_EQ(t.rows.size(), 8u);  // validation + Random for each run
  for (const char* column : {"run",
                             "point",
                             "model.ridge",
                             "repeat",
                             "fold",
                             "train_seed",
                             "split_seed",
                             "eval",
                             "status",
                             "error",
                             "epochs",
                             "best_epoch",
                             "mae_mean",
                             "rmse_mean",
                             "r2_global",
                             "mae_torq_left_s0",
                             "r2_torq_left_w2",
                             "wall_seconds",
                             "train_windows_per_s",
                             "inference_us"}) {
    EXPECT_GE(t.Find(column), 0) << column;
  }
  // Row 3: r0001 (ridge 0, repeat 1) on Random: its numbers are those of its eval file.
  const auto& row = t.rows[3];
  EXPECT_EQ(row[static_cast<size_t>(t.Find("run"))], "r0001");
  EXPECT_EQ(row[static_cast<size_t>(t.Find("eval"))], "Random_ang_vel_torq.csv");
  EXPECT_EQ(row[static_cast<size_t>(t.Find("train_seed"))], "2");
  const nlohmann::json e = ReadJson(out / "runs/r0001/eval-Random_ang_vel_torq.csv.json");
  EXPECT_NEAR(std::stod(row[static_cast<size_t>(t.Find("mae_mean"))]), e["mae_mean"].get<double>(),
              1e-8 * e["mae_mean"].get<double>());
  // The validation row repeats metrics.json.
  const nlohmann::json m = ReadJson(out / "runs/r0001/metrics.json");
  EXPECT_NEAR(std::stod(t.rows[2][static_cast<size_t>(t.Find("mae_mean"))]),
              m["val_mae_mean"].get<double>(), 1e-8);
  // Ridge changes the model: the two points differ.
  EXPECT_NE(t.rows[1][static_cast<size_t>(t.Find("mae_mean"))],
            t.rows[5][static_cast<size_t>(t.Find("mae_mean"))]);
  // The run folder's config trains the same model alone.
  const auto alone = RunDynid("train --quiet --config " + Q(out / "runs/r0002/config.toml") +
                              " --out " + Q(dir_ / "alone"));
  ASSERT_EQ(alone.exit_code, 0) << alone.out;
  EXPECT_EQ(ReadJson(dir_ / "alone/metrics.json")["val_mae_mean"],
            ReadJson(out / "runs/r0002/metrics.json")["val_mae_mean"]);
}

TEST_F(SweepRunnerTest, LocalBackendRunsEveryRunAndAFailedRunDoesNotStopTheSweep) {
  WriteText(dir_ / "base.toml", sweep_test::OlsBase());
  WriteText(dir_ / "spec.toml",
            "base = \"base.toml\"\n[axes]\n\"data.inputs\" = { q = [\"ang_left_*\"], "
            "missing = [\"nothing_*\"], q_qd = [\"ang_left_*\", \"vel_left_*\"] }\n");
  const fs::path out = dir_ / "out";
  const auto r = RunDynid("sweep run --quiet --jobs 2 --threads 1 --spec " + Q(dir_ / "spec.toml") +
                          " --out " + Q(out));
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_THAT(r.out, HasSubstr("1 runs failed"));
  EXPECT_THAT(r.out, HasSubstr("r0001 failed: "));
  EXPECT_THAT(r.out, HasSubstr("nothing_*"));
  const Table t = ReadCsvFile(out / "results.csv", false);
  ASSERT_EQ(t.rows.size(), 3u);  // q: validation; missing: failed; q_qd: validation
  const auto s = static_cast<size_t>(t.Find("status"));
  EXPECT_EQ(t.rows[0][s], "ok");
  EXPECT_EQ(t.rows[1][s], "failed");
  EXPECT_EQ(t.rows[2][s], "ok");
  EXPECT_EQ(t.rows[1][static_cast<size_t>(t.Find("data.inputs"))], "missing");
  EXPECT_THAT(t.rows[1][static_cast<size_t>(t.Find("error"))], HasSubstr("nothing_*"));
  EXPECT_EQ(t.rows[2][static_cast<size_t>(t.Find("threads"))], "1");

  // Nothing left: a rerun starts nothing; --retry-failed runs the failed one again.
  auto again = RunDynid("sweep run --quiet --spec " + Q(dir_ / "spec.toml") + " --out " + Q(out));
  EXPECT_THAT(again.out, HasSubstr("0 started here"));
  again = RunDynid("sweep run --quiet --retry-failed --spec " + Q(dir_ / "spec.toml") + " --out " +
                   Q(out));
  EXPECT_THAT(again.out, HasSubstr("1 started here"));
  EXPECT_EQ(ReadCsvFile(out / "results.csv", false).rows.size(), 3u);
  const auto status = RunDynid("sweep status " + Q(out));
  EXPECT_THAT(status.out, HasSubstr("2 done / 0 running / 1 failed / 0 left of 3 runs"));
}

// chain_epochs: the runs of an epochs axis continue each other (r0001 the 1-epoch run, r0002
// the 2-epoch one, per units value) and give the same rows, timings aside, as training each from
// the start; the local backend starts a run only after the one it extends. A spec whose runs
// differ in no epochs is refused.
TEST_F(SweepRunnerTest, ChainedEpochsGiveTheRowsOfRunsFromTheStart) {
  WriteText(dir_ / "base.toml", sweep_test::BrnnBase(1));
  const std::string axes =
      "[axes]\n\"model.units\" = [[3], [4]]\n\"training.epochs\" = [3, 1, 2]\n";
  WriteText(dir_ / "plain.toml", "base = \"base.toml\"\n" + axes);
  WriteText(dir_ / "chained.toml", "base = \"base.toml\"\nchain_epochs = true\n" + axes);
  for (const char* name : {"plain", "chained"}) {
    const auto r = RunDynid(fmt::format("sweep run --quiet --jobs 2 --threads 1 --spec {} --out {}",
                                        Q(dir_ / (std::string(name) + ".toml")), Q(dir_ / name)));
    ASSERT_EQ(r.exit_code, 0) << r.out;
  }
  const Table plain = ReadCsvFile(dir_ / "plain" / "results.csv", false);
  const Table chained = ReadCsvFile(dir_ / "chained" / "results.csv", false);
  ASSERT_EQ(plain.rows.size(), 6u);
  EXPECT_EQ(sweep_test::WithoutTimings(plain).rows, sweep_test::WithoutTimings(chained).rows);
  // Epochs 3, 1, 2 per units value: r0000 (3) extends r0002 (2), which extends r0001 (1).
  const fs::path runs = dir_ / "chained" / "runs";
  EXPECT_EQ(ReadJson(runs / "r0000" / "run.json")["after"], 2);
  EXPECT_EQ(ReadJson(runs / "r0002" / "run.json")["after"], 1);
  EXPECT_EQ(ReadJson(runs / "r0001" / "run.json")["after"], -1);
  EXPECT_EQ(ReadJson(runs / "r0003" / "run.json")["after"], 5);
  EXPECT_EQ(ReadJson(runs / "r0000" / "timing.json")["chained_from"], "r0002");
  EXPECT_EQ(ReadJson(runs / "r0005" / "timing.json")["chained_from"], "r0004");
  EXPECT_FALSE(ReadJson(runs / "r0001" / "timing.json").contains("chained_from"));
  EXPECT_EQ(ReadJson(runs / "r0000" / "metrics.json")["epochs"], 3);

  WriteText(dir_ / "nochain.toml",
            "base = \"base.toml\"\nchain_epochs = true\n[axes]\n\"model.units\" = [[3], [4]]\n");
  const auto refused = RunDynid("sweep run --quiet --spec " + Q(dir_ / "nochain.toml") + " --out " +
                                Q(dir_ / "nochain"));
  EXPECT_NE(refused.exit_code, 0);
  EXPECT_THAT(refused.out, HasSubstr("chain_epochs = true, but no two runs differ only in "
                                     "training.epochs"));
}

TEST_F(SweepRunnerTest, AFolderOfAnotherSweepOrOtherFilesIsRefused) {
  WriteText(dir_ / "base.toml", sweep_test::OlsBase());
  WriteText(dir_ / "a.toml", "base = \"base.toml\"\n[axes]\n\"data.past\" = [1]\n");
  WriteText(dir_ / "b.toml", "base = \"base.toml\"\n[axes]\n\"data.past\" = [2]\n");
  const fs::path out = dir_ / "out";
  ASSERT_EQ(
      RunDynid("sweep run --quiet --spec " + Q(dir_ / "a.toml") + " --out " + Q(out)).exit_code, 0);
  const auto r = RunDynid("sweep run --quiet --spec " + Q(dir_ / "b.toml") + " --out " + Q(out));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.out, HasSubstr("holds another sweep ('a' from "));
  WriteText(dir_ / "other" / "notes.txt", "mine");
  const auto o =
      RunDynid("sweep run --quiet --spec " + Q(dir_ / "a.toml") + " --out " + Q(dir_ / "other"));
  EXPECT_EQ(o.exit_code, 1);
  EXPECT_THAT(o.out, HasSubstr("not empty and holds no sweep (found 'notes.txt')"));
}

// kill -9 of the coordinator mid-sweep: its running child dies with it, and the same command
// completes only the missing runs, the interrupted one resuming from its checkpoint, with the
// results of a sweep that was never interrupted.
TEST_F(SweepRunnerTest, KilledSweepResumesOnlyMissingRunsToTheUninterruptedResult) {
  WriteText(dir_ / "base.toml", sweep_test::BrnnBase(12));
  WriteText(dir_ / "spec.toml", "base = \"base.toml\"\nrepeats = 3\n");
  const fs::path killed = dir_ / "killed", reference = dir_ / "reference";
  const std::string args =
      fmt::format("sweep run --quiet --jobs 1 --threads 1 --spec {}", Q(dir_ / "spec.toml"));
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const std::string out = killed.string();
    execl(DYNID_CLI_PATH, DYNID_CLI_PATH, "sweep", "run", "--quiet", "--jobs", "1", "--threads",
          "1", "--spec", (dir_ / "spec.toml").c_str(), "--out", out.c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  // Wait until r0000 is finished and r0001 has written a checkpoint but not finished.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(5);
  bool mid_run = false;
  while (std::chrono::steady_clock::now() < deadline) {
    if (fs::exists(killed / "runs/r0000/rows.csv") &&
        fs::exists(killed / "runs/r0001/checkpoint.h5") &&
        !fs::exists(killed / "runs/r0001/rows.csv")) {
      mid_run = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_TRUE(mid_run) << "the sweep never reached r0001's training";
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
  // The child running r0001 dies with the coordinator (PR_SET_PDEATHSIG): its lock goes.
  for (int i = 0; i < 200 && StateOf(killed, 1) == RunState::kRunning; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(StateOf(killed, 0), RunState::kDone);
  EXPECT_EQ(StateOf(killed, 1), RunState::kPending);
  EXPECT_EQ(StateOf(killed, 2), RunState::kPending);

  const auto resumed = RunDynid(args + " --out " + Q(killed));
  ASSERT_EQ(resumed.exit_code, 0) << resumed.out;
  EXPECT_THAT(resumed.out, HasSubstr("3 done, 0 failed, 0 left of 3 runs; 2 started here"));
  EXPECT_TRUE(ReadJson(killed / "runs/r0001/timing.json")["resumed"].get<bool>());
  EXPECT_FALSE(ReadJson(killed / "runs/r0002/timing.json")["resumed"].get<bool>());

  ASSERT_EQ(RunDynid(args + " --out " + Q(reference)).exit_code, 0);
  const Table a = sweep_test::WithoutTimings(ReadCsvFile(killed / "results.csv", false));
  const Table b = sweep_test::WithoutTimings(ReadCsvFile(reference / "results.csv", false));
  EXPECT_EQ(a.header, b.header);
  ASSERT_EQ(a.rows.size(), 3u);
  EXPECT_EQ(a.rows, b.rows);
}

TEST_F(SweepRunnerTest, RunOneRefusesAMissingRunAndANonSweepFolder) {
  EXPECT_THAT(RunDynid("sweep run-one " + Q(dir_) + " --index 0").out,
              HasSubstr("not a sweep folder (no sweep.json)"));
  WriteText(dir_ / "base.toml", sweep_test::OlsBase());
  WriteText(dir_ / "spec.toml", "base = \"base.toml\"\n");
  ASSERT_EQ(
      RunDynid("sweep run --quiet --spec " + Q(dir_ / "spec.toml") + " --out " + Q(dir_ / "out"))
          .exit_code,
      0);
  EXPECT_THAT(RunDynid("sweep run-one " + Q(dir_ / "out") + " --index 5").out,
              HasSubstr("no run 5 (the sweep has runs 0 to 0)"));
}

// Runs side by side first; threads only for the cores that too few runs leave idle; --jobs or
// --threads alone takes the rest of the cores.
TEST(LocalLayout, PrefersRunsSideBySide) {
  using L = std::pair<int, int>;
  LocalOptions o;
  EXPECT_EQ(LocalLayout(o, 2, 45), L(2, 1));
  EXPECT_EQ(LocalLayout(o, 2, 2), L(2, 1));
  EXPECT_EQ(LocalLayout(o, 2, 1), L(1, 2));
  EXPECT_EQ(LocalLayout(o, 8, 3), L(4, 2));
  EXPECT_EQ(LocalLayout(o, 1, 0), L(1, 1));
  o.jobs = 1;
  EXPECT_EQ(LocalLayout(o, 4, 45), L(1, 4));
  o.jobs = 0;
  o.threads = 2;
  EXPECT_EQ(LocalLayout(o, 8, 45), L(4, 2));
}

}  // namespace
}  // namespace dynid::sweep
