#include "dynid/ad/activation.h"

#include "dynid/core/enum_names.h"

namespace dynid::ad {

const char* ActivationToString(Activation activation) {
  switch (activation) {
    case Activation::kLinear:
      return "linear";
    case Activation::kTanh:
      return "tanh";
    case Activation::kSigmoid:
      return "sigmoid";
    case Activation::kRelu:
      return "relu";
    case Activation::kLeakyRelu:
      return "leaky_relu";
  }
  return "unknown";
}

bool StringToActivation(const std::string& name, Activation* activation) {
  return FromName(name, kAllActivations, ActivationToString, activation);
}

}  // namespace dynid::ad
