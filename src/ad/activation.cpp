#include "dynid/ad/activation.h"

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
  for (Activation a : {Activation::kLinear, Activation::kTanh, Activation::kSigmoid,
                       Activation::kRelu, Activation::kLeakyRelu}) {
    if (name == ActivationToString(a)) {
      *activation = a;
      return true;
    }
  }
  return false;
}

}  // namespace dynid::ad
