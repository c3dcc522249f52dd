// Activation functions of dense layers, by name (as the configuration files spell them).
#ifndef DYNID_NN_ACTIVATION_H_
#define DYNID_NN_ACTIVATION_H_

#include <string>

#include "dynid/ad/activation.h"
#include "dynid/ad/tape.h"

namespace dynid::nn {

using ad::Activation;
using ad::ActivationToString;
using ad::kAllActivations;

// "linear", "tanh", "sigmoid", "relu", "leaky_relu"; throws dynid::Error otherwise.
Activation ActivationFromString(const std::string& name);

// f(x) recorded on x's tape; `slope` is the negative-side slope of kLeakyRelu.
template <typename Scalar>
ad::Var<Scalar> Activate(const ad::Var<Scalar>& x, Activation a, Scalar slope);

}  // namespace dynid::nn

#endif  // DYNID_NN_ACTIVATION_H_
