#include "dynid/nn/gru_stability.h"

#include <fmt/format.h>

#include <cmath>

#include "dynid/ad/ops.h"
#include "dynid/core/error.h"

namespace dynid::nn {
namespace {

double InfNorm(const Eigen::MatrixXd& m) { return m.cwiseAbs().rowwise().sum().maxCoeff(); }
double Sigmoid(double a) { return 1.0 / (1.0 + std::exp(-a)); }

void CheckShapes(Eigen::Index w_rows, Eigen::Index u_rows, Eigen::Index u_cols, Eigen::Index b_rows,
                 Eigen::Index b_cols) {
  if (u_rows != 3 * u_cols || w_rows != u_rows || b_rows != u_rows || b_cols != 1) {
    throw Error(
        fmt::format("GRU stability: expected W 3n x n_in, U 3n x n, b 3n x 1; got W with "
                    "{} rows, U {}x{}, b {}x{}",
                    w_rows, u_rows, u_cols, b_rows, b_cols));
  }
}

}  // namespace

GruStabilityBounds ComputeGruStability(const Eigen::MatrixXd& W, const Eigen::MatrixXd& U,
                                       const Eigen::MatrixXd& b) {
  CheckShapes(W.rows(), U.rows(), U.cols(), b.rows(), b.cols());
  const Eigen::Index n = U.cols();
  auto gate = [&](int g) {
    Eigen::MatrixXd m(n, W.cols() + n + 1);
    m << W.middleRows(g * n, n), U.middleRows(g * n, n), b.middleRows(g * n, n);
    return InfNorm(m);
  };
  GruStabilityBounds s;
  s.sigma_z = Sigmoid(gate(0));
  s.sigma_r = Sigmoid(gate(1));
  s.phi_h = std::tanh(gate(2));
  const double uz = InfNorm(U.middleRows(0, n));
  const double ur = InfNorm(U.middleRows(n, n));
  const double uh = InfNorm(U.middleRows(2 * n, n));
  s.nu_iss = uh * s.sigma_r - 1.0;
  // 1 / (1 − σ(a)) = 1 + e^a: finite up to a ≈ 709, where 1 − σ(a) has long rounded to 0
  // (trained gates reach a ≈ 40, and the quotient would be reported as infinite).
  s.nu_diss =
      uh * (0.25 * ur + s.sigma_r) + 0.25 * (1.0 + s.phi_h) * (1.0 + std::exp(gate(0))) * uz - 1.0;
  return s;
}

template <typename Scalar>
ad::Var<Scalar> GruStabilityResidual(const ad::Var<Scalar>& W, const ad::Var<Scalar>& U,
                                     const ad::Var<Scalar>& b, bool diss) {
  CheckShapes(W.rows(), U.rows(), U.cols(), b.rows(), b.cols());
  ad::Tape<Scalar>& tape = *U.tape();
  const int n = U.cols();
  auto gate_norm = [&](int g) {
    ad::Var<Scalar> m =
        ad::ConcatCols(ad::ConcatCols(ad::SliceRows(W, g * n, n), ad::SliceRows(U, g * n, n)),
                       ad::SliceRows(b, g * n, n));
    return ad::InfNorm(m);
  };
  const ad::Var<Scalar> one = tape.Filled(1, 1, static_cast<Scalar>(1));
  const ad::Var<Scalar> uh = ad::InfNorm(ad::SliceRows(U, 2 * n, n));
  const ad::Var<Scalar> sigma_r = ad::Sigmoid(gate_norm(1));
  if (!diss) return ad::Sub(ad::Mul(uh, sigma_r), one);
  const ad::Var<Scalar> ur = ad::InfNorm(ad::SliceRows(U, n, n));
  const ad::Var<Scalar> uz = ad::InfNorm(ad::SliceRows(U, 0, n));
  const ad::Var<Scalar> phi_h = ad::Tanh(gate_norm(2));
  // 1 / (1 − σ(a)) = 1 + e^a.
  const ad::Var<Scalar> inv_one_minus_sigma_z = ad::Add(ad::Exp(gate_norm(0)), one);
  const ad::Var<Scalar> first =
      ad::Mul(uh, ad::Add(ad::Scale(ur, static_cast<Scalar>(0.25)), sigma_r));
  const ad::Var<Scalar> second = ad::Scale(
      ad::Mul(ad::Mul(ad::Add(phi_h, one), inv_one_minus_sigma_z), uz), static_cast<Scalar>(0.25));
  return ad::Sub(ad::Add(first, second), one);
}

template ad::Var<float> GruStabilityResidual<float>(const ad::Var<float>&, const ad::Var<float>&,
                                                    const ad::Var<float>&, bool);
template ad::Var<double> GruStabilityResidual<double>(const ad::Var<double>&,
                                                      const ad::Var<double>&,
                                                      const ad::Var<double>&, bool);

}  // namespace dynid::nn
