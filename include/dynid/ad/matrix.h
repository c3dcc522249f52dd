// The dense matrix types of the ad engine: column-major Eigen matrices and maps over them.
#ifndef DYNID_AD_MATRIX_H_
#define DYNID_AD_MATRIX_H_

// GCC 12 reports false -W(maybe-)uninitialized inside its own AVX-512 intrinsics when Eigen
// is compiled with -march=native (GCC bug 105593); silence it for Eigen's headers only.
#pragma GCC diagnostic push
#if defined(__GNUC__) && !defined(__clang__)  // clang has no -Wmaybe-uninitialized
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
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

}  // namespace dynid::ad

#endif  // DYNID_AD_MATRIX_H_
