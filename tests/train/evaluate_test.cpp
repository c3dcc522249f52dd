// train/evaluate: combining an ensemble's predictions (mean, spread, the shrunk residual) and
// the CSV and JSON forms of predictions and evaluations; a hand-set model evaluated on a file.
#include "dynid/train/evaluate.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "common/error_message.h"
#include "common/temp_dir.h"
#include "dynid/core/error.h"
#include "dynid/stats/metrics.h"
#include "train/hand_models.h"

namespace dynid::train {
namespace {

using ::testing::HasSubstr;

// One file, two windows, one output; ESID when baseline is given.
FilePrediction Member(double p0, double p1, std::vector<double> baseline = {}) {
  FilePrediction f;
  f.name = "a.csv";
  f.rows = {4, 5};
  f.predicted = Eigen::MatrixXd(2, 1);
  f.predicted << p0, p1;
  f.measured = Eigen::MatrixXd::Constant(2, 1, 1.0);
  if (!baseline.empty()) {
    f.baseline = Eigen::MatrixXd(2, 1);
    f.baseline << baseline[0], baseline[1];
  }
  return f;
}

TEST(CombinePredictionsTest, MeanAndPopulationSpread) {
  const std::vector<FilePrediction> c =
      CombinePredictions({{Member(1.0, 2.0)}, {Member(3.0, 2.0)}}, EnsembleCombine::kMean);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_DOUBLE_EQ(c[0].predicted(0, 0), 2.0);
  EXPECT_DOUBLE_EQ(c[0].predicted(1, 0), 2.0);
  EXPECT_DOUBLE_EQ(c[0].spread(0, 0), 1.0);  // std of {1, 3} over the 2 members
  EXPECT_DOUBLE_EQ(c[0].spread(1, 0), 0.0);
  // Shrink without a baseline (not ESID) is the mean.
  const std::vector<FilePrediction> s =
      CombinePredictions({{Member(1.0, 2.0)}, {Member(3.0, 2.0)}}, EnsembleCombine::kShrink);
  EXPECT_EQ(s[0].predicted, c[0].predicted);
}

// ESID: residuals r = prediction − τ_RBD. Window 0: members' residuals 1 and 3, mean 2, spread
// 1, gain 4/(4 + 1) = 0.8, so τ_RBD + 1.6. Window 1: residuals −1 and +1, mean 0: τ_RBD alone.
TEST(CombinePredictionsTest, ShrinkKeepsAgreedResidualsAndDropsDisputedOnes) {
  const std::vector<double> tau_rbd = {10.0, -5.0};
  const std::vector<FilePrediction> c = CombinePredictions(
      {{Member(11.0, -6.0, tau_rbd)}, {Member(13.0, -4.0, tau_rbd)}}, EnsembleCombine::kShrink);
  EXPECT_DOUBLE_EQ(c[0].predicted(0, 0), 10.0 + 2.0 * 0.8);
  EXPECT_DOUBLE_EQ(c[0].predicted(1, 0), -5.0);
  EXPECT_DOUBLE_EQ(c[0].spread(0, 0), 1.0);
  EXPECT_DOUBLE_EQ(c[0].spread(1, 0), 1.0);
  // Members that agree exactly keep their residual (gain 1; 0/0 is taken as 1).
  const std::vector<FilePrediction> same = CombinePredictions(
      {{Member(12.0, -5.0, tau_rbd)}, {Member(12.0, -5.0, tau_rbd)}}, EnsembleCombine::kShrink);
  EXPECT_DOUBLE_EQ(same[0].predicted(0, 0), 12.0);
  EXPECT_DOUBLE_EQ(same[0].predicted(1, 0), -5.0);
  // The mean of the same members.
  const std::vector<FilePrediction> mean = CombinePredictions(
      {{Member(11.0, -6.0, tau_rbd)}, {Member(13.0, -4.0, tau_rbd)}}, EnsembleCombine::kMean);
  EXPECT_DOUBLE_EQ(mean[0].predicted(0, 0), 12.0);
  EXPECT_DOUBLE_EQ(mean[0].predicted(1, 0), -5.0);
}

// Members on different rigid-body models: each one's residual is over its own τ_RBD, and the
// baseline is their mean. Residuals 1 and 3 over τ_RBD 10 and 12: baseline 11, mean residual 2.
TEST(CombinePredictionsTest, EachMembersResidualIsOverItsOwnBaseline) {
  const std::vector<FilePrediction> c = CombinePredictions(
      {{Member(11.0, 0.0, {10.0, 0.0})}, {Member(15.0, 0.0, {12.0, 0.0})}}, EnsembleCombine::kMean);
  EXPECT_DOUBLE_EQ(c[0].baseline(0, 0), 11.0);
  EXPECT_DOUBLE_EQ(c[0].predicted(0, 0), 13.0);
  EXPECT_DOUBLE_EQ(c[0].spread(0, 0), 1.0);
}

TEST(CombinePredictionsTest, MembersMustPredictTheSameWindows) {
  FilePrediction other = Member(1.0, 2.0);
  other.rows = {5, 6};
  try {
    CombinePredictions({{Member(1.0, 2.0)}, {other}}, EnsembleCombine::kMean);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("a.csv: the ensemble's members predict different windows"));
  }
  EXPECT_THROW(CombinePredictions({}, EnsembleCombine::kMean), Error);
  EXPECT_EQ(StringToEnsembleCombine("shrink"), EnsembleCombine::kShrink);
  EXPECT_STREQ(EnsembleCombineToString(EnsembleCombine::kMean), "mean");
  EXPECT_THROW(StringToEnsembleCombine("median"), Error);
}

TEST(PredictionCsvTest, SpreadColumnsFollowForAnEnsemble) {
  EXPECT_EQ(PredictionCsv(Member(1.5, 2.0), {"y"}), "row,y_pred,y\n4,1.5,1\n5,2,1\n");
  const std::vector<FilePrediction> c =
      CombinePredictions({{Member(1.0, 2.0)}, {Member(3.0, 2.0)}}, EnsembleCombine::kMean);
  EXPECT_EQ(PredictionCsv(c[0], {"y"}), "row,y_pred,y,y_spread\n4,2,1,1\n5,2,1,0\n");
}

// Contact detection by prediction error (the hexapod study's Fig. 7): the first target row
// whose error exceeds the threshold, in either direction; -1 when none does.
TEST(FirstExceedanceTest, FirstTargetRowAboveTheThreshold) {
  EXPECT_EQ(FirstExceedance(Member(1.01, 1.2), 0.05), 5);
  EXPECT_EQ(FirstExceedance(Member(0.9, 1.2), 0.05), 4);   // |0.9 - 1| = 0.1
  EXPECT_EQ(FirstExceedance(Member(1.01, 1.2), 0.2), -1);  // 0.2 is not above 0.2
  Evaluation e;
  e.outputs = {"y"};
  e.per_file.emplace_back("a.csv", stats::ComputeRegressionMetrics(Member(1.0, 1.2).measured,
                                                                   Member(1.0, 1.2).predicted));
  e.overall = e.per_file[0].second;
  e.threshold = 0.05;
  e.exceeds_row = {5};
  const std::string json = EvaluationJson(e);
  EXPECT_THAT(json, HasSubstr("\"exceeds_row\":5"));
  EXPECT_THAT(json, HasSubstr("\"threshold\":0.05"));
  EXPECT_THAT(EvaluationTable(e), HasSubstr("first row with an error above 0.05"));
}

// Envelope q ∈ [0, 1] (s = 0.5), v ∈ [−1, 1] (s = 2). Residuals over τ_RBD = 10 are 4 in both
// windows. Row 4: q = 0.5, v = 0 inside: gain 1, 14. Row 5: q = 1.5 (0.5 beyond, one s) and
// v = 3 (2 beyond, one s): d² = 2, gain 1/3, 10 + 4/3.
TEST(ShrinkOutsideEnvelopeTest, ResidualKeptInsideAndShrunkByDistanceOutside) {
  data::Trajectory t;
  t.name = "a.csv";
  t.columns = {"q", "v"};
  t.values = Eigen::MatrixXd::Zero(6, 2);
  t.values.row(4) << 0.5, 0.0;
  t.values.row(5) << 1.5, 3.0;
  const InputEnvelope e{Eigen::Vector2d(0.0, -1.0), Eigen::Vector2d(1.0, 1.0),
                        Eigen::Vector2d(0.5, 2.0)};
  FilePrediction p = Member(14.0, 14.0, {10.0, 10.0});
  ShrinkOutsideEnvelope(e, {"q", "v"}, t, &p);
  EXPECT_DOUBLE_EQ(p.predicted(0, 0), 14.0);
  EXPECT_DOUBLE_EQ(p.predicted(1, 0), 10.0 + 4.0 / 3.0);
  EXPECT_DOUBLE_EQ(p.gain(0), 1.0);
  EXPECT_DOUBLE_EQ(p.gain(1), 1.0 / 3.0);
  EXPECT_EQ(PredictionCsv(p, {"tau"}),
            "row,tau_pred,tau,shrink_gain\n4,14,1,1\n5,11.3333333,1,"
            "0.333333333\n");
  // An input that never varied in training: any excess leaves τ_RBD alone.
  const InputEnvelope flat{Eigen::Vector2d(0.0, -1.0), Eigen::Vector2d(1.0, 1.0),
                           Eigen::Vector2d(0.0, 2.0)};
  FilePrediction f = Member(14.0, 14.0, {10.0, 10.0});
  ShrinkOutsideEnvelope(flat, {"q", "v"}, t, &f);
  EXPECT_DOUBLE_EQ(f.predicted(0, 0), 14.0);
  EXPECT_DOUBLE_EQ(f.predicted(1, 0), 10.0);
  // Not an ESID prediction, or a model without an envelope: refused.
  FilePrediction nid = Member(14.0, 14.0);
  EXPECT_THAT(test_support::ErrorMessage([&] {
                ShrinkOutsideEnvelope(e, {"q", "v"}, t, &nid);
              }),
              HasSubstr("needs an ESID model"));
  EXPECT_THAT(test_support::ErrorMessage([&] {
                ShrinkOutsideEnvelope({}, {"q", "v"}, t, &p);
              }),
              HasSubstr("has no input envelope"));
}

// HandLinearModel on its recording: predictions 11.5 and 17.5 against 12 and 20 at rows 1, 2.
TEST(EvaluateTest, HandModelOnARecordingGivesTheWorkedOutMetrics) {
  const std::filesystem::path dir = test_support::FreshTestDir("evaluate");
  const std::string rec = test_models::WriteHandRecording(dir).string();
  const TrainedModel model = test_models::HandLinearModel();
  const Evaluation e = Evaluate(model, {rec}, {});
  EXPECT_EQ(e.outputs, (std::vector<std::string>{"tau"}));
  EXPECT_EQ(e.windows, 2);
  EXPECT_EQ(e.members, 1);
  ASSERT_EQ(e.overall.mae.size(), 1u);
  EXPECT_DOUBLE_EQ(e.overall.mae[0], 1.5);
  EXPECT_DOUBLE_EQ(e.overall.rmse[0], std::sqrt(3.25));
  ASSERT_EQ(e.per_file.size(), 1u);
  EXPECT_EQ(e.per_file[0].first, "rec.csv");
  EXPECT_DOUBLE_EQ(e.per_file[0].second.mae[0], 1.5);

  EvaluationOptions threshold;
  threshold.threshold = 1.0;  // |error| 2.5 > 1 first at row 2
  EXPECT_EQ(Evaluate(model, {rec}, threshold).exceeds_row, (std::vector<Eigen::Index>{2}));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace dynid::train
