// Trained models to model files and back (train/model_store.h): what the file holds, that the
// rebuilt model predicts the same numbers, and the errors for files naming an unknown kind or
// configuration.
#include "dynid/train/model_store.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "common/error_message.h"
#include "common/temp_dir.h"
#include "train/hand_models.h"

namespace dynid::train {
namespace {

using test_support::ErrorMessage;

TrainedModel GruModel(bool series) {
  TrainedModel m;
  m.kind = series ? ModelKind::kLstm : ModelKind::kGru;
  m.columns.inputs = {"q", "v", "tau_rbd"};
  m.columns.outputs = {"tau"};
  m.columns.rbd = {"tau_rbd"};
  m.columns.configuration = ModelConfiguration::kSid;
  m.window.past = series ? 0 : 3;
  m.window.future = 0;
  m.input_scaling.kind = io::ScalingKind::kNone;
  m.output_scaling.kind = io::ScalingKind::kNone;
  nn::ModelConfig& c = m.network_config;
  c.kind = m.kind;
  c.num_inputs = 3;
  c.num_outputs = 1;
  c.past = m.window.past;
  c.future = 0;
  c.units = {5};
  c.seed = 11;
  c.series = series;
  m.network = nn::CreateModel<float>(c);
  return m;
}

TEST(ModelStoreTest, LinearModelFileHoldsItsKindAndPredictsTheSame) {
  const io::ModelFile f = ToModelFile(test_models::HandLinearModel());
  EXPECT_EQ(f.kind, "ols");
  EXPECT_EQ(f.architecture.at("configuration"), "nid");
  EXPECT_EQ(f.architecture.at("past"), 1);
  EXPECT_EQ(f.architecture.at("polynomial"), false);
  EXPECT_FALSE(f.architecture.contains("sequence"));
  EXPECT_EQ(f.precision, io::H5Precision::kFloat64);
  const TrainedModel back = FromModelFile(f);
  EXPECT_EQ(back.kind, ModelKind::kOls);
  EXPECT_EQ(back.columns.configuration, ModelConfiguration::kNid);
  ASSERT_TRUE(back.is_linear());
  // One window, flattened: q(t-1) = 1, v(t-1) = 2, q(t) = 3, v(t) = 4: 1 + 4 + 9 + 16 + 0.5.
  const Eigen::MatrixXf x = (Eigen::MatrixXf(4, 1) << 1, 2, 3, 4).finished();
  EXPECT_FLOAT_EQ(back.PredictNormalized(x, 1)(0, 0), 30.5f);
}

TEST(ModelStoreTest, NetworkRoundTripsThroughADiskFileBitForBit) {
  const std::filesystem::path dir = test_support::FreshTestDir("model_store");
  const TrainedModel m = GruModel(false);
  io::WriteModelFile(dir / "model.h5", ToModelFile(m));
  const TrainedModel back = LoadTrainedModel(dir / "model.h5");
  EXPECT_EQ(back.kind, ModelKind::kGru);
  EXPECT_EQ(back.columns.configuration, ModelConfiguration::kSid);
  EXPECT_EQ(back.columns.rbd, (std::vector<std::string>{"tau_rbd"}));
  EXPECT_EQ(back.window.past, 3);
  EXPECT_FALSE(back.network_config.series);
  // Two windows of 4 steps, 3 inputs: 3 × 8 in the kSequence layout, 12 × 2 flat.
  const bool sequence = m.layout() == nn::InputLayout::kSequence;
  Eigen::MatrixXf x(sequence ? 3 : 12, sequence ? 8 : 2);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = 0.1f * static_cast<float>(i % 7) - 0.3f;
  const Eigen::MatrixXf p = m.PredictNormalized(x, 2);
  const Eigen::MatrixXf q = back.PredictNormalized(x, 2);
  ASSERT_EQ(p.rows(), 1);
  ASSERT_EQ(p.cols(), 2);
  EXPECT_EQ(p, q);  // float32 weights stored as float32: exact
  std::filesystem::remove_all(dir);
}

TEST(ModelStoreTest, SeriesModelsCarryTheSequenceKey) {
  const io::ModelFile f = ToModelFile(GruModel(true));
  EXPECT_EQ(f.kind, "lstm");
  EXPECT_EQ(f.architecture.at("sequence"), "series");
  EXPECT_TRUE(FromModelFile(f).network_config.series);
}

TEST(ModelStoreTest, UnknownSpellingsNameTheFileAndTheKey) {
  io::ModelFile f = ToModelFile(test_models::HandLinearModel());
  f.path = "m.h5";
  f.kind = "cnn";
  EXPECT_EQ(ErrorMessage([&] { FromModelFile(f); }),
            "m.h5: kind: unknown model kind 'cnn', expected one of: brnn, gru, brnn_lstm, lstm, "
            "mlp, relu, ols, poly");
  f.kind = "ols";
  f.architecture["configuration"] = "xid";
  EXPECT_EQ(ErrorMessage([&] { FromModelFile(f); }),
            "m.h5: architecture 'configuration': unknown model configuration 'xid', expected one "
            "of: nid, sid, esid");
  io::ModelFile g = ToModelFile(GruModel(true));
  g.path = "s.h5";
  g.architecture["sequence"] = "batch";
  EXPECT_EQ(ErrorMessage([&] { FromModelFile(g); }),
            "s.h5: architecture 'sequence': unknown sequence mode 'batch', expected one of: "
            "window, series");
}

// The input envelope goes to /documents/input_envelope and back exactly; a damaged one is
// refused naming the file and the list.
TEST(ModelStoreTest, InputEnvelopeRoundTripsAndIsChecked) {
  const std::filesystem::path dir = test_support::FreshTestDir("model_store_envelope");
  TrainedModel m = test_models::HandLinearModel();
  m.envelope = {Eigen::Vector2d(-1.25, 0.0), Eigen::Vector2d(2.5, 0.0), Eigen::Vector2d(0.75, 0.0)};
  io::WriteModelFile(dir / "model.h5", ToModelFile(m));
  const TrainedModel back = LoadTrainedModel(dir / "model.h5");
  EXPECT_EQ(back.envelope.min, m.envelope.min);
  EXPECT_EQ(back.envelope.max, m.envelope.max);
  EXPECT_EQ(back.envelope.scale, m.envelope.scale);
  EXPECT_TRUE(FromModelFile(ToModelFile(test_models::HandLinearModel())).envelope.empty());

  io::ModelFile f = ToModelFile(m);
  f.path = "m.h5";
  f.documents["input_envelope"] = R"({"min": [0, 0], "max": [1], "scale": [1, 1]})";
  EXPECT_EQ(ErrorMessage([&] { FromModelFile(f); }),
            "m.h5: /documents/input_envelope: 'max' must be a list of 2 numbers (one per input "
            "column)");
  f.documents["input_envelope"] = R"({"min": [0, 2], "max": [1, 1], "scale": [1, 1]})";
  EXPECT_EQ(ErrorMessage([&] { FromModelFile(f); }),
            "m.h5: /documents/input_envelope: input 1 (v) has min 2 > max 1 or a negative scale 1");
  f.documents["input_envelope"] = "{";
  EXPECT_EQ(ErrorMessage([&] { FromModelFile(f); }).substr(0, 42),
            "m.h5: /documents/input_envelope: not JSON ");
  std::filesystem::remove_all(dir);
}

// The input support (input_support.h) is kept in /documents/input_support and
// /arrays/input_support and read back bit for bit; a file whose support names a column the
// model does not read, or whose rows have the wrong width, is refused by name.
TEST(ModelStoreTest, InputSupportRoundTripsAndIsChecked) {
  const std::filesystem::path dir = test_support::FreshTestDir("model_store_support");
  TrainedModel m = test_models::HandLinearModel();
  m.support.columns = {"v"};
  m.support.scale = Eigen::VectorXd::Constant(1, 0.25);
  m.support.rows = (Eigen::MatrixXd(3, 1) << 1.0 / 3.0, -2.0, 7.5).finished();
  m.support.stride = 4;
  m.support.length = 1.0 / 7.0;
  io::WriteModelFile(dir / "model.h5", ToModelFile(m));
  const io::ModelFile f = io::ReadModelFile(dir / "model.h5");
  EXPECT_EQ(f.format_version, 3);
  ASSERT_EQ(f.arrays.count("input_support"), 1u);
  const TrainedModel back = FromModelFile(f);
  EXPECT_EQ(back.support.columns, m.support.columns);
  EXPECT_EQ(back.support.scale, m.support.scale);
  EXPECT_EQ(back.support.rows, m.support.rows);
  EXPECT_EQ(back.support.stride, 4);
  EXPECT_EQ(back.support.length, 1.0 / 7.0);
  EXPECT_TRUE(FromModelFile(ToModelFile(test_models::HandLinearModel())).support.empty());

  io::ModelFile bad = f;
  bad.path = "m.h5";
  bad.documents["input_support"] =
      R"({"columns": ["w"], "scale": [1], "stride": 1, "length": 1, "quantile": 0.95})";
  EXPECT_EQ(ErrorMessage([&] { FromModelFile(bad); }),
            "m.h5: /documents/input_support: column 'w' is not an input of the model");
  bad.documents["input_support"] =
      R"({"columns": ["q", "v"], "scale": [1, 1], "stride": 1, "length": 1, "quantile": 0.95})";
  EXPECT_THAT(ErrorMessage([&] { FromModelFile(bad); }),
              ::testing::HasSubstr("2 columns need as many positive scales (2 given), rows of "
                                   "that width (3x1, finite)"));
  bad.arrays.clear();
  EXPECT_EQ(ErrorMessage([&] { FromModelFile(bad); }), "m.h5: /arrays/input_support is missing");
  std::filesystem::remove_all(dir);
}

// The envelope of the given rows only: range and population standard deviation, a constant
// column keeping its zero range and spread.
TEST(ModelStoreTest, FitEnvelopeUsesTheGivenRowsOnly) {
  data::Dataset d;
  data::Trajectory t;
  t.name = "a";
  t.columns = {"q", "c"};
  t.values = (Eigen::MatrixXd(4, 2) << 1, 5, 3, 5, 2, 5, 100, 5).finished();
  d.trajectories.push_back(t);
  const InputEnvelope e = FitEnvelope(d, {"q", "c"}, {{0, 0}, {0, 1}, {0, 2}});  // not row 3
  EXPECT_DOUBLE_EQ(e.min(0), 1.0);
  EXPECT_DOUBLE_EQ(e.max(0), 3.0);
  EXPECT_DOUBLE_EQ(e.scale(0), std::sqrt(2.0 / 3.0));  // values 1, 3, 2 about their mean 2
  EXPECT_DOUBLE_EQ(e.min(1), 5.0);
  EXPECT_DOUBLE_EQ(e.max(1), 5.0);
  EXPECT_DOUBLE_EQ(e.scale(1), 0.0);
}

}  // namespace
}  // namespace dynid::train
