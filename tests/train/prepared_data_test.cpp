// Column plans, scalings, normalised trajectories and the batch gathers of train/prepared_data.h
// on a hand-made two-trajectory dataset (values chosen so that every number below is worked out
// by hand).
#include "dynid/train/prepared_data.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/error_message.h"
#include "dynid/data/windows.h"

namespace dynid::train {
namespace {

using test_support::ErrorMessage;

// Columns q, tau, tau_rbd; trajectory a has 4 rows, b has 3.
data::Dataset TwoTrajectories() {
  data::Dataset d;
  data::Trajectory a;
  a.name = a.source = "a.csv";
  a.columns = {"q", "tau", "tau_rbd"};
  a.values.resize(4, 3);
  a.values << 1, 10, 1,  //
      2, 20, 2,          //
      3, 30, 3,          //
      4, 40, 4;
  data::Trajectory b = a;
  b.name = b.source = "b.csv";
  b.values.resize(3, 3);
  b.values << 5, 50, 5,  //
      6, 60, 6,          //
      7, 70, 7;
  d.trajectories = {a, b};
  return d;
}

DataSpec Spec() {
  DataSpec s;
  s.dir = "unused";
  s.inputs = {"q"};
  s.outputs = {"tau"};
  s.rbd = {"tau_rbd"};
  return s;
}

// Windows of two samples ending at the target.
data::WindowOptions PastOne() {
  data::WindowOptions w;
  w.past = 1;
  w.future = 0;
  return w;
}

io::ColumnScaling NoScaling() {
  io::ColumnScaling s;
  s.kind = io::ScalingKind::kNone;
  return s;
}

TEST(PlanColumnsTest, SidAndEsidAppendTheRbdColumnsToTheInputs) {
  const data::Dataset d = TwoTrajectories();
  const ColumnPlan nid = PlanColumns(d, Spec(), ModelConfiguration::kNid);
  EXPECT_EQ(nid.inputs, (std::vector<std::string>{"q"}));
  EXPECT_EQ(nid.outputs, (std::vector<std::string>{"tau"}));
  EXPECT_TRUE(nid.rbd.empty());
  const ColumnPlan esid = PlanColumns(d, Spec(), ModelConfiguration::kEsid);
  EXPECT_EQ(esid.configuration, ModelConfiguration::kEsid);
  EXPECT_EQ(esid.inputs, (std::vector<std::string>{"q", "tau_rbd"}));
  EXPECT_EQ(esid.rbd, (std::vector<std::string>{"tau_rbd"}));

  DataSpec two_rbd = Spec();
  two_rbd.rbd = {"tau_rbd", "q"};
  EXPECT_EQ(ErrorMessage([&] { PlanColumns(d, two_rbd, ModelConfiguration::kSid); }),
            "a.csv: data.rbd selects 2 columns for 1 outputs");
  DataSpec overlap = Spec();
  overlap.inputs = {"q", "tau"};
  EXPECT_EQ(ErrorMessage([&] { PlanColumns(d, overlap, ModelConfiguration::kNid); }),
            "column 'tau' is both an input and an output");
}

TEST(FitScalingTest, StatisticsOfTheGivenRowsOnly) {
  const data::Dataset d = TwoTrajectories();
  // Rows 0..3 of a: q = 1, 2, 3, 4: mean 2.5, population std sqrt(1.25).
  std::vector<data::RowRef> rows;
  for (Eigen::Index r = 0; r < 4; ++r) rows.push_back({0, r});
  const io::ColumnScaling z = FitScaling(data::NormalizerKind::kZScore, d, {"q"}, rows);
  EXPECT_EQ(z.kind, io::ScalingKind::kZScore);
  ASSERT_EQ(z.offset.size(), 1);
  EXPECT_DOUBLE_EQ(z.offset(0), 2.5);
  EXPECT_DOUBLE_EQ(z.scale(0), std::sqrt(1.25));
  // minmax11 over rows 1, 2 of b (60, 70): centre 65, half range 5.
  const io::ColumnScaling m =
      FitScaling(data::NormalizerKind::kMinMaxSymmetric, d, {"tau"}, {{1, 1}, {1, 2}});
  EXPECT_EQ(m.kind, io::ScalingKind::kMinMax11);
  EXPECT_DOUBLE_EQ(m.offset(0), 65.0);
  EXPECT_DOUBLE_EQ(m.scale(0), 5.0);
  const io::ColumnScaling none = FitScaling(std::nullopt, d, {"q"}, rows);
  EXPECT_EQ(none.kind, io::ScalingKind::kNone);
  EXPECT_EQ(none.offset.size(), 0);
}

// A normalised prediction back in units: offset + scale·v, then τ_RBD of the row for esid.
TEST(PredictionInUnitsTest, DenormalisesThenAddsTheRbdTorqueOfTheRow) {
  const data::Dataset d = TwoTrajectories();
  // minmax11 over tau = 60, 70 (rows 1, 2 of b): offset 65, scale 5.
  const io::ColumnScaling out =
      FitScaling(data::NormalizerKind::kMinMaxSymmetric, d, {"tau"}, {{1, 1}, {1, 2}});
  const ColumnPlan esid = PlanColumns(d, Spec(), ModelConfiguration::kEsid);
  const PreparedData<float> p = Prepare<float>(d, esid, PastOne(), NoScaling(), out);
  // Row 2 of a: τ_RBD = 3; 65 + 5 · 0.5 + 3.
  EXPECT_EQ(PredictionInUnits(out, p.trajectories[0], 0, 2, 0.5), 70.5);
  EXPECT_EQ(PredictionInUnits(NoScaling(), p.trajectories[0], 0, 2, 0.5), 3.5);
  // nid trajectories carry no τ_RBD: denormalised only.
  const ColumnPlan nid = PlanColumns(d, Spec(), ModelConfiguration::kNid);
  const PreparedData<float> q = Prepare<float>(d, nid, PastOne(), NoScaling(), out);
  ASSERT_EQ(q.trajectories[0].R.size(), 0);
  EXPECT_EQ(PredictionInUnits(out, q.trajectories[0], 0, 2, 0.5), 67.5);
  EXPECT_EQ(PredictionInUnits(out, q.trajectories[1], 0, 0, -1.0), 60.0);
}

TEST(PrepareTest, EsidTargetsAreTheResidualScaledAndRawTorquesKept) {
  const data::Dataset d = TwoTrajectories();
  const ColumnPlan plan = PlanColumns(d, Spec(), ModelConfiguration::kEsid);
  io::ColumnScaling in;  // q: (q - 1) / 2; tau_rbd: (r - 0) / 1
  in.kind = io::ScalingKind::kZScore;
  in.offset = Eigen::Vector2d(1.0, 0.0);
  in.scale = Eigen::Vector2d(2.0, 1.0);
  const PreparedData<double> p = Prepare<double>(d, plan, PastOne(), in, NoScaling());
  ASSERT_EQ(p.trajectories.size(), 2u);
  const PreparedTrajectory<double>& a = p.trajectories[0];
  EXPECT_EQ(a.name, "a.csv");
  ASSERT_EQ(a.X.rows(), 2);
  ASSERT_EQ(a.X.cols(), 4);
  EXPECT_DOUBLE_EQ(a.X(0, 3), 1.5);  // (4 - 1) / 2
  EXPECT_DOUBLE_EQ(a.X(1, 3), 4.0);
  EXPECT_DOUBLE_EQ(a.Y(0, 2), 27.0);  // 30 - 3, unscaled
  EXPECT_DOUBLE_EQ(a.R(0, 2), 3.0);
  EXPECT_DOUBLE_EQ(a.Y_raw(0, 2), 30.0);
}

TEST(GatherTest, WindowsInBothLayoutsAndSeriesPaddedWithAMask) {
  const data::Dataset d = TwoTrajectories();
  const ColumnPlan plan = PlanColumns(d, Spec(), ModelConfiguration::kNid);
  const data::WindowOptions w = PastOne();
  const io::ColumnScaling none = NoScaling();
  const PreparedData<double> p = Prepare<double>(d, plan, w, none, none);
  // Windows of 2 samples: a has targets 1, 2, 3; b has 1, 2.
  const std::vector<data::WindowIndex> windows = data::MakeWindows(d, w);
  ASSERT_EQ(windows.size(), 5u);
  Eigen::MatrixXd x, y;
  GatherWindows(p, windows, 2, 2, nn::InputLayout::kFlat, &x, &y);
  // Window 2: a rows 2, 3 (q 3, 4 → tau 40); window 3: b rows 0, 1 (q 5, 6 → tau 60).
  ASSERT_EQ(x.rows(), 2);
  ASSERT_EQ(x.cols(), 2);
  EXPECT_EQ(x, (Eigen::MatrixXd(2, 2) << 3, 5, 4, 6).finished());
  EXPECT_EQ(y, (Eigen::MatrixXd(1, 2) << 40, 60).finished());
  GatherWindows(p, windows, 2, 2, nn::InputLayout::kSequence, &x, &y);
  // Column s·B + b: step s of window b.
  EXPECT_EQ(x, (Eigen::MatrixXd(1, 4) << 3, 5, 4, 6).finished());

  // Targets a: 1, 2, 3 and b: 1, 2 (out of order, a gap in a) make three series.
  const std::vector<SeriesIndex> series =
      SeriesOfWindows({windows[4], windows[0], windows[2], windows[3]});
  ASSERT_EQ(series.size(), 3u);
  EXPECT_EQ(series[0].trajectory, 0);
  EXPECT_EQ(series[0].start, 1);
  EXPECT_EQ(series[0].length, 1);
  EXPECT_EQ(series[1].start, 3);
  EXPECT_EQ(series[2].trajectory, 1);
  EXPECT_EQ(series[2].start, 1);
  EXPECT_EQ(series[2].length, 2);

  const PreparedData<float> pf = Prepare<float>(d, plan, w, none, none);
  Eigen::MatrixXf xs, ys, mask;
  const Eigen::Index real = GatherSeries(pf, series, 1, 2, &xs, &ys, &mask);
  EXPECT_EQ(real, 3);  // 1 + 2 real steps in 2 × 2 columns
  EXPECT_EQ(xs, (Eigen::MatrixXf(1, 4) << 4, 6, 0, 7).finished());
  EXPECT_EQ(ys, (Eigen::MatrixXf(1, 4) << 40, 60, 0, 70).finished());
  EXPECT_EQ(mask, (Eigen::MatrixXf(1, 4) << 1, 1, 0, 1).finished());
}

}  // namespace
}  // namespace dynid::train
