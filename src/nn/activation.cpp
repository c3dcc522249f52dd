#include "dynid/nn/activation.h"

#include "dynid/ad/ops.h"
#include "dynid/core/error.h"

namespace dynid::nn {

Activation ActivationFromString(const std::string& name) {
  Activation a;
  if (ad::StringToActivation(name, &a)) return a;
  throw Error("unknown activation '" + name +
              "' (expected linear, tanh, sigmoid, relu or leaky_relu)");
}

template <typename Scalar>
ad::Var<Scalar> Activate(const ad::Var<Scalar>& x, Activation a, Scalar slope) {
  switch (a) {
    case Activation::kLinear:
      return x;
    case Activation::kTanh:
      return ad::Tanh(x);
    case Activation::kSigmoid:
      return ad::Sigmoid(x);
    case Activation::kRelu:
      return ad::Relu(x);
    case Activation::kLeakyRelu:
      return ad::LeakyRelu(x, slope);
  }
  return x;
}

template ad::Var<float> Activate<float>(const ad::Var<float>&, Activation, float);
template ad::Var<double> Activate<double>(const ad::Var<double>&, Activation, double);

}  // namespace dynid::nn
