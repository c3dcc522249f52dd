// Optimal excitation design (Swevers et al. 1997; Park 2006; algorithms.md section 4): choose
// the Fourier coefficients of a periodic trajectory that make the stacked regressor
// W = [Y(q(t_k), q̇(t_k), q̈(t_k))]_k well conditioned, subject to joint position, velocity
// and acceleration limits checked on a dense time grid (NLopt inequality constraints).
// Two stages: a global one (GN_ISRES inside coefficient bounds, or a multistart of the local
// solver from random feasible points) and a local constrained one (LN_COBYLA, or gradient-based
// LD_SLSQP / LD_MMA with forward-difference gradients). The regressor is a callback, so the
// same code designs trajectories for a single joint's friction model and for an rbd chain's
// base regressor.
#ifndef DYNID_IDENT_EXCITATION_H_
#define DYNID_IDENT_EXCITATION_H_

#include <Eigen/Core>

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "dynid/ident/fourier_trajectory.h"

namespace dynid::ident {

// Writes the regressor rows (any number r of rows × p parameters, fixed across calls) of one
// state. \param[in] q, qd, qdd joint position, velocity, acceleration (dim = joints).
using RegressorFunction = std::function<void(const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                                             const Eigen::VectorXd& qdd, Eigen::MatrixXd* rows)>;

// The regressor rows and their derivatives: d_rows (3·dim entries, each rows-sized) holds
// ∂rows/∂q_j at j, ∂rows/∂q̇_j at dim + j and ∂rows/∂q̈_j at 2 dim + j (dim = joints).
using RegressorJacobianFunction = std::function<void(
    const Eigen::VectorXd& q, const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd,
    Eigen::MatrixXd* rows, std::vector<Eigen::MatrixXd>* d_rows)>;

enum class ExcitationCriterion {
  kConditionNumber,  // cond of W with unit-norm columns (scale-free across parameters)
  kLogDet,           // −log det(WᵀW / rows), D-optimality of the information matrix
};
// "cond" / "logdet".
inline constexpr ExcitationCriterion kAllExcitationCriteria[] = {
    ExcitationCriterion::kConditionNumber, ExcitationCriterion::kLogDet};
const char* ExcitationCriterionToString(ExcitationCriterion criterion);
bool StringToExcitationCriterion(const std::string& name, ExcitationCriterion* criterion);

// The global stage of OptimizeExcitation: NLopt's GN_ISRES, a multistart of the local
// algorithm from the best random starts, or none. Names "GN_ISRES", "multistart", "none".
enum class GlobalStage { kIsres, kMultistart, kNone };
inline constexpr GlobalStage kAllGlobalStages[] = {GlobalStage::kIsres, GlobalStage::kMultistart,
                                                   GlobalStage::kNone};
const char* GlobalStageToString(GlobalStage stage);
bool StringToGlobalStage(const std::string& name, GlobalStage* stage);

// The NLopt local algorithms OptimizeExcitation runs, named as NLopt names them ("LN_COBYLA",
// "LD_SLSQP", "LD_MMA", "LN_BOBYQA", "LN_SBPLX", "LN_NELDERMEAD"; "none": no local stage).
enum class LocalAlgorithm { kNone, kCobyla, kSlsqp, kMma, kBobyqa, kSbplx, kNelderMead };
// The algorithms of a local or polish stage, in the order of docs/identification.md ("none",
// no stage, is a choice of the local stage only: kAllLocalStages).
inline constexpr LocalAlgorithm kAllLocalAlgorithms[] = {
    LocalAlgorithm::kCobyla, LocalAlgorithm::kSlsqp, LocalAlgorithm::kMma,
    LocalAlgorithm::kBobyqa, LocalAlgorithm::kSbplx, LocalAlgorithm::kNelderMead};
inline constexpr LocalAlgorithm kAllLocalStages[] = {
    LocalAlgorithm::kCobyla, LocalAlgorithm::kSlsqp, LocalAlgorithm::kMma,
    LocalAlgorithm::kBobyqa, LocalAlgorithm::kSbplx, LocalAlgorithm::kNelderMead,
    LocalAlgorithm::kNone};
const char* LocalAlgorithmToString(LocalAlgorithm algorithm);
bool StringToLocalAlgorithm(const std::string& name, LocalAlgorithm* algorithm);

// The local algorithms that take no constraints (LN_BOBYQA, LN_SBPLX, LN_NELDERMEAD): they
// run in the formulation "scaled" (ExcitationOptions::formulation, polish_algorithm).
bool IsUnconstrainedAlgorithm(LocalAlgorithm algorithm);

// How the limits reach the optimiser (ExcitationOptions::formulation); names "constrained",
// "linear", "scaled".
enum class ExcitationFormulation { kConstrained, kLinear, kScaled };
inline constexpr ExcitationFormulation kAllExcitationFormulations[] = {
    ExcitationFormulation::kConstrained, ExcitationFormulation::kLinear,
    ExcitationFormulation::kScaled};
const char* ExcitationFormulationToString(ExcitationFormulation formulation);
bool StringToExcitationFormulation(const std::string& name, ExcitationFormulation* formulation);

struct JointLimits {
  Eigen::VectorXd q_min, q_max;  // [rad]
  Eigen::VectorXd qd_max;        // |q̇| bound [rad/s]
  Eigen::VectorXd qdd_max;       // |q̈| bound [rad/s²]

