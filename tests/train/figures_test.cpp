// The figures of a training run (train/figures.h): the learning curve from history.csv, and the
// predicted and residual panels of a hand-set model on a recording.
#include "dynid/train/figures.h"

#include <gtest/gtest.h>

#include <fstream>

#include "common/error_message.h"
#include "common/temp_dir.h"
#include "dynid/io/model_file.h"
#include "train/hand_models.h"

namespace dynid::train {
namespace {

using test_support::ErrorMessage;

class RunFiguresTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test_support::FreshTestDir("figures");
    // Epoch 1 has no validation loss (nan): left out of the log axis.
    std::ofstream(dir_ / "history.csv")
        << "epoch,train_loss,val_loss,seconds\n1,0.5,nan,1.0\n2,0.25,0.3,1.0\n3,0.125,0.2,1.0\n";
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

TEST_F(RunFiguresTest, LearningCurveOfTheHistory) {
  const std::vector<plot::Figure> f = RunFigures(dir_, {});
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].file, "learning_curve");
  EXPECT_EQ(f[0].title, "Learning curve of " + dir_.filename().string());
  ASSERT_EQ(f[0].panels.size(), 1u);
  const plot::Panel& p = f[0].panels[0];
  EXPECT_TRUE(p.logy);
  ASSERT_EQ(p.series.size(), 2u);
  EXPECT_EQ(p.series[0].label, "train");
  EXPECT_EQ(p.series[0].x, (std::vector<double>{1, 2, 3}));
  EXPECT_EQ(p.series[0].y, (std::vector<double>{0.5, 0.25, 0.125}));
  EXPECT_EQ(p.series[1].label, "validation");
  EXPECT_EQ(p.series[1].x, (std::vector<double>{2, 3}));
  EXPECT_EQ(p.series[1].y, (std::vector<double>{0.3, 0.2}));
}

TEST_F(RunFiguresTest, PredictedAndResidualsOnTheFirstRecording) {
  io::WriteModelFile(dir_ / "model.h5", ToModelFile(test_models::HandLinearModel()));
  RunFigureOptions o;
  o.data = {test_models::WriteHandRecording(dir_).string()};
  const std::vector<plot::Figure> f = RunFigures(dir_, o);
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f[1].file, "predicted");
  EXPECT_EQ(f[1].title, "Predicted and measured on rec.csv (2 samples)");
  ASSERT_EQ(f[1].panels.size(), 1u);  // one output
  const plot::Panel& compare = f[1].panels[0];
  EXPECT_EQ(compare.title, "tau");
  ASSERT_EQ(compare.series.size(), 2u);
  // Target rows 1 and 2 of rec.csv.
  EXPECT_EQ(compare.series[0].label, "measured");
  EXPECT_EQ(compare.series[0].y, (std::vector<double>{12, 20}));
  EXPECT_EQ(compare.series[1].label, "predicted");
  EXPECT_EQ(compare.series[1].x.size(), 2u);
  EXPECT_DOUBLE_EQ(compare.series[1].y[0], 11.5);
  EXPECT_DOUBLE_EQ(compare.series[1].y[1], 17.5);
  EXPECT_EQ(f[2].file, "residuals");
  const plot::Series& r = f[2].panels[0].series[0];
  EXPECT_DOUBLE_EQ(r.y[0], 0.5);
  EXPECT_DOUBLE_EQ(r.y[1], 2.5);

  o.max_samples = 1;
  EXPECT_EQ(RunFigures(dir_, o)[2].panels[0].series[0].y.size(), 1u);
}

TEST_F(RunFiguresTest, MissingOrMalformedHistoryNamesTheFile) {
  std::ofstream(dir_ / "history.csv") << "step,loss\n";
  EXPECT_EQ(ErrorMessage([&] { RunFigures(dir_, {}); }),
            (dir_ / "history.csv").string() +
                ":1: expected the header epoch,train_loss,val_loss,seconds");
  std::filesystem::remove(dir_ / "history.csv");
  EXPECT_EQ(ErrorMessage([&] { RunFigures(dir_, {}); }),
            (dir_ / "history.csv").string() + ": cannot open (not a `dynid train` folder?)");
  RunFigureOptions bad;
  bad.max_samples = 0;
  EXPECT_EQ(ErrorMessage([&] { RunFigures(dir_, bad); }), "max_samples must be >= 1");
}

}  // namespace
}  // namespace dynid::train
