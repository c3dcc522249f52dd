// Input-to-state stability residuals of a GRU (Bonassi, Farina & Scattolini 2021, in the form
// of algorithms.md section 1: reset applied before the recurrent product; ‖·‖∞ the induced
// infinity norm, i.e. the maximum absolute ROW sum, of the gate matrices side by side):
//   σ̄_z = σ(‖[W_z U_z b_z]‖∞), σ̄_r = σ(‖[W_r U_r b_r]‖∞), φ̄_h = tanh(‖[W_h U_h b_h]‖∞)
//   ν_ISS  = ‖U_h‖∞ σ̄_r − 1
//   ν_δISS = ‖U_h‖∞ (¼‖U_r‖∞ + σ̄_r) + ¼ (1 + φ̄_h)/(1 − σ̄_z) ‖U_z‖∞ − 1
// The GRU is ISS (δISS) when the residual is negative. The BRNN study's paper misprints the
// δISS bound; this follows the original.
#ifndef DYNID_NN_GRU_STABILITY_H_
#define DYNID_NN_GRU_STABILITY_H_

#include <Eigen/Core>

#include "dynid/ad/tape.h"

namespace dynid::nn {

struct GruStabilityBounds {
  double sigma_z = 0.0;  // σ̄_z
  double sigma_r = 0.0;  // σ̄_r
  double phi_h = 0.0;    // φ̄_h
  double nu_iss = 0.0;
  double nu_diss = 0.0;
};

// W: 3n × n_in = [W_z; W_r; W_h], U: 3n × n, b: 3n × 1 (the ad fused-GRU layout).
GruStabilityBounds ComputeGruStability(const Eigen::MatrixXd& W, const Eigen::MatrixXd& U,
                                       const Eigen::MatrixXd& b);

// The residual (ν_ISS, or ν_δISS when `diss`) as a differentiable 1 × 1 Var of W, U, b, for
// the training penalty λ·max(ν + ε, 0). Uses 1/(1 − σ(a)) = 1 + e^a to avoid a division.
template <typename Scalar>
ad::Var<Scalar> GruStabilityResidual(const ad::Var<Scalar>& W, const ad::Var<Scalar>& U,
                                     const ad::Var<Scalar>& b, bool diss);

}  // namespace dynid::nn

#endif  // DYNID_NN_GRU_STABILITY_H_
