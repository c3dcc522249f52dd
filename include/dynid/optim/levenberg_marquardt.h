// Levenberg–Marquardt for nonlinear least squares in double precision.
//
// Default mode: MATLAB `trainlm` semantics (Hagan & Menhaj 1994, "Training feedforward networks
// with the Marquardt algorithm", IEEE Trans. Neural Networks 5(6)): per epoch
//   dw = −(JᵀJ + μI)⁻¹ Jᵀe,  accept if the MSE decreased (μ ← μ·mu_dec), else μ ← μ·mu_inc and
//   retry while μ ≤ mu_max,
// with MATLAB's stopping rules (goal, epochs, min_grad, mu_max, max_fail validation stop).
//
// Scaled mode (ScaledLevenbergMarquardtOptions()): Marquardt's diagonal scaling
// (Marquardt 1963, SIAM J. Appl. Math. 11(2)), damping μ·diag(JᵀJ), with the gain-ratio μ update
// of Madsen, Nielsen & Tingleff 2004, "Methods for non-linear least squares problems", eq. 3.16,
// and Ceres-style relative stopping tolerances. Better for general problems (NIST StRD) whose
// parameters differ by orders of magnitude in scale.
//
// See docs/optimizers.md.
#ifndef DYNID_OPTIM_LEVENBERG_MARQUARDT_H_
#define DYNID_OPTIM_LEVENBERG_MARQUARDT_H_

#include <string>
#include <vector>

#include <Eigen/Core>

#include "dynid/optim/least_squares_problem.h"

namespace dynid::optim {

// The matrix D in (JᵀJ + μD) dw = −Jᵀe.
enum class DampingType {
  kIdentity,          // D = I (Levenberg 1944; MATLAB trainlm)
  kJacobianDiagonal,  // D = diag(JᵀJ), clamped to [min_diagonal, max_diagonal] (Marquardt 1963)
};
const char* DampingTypeToString(DampingType type);
// Returns false if `value` names no type ("identity", "jacobian_diagonal").
bool StringToDampingType(const std::string& value, DampingType* type);

// How μ changes after a trial step.
enum class MuUpdateType {
  kFactors,    // accept: μ ← max(μ·mu_dec, mu_min); reject: μ ← μ·mu_inc (trainlm)
  kGainRatio,  // accept: μ ← max(μ·max(1/3, 1 − (2ρ − 1)³), mu_min), ν ← 2;
               // reject: μ ← μ·ν, ν ← 2ν (Madsen, Nielsen & Tingleff 2004, eq. 3.16)
};
const char* MuUpdateTypeToString(MuUpdateType type);
// Returns false if `value` names no type ("factors", "gain_ratio").
bool StringToMuUpdateType(const std::string& value, MuUpdateType* type);

struct LevenbergMarquardtOptions {
  // ---- trainlm parameters (MATLAB names and defaults) ----
  // Maximum number of epochs (one epoch = one accepted step, or the trials that failed to find
  // one).
  int epochs = 1000;
  // Stop when the performance (MSE over all residuals) is ≤ goal.
  double goal = 0.0;
  // Stop after this many epochs in a row in which the validation MSE rose above its best.
  int max_fail = 6;
  // Stop when ‖Jᵀe‖₂ < min_grad (absolute; set 0 to disable).
  double min_grad = 1e-7;
  // Initial μ and its factors.
  double mu = 1e-3;
  double mu_dec = 0.1;
  double mu_inc = 10.0;
  // Stop when μ exceeds this (no step can decrease the error any more).
  double mu_max = 1e10;
  // Floor on μ after a decrease; MATLAB's trainlm clamps at 1e-20 (mu = max(mu*mu_dec, 1e-20)).
  double mu_min = 1e-20;

  // ---- general-purpose extensions (defaults keep trainlm behaviour) ----
  DampingType damping = DampingType::kIdentity;
  MuUpdateType mu_update = MuUpdateType::kFactors;
  // Clamp on diag(JᵀJ) for kJacobianDiagonal, as Ceres's min_lm_diagonal / max_lm_diagonal: a
  // zero column would otherwise get no damping at all.
  double min_diagonal = 1e-6;
  double max_diagonal = 1e32;
  // Accept a trial only if the gain ratio ρ (actual / predicted decrease) exceeds this; trainlm
  // accepts any decrease (0), Ceres requires 1e-3 (min_relative_decrease).
  double min_relative_decrease = 0.0;
  // Stop when an accepted step lowers the MSE by at most function_tolerance·MSE (relative
  // decrease, as Ceres's function_tolerance). 0 disables.
  double function_tolerance = 0.0;
  // Stop when a trial step has ‖dw‖ ≤ parameter_tolerance·(‖w‖ + parameter_tolerance)
  // (as Ceres's parameter_tolerance). 0 disables.
  double parameter_tolerance = 0.0;

