// GCC 12 with -march=native (AVX-512) reports false -Wmaybe-uninitialized warnings inside
// Eigen's reductions (avx512fintrin.h); the pragma must precede the first Eigen include.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"  // the same, as the sanitizer build reports it

#include "dynid/data/normalizer.h"

#include <gtest/gtest.h>

#include <cmath>

#include "dynid/core/error.h"

namespace dynid::data {
namespace {

Eigen::MatrixXd Samples() {
  Eigen::MatrixXd x(4, 3);
  x << 1, 10, 5,  //
      2, -10, 5,  //
      3, 30, 5,   //
      4, 10, 5;
  return x;
}

TEST(NormalizerTest, ZScore) {
  // numpy 1.24: x.mean(0) = [2.5, 10, 5], x.std(0) (ddof=0) = [1.118033988749895,
  // 14.142135623730951, 0]; the constant column gets scale 1.
  const Normalizer n = Normalizer::Fit(NormalizerKind::kZScore, Samples());
  EXPECT_EQ(n.offset(), (std::vector<double>{2.5, 10, 5}));
  EXPECT_NEAR(n.scale()[0], 1.118033988749895, 1e-15);
  EXPECT_NEAR(n.scale()[1], 14.142135623730951, 1e-14);
  EXPECT_EQ(n.scale()[2], 1.0);
  Eigen::MatrixXd x = Samples();
  n.Transform(x);
  EXPECT_NEAR(x.col(0).mean(), 0.0, 1e-15);
  EXPECT_NEAR(std::sqrt(x.col(1).squaredNorm() / 4), 1.0, 1e-15);
  EXPECT_EQ(x(0, 2), 0.0);
  n.InverseTransform(x);
  EXPECT_LT((x - Samples()).cwiseAbs().maxCoeff(), 1e-14);
}

TEST(NormalizerTest, MinMax) {
  Normalizer n = Normalizer::Fit(NormalizerKind::kMinMax01, Samples());
  EXPECT_EQ(n.offset(), (std::vector<double>{1, -10, 5}));
  EXPECT_EQ(n.scale(), (std::vector<double>{3, 40, 1}));
  Eigen::MatrixXd x = Samples();
  n.Transform(x);
  EXPECT_EQ(x.col(0).minCoeff(), 0.0);
  EXPECT_EQ(x.col(0).maxCoeff(), 1.0);
  n = Normalizer::Fit(NormalizerKind::kMinMaxSymmetric, Samples());
  EXPECT_EQ(n.offset(), (std::vector<double>{2.5, 10, 5}));
  EXPECT_EQ(n.scale(), (std::vector<double>{1.5, 20, 1}));
  x = Samples();
  n.Transform(x);
  EXPECT_EQ(x.col(1).minCoeff(), -1.0);
  EXPECT_EQ(x.col(1).maxCoeff(), 1.0);
}

TEST(NormalizerTest, FitOnTrainingRowsOnly) {
  Dataset d;
  Trajectory t;
  t.columns = {"q", "tau"};
  t.values.resize(6, 2);
  t.values << 0, 100, 1, 101, 2, 102, 3, 103, 4, 104, 1000, -1000;  // last row: test only
  d.trajectories = {t};
  WindowOptions o;
  o.past = 1;
  const std::vector<WindowIndex> train = {{0, 0, 1}, {0, 1, 2}, {0, 3, 4}};
  const std::vector<RowRef> in = InputRows(train, o);
  ASSERT_EQ(in.size(), 5u);  // rows 0..4 once each
  const std::vector<RowRef> out = TargetRows(train);
  ASSERT_EQ(out.size(), 3u);
  const Normalizer nq = Normalizer::Fit(NormalizerKind::kMinMax01, d, {0}, in);
  EXPECT_EQ(nq.offset()[0], 0.0);
  EXPECT_EQ(nq.scale()[0], 4.0);  // row 5 (1000) not seen
  const Normalizer nt = Normalizer::Fit(NormalizerKind::kZScore, d, {1}, out);
  EXPECT_NEAR(nt.offset()[0], (101 + 102 + 104) / 3.0, 1e-12);
  nq.Transform(&d, {0});
  EXPECT_EQ(d.trajectories[0].values(4, 0), 1.0);
  nq.InverseTransform(&d, {0});
  EXPECT_EQ(d.trajectories[0].values(4, 0), 4.0);
  d.trajectories[0].name = "a.csv";
  try {
    nq.Transform(&d, {2});
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "normaliser: column 2 out of range in a.csv (2 columns)");
  }
}

// The measured statistics: a constant column keeps its zero spread and range (the fits give it
// scale 1); the rows out of the list are not seen.
TEST(NormalizerTest, SummarizeColumnsKeepsAZeroSpread) {
  Dataset d;
  Trajectory t;
  t.columns = {"q", "c"};
  t.values.resize(4, 2);
  t.values << 1, 5, 3, 5, 2, 5, 100, 5;
  d.trajectories = {t};
  const ColumnSummary s = SummarizeColumns(d, {0, 1}, {{0, 0}, {0, 1}, {0, 2}});
  EXPECT_DOUBLE_EQ(s.mean[0], 2.0);
  EXPECT_DOUBLE_EQ(s.std[0], std::sqrt(2.0 / 3.0));
  EXPECT_EQ(s.min[0], 1.0);
  EXPECT_EQ(s.max[0], 3.0);
  EXPECT_EQ(s.std[1], 0.0);
  EXPECT_EQ(s.min[1], 5.0);
  EXPECT_EQ(s.max[1], 5.0);
  EXPECT_EQ(Normalizer::Fit(NormalizerKind::kZScore, d, {1}, {{0, 0}, {0, 1}}).scale()[0], 1.0);
  EXPECT_THROW(SummarizeColumns(d, {0}, {}), Error);
}

TEST(NormalizerTest, SerialisedVectors) {
  const Normalizer n = Normalizer::Fit(NormalizerKind::kZScore, Samples());
  const Normalizer m(StringToNormalizerKind(NormalizerKindToString(n.kind())), n.offset(),
                     n.scale());
  Eigen::MatrixXd a = Samples(), b = Samples();
  n.Transform(a);
  m.Transform(b);
  EXPECT_EQ(a, b);
  try {
    Normalizer(NormalizerKind::kZScore, {1.0}, {0.0});
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "normaliser: column 0 has offset 1 and scale 0 (need finite, scale > 0)");
  }
  EXPECT_THROW(Normalizer(NormalizerKind::kZScore, {1.0}, {}), Error);
  EXPECT_THROW(StringToNormalizerKind("robust"), Error);
  Eigen::MatrixXd wrong(2, 2);
  try {
    n.Transform(wrong);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "normaliser has 3 columns, data has 2");
  }
}

}  // namespace
}  // namespace dynid::data
