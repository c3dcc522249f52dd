// The trainable parameters of a model: named ad::Parameter matrices with stable addresses,
// flattening to one vector (Levenberg–Marquardt, checkpoints) in a fixed documented order:
// parameters in the order they were added, each matrix column-major.
#ifndef DYNID_NN_PARAMETERS_H_
#define DYNID_NN_PARAMETERS_H_

#include <deque>
#include <string>
#include <vector>

#include "dynid/ad/tape.h"

namespace dynid::nn {

template <typename Scalar>
using VectorX = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;

template <typename Scalar>
class ParameterStore {
 public:
  ParameterStore() = default;
  ParameterStore(const ParameterStore&) = delete;
  ParameterStore& operator=(const ParameterStore&) = delete;

  // Adds a parameter; throws dynid::Error if the name exists. The reference stays valid for
  // the store's lifetime.
  ad::Parameter<Scalar>& Add(const std::string& name, ad::MatrixX<Scalar> value);
  // Throws dynid::Error naming the parameter if absent.
  ad::Parameter<Scalar>& Get(const std::string& name);
  const ad::Parameter<Scalar>& Get(const std::string& name) const;

  int size() const { return static_cast<int>(params_.size()); }
  const std::string& name(int i) const { return names_[static_cast<size_t>(i)]; }
  ad::Parameter<Scalar>& at(int i) { return params_[static_cast<size_t>(i)]; }
  const ad::Parameter<Scalar>& at(int i) const { return params_[static_cast<size_t>(i)]; }
  // Total number of scalars.
  Eigen::Index NumScalars() const;

  void ZeroGrad();
  // All values (or gradients) in one vector, in the store's order.
  void GetValues(VectorX<Scalar>* values) const;
  void SetValues(const VectorX<Scalar>& values);  // throws on a size mismatch
  void GetGradients(VectorX<Scalar>* gradients) const;

 private:
  std::deque<ad::Parameter<Scalar>> params_;  // deque: addresses never move
  std::vector<std::string> names_;
};

}  // namespace dynid::nn

#endif  // DYNID_NN_PARAMETERS_H_