  // With a validation function: return the weights of the best validation MSE on every stop
  // (MATLAB returns its `best` network); otherwise the last accepted weights.
  bool return_best_validation_weights = true;
  // Record per-epoch history in the summary.
  bool record_history = true;

  // Returns false and sets *error (if not null) to a one-line reason when an option is invalid.
  bool IsValid(std::string* error) const;
};

// Recommended settings for general nonlinear least squares, Ceres Solver 2.1's LM defaults mapped
// onto μ = 1/trust-region radius: Marquardt diagonal scaling, gain-ratio μ update,
// μ₀ = 1e-4 (initial radius 1e4), mu_min = 1e-16 (max radius 1e16), mu_max = 1e32 (min radius
// 1e-32), min_relative_decrease 1e-3, function_tolerance 1e-6, parameter_tolerance 1e-8, and no
// absolute gradient stop (min_grad = 0).
LevenbergMarquardtOptions ScaledLevenbergMarquardtOptions();

enum class TerminationType {
  kGoalMet,             // MSE ≤ goal
  kMaxEpochs,           // epochs reached
  kMinGradient,         // ‖Jᵀe‖₂ < min_grad
  kMaxMu,               // μ > mu_max
  kValidationStop,      // max_fail validation failures in a row
  kFunctionTolerance,   // relative MSE decrease ≤ function_tolerance
  kParameterTolerance,  // relative step ≤ parameter_tolerance
  kFailure,             // the residuals could not be evaluated at the initial point
};
const char* TerminationTypeToString(TerminationType type);
// Returns false if `value` names no type (e.g. "GOAL_MET", "VALIDATION_STOP").
bool StringToTerminationType(const std::string& value, TerminationType* type);

// One row per epoch, epoch 0 being the initial point (as MATLAB's training record `tr`).
struct LevenbergMarquardtEpoch {
  int epoch = 0;
  double performance = 0.0;             // training MSE after the epoch
  double validation_performance = 0.0;  // NaN without a validation function
  double mu = 0.0;                      // μ after the epoch
  double gradient_norm = 0.0;           // ‖Jᵀe‖₂ at the weights after the epoch
  int num_trials = 0;                   // linear solves tried in the epoch (0 for epoch 0)
  int validation_failures = 0;          // consecutive validation failures after the epoch
};

struct LevenbergMarquardtSummary {
  TerminationType termination_type = TerminationType::kFailure;
  std::string message;
  int num_epochs = 0;                // epochs run (last history row's epoch)
  int num_residual_evaluations = 0;  // training Evaluate calls without Jacobian
  int num_jacobian_evaluations = 0;  // training Evaluate calls with Jacobian
  double initial_performance = 0.0;  // MSE at the initial weights
  double final_performance = 0.0;    // training MSE at the returned weights
  double final_gradient_norm = 0.0;  // ‖Jᵀe‖₂ at the last accepted weights
  double final_mu = 0.0;
  bool has_validation = false;
  double best_validation_performance = 0.0;  // NaN without validation
  int best_validation_epoch = 0;
  double wall_time_seconds = 0.0;
  std::vector<LevenbergMarquardtEpoch> history;  // empty unless options.record_history

  // True when the termination is a convergence or a user-set limit, not a failure.
  bool IsSolutionUsable() const { return termination_type != TerminationType::kFailure; }
  std::string BriefReport() const;
  std::string FullReport() const;
};

// Minimises the mean of squared residuals of problem.residuals over *w, starting from *w.
// Throws dynid::Error for invalid options, a null residual function, or sizes that disagree;
// numerical failure at the initial point is reported as TerminationType::kFailure (w unchanged).
void Solve(const LevenbergMarquardtOptions& options, const LeastSquaresProblem& problem,
           Eigen::VectorXd* w, LevenbergMarquardtSummary* summary);

}  // namespace dynid::optim

#endif  // DYNID_OPTIM_LEVENBERG_MARQUARDT_H_
