// End-to-end tests of `dynid train`, `dynid eval` and `dynid predict` (apps/dynid/train.cpp)
// through the built program: the output files and JSON fields scripts rely on, bad input as one
// line and no output folder, Levenberg–Marquardt from the command line.
#include <gtest/gtest.h>

#include "common/temp_dir.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>

#include "common/cli.h"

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

  r = RunDynid("eval --model " + Path("missing.h5") + " --data " + Path("data"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.out.rfind("dynid: error: ", 0), 0u) << r.out;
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
