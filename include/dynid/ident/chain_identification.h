// Identification of a serial chain's base inertial parameters, with per-joint friction
// (Coulomb, viscous, offset) and optional per-joint spring terms k q (Baxter's s1 carries a
// passive spring the URDF omits), from joint torques: τ = W_b(q, q̇, q̈) π_b with W_b the base
// columns of the rbd regressor (Gautier 1990; Khalil & Dombre 2002, ch. 12; rbd/regressor.h,
// rbd/base_parameters.h). Solvers: ordinary least squares (Householder QR), weighted least
// squares with per-joint weights 1/σ_j² from a first OLS pass (Gautier & Poignet 2001), and
// Ceres (optional robust loss; SPARSE_NORMAL_CHOLESKY through SuiteSparse when large).
#ifndef DYNID_IDENT_CHAIN_IDENTIFICATION_H_
#define DYNID_IDENT_CHAIN_IDENTIFICATION_H_

// Needs the rbd module (see src/ident/chain_identification.cpp).
#if __has_include("dynid/rbd/base_parameters.h")

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "dynid/ident/excitation.h"
#include "dynid/ident/joint_module.h"
#include "dynid/rbd/base_parameters.h"
#include "dynid/rbd/model.h"
#include "dynid/rbd/regressor.h"
#include "dynid/stats/metrics.h"

namespace dynid::ident {

// The model being identified: the chain, its regressor columns and its base parameters.
struct ChainModel {
  rbd::Model model;
  rbd::RegressorLayout layout;
  rbd::BaseParameters base;

  // Computes the base parameters of `model` with `layout` (rbd::ComputeBaseParameters).
  ChainModel(rbd::Model model, rbd::RegressorLayout layout,
             const rbd::BaseParameterOptions& base_options = rbd::BaseParameterOptions());
  int nq() const { return model.nq(); }
  int num_base() const { return base.rank; }
  // "base_0", "base_1", …
  std::vector<std::string> BaseNames() const;
};

// Samples × nq each.
struct ChainSamples {
  Eigen::MatrixXd q, qd, qdd, tau;
};

// W_b stacked sample by sample (rows k·nq … k·nq + nq − 1 are sample k): (N nq) × r.
Eigen::MatrixXd StackBaseRegressor(const ChainModel& model, const Eigen::MatrixXd& q,
                                   const Eigen::MatrixXd& qd, const Eigen::MatrixXd& qdd);

// The base regressor as an excitation callback (rows: nq × r).
RegressorFunction BaseRegressorFunction(const ChainModel& model);

// The base regressor and its derivatives with respect to each q_j, q̇_j, q̈_j (forward-mode
// automatic differentiation: the rbd regressor on ceres::Jet<double, 3>, one pass per joint;
// sgn q̇ has derivative 0), for ExcitationCriterionGradient.
//
// coulomb_smoothing = ε > 0 replaces each Coulomb column sgn q̇_j by tanh(q̇_j/ε), with its
// derivative (1 − tanh²)/ε: for an optimiser of the sampled design criterion, where sgn makes
// a jump wherever a joint's velocity changes sign at a sample time (the tanh smoothing of
// Makkar et al., "A new continuously differentiable friction model", 2005). Throws
// dynid::Error for ε < 0 or non-finite ε.
RegressorJacobianFunction BaseRegressorJacobianFunction(const ChainModel& model,
                                                        double coulomb_smoothing = 0.0);

// kConsistent: the full parameters with every body physically consistent (its 4 × 4
// pseudo-inertia positive definite; Wensing, Kim & Slotine, IEEE RA-L 2017) and Coulomb and
// viscous friction positive: the weighted data term of kWeighted plus the entropic (log-det)
// divergence from the URDF's bodies (Lee, Wensing & Park, IEEE T-RO 2020), a convex problem
// solved by damped Newton (ChainIdentificationOptions::prior_weight).
enum class ChainSolver { kOrdinary, kWeighted, kCeres, kConsistent };
// "ols" / "wls" / "ceres" / "consistent".
inline constexpr ChainSolver kAllChainSolvers[] = {ChainSolver::kOrdinary, ChainSolver::kWeighted,
                                                   ChainSolver::kCeres, ChainSolver::kConsistent};
const char* ChainSolverToString(ChainSolver solver);
bool StringToChainSolver(const std::string& name, ChainSolver* solver);

struct ChainIdentificationOptions {
  ChainSolver solver = ChainSolver::kWeighted;
  // Ceres only.
  LossKind loss = LossKind::kNone;
  double loss_scale = 1.0;
  int max_iterations = 100;
  // Ceres uses SPARSE_NORMAL_CHOLESKY (SuiteSparse) from this many stacked rows, DENSE_QR below.
  int sparse_from_rows = 20000;
  // kConsistent only: the weight γ of the prior, in the χ² units of the weighted data term (1:
  // the URDF's bodies count as much as one standard deviation of one torque sample). It decides
  // the directions the data cannot see, and barely moves the ones they can; it is also the
  // barrier that keeps each body inside the consistent set.
  double prior_weight = 1.0;
  // kConsistent only: the part of each body's 10 parameters that is not identified and stays
  // as given (the URDF links welded to the joint's child link: WeldedInertials), 10 nq values
  // or empty (none). The identified rest, the child link itself, is the consistent part.
  Eigen::VectorXd fixed_inertial;

