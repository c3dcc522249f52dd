// Fused recurrent cells with hand-derived backward passes: a GRU or LSTM step, or a whole
// sequence of them, is ONE tape node, so a bidirectional-GRU training step is a handful of
// nodes.
//
// Layout (column-major, one column per sample, which makes every product a W * U GEMM):
//   inputs  X    n_in x (T * B): time step t occupies columns [t * B, (t + 1) * B)
//   state   x/h  n_h x B
//   GRU     W    3 n_h x n_in = [W_z; W_r; W_h]   U  3 n_h x n_h = [U_z; U_r; U_h]
//           b    3 n_h x 1    = [b_z; b_r; b_h]
//   LSTM    W    4 n_h x n_in = [W_i; W_f; W_g; W_o], U 4 n_h x n_h, b 4 n_h x 1 (same order)
//           state [h; c]: 2 n_h x B
// The input projection W X + b of all T steps is one GEMM (it is not recurrent); per step
// the recurrent product for the z and r gates (GRU) or all four gates (LSTM) is one GEMM.
//
// GRU (algorithms.md section 1; Keras reset_after=False, reset before the recurrent matmul):
//   z = s(W_z u + U_z x + b_z),  r = s(W_r u + U_r x + b_r),
//   h~ = tanh(W_h u + U_h (r .* x) + b_h),  x+ = z .* x + (1 - z) .* h~.
// LSTM (Hochreiter & Schmidhuber 1997 with forget gate, no peepholes):
//   i, f, o = s(.), g = tanh(.) of W u + U h + b;  c+ = f .* c + i .* g;  h+ = o .* tanh(c+).
#ifndef DYNID_AD_RECURRENT_H_
#define DYNID_AD_RECURRENT_H_

#include "dynid/ad/parallel.h"
#include "dynid/ad/tape.h"

namespace dynid::ad {

enum class SequenceOutput {
  kFinal,  // the state after the last processed step: n_h x B (LSTM: [h; c], 2 n_h x B)
  kAll,    // the state after each step, aligned with the inputs: column block t is the state
           // after reading input t (n_h x T*B; LSTM 2 n_h x T*B)
};

struct SequenceOptions {
  SequenceOutput output = SequenceOutput::kFinal;
  // Read the inputs from the last time step back to the first (the backward direction of
  // a bidirectional network) without copying them in reverse.
  bool reverse = false;
};

// One GRU step: u (n_in x B), x (n_h x B) -> x+ (n_h x B).
template <typename Scalar>
Var<Scalar> GruStep(const Var<Scalar>& u, const Var<Scalar>& x, const Var<Scalar>& W,
                    const Var<Scalar>& U, const Var<Scalar>& b);

// A GRU over `steps` time steps of inputs (n_in x steps*B) from state x0 (n_h x B).
template <typename Scalar>
Var<Scalar> GruSequence(const Var<Scalar>& inputs, const Var<Scalar>& x0, const Var<Scalar>& W,
                        const Var<Scalar>& U, const Var<Scalar>& b, int steps,
                        const SequenceOptions& options = SequenceOptions());

// Arguments of one GRU sequence for GruSequencePair.
template <typename Scalar>
struct GruSequenceArgs {
  Var<Scalar> inputs, x0, W, U, b;
  int steps = 0;
  bool reverse = false;
};

// Two independent GRU sequences (e.g. the two directions of a bidirectional window) as one
// node whose output is their final states stacked: [x_T(first); x_T(second)]
// ((n_h1 + n_h2) x B). With a worker, the first sequence runs on the worker's thread and
// the second on the caller's, in the forward and in the backward pass.
template <typename Scalar>
Var<Scalar> GruSequencePair(const GruSequenceArgs<Scalar>& first,
                            const GruSequenceArgs<Scalar>& second,
                            ParallelWorker* worker = nullptr);

// One LSTM step: u (n_in x B), state [h; c] (2 n_h x B) -> [h+; c+] (2 n_h x B).
template <typename Scalar>
Var<Scalar> LstmStep(const Var<Scalar>& u, const Var<Scalar>& state, const Var<Scalar>& W,
                     const Var<Scalar>& U, const Var<Scalar>& b);

// An LSTM over `steps` time steps from state0 = [h0; c0] (2 n_h x B).
template <typename Scalar>
Var<Scalar> LstmSequence(const Var<Scalar>& inputs, const Var<Scalar>& state0, const Var<Scalar>& W,
                         const Var<Scalar>& U, const Var<Scalar>& b, int steps,
                         const SequenceOptions& options = SequenceOptions());

}  // namespace dynid::ad

#endif  // DYNID_AD_RECURRENT_H_
