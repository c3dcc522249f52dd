#include "dynid/optim/adam.h"

#include <cmath>
#include <string>

#include <fmt/format.h>

#include "dynid/core/enum_names.h"

namespace dynid::optim {

const char* WeightDecayTypeToString(WeightDecayType type) {
  switch (type) {
    case WeightDecayType::kL2:
      return "loss";
    case WeightDecayType::kDecoupled:
      return "decoupled";
  }
  return "unknown";
}

bool StringToWeightDecayType(const std::string& value, WeightDecayType* type) {
  if (value == "l2") {
    *type = WeightDecayType::kL2;
    return true;
  }
  return FromName(value, kWeightDecayTypes, WeightDecayTypeToString, type);
}

bool AdamOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& message) {
    if (error != nullptr) *error = message;
    return false;
  };
  if (!std::isfinite(learning_rate) || learning_rate <= 0)
    return fail(fmt::format("learning_rate must be > 0, got {}", learning_rate));
  if (!(beta1 >= 0 && beta1 < 1))
    return fail(fmt::format("beta1 must be in [0, 1), got {}", beta1));
  if (!(beta2 >= 0 && beta2 < 1))
    return fail(fmt::format("beta2 must be in [0, 1), got {}", beta2));
  if (!std::isfinite(epsilon) || epsilon <= 0)
    return fail(fmt::format("epsilon must be > 0, got {}", epsilon));
  if (!std::isfinite(weight_decay) || weight_decay < 0)
    return fail(fmt::format("weight_decay must be >= 0, got {}", weight_decay));
  if (weight_decay_type == WeightDecayType::kDecoupled && learning_rate * weight_decay >= 1) {
    return fail(
        fmt::format("learning_rate * weight_decay must be < 1 for decoupled weight decay, got {}",
                    learning_rate * weight_decay));
  }
  return true;
}

template class Adam<float>;
template class Adam<double>;

}  // namespace dynid::optim
