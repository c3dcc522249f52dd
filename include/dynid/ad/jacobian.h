// Per-sample Jacobians of a feed-forward network (MLP) for Levenberg-Marquardt training:
// the Jacobian of every output of every sample with respect to every weight, by
// backpropagation of sensitivities (Hagan & Menhaj 1994, "Training feedforward networks
// with the Marquardt algorithm"; algorithms.md section 3) with all samples batched: for
// each network output h one backward sweep over all N samples at once, O(N * P * n_out)
// work in total, i.e. proportional to the size of J (not N full backward passes).
//
// Parameter order (P = sum over layers of n_m * n_{m-1} + n_m):
//   [vec(W1) (column-major), b1, vec(W2), b2, ..., vec(WM), bM]
// Row order: row q * n_out + h is output h of sample q.
// J holds d y / d w (the network output); for residuals e = t - y use -J, for e = y - t J.
#ifndef DYNID_AD_JACOBIAN_H_
#define DYNID_AD_JACOBIAN_H_

#include <string>
#include <vector>

#include "dynid/ad/activation.h"
#include "dynid/ad/tape.h"  // first: it includes Eigen with the GCC 12 workaround

namespace dynid::ad {

// One dense layer y = f(W x + b): W (n_out x n_in), b (n_out x 1).
template <typename Scalar>
struct DenseLayerSpec {
  MatrixX<Scalar> W;
  MatrixX<Scalar> b;
  Activation activation = Activation::kLinear;
  Scalar leaky_slope = static_cast<Scalar>(0.01);  // kLeakyRelu only
};

template <typename Scalar>
struct FeedForwardSpec {
  std::vector<DenseLayerSpec<Scalar>> layers;

  int num_inputs() const { return layers.empty() ? 0 : static_cast<int>(layers.front().W.cols()); }
  int num_outputs() const { return layers.empty() ? 0 : static_cast<int>(layers.back().W.rows()); }
  Eigen::Index num_parameters() const;
  // Non-empty, b columns of the right length, consecutive layers chained.
  bool IsValid(std::string* error) const;
};

// Parameters in the documented order (a vector of length num_parameters()).
template <typename Scalar>
Eigen::Matrix<Scalar, Eigen::Dynamic, 1> PackParameters(const FeedForwardSpec<Scalar>& spec);
// Writes `w` (length num_parameters(), same order) into the layers of `spec`.
template <typename Scalar>
void UnpackParameters(const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>& w,
                      FeedForwardSpec<Scalar>* spec);

// Network outputs for the inputs X (n_in x N): n_out x N.
template <typename Scalar>
MatrixX<Scalar> FeedForward(const FeedForwardSpec<Scalar>& spec, const MatrixX<Scalar>& X);

// outputs: n_out x N; jacobian: (N * n_out) x P, d y_{q,h} / d w_p. Throws dynid::Error
// for an invalid spec or when X does not have num_inputs() rows.
template <typename Scalar>
void PerSampleJacobian(const FeedForwardSpec<Scalar>& spec, const MatrixX<Scalar>& X,
                       MatrixX<Scalar>* outputs, MatrixX<Scalar>* jacobian);

}  // namespace dynid::ad

#endif  // DYNID_AD_JACOBIAN_H_
