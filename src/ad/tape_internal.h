// The op-implementation side of the tape (tape.h): the nodes ops record, the operands their
// backward functions read, and OpTape, the view of a Tape through which forward ops record
// nodes and backward functions reach their inputs' values and gradients. Used by src/ad/*.cpp
// and by tests that define their own ops; not part of the public API.
#ifndef DYNID_AD_TAPE_INTERNAL_H_
#define DYNID_AD_TAPE_INTERNAL_H_

#include <cstddef>
#include <initializer_list>

#include "dynid/ad/tape.h"

namespace dynid::ad::internal {

// One input of a node as seen by its backward function.
template <typename Scalar>
struct Operand {
  const Scalar* value = nullptr;
  int rows = 0;
  int cols = 0;
  int node = -1;  // -1: constant, no gradient wanted
  ConstMatrixMap<Scalar> map() const { return ConstMatrixMap<Scalar>(value, rows, cols); }
};

// Adds the node's contribution to its inputs' gradients (grad of the node itself is final
// when called). Must only ADD into input gradients.
template <typename Scalar>
using BackwardFn = void (*)(OpTape<Scalar>& tape, const Node<Scalar>& node);

template <typename Scalar>
struct Node {
  const char* name = "";
  BackwardFn<Scalar> backward = nullptr;  // nullptr for leaves
  Scalar* value = nullptr;
  Scalar* grad = nullptr;  // allocated by Backward() unless external (parameters)
  int rows = 0;
  int cols = 0;
  int first_input = 0;  // into the tape's operand list
  int num_inputs = 0;
  bool external_grad = false;  // grad points into a Parameter: never zeroed by the tape
  // Op-specific state, all trivially destructible (the tape never runs destructors).
  Scalar* saved = nullptr;  // arena storage the op kept for its backward
  Scalar alpha = 0;
  int iarg[4] = {0, 0, 0, 0};
  const void* context = nullptr;
};

// What an op implementation may do with a tape beyond the public API. Cheap to copy (one
// pointer); valid as long as the tape.
template <typename Scalar>
class OpTape {
 public:
  explicit OpTape(Tape<Scalar>& tape) : tape_(&tape) {}

  // Uninitialised arena storage for a value of the given shape (not a node).
  Var<Scalar> NewValue(int rows, int cols) { return tape_->NewValue(rows, cols); }
  Scalar* AllocateSaved(std::size_t n) { return tape_->values_.Allocate(n); }
  // Scratch for backward functions (recycled by the next Backward() or Reset()).
  Scalar* AllocateGradScratch(std::size_t n) { return tape_->grads_.Allocate(n); }
  // True when an op with these inputs must record a node (grad mode on and some input
  // tracked).
  bool ShouldRecord(std::initializer_list<Var<Scalar>> inputs) const;
  bool ShouldRecord(const Var<Scalar>* inputs, int n) const;
  // Makes `output` a node computed from `inputs`; returns it for the op to fill saved
  // state (the pointer is valid until the next Record()). Call only if ShouldRecord().
  Node<Scalar>* Record(const char* name, BackwardFn<Scalar> backward, Var<Scalar>* output,
                       std::initializer_list<Var<Scalar>> inputs);
  Node<Scalar>* Record(const char* name, BackwardFn<Scalar> backward, Var<Scalar>* output,
                       const Var<Scalar>* inputs, int n);
  const Operand<Scalar>& operand(const Node<Scalar>& node, int i) const {
    return tape_
        ->operands_[static_cast<std::size_t>(node.first_input) + static_cast<std::size_t>(i)];
  }
  // Gradient buffer of input i of `node`, or nullptr when that input wants no gradient.
  Scalar* input_grad(const Node<Scalar>& node, int i) const {
    const int n = operand(node, i).node;
    return n < 0 ? nullptr : tape_->nodes_[static_cast<std::size_t>(n)].grad;
  }

 private:
  Tape<Scalar>* tape_;
};

}  // namespace dynid::ad::internal

#endif  // DYNID_AD_TAPE_INTERNAL_H_
