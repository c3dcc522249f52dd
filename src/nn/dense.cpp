#include "dynid/nn/dense.h"

#include "dynid/ad/ops.h"

namespace dynid::nn {

template <typename Scalar>
Dense<Scalar>::Dense(ParameterStore<Scalar>& store, const std::string& name, int in, int out,
                     Activation activation, Scalar leaky_slope, Rng& rng)
    : W_(&store.Add(name + "/W", GlorotUniform<Scalar>(out, in, rng))),
      b_(&store.Add(name + "/b", ad::MatrixX<Scalar>::Zero(out, 1))),
      in_(in),
      out_(out),
      activation_(activation),
      leaky_slope_(leaky_slope) {}

template <typename Scalar>
ad::Var<Scalar> Dense<Scalar>::Forward(ad::Tape<Scalar>& tape, const ad::Var<Scalar>& x) const {
  ad::Var<Scalar> z = ad::Add(ad::MatMul(tape.Param(*W_), x), tape.Param(*b_));
  return Activate(z, activation_, leaky_slope_);
}

template class Dense<float>;
template class Dense<double>;

}  // namespace dynid::nn
