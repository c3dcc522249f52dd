#include "dynid/nn/model.h"

#include <fmt/format.h>

#include <algorithm>

#include "dynid/core/error.h"
#include "dynid/nn/mlp.h"
#include "dynid/nn/recurrent_models.h"

namespace dynid::nn {

bool ModelConfig::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error != nullptr) *error = m;
    return false;
  };
  if (num_inputs < 1 || num_outputs < 1) return fail("needs at least one input and one output");
  if (past < 0 || future < 0) return fail("past and future must be >= 0");
  if (std::any_of(units.begin(), units.end(), [](int u) { return u < 1; }) ||
      std::any_of(hidden.begin(), hidden.end(), [](int u) { return u < 1; })) {
    return fail("layer sizes must be positive");
  }
  if (!(dropout >= 0.0 && dropout < 1.0)) return fail("dropout must be in [0, 1)");
  if (threads < 1) return fail("threads must be >= 1");
  if (series && kind != "lstm") return fail("sequence-to-sequence (series) is for kind lstm only");
  if (series && (past != 0 || future != 0)) {
    return fail("a sequence-to-sequence (series) model reads whole series: past and future are 0");
  }
  return true;
}

template <typename Scalar>
std::unique_ptr<Model<Scalar>> CreateModel(const ModelConfig& config) {
  if (config.kind == "mlp" || config.kind == "relu") return std::make_unique<Mlp<Scalar>>(config);
  if (config.kind == "brnn" || config.kind == "brnn_lstm") {
    return std::make_unique<Brnn<Scalar>>(config);
  }
  if (config.kind == "gru") return std::make_unique<UniGru<Scalar>>(config);
  if (config.kind == "lstm") return std::make_unique<LstmStack<Scalar>>(config);
  throw Error(fmt::format("model kind '{}' is not available", config.kind));
}

template std::unique_ptr<Model<float>> CreateModel<float>(const ModelConfig&);
template std::unique_ptr<Model<double>> CreateModel<double>(const ModelConfig&);

}  // namespace dynid::nn
