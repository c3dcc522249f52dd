// A handle to one matrix value recorded on a tape.
#ifndef DYNID_AD_VAR_H_
#define DYNID_AD_VAR_H_

#include "dynid/ad/matrix.h"

namespace dynid::ad {

template <typename Scalar>
class Tape;

// A handle to a matrix value on a tape: its storage, shape and (when it takes part in
// differentiation) its node. Cheap to copy; valid until the tape's next Reset().
template <typename Scalar>
class Var {
 public:
  Var() = default;
  Var(Tape<Scalar>* tape, Scalar* data, int rows, int cols, int node)
      : tape_(tape), data_(data), rows_(rows), cols_(cols), node_(node) {}

  int rows() const { return rows_; }
  int cols() const { return cols_; }
  int size() const { return rows_ * cols_; }
  // The node index on the tape, or -1 when no gradient flows to this value.
  int node() const { return node_; }
  bool requires_grad() const { return node_ >= 0; }
  Tape<Scalar>* tape() const { return tape_; }
  const Scalar* data() const { return data_; }
  ConstMatrixMap<Scalar> value() const { return ConstMatrixMap<Scalar>(data_, rows_, cols_); }
  // Write access for ops filling their freshly allocated output. Not for users.
  MatrixMap<Scalar> mutable_value() const { return MatrixMap<Scalar>(data_, rows_, cols_); }
  bool valid() const { return tape_ != nullptr; }

 private:
  Tape<Scalar>* tape_ = nullptr;
  Scalar* data_ = nullptr;
  int rows_ = 0;
  int cols_ = 0;
  int node_ = -1;
};

}  // namespace dynid::ad

#endif  // DYNID_AD_VAR_H_
