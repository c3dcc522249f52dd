// Element-wise activation functions of dense layers, by the names configuration files use.
// One enum for the whole library: the tape's dense layers (nn/dense.h) and the per-sample
// Jacobian (ad/jacobian.h) both take it.
#ifndef DYNID_AD_ACTIVATION_H_
#define DYNID_AD_ACTIVATION_H_

#include <string>

namespace dynid::ad {

// kLeakyRelu: f(x) = x for x > 0, slope·x otherwise (the slope is a layer setting).
enum class Activation { kLinear, kTanh, kSigmoid, kRelu, kLeakyRelu };
// Every activation, in the order configuration errors list them.
inline constexpr Activation kAllActivations[] = {Activation::kTanh, Activation::kSigmoid,
                                                 Activation::kRelu, Activation::kLeakyRelu,
                                                 Activation::kLinear};

// "linear", "tanh", "sigmoid", "relu", "leaky_relu".
const char* ActivationToString(Activation activation);
// The inverse of ActivationToString; false for any other name.
bool StringToActivation(const std::string& name, Activation* activation);

}  // namespace dynid::ad

#endif  // DYNID_AD_ACTIVATION_H_
