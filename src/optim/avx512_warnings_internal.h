// GCC 12 reports -W(maybe-)uninitialized false positives inside Eigen 3.4's AVX-512 kernels
// (-march=native; _mm512_undefined_pd operands). The pragmas have to precede the first include
// of <immintrin.h> to cover them: include this header first, in its own block.
#ifndef DYNID_SRC_OPTIM_AVX512_WARNINGS_INTERNAL_H_
#define DYNID_SRC_OPTIM_AVX512_WARNINGS_INTERNAL_H_

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif

#endif  // DYNID_SRC_OPTIM_AVX512_WARNINGS_INTERNAL_H_
