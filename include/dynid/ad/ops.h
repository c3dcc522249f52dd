// Differentiable ops on tape variables (see tape.h). Every op computes its value at once;
// when grad mode is on and some input is tracked it records one node whose backward (in
// src/ad/ops.cpp, next to the forward) adds into its inputs' gradients.
//
// Shapes are stated as rows x cols. All inputs of an op must live on the same tape. Shape
// mismatches throw dynid::Error naming the op and both shapes. Explicitly instantiated for
// float and double.
#ifndef DYNID_AD_OPS_H_
#define DYNID_AD_OPS_H_

#include <cstdint>

#include "dynid/ad/tape.h"

namespace dynid::ad {

// ---- products ---------------------------------------------------------------------------
// a (m x k) * b (k x n) -> m x n.
template <typename Scalar>
Var<Scalar> MatMul(const Var<Scalar>& a, const Var<Scalar>& b);
// a^T * b: a (k x m), b (k x n) -> m x n.
template <typename Scalar>
Var<Scalar> MatMulTN(const Var<Scalar>& a, const Var<Scalar>& b);
// a * b^T: a (m x k), b (n x k) -> m x n.
template <typename Scalar>
Var<Scalar> MatMulNT(const Var<Scalar>& a, const Var<Scalar>& b);

// ---- sums and differences ---------------------------------------------------------------
// a (m x n) + b, where b is m x n (element-wise), 1 x n (one row added to every row) or
// m x 1 (one column added to every column, e.g. a bias over a batch of columns).
template <typename Scalar>
Var<Scalar> Add(const Var<Scalar>& a, const Var<Scalar>& b);
// a - b with the same broadcasting rules as Add.
template <typename Scalar>
Var<Scalar> Sub(const Var<Scalar>& a, const Var<Scalar>& b);
// Element-wise (Hadamard) product; a and b have equal shapes.
template <typename Scalar>
Var<Scalar> Mul(const Var<Scalar>& a, const Var<Scalar>& b);
// c * a for a constant c.
template <typename Scalar>
Var<Scalar> Scale(const Var<Scalar>& a, Scalar c);

// ---- element-wise functions (output shape = input shape) --------------------------------
template <typename Scalar>
Var<Scalar> Sigmoid(const Var<Scalar>& a);
template <typename Scalar>
Var<Scalar> Tanh(const Var<Scalar>& a);
// max(a, 0); subgradient 0 at 0.
template <typename Scalar>
Var<Scalar> Relu(const Var<Scalar>& a);
// a if a > 0 else slope * a.
template <typename Scalar>
Var<Scalar> LeakyRelu(const Var<Scalar>& a, Scalar slope);
template <typename Scalar>
Var<Scalar> Exp(const Var<Scalar>& a);
// Natural logarithm; entries must be positive (not checked).
template <typename Scalar>
Var<Scalar> Log(const Var<Scalar>& a);
template <typename Scalar>
Var<Scalar> Square(const Var<Scalar>& a);
// |a|; subgradient sign(a) (0 at 0).
template <typename Scalar>
Var<Scalar> Abs(const Var<Scalar>& a);

// ---- shape ------------------------------------------------------------------------------
// [a; b]: a (m1 x n) above b (m2 x n) -> (m1 + m2) x n.
template <typename Scalar>
Var<Scalar> ConcatRows(const Var<Scalar>& a, const Var<Scalar>& b);
// [a, b]: a (m x n1) left of b (m x n2) -> m x (n1 + n2).
template <typename Scalar>
Var<Scalar> ConcatCols(const Var<Scalar>& a, const Var<Scalar>& b);
// Rows [start, start + count) of a -> count x n.
template <typename Scalar>
Var<Scalar> SliceRows(const Var<Scalar>& a, int start, int count);
// Columns [start, start + count) of a -> m x count.
template <typename Scalar>
Var<Scalar> SliceCols(const Var<Scalar>& a, int start, int count);

// ---- reductions -------------------------------------------------------------------------
// Sum of all entries -> 1 x 1.
template <typename Scalar>
Var<Scalar> Sum(const Var<Scalar>& a);
// Sum over each row (across its columns) -> m x 1.
template <typename Scalar>
Var<Scalar> RowSum(const Var<Scalar>& a);
// Sum over each column (across its rows) -> 1 x n.
template <typename Scalar>
Var<Scalar> ColSum(const Var<Scalar>& a);
template <typename Scalar>
Var<Scalar> Mean(const Var<Scalar>& a);
template <typename Scalar>
Var<Scalar> RowMean(const Var<Scalar>& a);
template <typename Scalar>
Var<Scalar> ColMean(const Var<Scalar>& a);

// ---- losses and regularisers ------------------------------------------------------------
// mean((prediction - target)^2) over all entries -> 1 x 1. Shapes equal.
template <typename Scalar>
Var<Scalar> MseLoss(const Var<Scalar>& prediction, const Var<Scalar>& target);
// MseLoss over the columns a mask keeps: mask is 1 x n of 0/1 weights, one per column, and the
// value is sum_j mask_j |p_j - y_j|^2 / (m * sum_j mask_j) -> 1 x 1, so masked-out columns
// (padding of variable-length series) add neither loss nor gradient. The mask is a constant:
// it receives no gradient. Throws when the mask keeps no column.
template <typename Scalar>
Var<Scalar> MaskedMseLoss(const Var<Scalar>& prediction, const Var<Scalar>& target,
                          const Var<Scalar>& mask);
// Induced infinity norm max_i sum_j |a_ij| (maximum absolute ROW sum) -> 1 x 1, as the GRU
// stability conditions use it (Bonassi et al. 2021; algorithms.md section 1). Subgradient:
// sign(a_ij) on the arg-max row (the first one on ties), zero elsewhere.
template <typename Scalar>
Var<Scalar> InfNorm(const Var<Scalar>& a);
// Inverted dropout: each entry kept with probability 1 - rate and scaled by 1/(1 - rate),
// the mask a pure function of (seed, entry index), so runs are reproducible. Identity
// when training is false. 0 <= rate < 1.
template <typename Scalar>
Var<Scalar> Dropout(const Var<Scalar>& a, Scalar rate, std::uint64_t seed, bool training = true);

}  // namespace dynid::ad

#endif  // DYNID_AD_OPS_H_
