// nn::ModelKind's spellings (src/nn/model_kind.cpp).
#include <gtest/gtest.h>

#include <utility>

#include "dynid/core/error.h"
#include "dynid/nn/model.h"

namespace dynid::nn {
namespace {

// The spellings of the configuration and model files (docs/training.md, model.h5 "kind").
TEST(ModelKindTest, SpellingsRoundTripAndUnknownNamesTheChoices) {
  const std::pair<ModelKind, const char*> spellings[] = {
      {ModelKind::kBrnn, "brnn"}, {ModelKind::kGru, "gru"},  {ModelKind::kBrnnLstm, "brnn_lstm"},
      {ModelKind::kLstm, "lstm"}, {ModelKind::kMlp, "mlp"},  {ModelKind::kRelu, "relu"},
      {ModelKind::kOls, "ols"},   {ModelKind::kPoly, "poly"}};
  for (const auto& [kind, name] : spellings) {
    EXPECT_STREQ(ModelKindToString(kind), name);
    EXPECT_EQ(StringToModelKind(name), kind) << name;
  }
  try {
    StringToModelKind("transformer");
    FAIL() << "expected dynid::Error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "unknown model kind 'transformer', expected one of: brnn, gru, brnn_lstm, lstm, "
                 "mlp, relu, ols, poly");
  }
}

}  // namespace
}  // namespace dynid::nn
