// End-to-end tests of `dynid train`, `dynid eval` and `dynid predict` (apps/dynid/train.cpp)
// through the built program: the output files and JSON fields scripts rely on, bad input as one
// line and no output folder, Levenberg–Marquardt from the command line.
#include <gtest/gtest.h>

#include "common/temp_dir.h"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "common/cli.h"
#include "dynid/io/file_lock.h"
#include "dynid/train/figures.h"

namespace dynid::train {
namespace {

namespace fs = std::filesystem;
using test_support::RunDynid;

std::string ReadText(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class TrainCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test_support::FreshTestDir("dynid_train_cli");
    fs::create_directories(dir_ / "data");
    // y[k] = u0[k-2] + 0.5 u1[k] + 0.2 tanh(3 u0[k]), u uniform in [-1, 1] (seeded).
    std::mt19937_64 rng(99);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int f = 0; f < 3; ++f) {
      std::ofstream out(dir_ / "data" / ("run" + std::to_string(f) + ".csv"));
      out.precision(17);
      out << "u0 u1 y\n";
      double u0_1 = 0, u0_2 = 0;
      for (int k = 0; k < 300; ++k) {
        const double u0 = u(rng), u1 = u(rng);
        out << u0 << " " << u1 << " " << u0_2 + 0.5 * u1 + 0.2 * std::tanh(3 * u0) << "\n";
        u0_2 = u0_1;
        u0_1 = u0;
      }
    }
    std::ofstream(dir_ / "gru.toml") << R"([model]
kind = "gru"
units = [8]
[data]
dir = "data"
inputs = ["u*"]
outputs = ["y"]
past = 3
future = 0
[split]
kind = "trajectory"
[training]
epochs = 3
)";
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Quoted for the shell. (Appending, not "'" + s: GCC 12 warns falsely on that, -Wrestrict.)
  std::string Path(const std::string& name) const {
    std::string quoted(1, '\'');
    quoted += (dir_ / name).string();
    quoted += '\'';
    return quoted;
  }

  fs::path dir_;
};

