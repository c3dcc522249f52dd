// The spellings of nn::ModelKind (model files, [model] kind): apart from the networks so that
// readers of configurations and model files (and the fuzz targets) need not link them.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <iterator>
#include <string_view>
#include <vector>

#include "dynid/core/error.h"
#include "dynid/nn/model.h"

namespace dynid::nn {
const char* ModelKindToString(ModelKind kind) {
  switch (kind) {
    case ModelKind::kBrnn:
      return "brnn";
    case ModelKind::kGru:
      return "gru";
    case ModelKind::kBrnnLstm:
      return "brnn_lstm";
    case ModelKind::kLstm:
      return "lstm";
    case ModelKind::kMlp:
      return "mlp";
    case ModelKind::kRelu:
      return "relu";
    case ModelKind::kOls:
      return "ols";
    case ModelKind::kPoly:
      return "poly";
  }
  return "unknown";
}

ModelKind StringToModelKind(std::string_view s) {
  const ModelKind* found = std::ranges::find_if(
      kAllModelKinds, [&](ModelKind kind) { return s == ModelKindToString(kind); });
  if (found != std::end(kAllModelKinds)) return *found;
  std::vector<std::string_view> names;
  names.reserve(std::size(kAllModelKinds));
  for (ModelKind kind : kAllModelKinds) names.emplace_back(ModelKindToString(kind));
  throw Error(
      fmt::format("unknown model kind '{}', expected one of: {}", s, fmt::join(names, ", ")));
}

}  // namespace dynid::nn
