// Fully connected layer y = f(W x + b) over a batch of columns (x: in × B, y: out × B).
// The layer keeps pointers to its parameters in a ParameterStore and no per-call state.
#ifndef DYNID_NN_DENSE_H_
#define DYNID_NN_DENSE_H_

#include <string>

#include "dynid/nn/activation.h"
#include "dynid/nn/init.h"
#include "dynid/nn/parameters.h"

namespace dynid::nn {

template <typename Scalar>
class Dense {
 public:
  Dense() = default;
  // Adds "<name>/W" (out × in, Glorot uniform) and "<name>/b" (out × 1, zeros) to `store`.
  Dense(ParameterStore<Scalar>& store, const std::string& name, int in, int out,
        Activation activation, Scalar leaky_slope, Rng& rng);

  ad::Var<Scalar> Forward(ad::Tape<Scalar>& tape, const ad::Var<Scalar>& x) const;

  int in() const { return in_; }
  int out() const { return out_; }
  Activation activation() const { return activation_; }
  Scalar leaky_slope() const { return leaky_slope_; }
  ad::Parameter<Scalar>& W() const { return *W_; }
  ad::Parameter<Scalar>& b() const { return *b_; }

 private:
  ad::Parameter<Scalar>* W_ = nullptr;
  ad::Parameter<Scalar>* b_ = nullptr;
  int in_ = 0;
  int out_ = 0;
  Activation activation_ = Activation::kLinear;
  Scalar leaky_slope_ = static_cast<Scalar>(0.01);
};

}  // namespace dynid::nn

#endif  // DYNID_NN_DENSE_H_
