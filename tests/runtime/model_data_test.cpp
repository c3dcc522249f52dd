// The runtime's enums (runtime/model_data.h) and their names in the JSON format: each name
// parses to its value and is written back the same (json.h reads it once, export.cpp's ToJson
// writes it), and a name that is not one is refused with the allowed ones. The names are
// docs/export.md's; the enumerators are what the C++ export writes.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <string>
#include <utility>
#include <vector>

#include "common/error_message.h"
#include "dynid/runtime/export.h"
#include "dynid/runtime/json.h"
#include "dynid/runtime/model_data.h"

namespace dynid::runtime {
namespace {

using test_support::ErrorMessage;

template <class E>
void ExpectNames(const std::vector<std::pair<E, std::string>>& names, const std::string& all) {
  for (const auto& [value, name] : names) {
    EXPECT_EQ(NameOf(value), name);
    E back{};
    ASSERT_TRUE(FromName(name, &back)) << name;
    EXPECT_EQ(back, value) << name;
  }
  EXPECT_EQ(AllowedNames<E>(), all);
  E unchanged = names.back().first;
  EXPECT_FALSE(FromName("Brnn", &unchanged));  // names are case-sensitive
  EXPECT_FALSE(FromName("", &unchanged));
  EXPECT_EQ(unchanged, names.back().first);
}

TEST(RuntimeNamesTest, EachNameIsItsValue) {
  ExpectNames<ModelKind>({{ModelKind::kBrnn, "brnn"},
                          {ModelKind::kBrnnLstm, "brnn_lstm"},
                          {ModelKind::kGru, "gru"},
                          {ModelKind::kLstm, "lstm"},
                          {ModelKind::kMlp, "mlp"},
                          {ModelKind::kRelu, "relu"},
                          {ModelKind::kOls, "ols"},
                          {ModelKind::kPoly, "poly"}},
                         "brnn, brnn_lstm, gru, lstm, mlp, relu, ols, poly");
  ExpectNames<Configuration>(
      {{Configuration::kNid, "nid"}, {Configuration::kSid, "sid"}, {Configuration::kEsid, "esid"}},
      "nid, sid, esid");
  ExpectNames<LayerType>({{LayerType::kGru, "gru"},
                          {LayerType::kLstm, "lstm"},
                          {LayerType::kDense, "dense"},
                          {LayerType::kLinear, "linear"},
                          {LayerType::kPoly, "poly"}},
                         "gru, lstm, dense, linear, poly");
  ExpectNames<ScalingKind>({{ScalingKind::kNone, "none"},
                            {ScalingKind::kZScore, "zscore"},
                            {ScalingKind::kMinMax01, "minmax01"},
                            {ScalingKind::kMinMax11, "minmax11"}},
                           "none, zscore, minmax01, minmax11");
  ExpectNames<Activation>({{Activation::kLinear, "linear"},
                           {Activation::kTanh, "tanh"},
                           {Activation::kSigmoid, "sigmoid"},
                           {Activation::kRelu, "relu"},
                           {Activation::kLeakyRelu, "leaky_relu"}},
                          "linear, tanh, sigmoid, relu, leaky_relu");
}

TEST(RuntimeNamesTest, EnumeratorsAreTheCppSpellings) {
  EXPECT_STREQ(EnumeratorOf(ModelKind::kBrnnLstm), "kBrnnLstm");
  EXPECT_STREQ(EnumeratorOf(Configuration::kEsid), "kEsid");
  EXPECT_STREQ(EnumeratorOf(LayerType::kPoly), "kPoly");
  EXPECT_STREQ(EnumeratorOf(ScalingKind::kMinMax11), "kMinMax11");
  EXPECT_STREQ(EnumeratorOf(Activation::kLeakyRelu), "kLeakyRelu");
  // A value from outside the enum (a cast) has no name.
  EXPECT_STREQ(NameOf(static_cast<ModelKind>(99)), "?");
  EXPECT_STREQ(EnumeratorOf(static_cast<LayerType>(99)), "?");
}

// A 2-input, 1-output ols model on a one-sample window: y = 0.5 x0 - 2 x1 + 0.25.
nlohmann::json OlsJson() {
  return nlohmann::json::parse(R"({
    "format": "dynid-runtime-model", "format_version": 1, "kind": "ols",
    "configuration": "nid", "num_inputs": 2, "num_outputs": 1,
    "window": {"past": 0, "future": 0, "target_offset": 0},
    "columns": {"inputs": ["q", "qd"], "outputs": ["tau"]},
    "normalization": {"inputs": {"kind": "zscore", "offset": [1.0, -1.0], "scale": [2.0, 4.0]},
                      "outputs": {"kind": "none", "offset": [], "scale": []}},
    "rbd_inputs": [],
    "layers": [{"name": "linear", "type": "linear", "inputs": 2, "units": 1, "reverse": false,
                "activation": "linear", "leaky_slope": 0.01, "W": [[0.5, -2.0]], "b": [0.25]}]
  })");
}

ModelData Parse(const nlohmann::json& j) { return ParseModelJson(j.dump(), "m.json"); }

TEST(ModelJsonTest, NamesParseToTheirValuesAndAreWrittenBack) {
  nlohmann::json j = OlsJson();
  for (const char* kind : {"none", "zscore", "minmax01", "minmax11"}) {
    j["normalization"]["inputs"]["kind"] = kind;
    const ModelData d = Parse(j);
    ScalingKind expected{};
    ASSERT_TRUE(FromName(kind, &expected));
    EXPECT_EQ(d.input_scaling.kind, expected);
    // kind none reads no vectors (the runtime's identity), the others the file's.
    EXPECT_EQ(d.input_scaling.offset.size(), expected == ScalingKind::kNone ? 0u : 2u);
    EXPECT_EQ(nlohmann::json::parse(ToJson(d))["normalization"]["inputs"]["kind"], kind);
  }
  j = OlsJson();
  for (const char* configuration : {"nid", "sid"}) {
    j["configuration"] = configuration;
    EXPECT_EQ(nlohmann::json::parse(ToJson(Parse(j)))["configuration"], configuration);
  }
  for (const char* activation : {"linear", "tanh", "sigmoid", "relu", "leaky_relu"}) {
    j["layers"][0]["activation"] = activation;
    EXPECT_EQ(nlohmann::json::parse(ToJson(Parse(j)))["layers"][0]["activation"], activation);
  }
  j = OlsJson();
  const ModelData ols = Parse(j);
  EXPECT_EQ(ols.kind, ModelKind::kOls);
  EXPECT_EQ(ols.configuration, Configuration::kNid);
  EXPECT_EQ(ols.layers[0].type, LayerType::kLinear);
  EXPECT_EQ(ols.output_scaling.kind, ScalingKind::kNone);
  // poly: 2 inputs have 2 + 3 features.
  j["kind"] = "poly";
  j["layers"][0]["type"] = "poly";
  j["layers"][0]["W"] = {{0.5, -2.0, 0.0, 0.0, 1.0}};
  const ModelData poly = Parse(j);
  EXPECT_EQ(poly.kind, ModelKind::kPoly);
  EXPECT_EQ(poly.layers[0].type, LayerType::kPoly);
  const nlohmann::json back = nlohmann::json::parse(ToJson(poly));
  EXPECT_EQ(back["kind"], "poly");
  EXPECT_EQ(back["layers"][0]["type"], "poly");
}

TEST(ModelJsonTest, UnknownNamesListTheAllowedOnes) {
  const auto message = [](const char* key, const char* name) {
    nlohmann::json j = OlsJson();
    nlohmann::json::json_pointer p(key);
    j[p] = name;
    return ErrorMessage([&] { Parse(j); });
  };
  EXPECT_EQ(message("/kind", "cnn"),
            "m.json: kind: is 'cnn', expected one of: brnn, brnn_lstm, gru, lstm, mlp, relu, ols, "
            "poly");
  EXPECT_EQ(message("/configuration", "NID"),
            "m.json: configuration: is 'NID', expected one of: nid, sid, esid");
  EXPECT_EQ(message("/layers/0/type", "conv"),
            "m.json: layers[0].type: is 'conv', expected one of: gru, lstm, dense, linear, poly");
  EXPECT_EQ(message("/layers/0/activation", "softplus"),
            "m.json: layers[0].activation: is 'softplus', expected one of: linear, tanh, "
            "sigmoid, relu, leaky_relu");
  EXPECT_EQ(message("/normalization/outputs/kind", "robust"),
            "m.json: normalization.outputs.kind: is 'robust', expected one of: none, zscore, "
            "minmax01, minmax11");
  // A name that is not a string is a type error, as before.
  nlohmann::json j = OlsJson();
  j["kind"] = 3;
  EXPECT_EQ(ErrorMessage([&] { Parse(j); }), "m.json: kind: has the wrong type");
}

// A model built in C++ with a value cast from outside an enum (no JSON name) is refused by
// IsValid, which the runtime's constructors call.
TEST(ModelJsonTest, ValuesOutsideTheEnumsAreInvalid) {
  ModelData d = Parse(OlsJson());
  std::string error;
  ASSERT_TRUE(d.IsValid(&error)) << error;
  ModelData bad_kind = d;
  bad_kind.kind = static_cast<ModelKind>(99);
  EXPECT_FALSE(bad_kind.IsValid(&error));
  EXPECT_EQ(error, "unknown model kind 99");
  ModelData bad_type = d;
  bad_type.layers[0].type = static_cast<LayerType>(42);
  EXPECT_FALSE(bad_type.IsValid(&error));
  EXPECT_EQ(error, "linear: unknown layer type 42");
}

}  // namespace
}  // namespace dynid::runtime