  bool IsValid(int dof, std::string* error) const;
};

struct ExcitationOptions {
  int harmonics = 5;            // N
  double period = 10.0;         // T_f [s]
  int criterion_samples = 100;  // regressor evaluations over one period
  int constraint_samples = 0;   // limit checks over one period; 0 → 40 N
  ExcitationCriterion criterion = ExcitationCriterion::kConditionNumber;
  GlobalStage global_algorithm = GlobalStage::kIsres;
  // LN_COBYLA, LD_SLSQP, LD_MMA, none; with formulation kScaled also the unconstrained
  // derivative-free LN_BOBYQA, LN_SBPLX, LN_NELDERMEAD.
  LocalAlgorithm local_algorithm = LocalAlgorithm::kCobyla;
  // kConstrained: the limits are NLopt inequality constraints (per joint the largest excess
  // over the constraint grid). kLinear: every limit at every constraint-grid point is its own
  // inequality, linear in the coefficients (q, q̇, q̈ are), with its exact gradient; with a
  // regressor Jacobian (OptimizeExcitation's last argument) the LD_ algorithms get the
  // criterion's analytic gradient (ExcitationCriterionGradient). kScaled: no constraints; the
  // optimiser moves freely and every candidate is scaled about its start onto 99.9% of the
  // limits on the 4× denser grid that results are checked on (ScaleIntoLimits with grow)
  // before the criterion is evaluated, so every evaluated trajectory is feasible, touches a
  // limit and is the one returned (the random starts are scaled onto the limits too).
  ExcitationFormulation formulation = ExcitationFormulation::kConstrained;
  // The optimisers minimise log(criterion) (cond only; a monotone change that makes the
  // landscape of a condition number closer to quadratic for BOBYQA's models).
  bool log_criterion = false;
  // Local runs from the best `local_starts` random starts (the global stage's result first);
  // the best result is kept.
  int local_starts = 1;
  // Initial step of the local algorithm as a fraction of each coefficient's bound width
  // (±q̇_max); 0 leaves NLopt's default.
  double initial_step = 0.0;
  int global_evaluations = 3000;
  int local_evaluations = 3000;        // per local run
  int multistart_points = 5;           // local runs of the "multistart" global stage
  int random_starts = 20;              // random feasible trajectories drawn; the best one starts
  double constraint_tolerance = 1e-8;  // on the normalised constraints
  unsigned seed = 1;
  // The start (rest) position q_s — equivalently the offsets q0 — is a design variable within
  // each joint's range instead of the fixed q_start; the design vector is then
  // [free coefficients, q_s] (DesignVector). The random starts draw q_s uniformly inside the
  // ranges before their coefficients are scaled onto the limits about it.
  bool free_offsets = false;
  // Continuation on a smooth surrogate of cond before the true criterion (criterion "cond"):
  // each local run first minimises, for each p in turn, the log of the p-norm condition number
  // SoftConditionNumber (→ cond as p → ∞; cond itself is non-smooth where the extreme
  // eigenvalues coalesce), then polishes on the true criterion; local_evaluations per stage.
  std::vector<double> continuation;
  // > 0: after the local stage (and the hops) the best design gets one more local run of the
  // true criterion with this many evaluations (the result is kept only if it is better).
  int polish_evaluations = 0;
  // The polish run's algorithm; unset: local_algorithm (in the configured formulation). The
  // derivative-free unconstrained LN_BOBYQA, LN_SBPLX and LN_NELDERMEAD polish in the
  // formulation kScaled whatever `formulation` is: every candidate is scaled onto the limits
  // and the criterion is the exact one, without smoothed gradients. With Coulomb friction the
  // sampled criterion jumps wherever a joint's velocity changes sign at a criterion sample
  // (sgn q̇); a gradient-based run stops at such an edge, a direct search steps across it.
  // initial_step applies to it as to the local runs.
  std::optional<LocalAlgorithm> polish_algorithm;
  // Monotonic basin hopping (Wales & Doye 1997; Leary 2000) after the local stage: `hops`
  // times, the best design so far is perturbed (each joint's free coefficients by up to
  // ±hop_size of that joint's largest one, its start by up to ±hop_size of half its swing;
  // uniformly), each joint is scaled back inside its limits, and the design gets one local run
  // (the stages of hop_continuation, then the true criterion; local_evaluations each); the
  // result replaces the best only if it is better. The multistart local runs end in distinct
  // basins; hopping searches the neighbourhood of the best one.
  int hops = 0;
  double hop_size = 0.1;
  // Hops per round: each round perturbs the best design so far hop_round times (one draw after
  // the other) and runs them concurrently (threads); the best design is updated after the round.
  int hop_round = 2;
  // > 0: a hop perturbs this many joints (drawn at random) and leaves the others; 0: all.
  int hop_joints = 0;
  std::vector<double> hop_continuation;  // soft-cond powers of each hop's run; may be empty

