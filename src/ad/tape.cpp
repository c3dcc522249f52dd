#include "dynid/ad/tape.h"

#include <algorithm>
#include <cstring>
#include <new>
#include <string>

#include "ad/tape_internal.h"
#include "dynid/core/error.h"

namespace dynid::ad {

namespace {

constexpr std::size_t kAlignBytes = 64;

thread_local bool grad_mode_enabled = true;

using internal::Node;
using internal::Operand;
using internal::OpTape;

}  // namespace

bool GradModeEnabled() { return grad_mode_enabled; }
void SetGradModeEnabled(bool enabled) { grad_mode_enabled = enabled; }

// ---- Arena ------------------------------------------------------------------------------

template <typename Scalar>
Arena<Scalar>::Arena(std::size_t block_scalars)
    : block_scalars_(std::max<std::size_t>(block_scalars, 64)) {}

template <typename Scalar>
void Arena<Scalar>::AlignedDelete::operator()(Scalar* p) const {
  ::operator delete (static_cast<void*>(p), std::align_val_t{kAlignBytes});
}

template <typename Scalar>
Scalar* Arena<Scalar>::Allocate(std::size_t n) {
  constexpr std::size_t kAlignScalars = kAlignBytes / sizeof(Scalar);
  const std::size_t rounded =
      std::max<std::size_t>((n + kAlignScalars - 1) / kAlignScalars, 1) * kAlignScalars;
  if (!blocks_.empty() && used_ + rounded <= blocks_[current_].size) {
    Scalar* p = blocks_[current_].data.get() + used_;
    used_ += rounded;
    return p;
  }
  // Move on to the next block; reuse it when big enough, otherwise insert a new one there.
  // Replaying the same request sequence after Reset() therefore never allocates.
  const std::size_t next = blocks_.empty() ? 0 : current_ + 1;
  if (next >= blocks_.size() || blocks_[next].size < rounded) {
    Block block;
    block.size = std::max(rounded, block_scalars_);
    block.data.reset(static_cast<Scalar*>(
        ::operator new (block.size * sizeof(Scalar), std::align_val_t{kAlignBytes})));
    blocks_.insert(blocks_.begin() + static_cast<std::ptrdiff_t>(next), std::move(block));
  }
  current_ = next;
  used_ = rounded;
  return blocks_[current_].data.get();
}

template <typename Scalar>
void Arena<Scalar>::Reset() {
  current_ = 0;
  used_ = 0;
}

template <typename Scalar>
std::size_t Arena<Scalar>::capacity_bytes() const {
  std::size_t total = 0;
  for (const Block& b : blocks_) total += b.size * sizeof(Scalar);
  return total;
}

// ---- Tape -------------------------------------------------------------------------------

template <typename Scalar>
Tape<Scalar>::Tape() = default;

template <typename Scalar>
Tape<Scalar>::~Tape() = default;

template <typename Scalar>
std::size_t Tape<Scalar>::num_nodes() const {
  return nodes_.size();
}

template <typename Scalar>
void Tape<Scalar>::Reset() {
  nodes_.clear();
  operands_.clear();
  values_.Reset();
  grads_.Reset();
}

template <typename Scalar>
Var<Scalar> Tape<Scalar>::NewValue(int rows, int cols) {
  if (rows < 0 || cols < 0) {
    throw Error("ad: negative matrix shape " + std::to_string(rows) + "x" + std::to_string(cols));
  }
  Scalar* data = values_.Allocate(static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols));
  return Var<Scalar>(this, data, rows, cols, -1);
}

template <typename Scalar>
Var<Scalar> Tape<Scalar>::Constant(const Eigen::Ref<const MatrixX<Scalar>>& value) {
  Var<Scalar> v = NewValue(static_cast<int>(value.rows()), static_cast<int>(value.cols()));
  v.mutable_value() = value;
  return v;
}

template <typename Scalar>
Var<Scalar> Tape<Scalar>::Filled(int rows, int cols, Scalar fill) {
  Var<Scalar> v = NewValue(rows, cols);
  v.mutable_value().setConstant(fill);
  return v;
}

template <typename Scalar>
Var<Scalar> Tape<Scalar>::ConstantView(const Scalar* data, int rows, int cols) {
  return Var<Scalar>(this, const_cast<Scalar*>(data), rows, cols, -1);
}

