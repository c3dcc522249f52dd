// CreateModel builds the kind asked for, with the parameter names and counts the layer sizes
// give (counted by hand below), the same weights for the same seed, and
// ModelConfig::IsValid rejects each invalid setting with its message; a Workspace holds a
// worker thread exactly for the models that use one.
#include "dynid/nn/model.h"

#include <cmath>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "dynid/core/error.h"
#include "dynid/nn/mlp.h"
#include "dynid/nn/recurrent_models.h"
#include "test_config.h"

namespace dynid::nn {
namespace {

using testing_util::Config;

std::vector<std::string> Names(const ParameterStore<float>& p) {
  std::vector<std::string> names;
  for (int i = 0; i < p.size(); ++i) names.push_back(p.name(i));
  return names;
}

// A GRU cell of n units on m inputs: W 3n x m, U 3n x n, b 3n; an LSTM cell: 4n instead of 3n.
int Cell(int gates, int n, int m) { return gates * n * (m + n + 1); }
// A dense layer m -> k: W k x m, b k.
int DenseLayer(int m, int k) { return k * (m + 1); }

TEST(CreateModelTest, BrnnHasTwoGruDirectionsAndAnOutputLayer) {
  std::unique_ptr<Model<float>> m = CreateModel<float>(Config("brnn"));
  EXPECT_NE(dynamic_cast<Brnn<float>*>(m.get()), nullptr);
  EXPECT_EQ(m->layout(), InputLayout::kSequence);
  EXPECT_THAT(Names(m->parameters()),
              testing::ElementsAre("gru_fwd/W", "gru_fwd/U", "gru_fwd/b", "gru_bwd/W", "gru_bwd/U",
                                   "gru_bwd/b", "output/W", "output/b"));
  // 2 x 3*4*(3+4+1) + 2*(8+1) = 192 + 18.
  EXPECT_EQ(m->parameters().NumScalars(), 2 * Cell(3, 4, 3) + DenseLayer(8, 2));
  EXPECT_EQ(m->parameters().NumScalars(), 210);
  EXPECT_EQ(m->Stability().size(), 2u);
}

TEST(CreateModelTest, BrnnLstmHasLstmDirections) {
  std::unique_ptr<Model<float>> m = CreateModel<float>(Config("brnn_lstm"));
  EXPECT_NE(dynamic_cast<Brnn<float>*>(m.get()), nullptr);
  EXPECT_EQ(m->parameters().Get("lstm_fwd/U").value().rows(), 16);
  EXPECT_EQ(m->parameters().NumScalars(), 2 * Cell(4, 4, 3) + DenseLayer(8, 2));
  EXPECT_EQ(m->parameters().NumScalars(), 274);
  EXPECT_TRUE(m->Stability().empty());  // no GRU
}

TEST(CreateModelTest, GruStacksLayers) {
  ModelConfig c = Config("gru");
  c.units = {4, 6};
  std::unique_ptr<Model<float>> m = CreateModel<float>(c);
  EXPECT_NE(dynamic_cast<UniGru<float>*>(m.get()), nullptr);
  EXPECT_EQ(m->parameters().NumScalars(), Cell(3, 4, 3) + Cell(3, 6, 4) + DenseLayer(6, 2));
  EXPECT_EQ(m->parameters().NumScalars(), 96 + 198 + 14);
  EXPECT_EQ(m->Stability().size(), 2u);
}

TEST(CreateModelTest, LstmStacksLayersAndDenseHead) {
  std::unique_ptr<Model<float>> m = CreateModel<float>(Config("lstm"));  // lstm 4, 3; dense 5
  EXPECT_NE(dynamic_cast<LstmStack<float>*>(m.get()), nullptr);
  EXPECT_THAT(Names(m->parameters()),
              testing::ElementsAre("lstm0/W", "lstm0/U", "lstm0/b", "lstm1/W", "lstm1/U", "lstm1/b",
                                   "dense0/W", "dense0/b", "output/W", "output/b"));
  EXPECT_EQ(m->parameters().NumScalars(),
            Cell(4, 4, 3) + Cell(4, 3, 4) + DenseLayer(3, 5) + DenseLayer(5, 2));
  EXPECT_EQ(m->parameters().NumScalars(), 128 + 96 + 20 + 12);
}

TEST(CreateModelTest, MlpAndReluReadTheFlattenedWindow) {
  for (const char* kind : {"mlp", "relu"}) {
    ModelConfig c = Config(kind);
    c.hidden = {7};
    std::unique_ptr<Model<float>> m = CreateModel<float>(c);
    EXPECT_NE(dynamic_cast<Mlp<float>*>(m.get()), nullptr) << kind;
    EXPECT_EQ(m->layout(), InputLayout::kFlat) << kind;
    // (past + 1 + future) * inputs = 5 * 3 = 15 -> 7 -> 2.
    EXPECT_EQ(m->parameters().NumScalars(), DenseLayer(15, 7) + DenseLayer(7, 2)) << kind;
    EXPECT_EQ(m->parameters().NumScalars(), 112 + 16) << kind;
    EXPECT_TRUE(m->Stability().empty());
  }
}

TEST(CreateModelTest, SameSeedSameWeightsOtherSeedOthers) {
  ModelConfig c = Config("brnn");
  VectorX<float> a, b, other;
  CreateModel<float>(c)->parameters().GetValues(&a);
  CreateModel<float>(c)->parameters().GetValues(&b);
  c.seed = 22;
  CreateModel<float>(c)->parameters().GetValues(&other);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, other);
}

TEST(CreateModelTest, UnknownKindAndInvalidConfigThrow) {
  try {
    CreateModel<float>(Config("ols"));  // a linear model, not a network
    FAIL() << "expected dynid::Error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "model kind 'ols' is not available");
  }
  ModelConfig c = Config("brnn");
  c.num_outputs = 0;
  EXPECT_THROW(CreateModel<double>(c), Error);
}

TEST(WorkspaceTest, HoldsAWorkerOnlyForAParallelGruBrnn) {
  EXPECT_EQ(Workspace().worker(), nullptr);
  for (const char* kind : {"brnn", "brnn_lstm", "gru", "lstm", "mlp"}) {
    for (int threads : {1, 2}) {
      ModelConfig c = Config(kind);
      c.threads = threads;
      std::unique_ptr<Model<float>> m = CreateModel<float>(c);
      const bool parallel = std::string(kind) == "brnn" && threads == 2;
      EXPECT_EQ(m->UsesWorker(), parallel) << kind << " " << threads;
      Workspace w(*m);
      EXPECT_EQ(w.worker() != nullptr, parallel) << kind << " " << threads;
      ad::ParallelWorker* first = w.worker();
      w.Prepare(*m);  // already prepared: keeps its worker
      EXPECT_EQ(w.worker(), first);
    }
  }
}

TEST(ModelConfigTest, IsValidNamesTheProblem) {
  auto error_of = [](const ModelConfig& c) {
    std::string error;
    EXPECT_FALSE(c.IsValid(&error));
    return error;
  };
  std::string error;
  EXPECT_TRUE(Config("brnn").IsValid(&error));
  EXPECT_TRUE(Config("brnn").IsValid(nullptr));
  EXPECT_EQ(Config("brnn").steps(), 5);

  ModelConfig c = Config("brnn");
  c.num_inputs = 0;
  EXPECT_EQ(error_of(c), "needs at least one input and one output");
  c = Config("brnn");
  c.future = -1;
  EXPECT_EQ(error_of(c), "past and future must be >= 0");
  c = Config("brnn");
  c.units = {4, 0};
  EXPECT_EQ(error_of(c), "layer sizes must be positive");
  c = Config("mlp");
  c.hidden = {-3};
  EXPECT_EQ(error_of(c), "layer sizes must be positive");
  c = Config("lstm");
  c.dropout = 1.0;
  EXPECT_EQ(error_of(c), "dropout must be in [0, 1)");
  c.dropout = NAN;
  EXPECT_EQ(error_of(c), "dropout must be in [0, 1)");
  c = Config("brnn");
  c.threads = 0;
  EXPECT_EQ(error_of(c), "threads must be >= 1");
  c = Config("gru");
  c.series = true;
  EXPECT_EQ(error_of(c), "sequence-to-sequence (series) is for kind lstm only");
  c = Config("lstm");
  c.series = true;
  EXPECT_EQ(error_of(c),
            "a sequence-to-sequence (series) model reads whole series: past and future are 0");
  c.past = c.future = 0;
  EXPECT_TRUE(c.IsValid(&error));
}

}  // namespace
}  // namespace dynid::nn
