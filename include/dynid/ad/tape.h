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
#ifndef DYNID_AD_TAPE_H_
#define DYNID_AD_TAPE_H_

#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <vector>

// GCC 12 reports false -W(maybe-)uninitialized inside its own AVX-512 intrinsics when Eigen
// is compiled with -march=native (GCC bug 105593); silence it for Eigen's headers only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <Eigen/Core>
#pragma GCC diagnostic pop

namespace dynid::ad {

template <typename Scalar>
using MatrixX = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
template <typename Scalar>
using MatrixMap = Eigen::Map<MatrixX<Scalar>>;
template <typename Scalar>
using ConstMatrixMap = Eigen::Map<const MatrixX<Scalar>>;

template <typename Scalar>
class Tape;

// Bump allocator of Scalars in blocks whose addresses never move. Allocations are aligned
// to 64 bytes. Reset() rewinds to the first block and keeps all blocks, so an identical
// sequence of requests after Reset() is served without touching the heap.
template <typename Scalar>
class Arena {
 public:
  explicit Arena(std::size_t block_scalars = std::size_t{1} << 16);
  Arena(const Arena&) = delete;
  Arena& operator=(const Arena&) = delete;

  // Uninitialised storage for n Scalars (n may be 0: returns a valid non-null pointer).
  Scalar* Allocate(std::size_t n);
  void Reset();
  // Bytes obtained from the heap so far (grows only when a request does not fit).
  std::size_t capacity_bytes() const;
  std::size_t num_blocks() const { return blocks_.size(); }

 private:
  struct AlignedDelete {
    void operator()(Scalar* p) const;
  };
  struct Block {
    std::unique_ptr<Scalar, AlignedDelete> data;
    std::size_t size = 0;
  };
  std::size_t block_scalars_;
  std::vector<Block> blocks_;
  std::size_t current_ = 0;  // index of the block being filled
  std::size_t used_ = 0;     // Scalars used in blocks_[current_]
};

// Gradient recording on/off for the current thread (on by default). Use NoGradGuard.
bool GradModeEnabled();
void SetGradModeEnabled(bool enabled);

// RAII: while alive, ops on this thread record nothing (inference mode); values are still
// computed into the tape's arena, which Reset() recycles.
class NoGradGuard {
 public:
  NoGradGuard() : previous_(GradModeEnabled()) { SetGradModeEnabled(false); }
  ~NoGradGuard() { SetGradModeEnabled(previous_); }
  NoGradGuard(const NoGradGuard&) = delete;
  NoGradGuard& operator=(const NoGradGuard&) = delete;

 private:
  bool previous_;
};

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
  Parameter(Parameter&&) = default;
  Parameter& operator=(Parameter&&) = default;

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

// One input of a node as seen by its backward function.
template <typename Scalar>
struct Operand {
  const Scalar* value = nullptr;
  int rows = 0;
  int cols = 0;
  int node = -1;  // -1: constant, no gradient wanted
  ConstMatrixMap<Scalar> map() const { return ConstMatrixMap<Scalar>(value, rows, cols); }
};

template <typename Scalar>
struct Node;

// Adds the node's contribution to its inputs' gradients (grad of the node itself is final
// when called). Must only ADD into input gradients.
template <typename Scalar>
using BackwardFn = void (*)(Tape<Scalar>& tape, const Node<Scalar>& node);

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
  std::size_t num_nodes() const { return nodes_.size(); }

  // ---- for op implementations ---------------------------------------------------------
  // Uninitialised arena storage for a value of the given shape (not a node).
  Var<Scalar> NewValue(int rows, int cols);
  Scalar* AllocateSaved(std::size_t n) { return values_.Allocate(n); }
  // Scratch for backward functions (recycled by the next Backward() or Reset()).
  Scalar* AllocateGradScratch(std::size_t n) { return grads_.Allocate(n); }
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
    return operands_[static_cast<std::size_t>(node.first_input + i)];
  }
  // Gradient buffer of input i of `node`, or nullptr when that input wants no gradient.
  Scalar* input_grad(const Node<Scalar>& node, int i) const {
    const int n = operand(node, i).node;
    return n < 0 ? nullptr : nodes_[static_cast<std::size_t>(n)].grad;
  }
  const Node<Scalar>& node(int index) const { return nodes_[static_cast<std::size_t>(index)]; }

 private:
  void RunBackward(int output_node);

  std::vector<Node<Scalar>> nodes_;
  std::vector<Operand<Scalar>> operands_;
  Arena<Scalar> values_;
  Arena<Scalar> grads_;
  // Backward scratch, kept for reuse.
  std::vector<int> pending_;  // remaining consumers per node; -1 = unreachable
  std::vector<int> ready_;
};

}  // namespace dynid::ad

#endif  // DYNID_AD_TAPE_H_
