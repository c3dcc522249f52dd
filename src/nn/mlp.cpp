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

ad::FeedForwardSpec<double> ToFeedForwardSpec(const Mlp<float>& mlp) {
  ad::FeedForwardSpec<double> spec;
  for (const Dense<float>& l : mlp.layers()) {
    ad::DenseLayerSpec<double> d;
    d.W = l.W().value().cast<double>();
    d.b = l.b().value().cast<double>();
    d.activation = l.activation();
    d.leaky_slope = static_cast<double>(l.leaky_slope());
    spec.layers.push_back(std::move(d));
  }
  return spec;
}

void SetWeights(const ad::FeedForwardSpec<double>& spec, Mlp<float>* mlp) {
  const std::vector<Dense<float>>& layers = mlp->layers();
  if (spec.layers.size() != layers.size()) {
    throw Error(
        fmt::format("mlp: {} layers given for a network of {}", spec.layers.size(), layers.size()));
  }
  for (size_t i = 0; i < layers.size(); ++i) {
    const ad::DenseLayerSpec<double>& d = spec.layers[i];
    if (d.W.rows() != layers[i].out() || d.W.cols() != layers[i].in() || d.b.size() != d.W.rows()) {
      throw Error(fmt::format("mlp: layer {} is {}x{}, given {}x{}", i, layers[i].out(),
                              layers[i].in(), d.W.rows(), d.W.cols()));
    }
    layers[i].W().mutable_value() = d.W.cast<float>();
    layers[i].b().mutable_value() = d.b.cast<float>();
  }
}

template class Mlp<float>;
template class Mlp<double>;

}  // namespace dynid::nn
