#include "dynid/nn/activation.h"

#include "dynid/ad/ops.h"
#include "dynid/core/error.h"

namespace dynid::nn {

Activation ActivationFromString(const std::string& name) {
  if (name == "linear") return Activation::kLinear;
  if (name == "tanh") return Activation::kTanh;
  if (name == "sigmoid") return Activation::kSigmoid;
  if (name == "relu") return Activation::kRelu;
  if (name == "leaky_relu") return Activation::kLeakyRelu;
  throw Error("unknown activation '" + name +
              "' (expected linear, tanh, sigmoid, relu or leaky_relu)");
}

std::string ActivationToString(Activation a) {
  switch (a) {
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
  return "linear";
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
