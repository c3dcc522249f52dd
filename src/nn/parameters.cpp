#include "dynid/nn/parameters.h"

#include <fmt/format.h>

#include <algorithm>

#include "dynid/core/error.h"

namespace dynid::nn {

template <typename Scalar>
ad::Parameter<Scalar>& ParameterStore<Scalar>::Add(const std::string& name,
                                                   ad::MatrixX<Scalar> value) {
  if (std::find(names_.begin(), names_.end(), name) != names_.end()) {
    throw Error(fmt::format("parameter '{}' defined twice", name));
  }
  names_.push_back(name);
  params_.emplace_back(std::move(value));
  return params_.back();
}

template <typename Scalar>
ad::Parameter<Scalar>& ParameterStore<Scalar>::Get(const std::string& name) {
  auto it = std::find(names_.begin(), names_.end(), name);
  if (it == names_.end()) throw Error(fmt::format("no parameter named '{}'", name));
  return params_[static_cast<size_t>(it - names_.begin())];
}

template <typename Scalar>
const ad::Parameter<Scalar>& ParameterStore<Scalar>::Get(const std::string& name) const {
  return const_cast<ParameterStore*>(this)->Get(name);
}

template <typename Scalar>
Eigen::Index ParameterStore<Scalar>::NumScalars() const {
  Eigen::Index n = 0;
  for (const auto& p : params_) n += p.value().size();
  return n;
}

template <typename Scalar>
void ParameterStore<Scalar>::ZeroGrad() {
  for (auto& p : params_) p.ZeroGrad();
}

template <typename Scalar>
void ParameterStore<Scalar>::GetValues(VectorX<Scalar>* values) const {
  values->resize(NumScalars());
  Eigen::Index k = 0;
  for (const auto& p : params_) {
    values->segment(k, p.value().size()) = p.value().reshaped();
    k += p.value().size();
  }
}

template <typename Scalar>
void ParameterStore<Scalar>::SetValues(const VectorX<Scalar>& values) {
  if (values.size() != NumScalars()) {
    throw Error(fmt::format("parameter vector has {} entries, the model has {}", values.size(),
                            NumScalars()));
  }
  Eigen::Index k = 0;
  for (auto& p : params_) {
    p.mutable_value().reshaped() = values.segment(k, p.value().size());
    k += p.value().size();
  }
}

template <typename Scalar>
void ParameterStore<Scalar>::GetGradients(VectorX<Scalar>* gradients) const {
  gradients->resize(NumScalars());
  Eigen::Index k = 0;
  for (const auto& p : params_) {
    gradients->segment(k, p.grad().size()) = p.grad().reshaped();
    k += p.grad().size();
  }
}

template class ParameterStore<float>;
template class ParameterStore<double>;

}  // namespace dynid::nn