template <typename Scalar>
Var<Scalar> Tape<Scalar>::Variable(const Eigen::Ref<const MatrixX<Scalar>>& value) {
  Var<Scalar> v = Constant(value);
  if (!GradModeEnabled()) return v;
  auto* data = const_cast<Scalar*>(v.data());
  return Var<Scalar>(this, data, v.rows(), v.cols(),
                     AddLeaf("variable", data, v.rows(), v.cols(), nullptr));
}

template <typename Scalar>
Var<Scalar> Tape<Scalar>::Param(Parameter<Scalar>& parameter) {
  const int rows = static_cast<int>(parameter.rows());
  const int cols = static_cast<int>(parameter.cols());
  Scalar* data = parameter.mutable_value().data();
  if (!GradModeEnabled()) return Var<Scalar>(this, data, rows, cols, -1);
  if (parameter.grad().rows() != rows || parameter.grad().cols() != cols) {
    throw Error("ad: parameter gradient is " + std::to_string(parameter.grad().rows()) + "x" +
                std::to_string(parameter.grad().cols()) + " but its value is " +
                std::to_string(rows) + "x" + std::to_string(cols));
  }
  return Var<Scalar>(this, data, rows, cols,
                     AddLeaf("parameter", data, rows, cols, parameter.mutable_grad().data()));
}

template <typename Scalar>
int Tape<Scalar>::AddLeaf(const char* name, Scalar* value, int rows, int cols,
                          Scalar* external_grad) {
  Node<Scalar> n;
  n.name = name;
  n.value = value;
  n.grad = external_grad;
  n.external_grad = external_grad != nullptr;
  n.rows = rows;
  n.cols = cols;
  n.first_input = static_cast<int>(operands_.size());
  nodes_.push_back(n);
  return static_cast<int>(nodes_.size()) - 1;
}

template <typename Scalar>
void Tape<Scalar>::Backward(const Var<Scalar>& output) {
  if (output.rows() != 1 || output.cols() != 1) {
    throw Error("ad: Backward() without a seed needs a 1x1 output, got " +
                std::to_string(output.rows()) + "x" + std::to_string(output.cols()));
  }
  const Scalar one = 1;
  Backward(output, Eigen::Map<const MatrixX<Scalar>>(&one, 1, 1));
}

template <typename Scalar>
void Tape<Scalar>::Backward(const Var<Scalar>& output,
                            const Eigen::Ref<const MatrixX<Scalar>>& seed) {
  if (output.tape() != this) throw Error("ad: Backward() output belongs to another tape");
  if (seed.rows() != output.rows() || seed.cols() != output.cols()) {
    throw Error("ad: Backward() seed is " + std::to_string(seed.rows()) + "x" +
                std::to_string(seed.cols()) + " but the output is " +
                std::to_string(output.rows()) + "x" + std::to_string(output.cols()));
  }
  if (!output.requires_grad()) return;  // nothing tracked influenced it
  // Fresh zeroed gradients for every tape-owned node (parameters accumulate).
  grads_.Reset();
  for (Node<Scalar>& n : nodes_) {
    if (n.external_grad) continue;
    const std::size_t size = static_cast<std::size_t>(n.rows) * static_cast<std::size_t>(n.cols);
    n.grad = grads_.Allocate(size);
    std::memset(static_cast<void*>(n.grad), 0, size * sizeof(Scalar));
  }
  Node<Scalar>& out = nodes_[static_cast<std::size_t>(output.node())];
  MatrixMap<Scalar>(out.grad, out.rows, out.cols) += seed;
  RunBackward(output.node());
}

