// Small dense products of the recurrent kernels (sizes like 192×64 · 64×32) without packing.
// Eigen's general product packs both operands on every call and its AVX-512 micro-kernel is
// 48×4; here the left operand is read in place (it fits in L1) and the micro-kernel is 48×8,
// which measured 1.5x Eigen's throughput on these shapes (benchmarks/ad_brnn_benchmark.cpp).
// float with AVX-512 only; every other case goes through Eigen.
#ifndef DYNID_AD_SMALL_GEMM_H_
#define DYNID_AD_SMALL_GEMM_H_

#include <Eigen/Core>

namespace dynid::ad::internal {

// C = A·B (accumulate = false) or C += A·B. C is M×N column-major with column stride ldc; A is
// M×K column-major with column stride lda; B(k, j) is b[k·b_row_stride + j·b_col_stride], so a
// column-major K×N matrix has strides (1, ld) and the transpose of a column-major N×K matrix
// has strides (ld, 1). C must not overlap A or B.
template <typename Scalar>
void SmallGemm(int M, int N, int K, const Scalar* A, Eigen::Index lda, const Scalar* B,
               Eigen::Index b_row_stride, Eigen::Index b_col_stride, Scalar* C, Eigen::Index ldc,
               bool accumulate);

}  // namespace dynid::ad::internal

#endif  // DYNID_AD_SMALL_GEMM_H_
