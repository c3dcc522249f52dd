// Multi-layer perceptron on the flattened window: hidden dense layers with one activation,
// then a linear output layer. The Baxter study's baseline is 64-128-64 tanh; the hexapod
// study's "ReLU regressor" is one hidden layer of 100 leaky-ReLU units.
#ifndef DYNID_NN_MLP_H_
#define DYNID_NN_MLP_H_

#include <vector>

#include "dynid/ad/jacobian.h"
#include "dynid/nn/dense.h"
#include "dynid/nn/model.h"

namespace dynid::nn {

template <typename Scalar>
class Mlp : public Model<Scalar> {
 public:
  // Parameters: "dense0/W", "dense0/b", …, "output/W", "output/b".
  explicit Mlp(const ModelConfig& config);

  InputLayout layout() const override { return InputLayout::kFlat; }
  ad::Var<Scalar> Forward(ad::Tape<Scalar>& tape, const ad::Var<Scalar>& x, int batch,
                          const ForwardContext& context) const override;
  const std::vector<Dense<Scalar>>& layers() const { return layers_; }

 private:
  std::vector<Dense<Scalar>> layers_;  // hidden layers, then the output layer
};

// The network as a plain feed-forward description in double (for Levenberg–Marquardt through
// ad::PerSampleJacobian; parameters in the same order as the model's ParameterStore).
ad::FeedForwardSpec<double> ToFeedForwardSpec(const Mlp<float>& mlp);
// Writes the weights of `spec` (same shapes, rounded to float) into `mlp`'s parameters. Throws
// dynid::Error when the shapes differ.
void SetWeights(const ad::FeedForwardSpec<double>& spec, Mlp<float>* mlp);

}  // namespace dynid::nn

#endif  // DYNID_NN_MLP_H_
