#include "dynid/nn/mlp.h"

#include <fmt/format.h>

#include "dynid/ad/ops.h"
#include "dynid/core/error.h"

namespace dynid::nn {

template <typename Scalar>
Mlp<Scalar>::Mlp(const ModelConfig& config) : Model<Scalar>(config) {
  std::string error;
  if (!config.IsValid(&error)) throw Error("mlp: " + error);
  Rng rng(config.seed);
  int in = config.steps() * config.num_inputs;
  const auto slope = static_cast<Scalar>(config.leaky_slope);
  for (size_t i = 0; i < config.hidden.size(); ++i) {
    layers_.emplace_back(this->parameters_, fmt::format("dense{}", i), in, config.hidden[i],
                         config.activation, slope, rng);
    in = config.hidden[i];
  }
  layers_.emplace_back(this->parameters_, "output", in, config.num_outputs, Activation::kLinear,
                       slope, rng);
}

template <typename Scalar>
ad::Var<Scalar> Mlp<Scalar>::Forward(ad::Tape<Scalar>& tape, const ad::Var<Scalar>& x, int batch,
                                     const ForwardContext& context) const {
  const int expected = this->config_.steps() * this->config_.num_inputs;
  if (x.rows() != expected || x.cols() != batch) {
    throw Error(
        fmt::format("mlp: input is {}x{}, expected {}x{}", x.rows(), x.cols(), expected, batch));
  }
  ad::Var<Scalar> h = x;
  const auto rate = static_cast<Scalar>(this->config_.dropout);
  for (size_t i = 0; i < layers_.size(); ++i) {
    h = layers_[i].Forward(tape, h);
    if (i + 1 < layers_.size() && rate > 0 && context.training) {
      h = ad::Dropout(h, rate, context.dropout_seed + i, true);
    }
  }
  return h;
}

template class Mlp<float>;
template class Mlp<double>;

}  // namespace dynid::nn