  // Threads of the local runs and hops (OptimizeExcitation with regressor factories).
  int threads = 1;

  bool IsValid(std::string* error) const;
};

struct ExcitationSummary {
  FourierTrajectory trajectory;
  double start_criterion = 0.0;   // best of the random feasible starts (the baseline)
  int random_starts = 0;          // how many were drawn
  double global_criterion = 0.0;  // after the global stage
  double local_criterion = 0.0;   // after the local stage (before hops and polish)
  double final_criterion = 0.0;
  // Largest normalised constraint of the result on a 4× denser grid (≤ 0: within limits).
  double max_violation = 0.0;
  int evaluations = 0;
  double seconds = 0.0;
  std::string global_result, local_result;  // NLopt result names
  std::vector<double> local_criteria;       // criterion after each local run, in order
  std::string polish_result;                // empty without polish_evaluations
  std::string polish_algorithm;             // the polish run's algorithm
  double polish_criterion = 0.0;            // criterion after the polish run
  std::vector<double> hop_criteria;         // criterion after each hop's local run, in order
  std::string hop_result;                   // NLopt result names of the hops' runs

  std::string Report(ExcitationCriterion criterion) const;
};

// The eigenvalues (ascending) and eigenvectors of the column-scaled information matrix W̃ᵀW̃ of
// `samples` states over one period (cond = sqrt(λ_max/λ_min); the eigenvalues sum to the
// number of columns): the eigenvector of λ_min is the parameter combination the trajectory
// excites least. Throws dynid::Error if a column of W is zero.
struct InformationSpectrum {
  Eigen::VectorXd lambda;
  Eigen::MatrixXd V;  // columns: eigenvectors, in the order of lambda
};
InformationSpectrum ScaledInformationSpectrum(const FourierTrajectory& trajectory,
                                              const RegressorFunction& regressor, int samples);

// Throws dynid::Error for invalid options/limits or a q_start outside the limits. `jacobian`
// (may be null) gives the LD_ local algorithms analytic gradients with formulation "linear";
// without it they use forward differences of the criterion. Runs on one thread (the callbacks
// may keep a workspace): options.threads > 1 needs the overload below.
ExcitationSummary OptimizeExcitation(const ExcitationOptions& options, const JointLimits& limits,
                                     const Eigen::VectorXd& q_start,
                                     const RegressorFunction& regressor,
                                     const RegressorJacobianFunction* jacobian = nullptr);

// Each call makes a callback with its own workspace, one per thread.
using RegressorFactory = std::function<RegressorFunction()>;
using RegressorJacobianFactory = std::function<RegressorJacobianFunction()>;

// As above on options.threads threads: the local runs from the random starts (and of the
// multistart stage), and the hops of a round, run concurrently, each with the callbacks of
// its thread. The result does not depend on the number of threads. `polish_jacobian` (may
// be null: the local runs' Jacobian) is the one of the polish run (polish_evaluations), e.g.
// with less smoothing than the local runs (coulomb_smoothing of dynid excite).
ExcitationSummary OptimizeExcitation(const ExcitationOptions& options, const JointLimits& limits,
                                     const Eigen::VectorXd& q_start,
                                     const RegressorFactory& regressor,
                                     const RegressorJacobianFactory* jacobian,
                                     const RegressorJacobianFactory* polish_jacobian = nullptr);

}  // namespace dynid::ident

#endif  // DYNID_IDENT_EXCITATION_H_
