// train model → runtime data (runtime/export.h) on hand-set models: the kinds and
// configurations spelled as the model file does, the weights and scalings carried unchanged,
// the esid τ_RBD inputs found, and what the runtime cannot stream refused. The streaming and
// the compiled C/C++ exports of every kind are checked against the engine in runtime_test.cpp.
#include "dynid/runtime/export.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "common/error_message.h"
#include "dynid/train/model_store.h"
#include "train/hand_models.h"

namespace dynid::runtime {
namespace {

using test_support::ErrorMessage;

TEST(ToModelDataTest, LinearModelKeepsItsSpellingsAndWeights) {
  train::TrainedModel m = train::test_models::HandLinearModel();
  m.input_scaling.kind = io::ScalingKind::kZScore;
  m.input_scaling.offset = Eigen::Vector2d(1.0, -1.0);
  m.input_scaling.scale = Eigen::Vector2d(2.0, 4.0);
  const ModelData d = ToModelData(m);
  EXPECT_EQ(d.kind, ModelKind::kOls);
  EXPECT_EQ(d.configuration, Configuration::kNid);
  EXPECT_EQ(d.num_inputs, 2);
  EXPECT_EQ(d.num_outputs, 1);
  EXPECT_EQ(d.window(), 2);
  EXPECT_EQ(d.input_scaling.kind, ScalingKind::kZScore);
  EXPECT_EQ(d.input_scaling.offset, (std::vector<double>{1.0, -1.0}));
  EXPECT_EQ(d.input_scaling.scale, (std::vector<double>{2.0, 4.0}));
  EXPECT_EQ(d.output_scaling.kind, ScalingKind::kNone);
  EXPECT_TRUE(d.output_scaling.offset.empty());
  ASSERT_EQ(d.layers.size(), 1u);
  EXPECT_EQ(d.layers[0].type, LayerType::kLinear);
  EXPECT_EQ(d.layers[0].inputs, 4);
  EXPECT_EQ(d.layers[0].units, 1);
  EXPECT_EQ(d.layers[0].W.data, (std::vector<double>{1, 2, 3, 4}));
  EXPECT_EQ(d.layers[0].b.data, (std::vector<double>{0.5}));
  const nlohmann::json j = nlohmann::json::parse(ToJson(d));
  EXPECT_EQ(j.at("kind"), "ols");
  EXPECT_EQ(j.at("configuration"), "nid");
}

TEST(ToModelDataTest, EsidFindsEachOutputsRbdInput) {
  train::TrainedModel m = train::test_models::HandLinearModel();
  m.columns.configuration = train::ModelConfiguration::kEsid;
  m.columns.rbd = {"v"};
  const ModelData d = ToModelData(m);
  EXPECT_EQ(d.configuration, Configuration::kEsid);
  EXPECT_EQ(d.rbd_inputs, (std::vector<int>{1}));  // "v" is input 1
  m.columns.rbd = {"tau_rbd"};
  EXPECT_EQ(ErrorMessage([&] { ToModelData(m); }),
            "export: esid model has no input column 'tau_rbd' for its tau_RBD");
}

TEST(ToModelDataTest, FormatsHaveTheirSpellings) {
  for (ExportFormat f : {ExportFormat::kC, ExportFormat::kCpp, ExportFormat::kJson}) {
    ExportFormat back = ExportFormat::kJson;
    ASSERT_TRUE(StringToExportFormat(ExportFormatToString(f), &back));
    EXPECT_EQ(back, f);
  }
  ExportFormat unused = ExportFormat::kJson;
  EXPECT_FALSE(StringToExportFormat("onnx", &unused));
}

}  // namespace
}  // namespace dynid::runtime
