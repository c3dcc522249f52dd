// Base (identifiable) parameters of a regressor (Gautier 1990; Khalil & Dombre 2002, §12.5;
// the numerical QR method of Gautier, "Numerical calculation of the base inertial parameters
// of robots", J. Robotic Systems 1991).
//
// Stack the full regressor W (rows: nq per state) over random states, factor it by QR with
// column pivoting, W P = Q [R_1 R_2; 0 R_3], and keep the r columns with |R_ii| > tol |R_11|:
// the independent columns P_1 and dependent ones P_2 satisfy W P_2 = W P_1 β with
// β = R_1⁻¹ R_2, so τ = W π = W_b π_b with W_b = W P_1 and
//   π_b = π_1 + β π_2 = K π          (K is r × p: the combination matrix).
// Identification estimates π_b; FullFromBase gives one full π (π_2 = 0) with the same torques.
#ifndef DYNID_RBD_BASE_PARAMETERS_H_
#define DYNID_RBD_BASE_PARAMETERS_H_

#include "dynid/rbd/eigen.h"

#include <cstdint>
#include <string>
#include <vector>

#include "dynid/rbd/model.h"
#include "dynid/rbd/regressor.h"

namespace dynid::rbd {

struct BaseParameterOptions {
  int num_samples = 50;  // random states stacked (≥ 25)
  // Rank threshold, relative: column k is independent if |R_kk| > tolerance · |R_11|.
  double tolerance = 1e-8;
  std::uint64_t seed = 1;         // of the random states (std::mt19937_64)
  double max_velocity = 2.0;      // q̇ ~ U(−max, max) [rad/s or m/s]
  double max_acceleration = 5.0;  // q̈ ~ U(−max, max)
  // Positions are uniform within the joint limits, or in [−π, π] where a joint has none.

  bool IsValid(std::string* error) const;
};

struct BaseParameters {
  int num_parameters = 0;        // p: columns of the full regressor
  int rank = 0;                  // r: number of base parameters
  std::vector<int> independent;  // P_1: the r full-regressor columns kept, in pivot order
  std::vector<int> dependent;    // P_2: the p − r others, in pivot order
  Eigen::MatrixXd beta;          // r × (p − r): R_1⁻¹ R_2
  Eigen::MatrixXd K;             // r × p: π_b = K π
  Eigen::VectorXd r_diagonal;    // |R_kk| / |R_11|, k = 1..min(rows, p), pivot order
  // Human-readable base parameters, e.g. "left_s1.I_zz + 0.0729*left_e0.m".
  std::vector<std::string> names;

  // π_b = K π (π of dim p).
  Eigen::VectorXd BaseFromFull(const Eigen::VectorXd& pi) const;
  // A full π (dim p) with π_1 = π_b and π_2 = 0; W π = W_b π_b.
  Eigen::VectorXd FullFromBase(const Eigen::VectorXd& pi_b) const;
  // W_b = W P_1: the base-parameter columns of a full regressor block (any number of rows).
  // Throws dynid::Error if W does not have p columns or W_b is not rows × r.
  void SelectColumns(const Eigen::Ref<const Eigen::MatrixXd>& W,
                     Eigen::Ref<Eigen::MatrixXd> W_b) const;
};

// Base parameters of `model` with the regressor columns of `layout`. Throws dynid::Error on
// invalid options or a layout that does not fit the model.
BaseParameters ComputeBaseParameters(const Model& model, const RegressorLayout& layout,
                                     const BaseParameterOptions& options = BaseParameterOptions());

}  // namespace dynid::rbd

#endif  // DYNID_RBD_BASE_PARAMETERS_H_
