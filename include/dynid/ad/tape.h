// Reverse-mode automatic differentiation over dense Eigen matrices: the tape (graph),
// variables, parameters and the no-grad mode.
//
// A node holds a whole matrix value and its gradient (never one node per scalar). Ops are
// free functions (ops.h, recurrent.h) that compute their value at once and, when gradients
// are wanted, append one node to the tape with a pointer to their backward function. The
// tape is a Wengert list: inputs always precede their consumers. Backward() counts, for
// every node reachable from the output, how many reachable consumers it has, then runs each
// node's backward exactly once, when all of its incoming gradients have been summed (as
// LibTorch's engine does), iteratively, so chains of millions of nodes cannot overflow the
// stack; shared subexpressions cost linear time.
//
// Memory: values, saved tensors and gradients come from chunked arenas owned by the tape;
// Reset() forgets the graph but keeps every buffer, so recording the same-shaped graph again
// (one training step after another) allocates no heap memory.
//
// Layout convention used by every op: column-major Eigen matrices; in networks one column is
// one sample (states are n_h x B), which makes W * U products Eigen's fastest case.
//
// The pieces have their own headers (arena.h, grad_mode.h, parameter.h, var.h), all included
// here. What op implementations use to record nodes and reach their inputs in backward
// (internal::Node, Operand, OpTape) is in src/ad/tape_internal.h, not in the public API.
#ifndef DYNID_AD_TAPE_H_
#define DYNID_AD_TAPE_H_

#include <cstddef>
#include <vector>

#include "dynid/ad/arena.h"
#include "dynid/ad/grad_mode.h"
#include "dynid/ad/matrix.h"
#include "dynid/ad/parameter.h"
#include "dynid/ad/var.h"

namespace dynid::ad {

namespace internal {
// Defined in src/ad/tape_internal.h (op implementations only).
template <typename Scalar>
struct Node;
template <typename Scalar>
struct Operand;
template <typename Scalar>
class OpTape;
}  // namespace internal

// Counts of what a tape holds, for tests and diagnostics.
struct TapeStats {
  std::size_t num_nodes = 0;
  std::size_t num_operands = 0;
  std::size_t value_arena_bytes = 0;
  std::size_t grad_arena_bytes = 0;
};

template <typename Scalar>
class Tape {
 public:
  Tape();
  ~Tape();
  Tape(const Tape&) = delete;
  Tape& operator=(const Tape&) = delete;

  // Forgets the graph and all values; keeps every buffer for the next recording.
  void Reset();

  // A constant copied into the tape (no gradient).
  Var<Scalar> Constant(const Eigen::Ref<const MatrixX<Scalar>>& value);
  // A rows x cols constant filled with `fill`, in the tape's arena: unlike
  // Constant(MatrixX::Zero(...)) it allocates nothing once the arena has grown (initial
  // recurrent states in inference).
  Var<Scalar> Filled(int rows, int cols, Scalar fill);
  // A constant viewing caller memory (no copy); `data` (column-major rows x cols) must
  // outlive the use of the Var.
  Var<Scalar> ConstantView(const Scalar* data, int rows, int cols);
  // A leaf copied into the tape whose gradient is kept on the tape (read it with grad()).
  Var<Scalar> Variable(const Eigen::Ref<const MatrixX<Scalar>>& value);
  // A leaf referring to a parameter: backward adds into parameter->mutable_grad().
  Var<Scalar> Param(Parameter<Scalar>& parameter);

  // Backpropagates from a 1x1 output (seed 1).
  void Backward(const Var<Scalar>& output);
  // Backpropagates from `output` with the given seed gradient (same shape as output).
  void Backward(const Var<Scalar>& output, const Eigen::Ref<const MatrixX<Scalar>>& seed);

  // Gradient of a tracked Var after Backward() (zeros if it did not influence the output;
  // for Param() vars this is the parameter's accumulated gradient).
  ConstMatrixMap<Scalar> grad(const Var<Scalar>& var) const;

  TapeStats stats() const;
  std::size_t num_nodes() const;

 private:
  // Recording and backward access for op implementations.
  friend class internal::OpTape<Scalar>;

  // Uninitialised arena storage for a value of the given shape (not a node).
  Var<Scalar> NewValue(int rows, int cols);
  // Appends a leaf node (no inputs, no backward) over `value`; returns its index.
  int AddLeaf(const char* name, Scalar* value, int rows, int cols, Scalar* external_grad);
  void RunBackward(int output_node);

  std::vector<internal::Node<Scalar>> nodes_;
  std::vector<internal::Operand<Scalar>> operands_;
  Arena<Scalar> values_;
  Arena<Scalar> grads_;
  // Backward scratch, kept for reuse.
  std::vector<int> pending_;  // remaining consumers per node; -1 = unreachable
  std::vector<int> ready_;
};

}  // namespace dynid::ad

#endif  // DYNID_AD_TAPE_H_