template <typename Scalar>
void Tape<Scalar>::RunBackward(int output_node) {
  // Pass 1: reachability and dependency counts. The tape is in topological order, so one
  // sweep from the output down to node 0 visits every consumer before its inputs.
  pending_.assign(static_cast<std::size_t>(output_node) + 1, -1);
  pending_[static_cast<std::size_t>(output_node)] = 0;
  for (int i = output_node; i >= 0; --i) {
    if (pending_[static_cast<std::size_t>(i)] < 0) continue;
    const Node<Scalar>& n = nodes_[static_cast<std::size_t>(i)];
    for (int k = 0; k < n.num_inputs; ++k) {
      const int in =
          operands_[static_cast<std::size_t>(n.first_input) + static_cast<std::size_t>(k)].node;
      if (in < 0) continue;
      int& p = pending_[static_cast<std::size_t>(in)];
      p = p < 0 ? 1 : p + 1;
    }
  }
  // Pass 2: run each node once all its consumers have added their gradient.
  OpTape<Scalar> ops(*this);
  ready_.clear();
  ready_.push_back(output_node);
  while (!ready_.empty()) {
    const int i = ready_.back();
    ready_.pop_back();
    const Node<Scalar>& n = nodes_[static_cast<std::size_t>(i)];
    if (n.backward != nullptr) n.backward(ops, n);
    for (int k = 0; k < n.num_inputs; ++k) {
      const int in =
          operands_[static_cast<std::size_t>(n.first_input) + static_cast<std::size_t>(k)].node;
      if (in < 0) continue;
      if (--pending_[static_cast<std::size_t>(in)] == 0) ready_.push_back(in);
    }
  }
}

template <typename Scalar>
ConstMatrixMap<Scalar> Tape<Scalar>::grad(const Var<Scalar>& var) const {
  if (var.tape() != this) throw Error("ad: grad() of a Var from another tape");
  if (!var.requires_grad()) throw Error("ad: grad() of a Var that is not tracked (a constant)");
  const Node<Scalar>& n = nodes_[static_cast<std::size_t>(var.node())];
  if (n.grad == nullptr) throw Error("ad: grad() before Backward()");
  return ConstMatrixMap<Scalar>(n.grad, n.rows, n.cols);
}

template <typename Scalar>
TapeStats Tape<Scalar>::stats() const {
  TapeStats s;
  s.num_nodes = nodes_.size();
  s.num_operands = operands_.size();
  s.value_arena_bytes = values_.capacity_bytes();
  s.grad_arena_bytes = grads_.capacity_bytes();
  return s;
}

// ---- OpTape -----------------------------------------------------------------------------

namespace internal {

template <typename Scalar>
bool OpTape<Scalar>::ShouldRecord(const Var<Scalar>* inputs, int n) const {
  if (!GradModeEnabled()) return false;
  for (int i = 0; i < n; ++i) {
    if (inputs[i].requires_grad()) return true;
  }
  return false;
}

template <typename Scalar>
bool OpTape<Scalar>::ShouldRecord(std::initializer_list<Var<Scalar>> inputs) const {
  return ShouldRecord(inputs.begin(), static_cast<int>(inputs.size()));
}

template <typename Scalar>
Node<Scalar>* OpTape<Scalar>::Record(const char* name, BackwardFn<Scalar> backward,
                                     Var<Scalar>* output, const Var<Scalar>* inputs, int n) {
  Node<Scalar> node;
  node.name = name;
  node.backward = backward;
  node.value = const_cast<Scalar*>(output->data());
  node.rows = output->rows();
  node.cols = output->cols();
  node.first_input = static_cast<int>(tape_->operands_.size());
  node.num_inputs = n;
  for (int i = 0; i < n; ++i) {
    if (inputs[i].valid() && inputs[i].tape() != tape_) {
      throw Error(std::string("ad: ") + name + ": input " + std::to_string(i) +
                  " belongs to another tape");
    }
    Operand<Scalar> op;
    op.value = inputs[i].data();
    op.rows = inputs[i].rows();
    op.cols = inputs[i].cols();
    op.node = inputs[i].node();
    tape_->operands_.push_back(op);
  }
  tape_->nodes_.push_back(node);
  const int index = static_cast<int>(tape_->nodes_.size()) - 1;
  *output = Var<Scalar>(tape_, node.value, node.rows, node.cols, index);
  return &tape_->nodes_.back();
}

template <typename Scalar>
Node<Scalar>* OpTape<Scalar>::Record(const char* name, BackwardFn<Scalar> backward,
                                     Var<Scalar>* output,
                                     std::initializer_list<Var<Scalar>> inputs) {
  return Record(name, backward, output, inputs.begin(), static_cast<int>(inputs.size()));
}

template class OpTape<float>;
template class OpTape<double>;

}  // namespace internal

template class Arena<float>;
template class Arena<double>;
template class Tape<float>;
template class Tape<double>;

}  // namespace dynid::ad
