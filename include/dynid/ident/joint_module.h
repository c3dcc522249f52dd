// Identification of a single joint module (the joint-module study):
//   I q̈ + τ_f(q̇) (+ offset) = τ    (τ may be a motor current when K_t is absorbed in the
//                                   parameters: then every parameter is in current units)
// with τ_f Coulomb–viscous or Stribeck (friction.h). Solved with Ceres (Levenberg–Marquardt,
// analytic Jacobian, optional Huber/Cauchy loss), standard errors from ceres::Covariance scaled
// by σ² = RSS/(N − p). Coulomb–viscous is linear in its parameters and is also solved by
// Householder QR as a cross-check; Stribeck's linear part (v_s, δ fixed) starts Ceres.
#ifndef DYNID_IDENT_JOINT_MODULE_H_
#define DYNID_IDENT_JOINT_MODULE_H_

#include <Eigen/Core>

#include <string>
#include <vector>

#include "dynid/ident/friction.h"

namespace dynid::ident {

enum class LossKind { kNone, kHuber, kCauchy };
// "none" / "huber" / "cauchy".
inline constexpr LossKind kAllLossKinds[] = {LossKind::kNone, LossKind::kHuber, LossKind::kCauchy};
const char* LossKindToString(LossKind kind);
bool StringToLossKind(const std::string& name, LossKind* kind);

// [model] kind of the identify and excite configurations: an independent joint module per
// joint, or the rigid-body chain of a URDF.
enum class ModelKind { kSingleJoint, kChain };
// "single_joint" / "chain".
inline constexpr ModelKind kAllModelKinds[] = {ModelKind::kSingleJoint, ModelKind::kChain};
const char* ModelKindToString(ModelKind kind);
bool StringToModelKind(const std::string& name, ModelKind* kind);

struct JointModuleOptions {
  FrictionKind friction = FrictionKind::kCoulombViscous;
  bool offset = false;  // constant torque offset (sensor bias, gravity of an unbalanced link)
  SignOptions sign;
  LossKind loss = LossKind::kNone;
  double loss_scale = 1.0;  // Huber/Cauchy scale in torque units (residual size where it bends)
  int max_iterations = 200;
  double function_tolerance = 1e-14;
  double gradient_tolerance = 1e-16;
  double parameter_tolerance = 1e-14;
  // Stribeck start: v_s by a log-spaced grid of `stribeck_grid` values over
  // [1e-3, 1]·max|q̇| (each solved linearly with δ = delta_initial), unless v_s_initial > 0.
  double v_s_initial = 0.0;
  double delta_initial = 2.0;
  int stribeck_grid = 30;
  // Covariance: parameters whose reciprocal condition number falls below this are reported
  // as not estimable (Covariance::Compute fails and the identification throws).
  double min_reciprocal_condition_number = 1e-14;

  bool IsValid(std::string* error) const;
};

// One record of the joint: velocity, acceleration and torque (or current), equal lengths.
struct JointModuleSamples {
  Eigen::VectorXd qd;
  Eigen::VectorXd qdd;
  Eigen::VectorXd tau;
};

// Parameter names in the order of the parameter vector for these options:
// I, f_c, [f_s], f_v, [v_s, delta], [offset].
std::vector<std::string> JointModuleParameterNames(const JointModuleOptions& options);

// Model torque for each sample with parameters `theta` (order of JointModuleParameterNames).
Eigen::VectorXd PredictJointModule(const JointModuleOptions& options, const Eigen::VectorXd& theta,
                                   const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd);

// Analytic Jacobian ∂τ̂/∂θ (N × p) of PredictJointModule, the one Ceres uses.
Eigen::MatrixXd JointModuleJacobian(const JointModuleOptions& options, const Eigen::VectorXd& theta,
                                    const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd);

// Linear-in-the-parameters regressor for Coulomb–viscous, or for Stribeck with v_s and δ fixed
// (columns I, f_c, f_s, f_v, [offset]; algorithms.md section 6).
Eigen::MatrixXd JointModuleRegressor(const JointModuleOptions& options, const Eigen::VectorXd& qd,
                                     const Eigen::VectorXd& qdd, double v_s = 1.0,
                                     double delta = 1.0);

struct FitQuality {
  double rmse = 0.0;
  double r2 = 0.0;  // 1 − Σ(τ − τ̂)² / Σ(τ − mean τ)²
  Eigen::Index num_samples = 0;
};
FitQuality EvaluateFit(const Eigen::VectorXd& tau, const Eigen::VectorXd& tau_hat);

struct JointModuleSummary {
  std::vector<std::string> names;
  Eigen::VectorXd values;      // estimates
  Eigen::VectorXd std_errors;  // sqrt(diag(covariance))
  Eigen::MatrixXd covariance;  // σ² (JᵀJ)⁻¹ at the solution (Ceres Covariance)
  double rss = 0.0;            // Σ r² on the identification data (no robust loss)
  double sigma2 = 0.0;         // rss / (N − p)
  FitQuality fit;              // on the identification data
  bool has_validation = false;
  FitQuality validation;
  // Linear models only: the Householder QR solution and its standard errors (cross-check).
  bool has_least_squares = false;
  Eigen::VectorXd ls_values;
  Eigen::VectorXd ls_std_errors;
  // Ceres.
  std::string ceres_report;  // Solver::Summary::BriefReport()
  std::string termination;   // CONVERGENCE, NO_CONVERGENCE, ...
  int iterations = 0;
  bool converged = false;
  double initial_cost = 0.0;
  double final_cost = 0.0;

  // Several lines: Ceres report, parameter table with standard errors, RMSE and R².
  std::string Report() const;
};

// Identifies the joint module. `validation` may be null. Throws dynid::Error for invalid
// options, mismatched sample lengths, too few samples or a singular covariance.
JointModuleSummary IdentifyJointModule(const JointModuleOptions& options,
                                       const JointModuleSamples& samples,
                                       const JointModuleSamples* validation = nullptr);

}  // namespace dynid::ident

#endif  // DYNID_IDENT_JOINT_MODULE_H_
