#include "ad/small_gemm.h"

#include <type_traits>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

namespace dynid::ad::internal {
namespace {

template <typename Scalar>
void EigenGemm(int M, int N, int K, const Scalar* A, Eigen::Index lda, const Scalar* B,
               Eigen::Index b_row_stride, Eigen::Index b_col_stride, Scalar* C, Eigen::Index ldc,
               bool accumulate) {
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using Outer = Eigen::OuterStride<>;
  using Strides = Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic>;
  const Eigen::Map<const Matrix, 0, Outer> a(A, M, K, Outer(lda));
  Eigen::Map<Matrix, 0, Outer> c(C, M, N, Outer(ldc));
  if (b_row_stride == 1) {
    const Eigen::Map<const Matrix, 0, Outer> b(B, K, N, Outer(b_col_stride));
    if (accumulate) {
      c.noalias() += a * b;
    } else {
      c.noalias() = a * b;
    }
  } else if (b_col_stride == 1) {  // the transpose of a column-major N×K matrix
    const Eigen::Map<const Matrix, 0, Outer> bt(B, N, K, Outer(b_row_stride));
    if (accumulate) {
      c.noalias() += a * bt.transpose();
    } else {
      c.noalias() = a * bt.transpose();
    }
  } else {
    const Eigen::Map<const Matrix, 0, Strides> b(B, K, N, Strides(b_col_stride, b_row_stride));
    if (accumulate) {
      c.noalias() += a * b;
    } else {
      c.noalias() = a * b;
    }
  }
}

#if defined(__AVX512F__)

constexpr int kLanes = 16;

// One tile of MV·16 rows (the last vector masked by `tail`) × NR columns: NR·MV accumulators
// in registers, K rank-1 updates from A's columns and broadcasts of B. The loops over v and j
// must unroll completely so that the accumulators stay in registers.
// NOLINTBEGIN(readability-function-cognitive-complexity): one unrolled register micro-kernel
template <int MV, int NR>
inline void Tile(int K, const float* A, Eigen::Index lda, const float* B, Eigen::Index brs,
                 Eigen::Index bcs, float* C, Eigen::Index ldc, bool accumulate, __mmask16 tail) {
  __mmask16 mask[MV];
#pragma GCC unroll 4
  for (int v = 0; v < MV; ++v) mask[v] = v + 1 == MV ? tail : static_cast<__mmask16>(0xFFFF);
  __m512 c[MV][NR];
  if (accumulate) {
#pragma GCC unroll 4
    for (int v = 0; v < MV; ++v) {
#pragma GCC unroll 8
      for (int j = 0; j < NR; ++j)
        c[v][j] =
            _mm512_maskz_loadu_ps(mask[v], C + j * ldc + static_cast<Eigen::Index>(v) * kLanes);
    }
  } else {
#pragma GCC unroll 4
    for (int v = 0; v < MV; ++v) {
#pragma GCC unroll 8
      for (int j = 0; j < NR; ++j) c[v][j] = _mm512_setzero_ps();
    }
  }
  for (int k = 0; k < K; ++k) {
    const float* a = A + k * lda;
    __m512 av[MV];
#pragma GCC unroll 4
    for (int v = 0; v < MV; ++v)
      av[v] = _mm512_maskz_loadu_ps(mask[v], a + static_cast<Eigen::Index>(v) * kLanes);
    const float* b = B + k * brs;
#pragma GCC unroll 8
    for (int j = 0; j < NR; ++j) {
      const __m512 bj = _mm512_set1_ps(b[j * bcs]);
#pragma GCC unroll 4
      for (int v = 0; v < MV; ++v) c[v][j] = _mm512_fmadd_ps(av[v], bj, c[v][j]);
    }
  }
#pragma GCC unroll 4
  for (int v = 0; v < MV; ++v) {
#pragma GCC unroll 8
    for (int j = 0; j < NR; ++j)
      _mm512_mask_storeu_ps(C + j * ldc + static_cast<Eigen::Index>(v) * kLanes, mask[v], c[v][j]);
  }
}
// NOLINTEND(readability-function-cognitive-complexity)

template <int MV>
void RowBlock(int N, int K, const float* A, Eigen::Index lda, const float* B, Eigen::Index brs,
              Eigen::Index bcs, float* C, Eigen::Index ldc, bool accumulate, __mmask16 tail) {
  int j = 0;
  for (; j + 8 <= N; j += 8) {
    Tile<MV, 8>(K, A, lda, B + j * bcs, brs, bcs, C + j * ldc, ldc, accumulate, tail);
  }
  if (j + 4 <= N) {
    Tile<MV, 4>(K, A, lda, B + j * bcs, brs, bcs, C + j * ldc, ldc, accumulate, tail);
    j += 4;
  }
  for (; j < N; ++j) {
    Tile<MV, 1>(K, A, lda, B + j * bcs, brs, bcs, C + j * ldc, ldc, accumulate, tail);
  }
}

void Avx512Gemm(int M, int N, int K, const float* A, Eigen::Index lda, const float* B,
                Eigen::Index brs, Eigen::Index bcs, float* C, Eigen::Index ldc, bool accumulate) {
  constexpr __mmask16 kFull = 0xFFFF;
  int i = 0;
  for (; i + 3 * kLanes <= M; i += 3 * kLanes) {
    RowBlock<3>(N, K, A + i, lda, B, brs, bcs, C + i, ldc, accumulate, kFull);
  }
  const int rest = M - i;  // < 48 rows: 1–3 vectors, the last one masked
  if (rest <= 0) return;
  const int vectors = (rest + kLanes - 1) / kLanes;
  const int last = rest - (vectors - 1) * kLanes;
  const auto tail = static_cast<__mmask16>(last == kLanes ? kFull : (1u << last) - 1u);
  if (vectors == 3) {
    RowBlock<3>(N, K, A + i, lda, B, brs, bcs, C + i, ldc, accumulate, tail);
  } else if (vectors == 2) {
    RowBlock<2>(N, K, A + i, lda, B, brs, bcs, C + i, ldc, accumulate, tail);
  } else {
    RowBlock<1>(N, K, A + i, lda, B, brs, bcs, C + i, ldc, accumulate, tail);
  }
}

#endif  // __AVX512F__

}  // namespace

template <typename Scalar>
void SmallGemm(int M, int N, int K, const Scalar* A, Eigen::Index lda, const Scalar* B,
               Eigen::Index b_row_stride, Eigen::Index b_col_stride, Scalar* C, Eigen::Index ldc,
               bool accumulate) {
  if (M <= 0 || N <= 0) return;
  if (K <= 0) {
    if (!accumulate) {
      Eigen::Map<Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>, 0, Eigen::OuterStride<>>(
          C, M, N, Eigen::OuterStride<>(ldc))
          .setZero();
    }
    return;
  }
#if defined(__AVX512F__)
  if constexpr (std::is_same_v<Scalar, float>) {
    Avx512Gemm(M, N, K, A, lda, B, b_row_stride, b_col_stride, C, ldc, accumulate);
    return;
  }
#endif
  EigenGemm(M, N, K, A, lda, B, b_row_stride, b_col_stride, C, ldc, accumulate);
}

template void SmallGemm<float>(int, int, int, const float*, Eigen::Index, const float*,
                               Eigen::Index, Eigen::Index, float*, Eigen::Index, bool);
template void SmallGemm<double>(int, int, int, const double*, Eigen::Index, const double*,
                                Eigen::Index, Eigen::Index, double*, Eigen::Index, bool);

}  // namespace dynid::ad::internal
