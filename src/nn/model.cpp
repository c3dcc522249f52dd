#include "dynid/nn/model.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <iterator>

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
  if (series && kind != ModelKind::kLstm)
    return fail("sequence-to-sequence (series) is for kind lstm only");
  if (series && (past != 0 || future != 0)) {
    return fail("a sequence-to-sequence (series) model reads whole series: past and future are 0");
  }
  return true;
}

template <typename Scalar>
std::unique_ptr<Model<Scalar>> CreateModel(const ModelConfig& config) {
  switch (config.kind) {
    case ModelKind::kMlp:
    case ModelKind::kRelu:
      return std::make_unique<Mlp<Scalar>>(config);
    case ModelKind::kBrnn:
    case ModelKind::kBrnnLstm:
      return std::make_unique<Brnn<Scalar>>(config);
    case ModelKind::kGru:
      return std::make_unique<UniGru<Scalar>>(config);
    case ModelKind::kLstm:
      return std::make_unique<LstmStack<Scalar>>(config);
    case ModelKind::kOls:
    case ModelKind::kPoly:
      break;  // linear models are nn::LinearModel, not networks
  }
  throw Error(fmt::format("model kind '{}' is not available", ModelKindToString(config.kind)));
}

template std::unique_ptr<Model<float>> CreateModel<float>(const ModelConfig&);
template std::unique_ptr<Model<double>> CreateModel<double>(const ModelConfig&);

}  // namespace dynid::nn
