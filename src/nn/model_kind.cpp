// The spellings of nn::ModelKind (model files, [model] kind): apart from the networks so that
// readers of configurations and model files (and the fuzz targets) need not link them.
#include <fmt/format.h>

#include <string_view>

#include "dynid/core/enum_names.h"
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
  ModelKind kind = ModelKind::kBrnn;
  if (FromName(s, kAllModelKinds, ModelKindToString, &kind)) return kind;
  throw Error(fmt::format("unknown model kind '{}', expected one of: {}", s,
                          JoinedNamesOf(kAllModelKinds, ModelKindToString, ", ")));
}

}  // namespace dynid::nn