  bool IsValid(std::string* error) const;
};

struct ChainIdentificationSummary {
  std::vector<std::string> joints;        // the chain's joint names
  std::vector<std::string> names;         // base_0 …
  std::vector<std::string> descriptions;  // e.g. "left_s1.I_zz + 0.0729*left_e0.m"
  Eigen::VectorXd values, std_errors;     // π_b and its standard errors
  Eigen::MatrixXd covariance;
  Eigen::VectorXd joint_sigma;       // per joint residual standard deviation of the OLS pass
  FitQuality fit;                    // over all joints and samples (one mean)
  Eigen::VectorXd joint_rmse;        // per joint
  stats::RegressionMetrics metrics;  // per joint MAE, RMSE, R² on the identification data
  bool has_validation = false;
  FitQuality validation;
  stats::RegressionMetrics validation_metrics;
  std::string solver_report;  // Ceres BriefReport, or "ols"/"wls" with the rank
  // kConsistent: the identified full π (values = K π). Otherwise one full π with the same
  // torques (π_2 = 0).
  Eigen::VectorXd full_parameters;

  std::string Report() const;
  // {"parameters": {base_i: {"value", "std_error", "description"}}, "rmse", "r2", …}
  nlohmann::json ToJson() const;
};

// Throws dynid::Error for invalid options, shapes that do not fit the model, or too few samples.
ChainIdentificationSummary IdentifyChain(const ChainModel& model,
                                         const ChainIdentificationOptions& options,
                                         const ChainSamples& samples,
                                         const ChainSamples* validation = nullptr);

// Physical consistency of one body's 10 parameters (rbd order): m > 0 and the rotational
// inertia about the COM, I_O − m S(c)ᵀS(c), positive definite. `why` (may be null) says which
// fails.
bool IsPhysicallyConsistent(const Eigen::Matrix<double, 10, 1>& pi, std::string* why);

// The full parameter vector (dim p) closest to `prior` among those with the base parameters
// π_b, in the norm scaled by `scale` (> 0, dim p): the minimiser of Σ ((π_i − π_0,i)/s_i)²
// subject to K π = π_b, π = π_0 + S² Kᵀ (K S² Kᵀ)⁻¹ (π_b − K π_0). It is the λ → 0 limit of
// min ‖W π − τ‖² + λ ‖S⁻¹(π − π_0)‖²: the same torques as the base fit, the directions the data
// cannot see left at the prior. Throws dynid::Error on sizes that do not fit `base`.
Eigen::VectorXd ClosestFullParameters(const rbd::BaseParameters& base, const Eigen::VectorXd& pi_b,
                                      const Eigen::VectorXd& prior, const Eigen::VectorXd& scale);

// Per body of `model` (loaded from the URDF text `xml`), the parameters of the links welded to
// its joint's child link, in body coordinates: the body's URDF parameters minus the child
// link's own (the part WriteBackInertials keeps). Throws dynid::Error as WriteBackInertials.
Eigen::VectorXd WeldedInertials(const std::string& xml, const rbd::Model& model,
                                const std::string& source);

// Scales for ClosestFullParameters from a model's URDF inertias, per body: its mass for m, its
// mass times 0.1 m for mc_x, mc_y, mc_z, the mean diagonal of its rotational inertia about the
// origin for the six inertia entries (so that a change of each is measured against the size
// of what it changes); 1 for friction and spring parameters and for massless bodies.
Eigen::VectorXd PriorScales(const rbd::Model& model, const rbd::RegressorLayout& layout);

// {"parameters": {name: {"value"}}} for every column of the layout: the file `dynid rbd
// --params` reads (docs/rbd.md).
nlohmann::json ParameterFileJson(const rbd::RegressorLayout& layout, const Eigen::VectorXd& pi);

struct UrdfWriteBack {
  std::string xml;                    // the URDF with the new <inertial> elements
  std::vector<std::string> updated;   // links written
  std::vector<std::string> warnings;  // one per link left unchanged, naming it and why
};

// Writes identified body parameters (π_inertial: 10 per body of `model`, body frames) back
// into the URDF text `xml` that `model` was loaded from. A body is its joint's child link plus
// the links welded to it; their URDF inertias are kept and only the child link's <inertial>
// changes: π_link = π_body,identified − (π_body,URDF − π_link,URDF), written as mass, COM
// origin (rpy 0) and the inertia about the COM. A link whose π_link is not physically
// consistent (IsPhysicallyConsistent) is left unchanged with a warning. Throws dynid::Error
// when the XML does not hold a <link name="…"> of the chain or cannot be parsed.
UrdfWriteBack WriteBackInertials(const std::string& xml, const rbd::Model& model,
                                 const Eigen::VectorXd& pi_inertial, const std::string& source);

}  // namespace dynid::ident

#endif  // __has_include("dynid/rbd/base_parameters.h")
#endif  // DYNID_IDENT_CHAIN_IDENTIFICATION_H_
