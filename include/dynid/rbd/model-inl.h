// Template definitions of ModelTpl (included by model.h only).
#ifndef DYNID_RBD_MODEL_INL_H_
#define DYNID_RBD_MODEL_INL_H_

#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "dynid/core/error.h"

namespace dynid::rbd {

template <typename Scalar>
ModelTpl<Scalar>::ModelTpl(std::vector<BodyTpl<Scalar>> bodies, Vector3 gravity,
                           const PoseTpl<Scalar>& tip_placement, std::string base_link,
                           std::string tip_link, std::string source)
    : bodies_(std::move(bodies)),
      gravity_(std::move(gravity)),
      tip_placement_(tip_placement),
      base_link_(std::move(base_link)),
      tip_link_(std::move(tip_link)),
      source_(std::move(source)) {
  using std::abs;
  if (bodies_.empty()) {
    throw Error{source_ + ": the chain from '" + base_link_ + "' to '" + tip_link_ +
                "' has no moving joint"};  // braces: Error(dependent) reads as a C-style cast
  }
  for (const auto& b : bodies_) {
    const Scalar norm2 = b.axis.squaredNorm();
    if (!(abs(norm2 - static_cast<Scalar>(1)) < static_cast<Scalar>(1e-9))) {
      throw Error(source_ + ": joint '" + b.joint_name +
                  "' has an axis that is not of unit length");
    }
  }
}

template <typename Scalar>
std::vector<std::string> ModelTpl<Scalar>::JointNames() const {
  std::vector<std::string> names;
  names.reserve(bodies_.size());
  for (const auto& b : bodies_) names.push_back(b.joint_name);
  return names;
}

template <typename Scalar>
int ModelTpl<Scalar>::JointIndex(const std::string& name) const {
  for (size_t i = 0; i < bodies_.size(); ++i) {
    if (bodies_[i].joint_name == name) return static_cast<int>(i);
  }
  return -1;
}

template <typename Scalar>
Scalar ModelTpl<Scalar>::TotalMass() const {
  Scalar total(0);
  for (const auto& b : bodies_) total += b.inertia.m;
  return total;
}

template <typename Scalar>
Eigen::VectorXd ModelTpl<Scalar>::LowerLimits() const {
  Eigen::VectorXd out(nq());
  for (int i = 0; i < nq(); ++i) out[i] = body(i).limits.lower;
  return out;
}

template <typename Scalar>
Eigen::VectorXd ModelTpl<Scalar>::UpperLimits() const {
  Eigen::VectorXd out(nq());
  for (int i = 0; i < nq(); ++i) out[i] = body(i).limits.upper;
  return out;
}

template <typename Scalar>
typename ModelTpl<Scalar>::VectorX ModelTpl<Scalar>::InertialParameters() const {
  VectorX pi(10 * nq());
  for (int i = 0; i < nq(); ++i) pi.template segment<10>(10 * i) = body(i).inertia.ToParameters();
  return pi;
}

template <typename Scalar>
ModelTpl<Scalar> ModelTpl<Scalar>::WithInertialParameters(const VectorX& pi) const {
  if (pi.size() != 10 * nq()) {
    throw Error("inertial parameter vector has " + std::to_string(pi.size()) +
                " entries, the model needs " + std::to_string(10 * nq()) + " (10 per joint)");
  }
  ModelTpl out = *this;
  for (int i = 0; i < nq(); ++i) {
    out.bodies_[static_cast<size_t>(i)].inertia =
        SpatialInertiaTpl<Scalar>::FromParameters(pi.template segment<10>(10 * i));
  }
  return out;
}

template <typename Scalar>
ModelTpl<Scalar> ModelTpl<Scalar>::WithGravity(const Vector3& gravity) const {
  ModelTpl out = *this;
  out.gravity_ = gravity;
  return out;
}

extern template class ModelTpl<double>;

}  // namespace dynid::rbd

#endif  // DYNID_RBD_MODEL_INL_H_