TEST_F(TrainCliTest, TrainEvalPredictWriteWhatScriptsReadTheirOutputs) {
  test_support::CliRun r =
      RunDynid("train --quiet --config " + Path("gru.toml") + " --out " + Path("run"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(r.out, "");  // --quiet: no progress, no summary
  for (const char* f : {"model.h5", "metrics.json", "history.csv"}) {
    EXPECT_TRUE(fs::exists(dir_ / "run" / f)) << f;
  }
  const nlohmann::json m = nlohmann::json::parse(ReadText(dir_ / "run" / "metrics.json"));
  EXPECT_EQ(m["train_windows"], 2 * (300 - 3));
  EXPECT_EQ(m["val_windows"], 300 - 3);
  EXPECT_EQ(m["epochs"], 3);
  ASSERT_EQ(m["val_mae"].size(), 1u);
  EXPECT_GT(m["val_mae"][0].get<double>(), 0.0);
  EXPECT_EQ(m["stability"].size(), 1u);
  EXPECT_GT(m["wall_seconds"].get<double>(), 0.0);
  const std::string history = ReadText(dir_ / "run" / "history.csv");
  EXPECT_EQ(history.substr(0, history.find('\n')), "epoch,train_loss,val_loss,seconds");
  EXPECT_EQ(std::count(history.begin(), history.end(), '\n'), 4);

  r = RunDynid("eval --json --model " + Path("run/model.h5") + " --data " + Path("data"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json e = nlohmann::json::parse(r.out);
  EXPECT_EQ(e["outputs"], nlohmann::json::array({"y"}));
  for (const char* key : {"mae", "rmse", "r2"}) EXPECT_EQ(e[key].size(), 1u) << key;
  for (const char* key : {"mae_mean", "r2_mean", "r2_global"}) EXPECT_TRUE(e[key].is_number());
  ASSERT_EQ(e["per_file"].size(), 3u);
  EXPECT_TRUE(e["per_file"].contains("run2.csv")) << e.dump();
  // The validation file's figures equal the training run's validation metrics.
  EXPECT_NEAR(e["per_file"]["run2.csv"]["mae"][0].get<double>(), m["val_mae"][0].get<double>(),
              1e-6);

  r = RunDynid("predict --model " + Path("run/model.h5") + " --data " + Path("data/run1.csv") +
               " --out " + Path("pred.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const std::string pred = ReadText(dir_ / "pred.csv");
  EXPECT_EQ(pred.substr(0, pred.find('\n')), "row,y_pred,y");
  EXPECT_EQ(std::count(pred.begin(), pred.end(), '\n'), 1 + 300 - 3);

  // nmse, nrmse and fit % of the validation file by hand from predict's own columns:
  // nrmse = ||y - y_pred|| / ||y - mean(y)||, fit = 100 (1 - nrmse) (MATLAB's compare).
  r = RunDynid("predict --model " + Path("run/model.h5") + " --data " + Path("data/run2.csv") +
               " --out " + Path("pred2.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  std::istringstream rows(ReadText(dir_ / "pred2.csv"));
  std::string line;
  std::getline(rows, line);
  std::vector<double> y, y_pred;
  while (std::getline(rows, line)) {
    std::istringstream fields(line);
    std::string row, p, t;
    std::getline(fields, row, ',');
    std::getline(fields, p, ',');
    std::getline(fields, t, ',');
    y_pred.push_back(std::stod(p));
    y.push_back(std::stod(t));
  }
  ASSERT_EQ(y.size(), 297u);
  double mean = 0, sse = 0, sst = 0;
  for (double v : y) mean += v / static_cast<double>(y.size());
  for (size_t k = 0; k < y.size(); ++k) {
    sse += (y[k] - y_pred[k]) * (y[k] - y_pred[k]);
    sst += (y[k] - mean) * (y[k] - mean);
  }
  const nlohmann::json& f = e["per_file"]["run2.csv"];
  // predict writes %.9g-ish text: agree to 1e-6 relative.
  EXPECT_NEAR(f["nmse"][0].get<double>(), sse / sst, 1e-6 * sse / sst);
  EXPECT_NEAR(f["nrmse"][0].get<double>(), std::sqrt(sse / sst), 1e-6);
  EXPECT_NEAR(f["fit_percent"][0].get<double>(), 100 * (1 - std::sqrt(sse / sst)), 1e-4);
  EXPECT_NEAR(f["fit_percent_mean"].get<double>(), f["fit_percent"][0].get<double>(), 1e-12);
  EXPECT_NEAR(m["val_fit_percent"][0].get<double>(), f["fit_percent"][0].get<double>(), 1e-4);
  EXPECT_NEAR(m["val_nrmse"][0].get<double>(), f["nrmse"][0].get<double>(), 1e-6);

  // dynid plot run (issue 18 item 11): the figures hold history.csv and predict's numbers.
  RunFigureOptions fo;
  fo.data = {(dir_ / "data" / "run2.csv").string()};
  const std::vector<plot::Figure> figures = RunFigures(dir_ / "run", fo);
  ASSERT_EQ(figures.size(), 3u);
  EXPECT_EQ(figures[0].file, "learning_curve");
  ASSERT_EQ(figures[0].panels.size(), 1u);
  ASSERT_EQ(figures[0].panels[0].series.size(), 2u);
  std::istringstream hist(history);
  std::getline(hist, line);
  for (size_t k = 0; std::getline(hist, line); ++k) {
    double epoch = 0, tl = 0, vl = 0;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf", &epoch, &tl, &vl), 3) << line;
    EXPECT_EQ(figures[0].panels[0].series[0].x[k], epoch);
    EXPECT_EQ(figures[0].panels[0].series[0].y[k], tl);
    EXPECT_EQ(figures[0].panels[0].series[1].y[k], vl);
  }
  const plot::Series& measured = figures[1].panels[0].series[0];
  const plot::Series& predicted = figures[1].panels[0].series[1];
  const plot::Series& residual = figures[2].panels[0].series[0];
  ASSERT_EQ(predicted.y.size(), y.size());
  ASSERT_EQ(residual.y.size(), y.size());
  for (size_t k = 0; k < y.size(); ++k) {
    EXPECT_NEAR(measured.y[k], y[k], 1e-8 * (1 + std::abs(y[k])));
    EXPECT_NEAR(predicted.y[k], y_pred[k], 1e-8 * (1 + std::abs(y_pred[k])));
    EXPECT_NEAR(residual.y[k], y[k] - y_pred[k], 1e-7);
  }
  r = RunDynid("plot run " + Path("run") + " --data " + Path("data/run2.csv") + " --out " +
               Path("figs"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const std::string curve = ReadText(dir_ / "figs" / "learning_curve.svg");
  EXPECT_NE(curve.find("id=\"series-0-1\""), std::string::npos);
  EXPECT_EQ(curve.find("id=\"panel-1\""), std::string::npos);
  const std::string compare = ReadText(dir_ / "figs" / "predicted.svg");
  EXPECT_NE(compare.find("id=\"series-0-1\""), std::string::npos);
  const std::string resid = ReadText(dir_ / "figs" / "residuals.svg");
  EXPECT_NE(resid.find("id=\"series-0-0\""), std::string::npos);
  EXPECT_EQ(resid.find("id=\"series-0-1\""), std::string::npos);
  for (const char* png : {"learning_curve.png", "predicted.png", "residuals.png"}) {
    EXPECT_GT(fs::file_size(dir_ / "figs" / png), 1000u) << png;
  }
}

// data.test_files (issue 17 item 4): after training, the saved model on held-out recordings;
// metrics.json "test" is what `dynid eval --json` prints for the same model and files; the
// summary line names it; a test file that is also a training file is refused before training.
TEST_F(TrainCliTest, TestFilesAreEvaluatedAfterTrainingAndMustBeHeldOut) {
  fs::create_directories(dir_ / "held_out");
  fs::rename(dir_ / "data" / "run2.csv", dir_ / "held_out" / "run2.csv");
  fs::copy_file(dir_ / "data" / "run1.csv", dir_ / "held_out" / "copy_of_run1.csv");
  // On the command line a relative path is relative to where the command runs: absolute here.
  const std::string held_out = (dir_ / "held_out").string();
  test_support::CliRun r =
      RunDynid("train --config " + Path("gru.toml") + " --set 'data.test_files=[\"" + held_out +
               "/run2.csv\"]' --out " + Path("run"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("; test MAE mean "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("(1 files, 297 windows)"), std::string::npos) << r.out;
  const nlohmann::json m = nlohmann::json::parse(ReadText(dir_ / "run" / "metrics.json"));
  ASSERT_TRUE(m.contains("test")) << m.dump();
  r = RunDynid("eval --json --model " + Path("run/model.h5") + " --data " +
               Path("held_out/run2.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  nlohmann::json e = nlohmann::json::parse(r.out), t = m["test"];
  EXPECT_EQ(t["files"], nlohmann::json::array({(dir_ / "held_out" / "run2.csv").string()}));
  t.erase("files");
  EXPECT_EQ(t, e);
  EXPECT_EQ(t["windows"], 297);

  // A folder of test files, one of which is a training file under another name: refused
  // before any training, nothing written. (A copy is a different file: it is accepted.)
  fs::create_hard_link(dir_ / "data" / "run0.csv", dir_ / "held_out" / "link_to_run0.csv");
  r = RunDynid("train --quiet --config " + Path("gru.toml") + " --set 'data.test_files=[\"" +
               held_out + "\"]' --out " + Path("o1"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.out, "dynid: error: data.test_files: '" +
                       (dir_ / "held_out" / "link_to_run0.csv").string() +
                       "' is also a training file (data.dir, data.files): a test set must be "
                       "held out\n");
  EXPECT_FALSE(fs::exists(dir_ / "o1"));
  r = RunDynid("train --quiet --config " + Path("gru.toml") + " --set 'data.test_files=[\"" +
               held_out + "/nowhere.csv\"]' --out " + Path("o2"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.out.rfind("dynid: error: data.test_files: ", 0), 0u) << r.out;
  EXPECT_NE(r.out.find("nowhere.csv"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir_ / "o2"));
}

// A second run into a run's folder is refused (its files untouched) unless --force, which
// replaces them, or --resume (issue 18, item 4).
TEST_F(TrainCliTest, OutputHoldingAnotherRunNeedsForce) {
  ASSERT_EQ(
      RunDynid("train --quiet --config " + Path("gru.toml") + " --out " + Path("run")).exit_code,
      0);
  const std::string metrics = ReadText(dir_ / "run" / "metrics.json");
  test_support::CliRun r = RunDynid("train --quiet --config " + Path("gru.toml") +
                                    " --set training.epochs=1 --out " + Path("run"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.out, "dynid: error: " + (dir_ / "run").string() +
                       " holds another run (model.h5, metrics.json, history.csv): --force "
                       "replaces it, --resume continues it, or choose another --out\n");
  EXPECT_EQ(ReadText(dir_ / "run" / "metrics.json"), metrics);
  r = RunDynid("train --quiet --force --config " + Path("gru.toml") +
               " --set training.epochs=1 --out " + Path("run"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(nlohmann::json::parse(ReadText(dir_ / "run" / "metrics.json"))["epochs"], 1);
}

// Issue 19: two `dynid train` into one --out both exited 0 and one's results were lost. The
// run holds an exclusive lock on its folder; a second run is refused at once, by name.
TEST_F(TrainCliTest, SecondRunIntoABusyFolderIsRefused) {
  const fs::path log = dir_ / "first.log";
  const pid_t first = fork();
  if (first == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    const std::string config = (dir_ / "gru.toml").string(), out = (dir_ / "run").string();
    ::execl(DYNID_CLI_PATH, DYNID_CLI_PATH, "train", "--quiet", "--config", config.c_str(), "--set",
            "training.epochs=100000000", "--out", out.c_str(), nullptr);
    ::_exit(127);
  }
  ASSERT_GT(first, 0);
  // Wait (up to 60 s: the sanitizer build starts slowly) until the first run holds its lock.
  bool held = false;
  for (int i = 0; i < 600 && !held; ++i) {
    held = io::FileLock::IsHeld(dir_ / "run" / ".train.lock");
    if (!held) ::usleep(100000);
  }
  ASSERT_TRUE(held) << ReadText(log);
  const test_support::CliRun r =
      RunDynid("train --quiet --force --config " + Path("gru.toml") + " --out " + Path("run"));
  ::kill(first, SIGTERM);
  int status = 0;
  ::waitpid(first, &status, 0);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.out, "dynid: error: " + (dir_ / "run").string() +
                       ": another dynid train is writing to this folder (it holds " +
                       (dir_ / "run" / ".train.lock").string() +
                       "); wait for it to finish or choose another --out\n");
  // The first run was interrupted by SIGTERM and kept its checkpoint.
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1) << ReadText(log);
  EXPECT_TRUE(fs::exists(dir_ / "run" / "checkpoint.h5")) << ReadText(log);
}

// Issue 19: `eval --on-bad-row skip` dropped rows without saying so.
TEST_F(TrainCliTest, EvalSaysWhichRowsItSkipped) {
  ASSERT_EQ(RunDynid("train --quiet --config " + Path("gru.toml") +
                     " --set training.epochs=1 "
                     "--out " +
                     Path("run"))
                .exit_code,
            0);
  fs::create_directories(dir_ / "bad");
  std::string text = ReadText(dir_ / "data" / "run0.csv");
  const std::size_t line3 = text.find('\n', text.find('\n', text.find('\n') + 1) + 1) + 1;
  text.insert(line3, "0.5 oops 1\n");  // becomes line 4
  std::ofstream(dir_ / "bad" / "run0.csv") << text;
  const std::string bad = (dir_ / "bad" / "run0.csv").string();
  const test_support::CliSplitRun r = test_support::RunDynidSplit(
      "eval --json --on-bad-row skip --model " + Path("run/model.h5") + " --data " + Path("bad"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "dynid eval: skipped 1 malformed rows (--on-bad-row skip):\n  " + bad +
                       ":4:2: non-numeric value 'oops' (column 'u1')\n");
  EXPECT_EQ(nlohmann::json::parse(r.out)["dropped_rows"], 1);
}

TEST_F(TrainCliTest, BadInputIsOneLineAndWritesNothing) {
  test_support::CliRun r = RunDynid("train --quiet --config " + Path("gru.toml") +
                                    " --set model.wings=2 --out " + Path("o1"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  EXPECT_EQ(r.out.rfind("dynid: error: ", 0), 0u) << r.out;
  EXPECT_NE(r.out.find("model.wings"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir_ / "o1"));

  r = RunDynid("train --quiet --config " + Path("gru.toml") + " --set data.past=400 --out " +
               Path("o2"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("shorter than one window (401 samples)"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir_ / "o2"));

  // lr = inf was refused only by the optimiser, without naming the key, and left an empty
  // folder (issue 19).
  r = RunDynid("train --quiet --config " + Path("gru.toml") + " --set optimizer.lr=inf --out " +
               Path("o3"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.out,
            "dynid: error: --set 'optimizer.lr=inf': key 'optimizer.lr' must be a finite "
            "number, found inf\n");
  EXPECT_FALSE(fs::exists(dir_ / "o3"));

  r = RunDynid("eval --model " + Path("missing.h5") + " --data " + Path("data"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.out.rfind("dynid: error: ", 0), 0u) << r.out;
}

// A shuffle split of overlapping windows is warned about (issue 18 item 1); the summary line
// names the epoch whose weights were saved (item 6).
TEST_F(TrainCliTest, ShuffleSplitOfOverlappingWindowsWarns) {
  const test_support::CliRun r =
      RunDynid("train --config " + Path("gru.toml") +
               " --set 'split.kind=\"shuffle\"' --set training.epochs=2 --set 'model.units=[4]'"
               " --out " +
               Path("shuffle"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("split.kind = \"shuffle\" with windows of 4 samples at stride 1: validation "
                       "windows share samples with training windows, so the validation loss "
                       "flatters; split.kind = \"chronological\" or \"trajectory\" measures it "
                       "on unseen data (docs/training.md)"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("completed: 2 epochs; model.h5 holds epoch "), std::string::npos) << r.out;
  // Each epoch's line has the validation MAE in the outputs' units (item 7): the saved epoch's
  // is metrics.json's val_mae_mean to the 4 digits printed.
  const nlohmann::json m = nlohmann::json::parse(ReadText(dir_ / "shuffle" / "metrics.json"));
  const std::string tag = "epoch " + std::to_string(m["saved_epoch"].get<int>()) + "/2: train ";
  const size_t at = r.out.find(tag);
  ASSERT_NE(at, std::string::npos) << r.out;
  const size_t mae_at = r.out.find("val MAE mean ", at);
  ASSERT_NE(mae_at, std::string::npos) << r.out;
  const double printed = std::stod(r.out.substr(mae_at + 13, 12));
  EXPECT_NEAR(printed, m["val_mae_mean"].get<double>(), 6e-4 * printed) << r.out;
  EXPECT_NE(r.out.find("(outputs' units) (", at), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(" s, ETA ", at), std::string::npos) << r.out;
}

TEST_F(TrainCliTest, LevenbergMarquardtFromTheCommandLine) {
  const test_support::CliRun r =
      RunDynid("train --quiet --config " + Path("gru.toml") +
               " --set 'model.kind=\"mlp\"' --set 'model.hidden=[6]' --set 'optimizer.kind=\"lm\"'"
               " --set training.epochs=30 --out " +
               Path("lm"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json m = nlohmann::json::parse(ReadText(dir_ / "lm" / "metrics.json"));
  EXPECT_LE(m["epochs"].get<int>(), 30);
  EXPECT_GE(m["epochs"].get<int>(), 1);
  // The MLP sees the 4-sample window, which holds u0[k-2]: the map is learnable to far below
  // the target's variance (≈ 0.42 in normalised units would be the mean-only model's 1.0).
  EXPECT_LT(m["val_loss"].get<double>(), 0.05) << m.dump();
}

}  // namespace
}  // namespace dynid::train
