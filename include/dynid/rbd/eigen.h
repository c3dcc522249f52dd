// The Eigen headers of the rbd module. GCC 12 reports false -Wmaybe-uninitialized inside its
// own AVX-512 intrinsics when Eigen is compiled with -march=native (GCC bug 105593); the
// diagnostic is silenced for Eigen's headers only (include this before any other Eigen header).
#ifndef DYNID_RBD_EIGEN_H_
#define DYNID_RBD_EIGEN_H_

#pragma GCC diagnostic push
#if defined(__GNUC__) && !defined(__clang__)  // clang has no -Wmaybe-uninitialized
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/QR>
#pragma GCC diagnostic pop

#endif  // DYNID_RBD_EIGEN_H_
