// A trainable matrix: value and gradient that live outside any tape.
#ifndef DYNID_AD_PARAMETER_H_
#define DYNID_AD_PARAMETER_H_

#include <utility>

#include "dynid/ad/matrix.h"

namespace dynid::ad {

// A trainable leaf: value and accumulated gradient persist outside any tape (they survive
// Tape::Reset). Backward() ADDS into grad(); call ZeroGrad() between steps.
template <typename Scalar>
class Parameter {
 public:
  Parameter() = default;
  explicit Parameter(MatrixX<Scalar> value)
      : value_(std::move(value)), grad_(MatrixX<Scalar>::Zero(value_.rows(), value_.cols())) {}
  Parameter(const Parameter&) = delete;
  Parameter& operator=(const Parameter&) = delete;
  // Movable (e.g. into a std::vector); Eigen moves keep the heap buffers, but Vars recorded
  // before a move still point at them: move only between training steps.
  Parameter(Parameter&&) noexcept = default;
  Parameter& operator=(Parameter&&) noexcept = default;

  const MatrixX<Scalar>& value() const { return value_; }
  // Change the entries, not the shape (an optimizer step).
  MatrixX<Scalar>& mutable_value() { return value_; }
  const MatrixX<Scalar>& grad() const { return grad_; }
  MatrixX<Scalar>& mutable_grad() { return grad_; }
  void ZeroGrad() { grad_.setZero(); }
  // Replaces value and shape; gradient becomes zeros of the new shape.
  void Reset(MatrixX<Scalar> value) {
    value_ = std::move(value);
    grad_.setZero(value_.rows(), value_.cols());
  }
  Eigen::Index rows() const { return value_.rows(); }
  Eigen::Index cols() const { return value_.cols(); }

 private:
  MatrixX<Scalar> value_;
  MatrixX<Scalar> grad_;
};

}  // namespace dynid::ad

#endif  // DYNID_AD_PARAMETER_H_
