// Fused GRU and LSTM sequences. Forward and backward kernels work on raw column-major
// buffers so that GruSequencePair can run two of them on two threads. The backward passes
// are derived by hand from the cell equations in recurrent.h; the tests check them against
// the same cells composed from primitive ops (values and gradients to 1e-10).
#include "dynid/ad/recurrent.h"

#include <cstring>
#include <string>

#include "ad/small_gemm.h"
#include "ad/tape_internal.h"
#include "dynid/core/error.h"

namespace dynid::ad {

namespace {

using internal::Node;
using internal::OpTape;

template <typename Scalar>
using Map = MatrixMap<Scalar>;
template <typename Scalar>
using CMap = ConstMatrixMap<Scalar>;

using internal::SmallGemm;

// Uᵀ of a rows×cols column-major U into `out` (cols×rows), so that the backward products read
// Uᵀ's columns contiguously.
template <typename Scalar>
void Transpose(const Scalar* U, int rows, int cols, Scalar* out) {
  Map<Scalar>(out, cols, rows) = CMap<Scalar>(U, rows, cols).transpose();
}

// Vectorised logistic through Eigen's tanh: s(x) = (1 + tanh(x / 2)) / 2.
template <typename Derived>
void SigmoidInPlace(Eigen::ArrayBase<Derived>&& a) {
  using Scalar = typename Derived::Scalar;
  a.derived() =
      static_cast<Scalar>(0.5) * (static_cast<Scalar>(0.5) * a).tanh() + static_cast<Scalar>(0.5);
}

std::string Shape(int r, int c) { return std::to_string(r) + "x" + std::to_string(c); }

template <typename Scalar>
void CheckShape(const char* op, const char* what, const Var<Scalar>& v, int rows, int cols) {
  if (!v.valid()) throw Error(std::string("ad: ") + op + ": " + what + " is an empty Var");
  if (v.rows() != rows || v.cols() != cols) {
    throw Error(std::string("ad: ") + op + ": " + what + " must be " + Shape(rows, cols) +
                ", got " + Shape(v.rows(), v.cols()));
  }
}

// Sizes of one sequence and where its saved tensors live.
struct SeqDims {
  int n_in = 0, n_h = 0, steps = 0, batch = 0;
  bool reverse = false, all = false;
  int Time(int s) const { return reverse ? steps - 1 - s : s; }
  int tb() const { return steps * batch; }
};

template <typename Scalar>
SeqDims CheckRecurrent(const char* op, int gates, int state_rows_per_unit,
                       const Var<Scalar>& inputs, const Var<Scalar>& state0, const Var<Scalar>& W,
                       const Var<Scalar>& U, const Var<Scalar>& b, int steps,
                       const SequenceOptions& options) {
  if (!inputs.valid() || !state0.valid()) throw Error(std::string("ad: ") + op + ": empty Var");
  if (steps < 1)
    throw Error(std::string("ad: ") + op + ": steps must be >= 1, got " + std::to_string(steps));
  SeqDims d;
  d.steps = steps;
  d.n_in = inputs.rows();
  if (state0.rows() % state_rows_per_unit != 0) {
    throw Error(std::string("ad: ") + op + ": initial state has " + std::to_string(state0.rows()) +
                " rows, not a multiple of " + std::to_string(state_rows_per_unit));
  }
  d.n_h = state0.rows() / state_rows_per_unit;
  d.batch = state0.cols();
  if (inputs.cols() != steps * d.batch) {
    throw Error(std::string("ad: ") + op +
                ": inputs must have steps*batch = " + std::to_string(steps) + "*" +
                std::to_string(d.batch) + " columns, got " + std::to_string(inputs.cols()));
  }
  CheckShape(op, "W", W, gates * d.n_h, d.n_in);
  CheckShape(op, "U", U, gates * d.n_h, d.n_h);
  CheckShape(op, "b", b, gates * d.n_h, 1);
  if (inputs.tape() != state0.tape() || inputs.tape() != W.tape() || inputs.tape() != U.tape() ||
      inputs.tape() != b.tape()) {
    throw Error(std::string("ad: ") + op + ": inputs on different tapes");
  }
  d.reverse = options.reverse;
  d.all = options.output == SequenceOutput::kAll;
  return d;
}

// ---- GRU kernels ------------------------------------------------------------------------

// Saved per GRU sequence (all time-aligned, column block t belongs to input t):
//   G  3n_h x TB: activations [z; r; h~]
//   Hp n_h x TB:  state before reading input t
//   RX n_h x TB:  r .* Hp
template <typename Scalar>
struct GruSaved {
  Scalar* G;
  Scalar* Hp;
  Scalar* RX;
  static std::size_t Size(const SeqDims& d) { return static_cast<std::size_t>(5) * d.n_h * d.tb(); }
  GruSaved(Scalar* base, const SeqDims& d)
      : G(base),
        Hp(base + static_cast<std::size_t>(3) * d.n_h * d.tb()),
        RX(base + static_cast<std::size_t>(4) * d.n_h * d.tb()) {}
};

// A zero initial state (the models' default) makes the first step's recurrent products zero:
// the kernels skip them, about 1/6 of a 6-step sequence's recurrent work.
template <typename Scalar>
bool IsZero(const Scalar* x, std::size_t size) {
  for (std::size_t i = 0; i < size; ++i) {
    if (x[i] != static_cast<Scalar>(0)) return false;
  }
  return true;
}

// The columns of every step but the first (time-aligned: the first step's block is at one end).
struct LaterSteps {
  Eigen::Index first = 0, count = 0;
};
inline LaterSteps LaterStepColumns(const SeqDims& d, bool skip_first) {
  if (!skip_first) return {0, d.tb()};
  return {d.reverse ? 0 : d.batch, static_cast<Eigen::Index>(d.tb() - d.batch)};
}

// out: n_h x B (final) or n_h x TB (all). zero_x0: x0 is all zeros.
template <typename Scalar>
void GruForwardKernel(const SeqDims& d, const Scalar* X, const Scalar* x0, const Scalar* W,
                      const Scalar* U, const Scalar* b, const GruSaved<Scalar>& s, Scalar* out,
                      bool zero_x0) {
  const int n = d.n_h, B = d.batch;
  Map<Scalar> G(s.G, 3 * n, d.tb());
  Map<Scalar> Hp(s.Hp, n, d.tb());
  Map<Scalar> RX(s.RX, n, d.tb());
  const CMap<Scalar> bm(b, 3 * n, 1);
  // Input projection of every step at once (not recurrent).
  SmallGemm(3 * n, d.tb(), d.n_in, W, 3 * n, X, 1, d.n_in, s.G, 3 * n, false);
  G.colwise() += bm.col(0);
  Hp.middleCols(static_cast<Eigen::Index>(d.Time(0)) * B, B) = CMap<Scalar>(x0, n, B);
  for (int step = 0; step < d.steps; ++step) {
    const Eigen::Index c = static_cast<Eigen::Index>(d.Time(step)) * B;
    const auto x = Hp.middleCols(c, B);
    const bool zero_state = zero_x0 && step == 0;
    Scalar* g = s.G + c * 3 * n;  // [z; r; h~] pre-activations of this step
    auto zr = G.block(0, c, 2 * n, B);
    if (!zero_state) SmallGemm(2 * n, B, n, U, 3 * n, x.data(), 1, n, g, 3 * n, true);
    SigmoidInPlace(zr.array());
    auto rx = RX.middleCols(c, B);
    rx.array() = G.block(n, c, n, B).array() * x.array();
    auto hc = G.block(2 * n, c, n, B);
    if (!zero_state) SmallGemm(n, B, n, U + 2 * n, 3 * n, rx.data(), 1, n, g + 2 * n, 3 * n, true);
    hc.array() = hc.array().tanh();
    // x+ = z .* x + (1 - z) .* h~ = h~ + z .* (x - h~)
    Scalar* next;
    if (step + 1 < d.steps) {
      next = s.Hp + static_cast<std::size_t>(d.Time(step + 1)) * B * n;
    } else {
      next = d.all ? out + c * n : out;
    }
    Map<Scalar> xn(next, n, B);
    xn.array() = hc.array() + G.block(0, c, n, B).array() * (x.array() - hc.array());
    if (d.all && step + 1 < d.steps) Map<Scalar>(out + c * n, n, B) = xn;
  }
}

// Gradients are ADDED into the non-null outputs. gout: n_h x B (final) or n_h x TB (all).
// scratch: GruScratchSize(d) Scalars.
// zero_x0: the forward pass had x0 = 0 (then the first step's recurrent terms vanish).
template <typename Scalar>
void GruBackwardKernel(const SeqDims& d, const Scalar* X, const Scalar* W, const Scalar* U,
                       const GruSaved<Scalar>& s, const Scalar* gout, Scalar* scratch, Scalar* dx,
                       Scalar* dx0, Scalar* dw, Scalar* du, Scalar* db, bool zero_x0) {
  const int n = d.n_h, B = d.batch;
  const CMap<Scalar> G(s.G, 3 * n, d.tb()), Hp(s.Hp, n, d.tb()), RX(s.RX, n, d.tb());
  Map<Scalar> dgates(scratch, 3 * n, d.tb());
  Map<Scalar> dh(scratch + static_cast<std::size_t>(3) * n * d.tb(), n, B);
  Map<Scalar> drx(
      scratch + static_cast<std::size_t>(3) * n * d.tb() + static_cast<std::size_t>(n) * B, n, B);
  // Uᵀ (n × 3n): columns [0, 2n) are U_zrᵀ, columns [2n, 3n) are U_hᵀ.
  Scalar* Ut =
      scratch + static_cast<std::size_t>(3) * n * d.tb() + static_cast<std::size_t>(2) * n * B;
  Transpose(U, 3 * n, n, Ut);
  if (d.all) {
    dh.setZero();
  } else {
    dh = CMap<Scalar>(gout, n, B);
  }
  for (int step = d.steps - 1; step >= 0; --step) {
    const Eigen::Index c = static_cast<Eigen::Index>(d.Time(step)) * B;
    if (d.all) dh += CMap<Scalar>(gout + c * n, n, B);
    const auto z = G.block(0, c, n, B).array();
    const auto r = G.block(n, c, n, B).array();
    const auto hc = G.block(2 * n, c, n, B).array();
    const auto x = Hp.middleCols(c, B).array();
    auto dgate_z = dgates.block(0, c, n, B).array();
    auto dgate_r = dgates.block(n, c, n, B).array();
    auto dgate_h = dgates.block(2 * n, c, n, B).array();
    const auto g = dh.array();
    dgate_z = g * (x - hc) * z * (static_cast<Scalar>(1) - z);
    dgate_h = g * (static_cast<Scalar>(1) - z) * (static_cast<Scalar>(1) - hc.square());
    if (step == 0 && zero_x0 && dx0 == nullptr) {
      dgate_r.setZero();  // ∝ x = 0, and no gradient of x0 is wanted
      break;
    }
    Scalar* da = dgates.data() + c * 3 * n;
    SmallGemm(n, B, n, Ut + 2 * n * n, n, da + 2 * n, 1, 3 * n, drx.data(), n, false);
    dgate_r = drx.array() * x * r * (static_cast<Scalar>(1) - r);
    // dx = dh .* z + drx .* r + U_zr^T [dA_z; dA_r]
    dh.array() = g * z + drx.array() * r;
    SmallGemm(n, B, 2 * n, Ut, n, da, 1, 3 * n, dh.data(), n, true);
  }
  if (dx0) Map<Scalar>(dx0, n, B) += dh;
  if (dw) SmallGemm(3 * n, d.n_in, d.tb(), dgates.data(), 3 * n, X, d.n_in, 1, dw, 3 * n, true);
  if (dx) {
    Map<Scalar>(dx, d.n_in, d.tb()).noalias() +=
        CMap<Scalar>(W, 3 * n, d.n_in).transpose() * dgates;
  }
  if (db) Map<Scalar>(db, 3 * n, 1) += dgates.rowwise().sum();
  if (du) {
    // Hp and RX are zero in the first step's columns when x0 = 0.
    const LaterSteps k = LaterStepColumns(d, zero_x0);
    const Scalar* da = dgates.data() + k.first * 3 * n;
    SmallGemm(2 * n, n, static_cast<int>(k.count), da, 3 * n, s.Hp + k.first * n, n, 1, du, 3 * n,
              true);
    SmallGemm(n, n, static_cast<int>(k.count), da + 2 * n, 3 * n, s.RX + k.first * n, n, 1,
              du + 2 * n, 3 * n, true);
  }
}

// The fused sequence op of either cell: checks the shapes, runs `forward` into a fresh output
// (state_rows · n_h rows: x, or [h; c]) and, when gradients are wanted, records one node whose
// backward reads the kernel's saved state, the step count, the direction, whether every step's
// state is an output, and whether the initial state was zero.
template <typename Scalar, typename Saved, typename Forward>
Var<Scalar> FusedSequence(const char* name, int gates, int state_rows, Forward forward,
                          internal::BackwardFn<Scalar> backward, const Var<Scalar>& inputs,
                          const Var<Scalar>& state0, const Var<Scalar>& W, const Var<Scalar>& U,
                          const Var<Scalar>& b, int steps, const SequenceOptions& options) {
  const SeqDims d =
      CheckRecurrent(name, gates, state_rows, inputs, state0, W, U, b, steps, options);
  OpTape<Scalar> t(*inputs.tape());
  const bool record = t.ShouldRecord({inputs, state0, W, U, b});
  Scalar* saved = t.AllocateSaved(Saved::Size(d));
  Var<Scalar> out = t.NewValue(state_rows * d.n_h, d.all ? d.tb() : d.batch);
  const bool zero_state0 = IsZero(state0.data(), static_cast<std::size_t>(state0.value().size()));
  forward(d, inputs.data(), state0.data(), W.data(), U.data(), b.data(), Saved(saved, d),
          out.mutable_value().data(), zero_state0);
  if (record) {
    Node<Scalar>* node = t.Record(name, backward, &out, {inputs, state0, W, U, b});
    node->saved = saved;
    node->iarg[0] = steps;
    node->iarg[1] = d.reverse;
    node->iarg[2] = d.all;
    node->iarg[3] = zero_state0;
  }
  return out;
}

template <typename Scalar>
std::size_t GruScratchSize(const SeqDims& d) {
  return static_cast<std::size_t>(3) * d.n_h * d.tb() +
         static_cast<std::size_t>(2) * d.n_h * d.batch +
         static_cast<std::size_t>(3) * d.n_h * d.n_h;
}

// Node layout for GRU sequences: inputs X, x0, W, U, b; iarg = {steps, reverse, all, x0 is zero}.
template <typename Scalar>
SeqDims GruDimsOf(const OpTape<Scalar>& t, const Node<Scalar>& node, int first) {
  SeqDims d;
  d.n_in = t.operand(node, first).rows;
  d.n_h = t.operand(node, first + 1).rows;
  d.batch = t.operand(node, first + 1).cols;
  d.steps = t.operand(node, first).cols / d.batch;
  return d;
}

template <typename Scalar>
void GruSequenceBackward(OpTape<Scalar>& t, const Node<Scalar>& node) {
  SeqDims d = GruDimsOf(t, node, 0);
  d.reverse = node.iarg[1] != 0;
  d.all = node.iarg[2] != 0;
  Scalar* scratch = t.AllocateGradScratch(GruScratchSize<Scalar>(d));
  GruBackwardKernel(d, t.operand(node, 0).value, t.operand(node, 2).value, t.operand(node, 3).value,
                    GruSaved<Scalar>(node.saved, d), node.grad, scratch, t.input_grad(node, 0),
                    t.input_grad(node, 1), t.input_grad(node, 2), t.input_grad(node, 3),
                    t.input_grad(node, 4), node.iarg[3] != 0);
}

// Pair node: inputs X1, x01, W1, U1, b1, X2, x02, W2, U2, b2;
// iarg = {reverse1, reverse2, x01 is zero, x02 is zero};
// saved = [saved1 | saved2]; context = worker.
template <typename Scalar>
void GruPairBackward(OpTape<Scalar>& t, const Node<Scalar>& node) {
  SeqDims d1 = GruDimsOf(t, node, 0), d2 = GruDimsOf(t, node, 5);
  d1.reverse = node.iarg[0] != 0;
  d2.reverse = node.iarg[1] != 0;
  Scalar* scratch1 = t.AllocateGradScratch(GruScratchSize<Scalar>(d1));
  Scalar* scratch2 = t.AllocateGradScratch(GruScratchSize<Scalar>(d2));
  const GruSaved<Scalar> s1(node.saved, d1), s2(node.saved + GruSaved<Scalar>::Size(d1), d2);
  // The output gradient stacks both sequences' state gradients; give each a contiguous copy.
  Scalar* g1 = t.AllocateGradScratch(static_cast<std::size_t>(d1.n_h) * d1.batch);
  Scalar* g2 = t.AllocateGradScratch(static_cast<std::size_t>(d2.n_h) * d2.batch);
  const CMap<Scalar> g(node.grad, d1.n_h + d2.n_h, d1.batch);
  Map<Scalar>(g1, d1.n_h, d1.batch) = g.topRows(d1.n_h);
  Map<Scalar>(g2, d2.n_h, d2.batch) = g.bottomRows(d2.n_h);
  auto first = [&] {
    GruBackwardKernel(d1, t.operand(node, 0).value, t.operand(node, 2).value,
                      t.operand(node, 3).value, s1, g1, scratch1, t.input_grad(node, 0),
                      t.input_grad(node, 1), t.input_grad(node, 2), t.input_grad(node, 3),
                      t.input_grad(node, 4), node.iarg[2] != 0);
  };
  auto second = [&] {
    GruBackwardKernel(d2, t.operand(node, 5).value, t.operand(node, 7).value,
                      t.operand(node, 8).value, s2, g2, scratch2, t.input_grad(node, 5),
                      t.input_grad(node, 6), t.input_grad(node, 7), t.input_grad(node, 8),
                      t.input_grad(node, 9), node.iarg[3] != 0);
  };
  if (node.context != nullptr) {
    static_cast<ParallelWorker*>(const_cast<void*>(node.context))->Run(first, second);
  } else {
    first();
    second();
  }
}

}  // namespace

template <typename Scalar>
Var<Scalar> GruSequence(const Var<Scalar>& inputs, const Var<Scalar>& x0, const Var<Scalar>& W,
                        const Var<Scalar>& U, const Var<Scalar>& b, int steps,
                        const SequenceOptions& options) {
  return FusedSequence<Scalar, GruSaved<Scalar>>("GruSequence", 3, 1, &GruForwardKernel<Scalar>,
                                                 &GruSequenceBackward<Scalar>, inputs, x0, W, U, b,
                                                 steps, options);
}

template <typename Scalar>
Var<Scalar> GruStep(const Var<Scalar>& u, const Var<Scalar>& x, const Var<Scalar>& W,
                    const Var<Scalar>& U, const Var<Scalar>& b) {
  return GruSequence(u, x, W, U, b, 1);
}

template <typename Scalar>
Var<Scalar> GruSequencePair(const GruSequenceArgs<Scalar>& first,
                            const GruSequenceArgs<Scalar>& second, ParallelWorker* worker) {
  SequenceOptions o1, o2;
  o1.reverse = first.reverse;
  o2.reverse = second.reverse;
  const SeqDims d1 = CheckRecurrent("GruSequencePair", 3, 1, first.inputs, first.x0, first.W,
                                    first.U, first.b, first.steps, o1);
  const SeqDims d2 = CheckRecurrent("GruSequencePair", 3, 1, second.inputs, second.x0, second.W,
                                    second.U, second.b, second.steps, o2);
  if (d1.batch != d2.batch) {
    throw Error("ad: GruSequencePair: batch sizes differ (" + std::to_string(d1.batch) + " and " +
                std::to_string(d2.batch) + ")");
  }
  if (first.inputs.tape() != second.inputs.tape()) {
    throw Error("ad: GruSequencePair: inputs on different tapes");
  }
  OpTape<Scalar> t(*first.inputs.tape());
  const Var<Scalar> in[10] = {first.inputs,  first.x0,  first.W,  first.U,  first.b,
                              second.inputs, second.x0, second.W, second.U, second.b};
  const bool record = t.ShouldRecord(in, 10);
  Scalar* saved = t.AllocateSaved(GruSaved<Scalar>::Size(d1) + GruSaved<Scalar>::Size(d2));
  const GruSaved<Scalar> s1(saved, d1), s2(saved + GruSaved<Scalar>::Size(d1), d2);
  Var<Scalar> out = t.NewValue(d1.n_h + d2.n_h, d1.batch);
  // Each kernel writes its final state to a contiguous buffer; then both are stacked.
  Scalar* final1 = t.AllocateSaved(static_cast<std::size_t>(d1.n_h) * d1.batch);
  Scalar* final2 = t.AllocateSaved(static_cast<std::size_t>(d2.n_h) * d2.batch);
  const bool zero1 = IsZero(first.x0.data(), static_cast<std::size_t>(first.x0.value().size()));
  const bool zero2 = IsZero(second.x0.data(), static_cast<std::size_t>(second.x0.value().size()));
  auto run1 = [&] {
    GruForwardKernel(d1, first.inputs.data(), first.x0.data(), first.W.data(), first.U.data(),
                     first.b.data(), s1, final1, zero1);
  };
  auto run2 = [&] {
    GruForwardKernel(d2, second.inputs.data(), second.x0.data(), second.W.data(), second.U.data(),
                     second.b.data(), s2, final2, zero2);
  };
  if (worker != nullptr) {
    worker->Run(run1, run2);
  } else {
    run1();
    run2();
  }
  auto y = out.mutable_value();
  y.topRows(d1.n_h) = CMap<Scalar>(final1, d1.n_h, d1.batch);
  y.bottomRows(d2.n_h) = CMap<Scalar>(final2, d2.n_h, d2.batch);
  if (record) {
    Node<Scalar>* node = t.Record("GruSequencePair", &GruPairBackward<Scalar>, &out, in, 10);
    node->saved = saved;
    node->iarg[0] = d1.reverse;
    node->iarg[1] = d2.reverse;
    node->iarg[2] = zero1;
    node->iarg[3] = zero2;
    node->context = worker;
  }
  return out;
}

// ---- LSTM -------------------------------------------------------------------------------

namespace {

// Saved per LSTM sequence (time-aligned):
//   G  4n_h x TB: activations [i; f; g; o]
//   Hp n_h x TB, Cp n_h x TB: state before reading input t
//   TC n_h x TB: tanh(c after reading input t)
template <typename Scalar>
struct LstmSaved {
  Scalar *G, *Hp, *Cp, *TC;
  static std::size_t Size(const SeqDims& d) { return static_cast<std::size_t>(7) * d.n_h * d.tb(); }
  LstmSaved(Scalar* base, const SeqDims& d) {
    const std::size_t m = static_cast<std::size_t>(d.n_h) * d.tb();
    G = base;
    Hp = base + 4 * m;
    Cp = base + 5 * m;
    TC = base + 6 * m;
  }
};

// out: [h; c] 2n_h x B (final) or 2n_h x TB (all).
template <typename Scalar>
void LstmForwardKernel(const SeqDims& d, const Scalar* X, const Scalar* state0, const Scalar* W,
                       const Scalar* U, const Scalar* b, const LstmSaved<Scalar>& s, Scalar* out,
                       bool zero_state0) {
  const int n = d.n_h, B = d.batch;
  Map<Scalar> G(s.G, 4 * n, d.tb()), Hp(s.Hp, n, d.tb()), Cp(s.Cp, n, d.tb()), TC(s.TC, n, d.tb());
  const CMap<Scalar> bm(b, 4 * n, 1);
  SmallGemm(4 * n, d.tb(), d.n_in, W, 4 * n, X, 1, d.n_in, s.G, 4 * n, false);
  G.colwise() += bm.col(0);
  const CMap<Scalar> s0(state0, 2 * n, B);
  const Eigen::Index c0 = static_cast<Eigen::Index>(d.Time(0)) * B;
  Hp.middleCols(c0, B) = s0.topRows(n);
  Cp.middleCols(c0, B) = s0.bottomRows(n);
  Map<Scalar> outm(out, 2 * n, d.all ? d.tb() : B);
  for (int step = 0; step < d.steps; ++step) {
    const Eigen::Index c = static_cast<Eigen::Index>(d.Time(step)) * B;
    auto a = G.middleCols(c, B);
    if (!(zero_state0 && step == 0)) {
      SmallGemm(4 * n, B, n, U, 4 * n, s.Hp + c * n, 1, n, s.G + c * 4 * n, 4 * n, true);
    }
    SigmoidInPlace(a.topRows(2 * n).array());
    auto g = a.middleRows(2 * n, n).array();
    g = g.tanh();
    SigmoidInPlace(a.bottomRows(n).array());
    const auto i = a.topRows(n).array();
    const auto f = a.middleRows(n, n).array();
    const auto o = a.bottomRows(n).array();
    const Eigen::Index oc = d.all ? c : 0;
    auto h_next = outm.block(0, oc, n, B).array();
    auto c_next = outm.block(n, oc, n, B).array();
    c_next = f * Cp.middleCols(c, B).array() + i * g;
    auto tc = TC.middleCols(c, B).array();
    tc = c_next.tanh();
    h_next = o * tc;
    if (step + 1 < d.steps) {
      const Eigen::Index cn = static_cast<Eigen::Index>(d.Time(step + 1)) * B;
      Hp.middleCols(cn, B) = h_next.matrix();
      Cp.middleCols(cn, B) = c_next.matrix();
    }
  }
}

// scratch: 4 n_h x TB + 3 n_h x B + 4 n_h x n_h.
template <typename Scalar>
void LstmBackwardKernel(const SeqDims& d, const Scalar* X, const Scalar* W, const Scalar* U,
                        const LstmSaved<Scalar>& s, const Scalar* gout, Scalar* scratch, Scalar* dx,
                        Scalar* dstate0, Scalar* dw, Scalar* du, Scalar* db, bool zero_state0) {
  const int n = d.n_h, B = d.batch;
  const CMap<Scalar> G(s.G, 4 * n, d.tb()), Hp(s.Hp, n, d.tb()), Cp(s.Cp, n, d.tb()),
      TC(s.TC, n, d.tb());
  Map<Scalar> dgates(scratch, 4 * n, d.tb());
  Scalar* tail = scratch + static_cast<std::size_t>(4) * n * d.tb();
  Map<Scalar> dh(tail, n, B), dc(tail + static_cast<std::size_t>(n) * B, n, B);
  Scalar* Ut = tail + static_cast<std::size_t>(3) * n * B;  // Uᵀ, n × 4n
  Transpose(U, 4 * n, n, Ut);
  const CMap<Scalar> go(gout, 2 * n, d.all ? d.tb() : B);
  if (d.all) {
    dh.setZero();
    dc.setZero();
  } else {
    dh = go.topRows(n);
    dc = go.bottomRows(n);
  }
  for (int step = d.steps - 1; step >= 0; --step) {
    const Eigen::Index c = static_cast<Eigen::Index>(d.Time(step)) * B;
    if (d.all) {
      dh += go.block(0, c, n, B);
      dc += go.block(n, c, n, B);
    }
    const auto i = G.block(0, c, n, B).array();
    const auto f = G.block(n, c, n, B).array();
    const auto g = G.block(2 * n, c, n, B).array();
    const auto o = G.block(3 * n, c, n, B).array();
    const auto tc = TC.middleCols(c, B).array();
    const auto cp = Cp.middleCols(c, B).array();
    const Scalar one(1);
    // Total gradient of c after this step: direct plus through h = o .* tanh(c).
    dc.array() += dh.array() * o * (one - tc.square());
    dgates.block(3 * n, c, n, B).array() = dh.array() * tc * o * (one - o);
    dgates.block(0, c, n, B).array() = dc.array() * g * i * (one - i);
    dgates.block(2 * n, c, n, B).array() = dc.array() * i * (one - g.square());
    dgates.block(n, c, n, B).array() = dc.array() * cp * f * (one - f);
    if (step == 0 && zero_state0 && dstate0 == nullptr) break;  // h0, c0 need no gradient
    dc.array() *= f;
    SmallGemm(n, B, 4 * n, Ut, n, dgates.data() + c * 4 * n, 1, 4 * n, dh.data(), n, false);
  }
  if (dstate0) {
    Map<Scalar> ds(dstate0, 2 * n, B);
    ds.topRows(n) += dh;
    ds.bottomRows(n) += dc;
  }
  if (dw) SmallGemm(4 * n, d.n_in, d.tb(), dgates.data(), 4 * n, X, d.n_in, 1, dw, 4 * n, true);
  if (dx) {
    Map<Scalar>(dx, d.n_in, d.tb()).noalias() +=
        CMap<Scalar>(W, 4 * n, d.n_in).transpose() * dgates;
  }
  if (db) Map<Scalar>(db, 4 * n, 1) += dgates.rowwise().sum();
  if (du) {
    const LaterSteps k = LaterStepColumns(d, zero_state0);  // Hp = 0 in the first step
    SmallGemm(4 * n, n, static_cast<int>(k.count), dgates.data() + k.first * 4 * n, 4 * n,
              s.Hp + k.first * n, n, 1, du, 4 * n, true);
  }
}

template <typename Scalar>
void LstmSequenceBackward(OpTape<Scalar>& t, const Node<Scalar>& node) {
  SeqDims d;
  d.n_in = t.operand(node, 0).rows;
  d.n_h = t.operand(node, 1).rows / 2;
  d.batch = t.operand(node, 1).cols;
  d.steps = node.iarg[0];
  d.reverse = node.iarg[1] != 0;
  d.all = node.iarg[2] != 0;
  Scalar* scratch = t.AllocateGradScratch(static_cast<std::size_t>(4) * d.n_h * d.tb() +
                                          static_cast<std::size_t>(3) * d.n_h * d.batch +
                                          static_cast<std::size_t>(4) * d.n_h * d.n_h);
  LstmBackwardKernel(d, t.operand(node, 0).value, t.operand(node, 2).value,
                     t.operand(node, 3).value, LstmSaved<Scalar>(node.saved, d), node.grad, scratch,
                     t.input_grad(node, 0), t.input_grad(node, 1), t.input_grad(node, 2),
                     t.input_grad(node, 3), t.input_grad(node, 4), node.iarg[3] != 0);
}

}  // namespace

template <typename Scalar>
Var<Scalar> LstmSequence(const Var<Scalar>& inputs, const Var<Scalar>& state0, const Var<Scalar>& W,
                         const Var<Scalar>& U, const Var<Scalar>& b, int steps,
                         const SequenceOptions& options) {
  return FusedSequence<Scalar, LstmSaved<Scalar>>("LstmSequence", 4, 2, &LstmForwardKernel<Scalar>,
                                                  &LstmSequenceBackward<Scalar>, inputs, state0, W,
                                                  U, b, steps, options);
}

template <typename Scalar>
Var<Scalar> LstmStep(const Var<Scalar>& u, const Var<Scalar>& state, const Var<Scalar>& W,
                     const Var<Scalar>& U, const Var<Scalar>& b) {
  return LstmSequence(u, state, W, U, b, 1);
}

#define DYNID_AD_INSTANTIATE_RECURRENT(S)                                                  \
  template Var<S> GruStep(const Var<S>&, const Var<S>&, const Var<S>&, const Var<S>&,      \
                          const Var<S>&);                                                  \
  template Var<S> GruSequence(const Var<S>&, const Var<S>&, const Var<S>&, const Var<S>&,  \
                              const Var<S>&, int, const SequenceOptions&);                 \
  template Var<S> GruSequencePair(const GruSequenceArgs<S>&, const GruSequenceArgs<S>&,    \
                                  ParallelWorker*);                                        \
  template Var<S> LstmStep(const Var<S>&, const Var<S>&, const Var<S>&, const Var<S>&,     \
                           const Var<S>&);                                                 \
  template Var<S> LstmSequence(const Var<S>&, const Var<S>&, const Var<S>&, const Var<S>&, \
                               const Var<S>&, int, const SequenceOptions&);

DYNID_AD_INSTANTIATE_RECURRENT(float)
DYNID_AD_INSTANTIATE_RECURRENT(double)
#undef DYNID_AD_INSTANTIATE_RECURRENT

}  // namespace dynid::ad
