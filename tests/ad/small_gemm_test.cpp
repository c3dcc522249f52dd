// SmallGemm (the recurrent kernels' products) against a double-precision Eigen product, for
// float (the AVX-512 micro-kernel when the build has it) and double (Eigen), over row counts
// that exercise every tile and masked tail (1..130, the kernel's tiles are 48/32/16 rows × 8/4/1
// columns), both operand layouts of B, accumulation, and column strides larger than the rows.
#include "ad/small_gemm.h"

#include <random>
#include <type_traits>
#include <vector>

#include <gtest/gtest.h>

#include "test_seed.h"

namespace dynid::ad::internal {
namespace {

using testing_util::RandomMatrix;

template <typename Scalar>
void ExpectProduct(std::mt19937_64& rng, int M, int N, int K, bool b_transposed, bool accumulate) {
  // A lives in a taller buffer (column stride M + 3), as U's row blocks do.
  const Eigen::MatrixXd A_buf = RandomMatrix(rng, M + 3, K);
  const Eigen::MatrixXd A = A_buf.topRows(M);
  const Eigen::MatrixXd B = RandomMatrix(rng, K, N);
  const Eigen::MatrixXd C0 = RandomMatrix(rng, M + 2, N);
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  const Matrix a = A_buf.cast<Scalar>();
  // b_transposed: B is stored as its transpose (N×K column-major), strides (N, 1).
  const Matrix b = b_transposed ? Matrix(B.transpose().cast<Scalar>()) : Matrix(B.cast<Scalar>());
  Matrix c = C0.cast<Scalar>();
  SmallGemm<Scalar>(M, N, K, a.data(), a.rows(), b.data(), b_transposed ? N : 1,
                    b_transposed ? 1 : K, c.data(), c.rows(), accumulate);
  Eigen::MatrixXd expected = C0;
  expected.topRows(M) =
      (accumulate ? Eigen::MatrixXd(C0.topRows(M)) : Eigen::MatrixXd::Zero(M, N)) + A * B;
  // float: K products of |terms| <= 1 each, rounding ~ K · 2^-24 relative.
  const double tol = std::is_same_v<Scalar, float> ? 1e-6 * (K + 1) : 1e-13 * (K + 1);
  const double err = (c.template cast<double>() - expected).cwiseAbs().maxCoeff();
  EXPECT_LT(err, tol) << "M " << M << " N " << N << " K " << K << " transposed B " << b_transposed
                      << " accumulate " << accumulate;
}

TEST(SmallGemmTest, EqualsEigenOverTileShapes) {
  std::mt19937_64 rng(testing_util::TestSeed());
  for (int M : {1, 5, 15, 16, 17, 31, 32, 33, 47, 48, 49, 64, 95, 128, 130, 192}) {
    for (int N : {1, 3, 4, 7, 8, 13, 14, 32}) {
      for (int K : {1, 14, 64}) {
        for (bool transposed : {false, true}) {
          for (bool accumulate : {false, true}) {
            ExpectProduct<float>(rng, M, N, K, transposed, accumulate);
            ExpectProduct<double>(rng, M, N, K, transposed, accumulate);
          }
        }
      }
    }
  }
}

TEST(SmallGemmTest, EmptyInnerDimensionZeroesOrKeeps) {
  Eigen::MatrixXf c = Eigen::MatrixXf::Constant(3, 2, 5.0f);
  SmallGemm<float>(3, 2, 0, nullptr, 3, nullptr, 1, 0, c.data(), 3, true);
  EXPECT_EQ(c, Eigen::MatrixXf::Constant(3, 2, 5.0f));
  SmallGemm<float>(3, 2, 0, nullptr, 3, nullptr, 1, 0, c.data(), 3, false);
  EXPECT_EQ(c, Eigen::MatrixXf::Zero(3, 2));
}

}  // namespace
}  // namespace dynid::ad::internal
