// GCC 12 reports a false -Wuninitialized inside its AVX-512 intrinsics (GCC bug 105593) here,
// which the build's -Wno-maybe-uninitialized does not cover.
#pragma GCC diagnostic ignored "-Wuninitialized"

#include "dynid/ident/excitation.h"

#include <fmt/format.h>
#include <nlopt.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <functional>
#include <limits>
#include <numeric>
#include <optional>
#include <thread>
#include <vector>

#include "dynid/core/enum_names.h"
#include "dynid/core/error.h"
#include "ident/excitation_internal.h"

namespace dynid::ident {
namespace {

constexpr double kSingular = 1e20;

// The series rests at t = 0 only up to rounding (a_i1 = −Σ a_il): |q̇| ~ 1e-17 would give
// sgn q̇ = ±1 at random in the Coulomb columns, a jump of the criterion under tiny changes of
// the coefficients. Velocities below 1e-12 rad/s are rest.
void SnapRest(Eigen::VectorXd* qd) {
  for (Eigen::Index i = 0; i < qd->size(); ++i) {
    if (std::abs((*qd)(i)) < 1e-12) (*qd)(i) = 0.0;
  }
}

int ConstraintSamples(const ExcitationOptions& options) {
  return options.constraint_samples > 0 ? options.constraint_samples : 40 * options.harmonics;
}

nlopt::algorithm NloptAlgorithm(LocalAlgorithm algorithm) {
  switch (algorithm) {
    case LocalAlgorithm::kCobyla:
      return nlopt::LN_COBYLA;
    case LocalAlgorithm::kSlsqp:
      return nlopt::LD_SLSQP;
    case LocalAlgorithm::kMma:
      return nlopt::LD_MMA;
    case LocalAlgorithm::kBobyqa:
      return nlopt::LN_BOBYQA;
    case LocalAlgorithm::kSbplx:
      return nlopt::LN_SBPLX;
    case LocalAlgorithm::kNelderMead:
      return nlopt::LN_NELDERMEAD;
    case LocalAlgorithm::kNone:
      break;
  }
  throw Error("excitation: the local algorithm 'none' runs no NLopt stage");
}

// Name tables of the option enums, in the enums' order.
constexpr const char* kGlobalStageNames[] = {"GN_ISRES", "multistart", "none"};
constexpr const char* kLocalAlgorithmNames[] = {"none",      "LN_COBYLA", "LD_SLSQP",     "LD_MMA",
                                                "LN_BOBYQA", "LN_SBPLX",  "LN_NELDERMEAD"};
constexpr const char* kFormulationNames[] = {"constrained", "linear", "scaled"};

// ∂(q, q̇, q̈)(t)/∂x for the free coefficients x: the series is affine in x, so column m is the
// trajectory of the unit vector e_m minus that of 0.
struct TrajectoryBasis {
  std::vector<Eigen::MatrixXd> q, qd, qdd;  // per time: dof × dim
};
int DesignSize(const ExcitationOptions& options, int n) {
  return FourierTrajectory::NumFreeCoefficients(n, options.harmonics) +
         (options.free_offsets ? n : 0);
}

TrajectoryBasis MakeBasis(const ExcitationOptions& options, const Eigen::VectorXd& q_start,
                          const Eigen::VectorXd& t) {
  const int n = static_cast<int>(q_start.size());
  const int dim = DesignSize(options, n);
  TrajectoryBasis basis;
  const TrajectorySamples zero =
      TrajectoryFromDesign(options, q_start, Eigen::VectorXd::Zero(dim)).SampleTimes(t);
  basis.q.assign(t.size(), Eigen::MatrixXd(n, dim));
  basis.qd = basis.q;
  basis.qdd = basis.q;
  for (int m = 0; m < dim; ++m) {
    const TrajectorySamples s =
        TrajectoryFromDesign(options, q_start, Eigen::VectorXd::Unit(dim, m)).SampleTimes(t);
    for (Eigen::Index k = 0; k < t.size(); ++k) {
      basis.q[k].col(m) = (s.q.row(k) - zero.q.row(k)).transpose();
      basis.qd[k].col(m) = (s.qd.row(k) - zero.qd.row(k)).transpose();
      basis.qdd[k].col(m) = (s.qdd.row(k) - zero.qdd.row(k)).transpose();
    }
  }
  return basis;
}

Eigen::VectorXd CriterionTimes(const ExcitationOptions& options) {
  Eigen::VectorXd t(options.criterion_samples);
  for (int k = 0; k < options.criterion_samples; ++k) {
    t(k) = options.period * k / options.criterion_samples;
  }
  return t;
}

// The regressor stacked over the criterion samples (W, r rows per sample) and each sample's
// row derivatives d[k] (RegressorJacobianFunction's d_rows).
void StackRegressor(const ExcitationOptions& options, const FourierTrajectory& f,
                    const RegressorJacobianFunction& jacobian, Eigen::MatrixXd* W, Eigen::Index* r,
                    std::vector<std::vector<Eigen::MatrixXd>>* d) {
  const int samples = options.criterion_samples;
  Eigen::VectorXd q, qd, qdd;
  Eigen::MatrixXd rows;
  d->resize(static_cast<size_t>(samples));
  for (int k = 0; k < samples; ++k) {
    f.Evaluate(options.period * k / samples, &q, &qd, &qdd);
    SnapRest(&qd);
    jacobian(q, qd, qdd, &rows, &(*d)[static_cast<size_t>(k)]);
    if (k == 0) {
      *r = rows.rows();
      W->resize(*r * samples, rows.cols());
    }
    W->middleRows(k * *r, *r) = rows;
  }
}

// The condition-number criterion of W (columns scaled to unit norm): log cond, or with
// power > 0 the log soft condition number; exp of it unless options.log_criterion. With G,
// also ∂criterion/∂W into *G. kSingular for a rank-deficient W.
std::optional<double> ConditionCriterion(const ExcitationOptions& options, const Eigen::MatrixXd& W,
                                         double power, Eigen::MatrixXd* G) {
  const Eigen::Index p = W.cols();
  Eigen::VectorXd norms(p);
  for (Eigen::Index j = 0; j < p; ++j) {
    norms(j) = W.col(j).norm();
    if (!(norms(j) > 0.0)) return std::nullopt;
  }
  const Eigen::MatrixXd Ws = W * norms.cwiseInverse().asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(Ws.transpose() * Ws);
  const double lmin = eig.eigenvalues()(0), lmax = eig.eigenvalues()(p - 1);
  if (!(lmin > 1e-10 * lmax)) return std::nullopt;
  double value = 0.0;
  if (power > 0.0) {
    Eigen::VectorXd w;
    value = LogSoftConditionNumber(eig.eigenvalues(), power, G != nullptr ? &w : nullptr);
    if (G != nullptr) {
      // ∂λ_i/∂W̃ = 2 W̃ v_i v_iᵀ, so ∂/∂W̃ = W̃ V diag(2w) Vᵀ.
      const Eigen::MatrixXd& V = eig.eigenvectors();
      const Eigen::MatrixXd H = (Ws * V) * (2.0 * w).asDiagonal() * V.transpose();
      const Eigen::VectorXd along = (Ws.cwiseProduct(H)).colwise().sum().transpose();
      *G = (H - Ws * along.asDiagonal()) * norms.cwiseInverse().asDiagonal();
    }
  } else {
    value = 0.5 * std::log(lmax / lmin);
  }
  if (G != nullptr && !(power > 0.0)) {
    const Eigen::VectorXd v1 = eig.eigenvectors().col(p - 1), vr = eig.eigenvectors().col(0);
    // ∂ log σ_i/∂W̃ = u_i v_iᵀ/σ_i = W̃ v_i v_iᵀ/λ_i.
    const Eigen::MatrixXd H = (Ws * v1) * v1.transpose() / lmax - (Ws * vr) * vr.transpose() / lmin;
    const Eigen::VectorXd along = (Ws.cwiseProduct(H)).colwise().sum().transpose();
    *G = (H - Ws * along.asDiagonal()) * norms.cwiseInverse().asDiagonal();
  }
  if (!options.log_criterion) {
    value = std::exp(value);
    if (G != nullptr) *G *= value;
  }
  return value;
}

// −log det(WᵀW) + p log(rows) (the log-det criterion); with G, ∂/∂W into *G. nullopt if WᵀW
// is not positive definite.
std::optional<double> LogDetCriterion(const Eigen::MatrixXd& W, Eigen::MatrixXd* G) {
  const Eigen::Index p = W.cols();
  const Eigen::MatrixXd info = W.transpose() * W;
  const Eigen::LLT<Eigen::MatrixXd> llt(info);
  if (llt.info() != Eigen::Success) return std::nullopt;
  const double logdet = 2.0 * llt.matrixLLT().diagonal().array().log().sum();
  const double value = -(logdet - static_cast<double>(p) * std::log(static_cast<double>(W.rows())));
  if (G != nullptr) {
    *G = -2.0 * W * llt.solve(Eigen::MatrixXd::Identity(p, p));
  }
  return value;
}

double CriterionAndGradient(const ExcitationOptions& options, const Eigen::VectorXd& q_start,
                            const TrajectoryBasis& basis, const Eigen::VectorXd& x,
                            const RegressorJacobianFunction& jacobian, double power,
                            Eigen::VectorXd* grad) {
  const FourierTrajectory f = TrajectoryFromDesign(options, q_start, x);
  const int n = f.dof(), samples = options.criterion_samples;
  Eigen::MatrixXd W;
  std::vector<std::vector<Eigen::MatrixXd>> d;
  Eigen::Index r = 0;
  StackRegressor(options, f, jacobian, &W, &r, &d);
  const Eigen::Index p = W.cols();
  if (W.rows() < p) return kSingular;
  Eigen::MatrixXd G;  // ∂criterion/∂W
  Eigen::MatrixXd* const G_out = grad != nullptr ? &G : nullptr;
  const std::optional<double> criterion = options.criterion == ExcitationCriterion::kConditionNumber
                                              ? ConditionCriterion(options, W, power, G_out)
                                              : LogDetCriterion(W, G_out);
  if (!criterion.has_value()) return kSingular;
  const double value = *criterion;
  if (grad != nullptr) {
    grad->setZero(x.size());
    for (int k = 0; k < samples; ++k) {
      const auto Gk = G.middleRows(k * r, r);
      const std::vector<Eigen::MatrixXd>& dk = d[static_cast<size_t>(k)];
      Eigen::VectorXd c(3 * n);
      for (int i = 0; i < 3 * n; ++i) c(i) = Gk.cwiseProduct(dk[static_cast<size_t>(i)]).sum();
      *grad += basis.q[k].transpose() * c.head(n) + basis.qd[k].transpose() * c.segment(n, n) +
               basis.qdd[k].transpose() * c.tail(n);
    }
  }
  return value;
}

// Every limit at every constraint-grid point, normalised as in ExcitationConstraints:
// c = A x + b ≤ 0, per time and joint (q − q_max)/range, (q_min − q)/range, ±q̇/q̇_max − 1,
// ±q̈/q̈_max − 1.
struct LinearConstraints {
  Eigen::MatrixXd A;
  Eigen::VectorXd b;
};
LinearConstraints MakeLinearConstraints(const ExcitationOptions& options, const JointLimits& limits,
                                        const Eigen::VectorXd& q_start, int samples) {
  const int n = static_cast<int>(q_start.size());
  const int dim = DesignSize(options, n);
  Eigen::VectorXd t(samples);
  for (int k = 0; k < samples; ++k) t(k) = options.period * k / samples;
  const TrajectoryBasis basis = MakeBasis(options, q_start, t);
  const TrajectorySamples zero =
      TrajectoryFromDesign(options, q_start, Eigen::VectorXd::Zero(dim)).SampleTimes(t);
  LinearConstraints c{Eigen::MatrixXd(6 * n * samples, dim), Eigen::VectorXd(6 * n * samples)};
  Eigen::Index row = 0;
  for (int k = 0; k < samples; ++k) {
    for (int i = 0; i < n; ++i) {
      const double range = limits.q_max(i) - limits.q_min(i);
      c.A.row(row) = basis.q[k].row(i) / range;
      c.b(row++) = (zero.q(k, i) - limits.q_max(i)) / range;
      c.A.row(row) = -basis.q[k].row(i) / range;
      c.b(row++) = (limits.q_min(i) - zero.q(k, i)) / range;
      for (const double sign : {1.0, -1.0}) {
        c.A.row(row) = sign * basis.qd[k].row(i) / limits.qd_max(i);
        c.b(row++) = sign * zero.qd(k, i) / limits.qd_max(i) - 1.0;
        c.A.row(row) = sign * basis.qdd[k].row(i) / limits.qdd_max(i);
        c.b(row++) = sign * zero.qdd(k, i) / limits.qdd_max(i) - 1.0;
      }
    }
  }
  return c;
}

// W = [Y(q(t_k), q̇(t_k), q̈(t_k))]_k over `samples` states evenly spaced in one period.
Eigen::MatrixXd StackedRegressor(const FourierTrajectory& trajectory,
                                 const RegressorFunction& regressor, int samples) {
  Eigen::VectorXd q, qd, qdd;
  Eigen::MatrixXd rows, W;
  for (int k = 0; k < samples; ++k) {
    trajectory.Evaluate(trajectory.period() * k / samples, &q, &qd, &qdd);
    SnapRest(&qd);
    regressor(q, qd, qdd, &rows);
    if (k == 0) W.resize(rows.rows() * samples, rows.cols());
    W.middleRows(k * rows.rows(), rows.rows()) = rows;
  }
  return W;
}

// The log soft condition number of power p of the column-scaled W of `samples` states.
double EvaluateLogSoftCondition(const FourierTrajectory& trajectory,
                                const RegressorFunction& regressor, int samples, double p) {
  Eigen::MatrixXd W = StackedRegressor(trajectory, regressor, samples);  // scaled in place
  if (W.rows() < W.cols()) return std::log(kSingular);
  for (Eigen::Index j = 0; j < W.cols(); ++j) {
    const double norm = W.col(j).norm();
    if (!(norm > 0.0)) return std::log(kSingular);
    W.col(j) /= norm;
  }
  const Eigen::VectorXd lambda =
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(W.transpose() * W, Eigen::EigenvaluesOnly)
          .eigenvalues();
  if (!(lambda(0) > 1e-10 * lambda(lambda.size() - 1))) return std::log(kSingular);
  return LogSoftConditionNumber(lambda, p, nullptr);
}

// Everything the NLopt callbacks need; counts evaluations.
struct DesignProblem {
  const ExcitationOptions* options = nullptr;
  const JointLimits* limits = nullptr;
  const Eigen::VectorXd* q_start = nullptr;
  const RegressorFunction* regressor = nullptr;
  int constraint_samples = 0;
  int evaluations = 0;
  bool scaled = false;
  const RegressorJacobianFunction* jacobian = nullptr;  // analytic gradients when set
  TrajectoryBasis basis;                                // at the criterion times
  const LinearConstraints* linear = nullptr;            // formulation "linear"
  double power = 0.0;  // > 0: the soft condition number of this power (continuation stage)

  FourierTrajectory Trajectory(const double* x, unsigned n) const {
    return TrajectoryFromDesign(*options, *q_start,
                                Eigen::Map<const Eigen::VectorXd>(x, static_cast<Eigen::Index>(n)));
  }
  // Formulation "scaled": the candidate scaled about its start onto 99.9% of the limits on
  // the 4× denser grid every result is checked on, so that the objective evaluates exactly
  // the trajectory a stage returns (scaling on the constraint grid alone lets a direct search
  // favour peaks between its points, which the final check then shrinks away).
  FourierTrajectory ScaledOntoLimits(const FourierTrajectory& f) const {
    return ScaleIntoLimits(f, f.StartPosition(), *limits, 4 * constraint_samples, 1e-3,
                           /*grow=*/true);
  }
  double Objective(const double* x, unsigned n) {
    ++evaluations;
    FourierTrajectory f = Trajectory(x, n);
    if (scaled) f = ScaledOntoLimits(f);
    if (power > 0.0) {
      const double log_soft =
          EvaluateLogSoftCondition(f, *regressor, options->criterion_samples, power);
      return options->log_criterion ? log_soft : std::exp(log_soft);
    }
    const double value =
        EvaluateExcitationCriterion(options->criterion, f, *regressor, options->criterion_samples);
    return options->log_criterion ? std::log(value) : value;
  }
  void Constraints(double* c, const double* x, unsigned n) const {
    const Eigen::VectorXd v = ExcitationConstraints(Trajectory(x, n), *limits, constraint_samples);
    std::copy(v.data(), v.data() + v.size(), c);
  }
};

// Forward differences for the gradient-based local algorithms.
double ObjectiveCallback(unsigned n, const double* x, double* grad, void* data) {
  auto* problem = static_cast<DesignProblem*>(data);
  if (problem->jacobian != nullptr && !problem->scaled) {
    ++problem->evaluations;
    const Eigen::Map<const Eigen::VectorXd> xv(x, static_cast<Eigen::Index>(n));
    Eigen::VectorXd g;
    const double f =
        CriterionAndGradient(*problem->options, *problem->q_start, problem->basis, xv,
                             *problem->jacobian, problem->power, grad != nullptr ? &g : nullptr);
    if (grad != nullptr) {
      if (g.size() == static_cast<Eigen::Index>(n)) {
        std::copy(g.data(), g.data() + n, grad);
      } else {
        std::fill(grad, grad + n, 0.0);  // singular W: no useful direction
      }
    }
    return f;
  }
  const double f = problem->Objective(x, n);
  if (grad != nullptr) {
    std::vector<double> xp(x, x + n);
    for (unsigned j = 0; j < n; ++j) {
      const double h = 1e-7 * std::max(1.0, std::abs(x[j]));
      xp[j] = x[j] + h;
      grad[j] = (problem->Objective(xp.data(), n) - f) / h;
      xp[j] = x[j];
    }
  }
  return f;
}

void LinearConstraintCallback(unsigned m, double* c, unsigned n, const double* x, double* grad,
                              void* data) {
  const LinearConstraints& lc = *static_cast<const DesignProblem*>(data)->linear;
  const Eigen::Map<const Eigen::VectorXd> xv(x, static_cast<Eigen::Index>(n));
  Eigen::Map<Eigen::VectorXd>(c, static_cast<Eigen::Index>(m)) = lc.A * xv + lc.b;
  if (grad != nullptr) {
    // NLopt wants grad[i * n + j] = ∂c_i/∂x_j: row-major A.
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        grad, static_cast<Eigen::Index>(m), static_cast<Eigen::Index>(n)) = lc.A;
  }
}

void ConstraintCallback(unsigned m, double* c, unsigned n, const double* x, double* grad,
                        void* data) {
  const auto* problem = static_cast<const DesignProblem*>(data);
  problem->Constraints(c, x, n);
  if (grad != nullptr) {
    std::vector<double> xp(x, x + n), cp(m);
    for (unsigned j = 0; j < n; ++j) {
      const double h = 1e-7 * std::max(1.0, std::abs(x[j]));
      xp[j] = x[j] + h;
      problem->Constraints(cp.data(), xp.data(), n);
      for (unsigned i = 0; i < m; ++i) grad[i * n + j] = (cp[i] - c[i]) / h;
      xp[j] = x[j];
    }
  }
}

// Runs one NLopt stage from x (updated in place); returns the result name.
std::string RunStage(nlopt::algorithm algorithm, int max_evaluations, DesignProblem* problem,
                     const std::vector<double>& lower, const std::vector<double>& upper,
                     std::vector<double>* x) {
  const auto n = static_cast<unsigned>(x->size());
  const auto m = static_cast<unsigned>(4 * problem->q_start->size());
  nlopt::opt opt(algorithm, n);
  opt.set_lower_bounds(lower);
  opt.set_upper_bounds(upper);
  opt.set_min_objective(ObjectiveCallback, problem);
  if (problem->linear != nullptr) {
    opt.add_inequality_mconstraint(
        LinearConstraintCallback, problem,
        std::vector<double>(static_cast<size_t>(problem->linear->b.size()),
                            problem->options->constraint_tolerance));
  } else if (!problem->scaled) {
    opt.add_inequality_mconstraint(ConstraintCallback, problem,
                                   std::vector<double>(m, problem->options->constraint_tolerance));
  }
  const std::string name = nlopt_algorithm_to_string(static_cast<nlopt_algorithm>(algorithm));
  if (problem->options->initial_step > 0.0 && name.rfind("LN_", 0) == 0) {
    std::vector<double> step(n);
    for (unsigned j = 0; j < n; ++j)
      step[j] = problem->options->initial_step * (upper[j] - lower[j]);
    opt.set_initial_step(step);
  }
  opt.set_maxeval(max_evaluations);
  opt.set_xtol_rel(1e-10);
  for (size_t j = 0; j < x->size(); ++j) (*x)[j] = std::clamp((*x)[j], lower[j], upper[j]);
  double f = 0.0;
  try {
    return nlopt_result_to_string(static_cast<nlopt_result>(opt.optimize(*x, f)));
  } catch (const nlopt::roundoff_limited&) {
    return "ROUNDOFF_LIMITED";
  } catch (const nlopt::forced_stop&) {
    return "FORCED_STOP";
  } catch (const std::runtime_error& e) {
    return std::string("FAILURE: ") + e.what();
  }
}

// Runs task(i, t) once for every i in [0, count) on `threads` threads (t: the thread's index,
// 0 = the caller), taking the next i as a thread becomes free; rethrows the first exception.
void ParallelFor(int count, int threads, const std::function<void(int, int)>& task) {
  std::atomic<int> next{0};
  std::vector<std::exception_ptr> errors(static_cast<size_t>(threads));
  auto work = [&](int t) {
    try {
      for (int i = next++; i < count; i = next++) task(i, t);
    } catch (...) {
      errors[static_cast<size_t>(t)] = std::current_exception();
      next = count;
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::min(threads, count); ++t) pool.emplace_back(work, t);
  work(0);
  for (std::thread& thread : pool) thread.join();
  for (const std::exception_ptr& e : errors) {
    if (e) std::rethrow_exception(e);
  }
}

// The largest factor by which joint i's motion about q_s_i (samples s) can be scaled and stay
// within `keep` of its position, velocity and acceleration limits; infinity if it does not move.
double JointScale(const TrajectorySamples& s, int i, double q_s_i, const JointLimits& limits,
                  double keep) {
  double scale = std::numeric_limits<double>::infinity();
  const double up = (s.q.col(i).array() - q_s_i).maxCoeff();
  const double down = (q_s_i - s.q.col(i).array()).maxCoeff();
  if (up > 0.0) scale = std::min(scale, keep * (limits.q_max(i) - q_s_i) / up);
  if (down > 0.0) scale = std::min(scale, keep * (q_s_i - limits.q_min(i)) / down);
  const double v = s.qd.col(i).cwiseAbs().maxCoeff(), a = s.qdd.col(i).cwiseAbs().maxCoeff();
  if (v > 0.0) scale = std::min(scale, keep * limits.qd_max(i) / v);
  if (a > 0.0) scale = std::min(scale, keep * limits.qdd_max(i) / a);
  return scale;
}

// Each joint's motion scaled about its start position (not one scale for all joints, as
// ScaleIntoLimits) onto 1 − margin of its own limits where it exceeds them; other joints keep
// their motion.
FourierTrajectory ScaleJointsIntoLimits(const FourierTrajectory& trajectory,
                                        const JointLimits& limits, int samples, double margin) {
  const TrajectorySamples s = trajectory.Sample(samples);
  const Eigen::VectorXd q_s = trajectory.StartPosition();
  Eigen::MatrixXd a = trajectory.a(), b = trajectory.b();
  for (int i = 0; i < trajectory.dof(); ++i) {
    const double scale = std::min(1.0, JointScale(s, i, q_s(i), limits, 1.0 - margin));
    a.row(i) *= scale;
    b.row(i) *= scale;
  }
  return {trajectory.period(), a, b, q_s};
}

}  // namespace

const char* ExcitationCriterionToString(ExcitationCriterion criterion) {
  return criterion == ExcitationCriterion::kConditionNumber ? "cond" : "logdet";
}

bool StringToExcitationCriterion(const std::string& name, ExcitationCriterion* criterion) {
  return FromName(name, kAllExcitationCriteria, ExcitationCriterionToString, criterion);
}

bool JointLimits::IsValid(int dof, std::string* error) const {
  if (q_min.size() != dof || q_max.size() != dof || qd_max.size() != dof || qdd_max.size() != dof) {
    *error = fmt::format(
        "joint limits: q_min, q_max, qd_max, qdd_max have {}, {}, {}, {} "
        "entries for {} joints",
        q_min.size(), q_max.size(), qd_max.size(), qdd_max.size(), dof);
    return false;
  }
  for (int i = 0; i < dof; ++i) {
    if (!(q_min(i) < q_max(i)) || !(qd_max(i) > 0.0) || !(qdd_max(i) > 0.0) ||
        !std::isfinite(q_max(i) - q_min(i) + qd_max(i) + qdd_max(i))) {
      *error = fmt::format(
          "joint limits of joint {}: need q_min < q_max and positive finite "
          "qd_max, qdd_max (got {}, {}, {}, {})",
          i, q_min(i), q_max(i), qd_max(i), qdd_max(i));
      return false;
    }
  }
  return true;
}

const char* GlobalStageToString(GlobalStage stage) {
  return kGlobalStageNames[static_cast<size_t>(stage)];
}
bool StringToGlobalStage(const std::string& name, GlobalStage* stage) {
  return FromName(name, kAllGlobalStages, GlobalStageToString, stage);
}
const char* LocalAlgorithmToString(LocalAlgorithm algorithm) {
  return kLocalAlgorithmNames[static_cast<size_t>(algorithm)];
}
bool StringToLocalAlgorithm(const std::string& name, LocalAlgorithm* algorithm) {
  return FromName(name, kAllLocalStages, LocalAlgorithmToString, algorithm);
}
const char* ExcitationFormulationToString(ExcitationFormulation formulation) {
  return kFormulationNames[static_cast<size_t>(formulation)];
}
bool StringToExcitationFormulation(const std::string& name, ExcitationFormulation* formulation) {
  return FromName(name, kAllExcitationFormulations, ExcitationFormulationToString, formulation);
}

bool IsUnconstrainedAlgorithm(LocalAlgorithm algorithm) {
  return algorithm == LocalAlgorithm::kBobyqa || algorithm == LocalAlgorithm::kSbplx ||
         algorithm == LocalAlgorithm::kNelderMead;
}

namespace {

// The Fourier series and its sampling.
bool CheckSampling(const ExcitationOptions& o, std::string* error) {
  if (o.harmonics < 2) {
    *error = fmt::format("harmonics must be at least 2, got {}", o.harmonics);
    return false;
  }
  if (!(o.period > 0.0) || !std::isfinite(o.period)) {
    *error = fmt::format("period must be positive, got {}", o.period);
    return false;
  }
  if (o.criterion_samples < 2 || o.constraint_samples < 0) {
    *error = fmt::format(
        "criterion_samples must be at least 2 and constraint_samples "
        "non-negative, got {} and {}",
        o.criterion_samples, o.constraint_samples);
    return false;
  }
  return true;
}

// The stages and algorithms, and the formulation they need.
bool CheckAlgorithms(const ExcitationOptions& o, std::string* error) {
  const bool scaled = o.formulation == ExcitationFormulation::kScaled;
  if (o.polish_algorithm == LocalAlgorithm::kNone) {
    *error = "polish algorithm 'none': leave polish_algorithm unset, or polish_evaluations 0";
    return false;
  }
  if (o.polish_algorithm.has_value() && scaled && !IsUnconstrainedAlgorithm(*o.polish_algorithm)) {
    *error = fmt::format(
        "polish algorithm '{}' takes constraints: with formulation 'scaled' use one of "
        "LN_BOBYQA, LN_SBPLX, LN_NELDERMEAD",
        LocalAlgorithmToString(*o.polish_algorithm));
    return false;
  }
  if (IsUnconstrainedAlgorithm(o.local_algorithm) && !scaled) {
    *error = fmt::format("local algorithm '{}' takes no constraints: it needs formulation 'scaled'",
                         LocalAlgorithmToString(o.local_algorithm));
    return false;
  }
  if (o.global_algorithm == GlobalStage::kIsres &&
      o.formulation != ExcitationFormulation::kConstrained) {
    *error = "global algorithm GN_ISRES needs formulation 'constrained'";
    return false;
  }
  if (o.log_criterion && o.criterion != ExcitationCriterion::kConditionNumber) {
    *error = "log_criterion applies to criterion 'cond' only";
    return false;
  }
  if (o.local_starts < 1) {
    *error = fmt::format("local_starts must be at least 1, got {}", o.local_starts);
    return false;
  }
  if (!(o.initial_step >= 0.0 && o.initial_step <= 1.0)) {
    *error = fmt::format("initial_step must be in [0, 1], got {}", o.initial_step);
    return false;
  }
  if (o.global_algorithm == GlobalStage::kMultistart &&
      o.local_algorithm == LocalAlgorithm::kNone) {
    *error = "global algorithm 'multistart' needs a local algorithm";
    return false;
  }
  return true;
}

// Evaluation counts and tolerances.
bool CheckBudgets(const ExcitationOptions& o, std::string* error) {
  if (o.global_evaluations < 1 || o.local_evaluations < 1 || o.multistart_points < 1 ||
      o.random_starts < 1) {
    *error = "evaluation counts, multistart_points and random_starts must be at least 1";
    return false;
  }
  if (!(o.constraint_tolerance >= 0.0)) {
    *error = "constraint_tolerance must be non-negative";
    return false;
  }
  if (o.polish_evaluations < 0) {
    *error = fmt::format("polish_evaluations must be non-negative, got {}", o.polish_evaluations);
    return false;
  }
  return true;
}

// The continuation schedules of the soft condition number.
bool CheckContinuation(const ExcitationOptions& o, std::string* error) {
  for (const auto& [name, powers] :
       {std::pair<const char*, const std::vector<double>*>{"continuation", &o.continuation},
        {"hop_continuation", &o.hop_continuation}}) {
    if (powers->empty()) continue;
    if (o.criterion != ExcitationCriterion::kConditionNumber) {
      *error = fmt::format("{} applies to criterion 'cond' only", name);
      return false;
    }
    if (o.local_algorithm == LocalAlgorithm::kNone) {
      *error = fmt::format("{} needs a local algorithm", name);
      return false;
    }
    for (const double p : *powers) {
      if (!(p >= 1.0) || !std::isfinite(p)) {
        *error = fmt::format("{} powers must be finite and at least 1, got {}", name, p);
        return false;
      }
    }
  }
  return true;
}

// Basin hopping and the worker threads.
bool CheckHopsAndThreads(const ExcitationOptions& o, std::string* error) {
  if (o.hops < 0) {
    *error = fmt::format("hops must be non-negative, got {}", o.hops);
    return false;
  }
  if (!(o.hop_size > 0.0 && o.hop_size <= 1.0)) {
    *error = fmt::format("hop_size must be in (0, 1], got {}", o.hop_size);
    return false;
  }
  if (o.hop_joints < 0) {
    *error = fmt::format("hop_joints must be non-negative, got {}", o.hop_joints);
    return false;
  }
  if (o.hop_round < 1) {
    *error = fmt::format("hop_round must be at least 1, got {}", o.hop_round);
    return false;
  }
  if (o.threads < 1 || o.threads > 64) {
    *error = fmt::format("threads must be in [1, 64], got {}", o.threads);
    return false;
  }
  if (o.hops > 0 && o.local_algorithm == LocalAlgorithm::kNone) {
    *error = "hops need a local algorithm";
    return false;
  }
  return true;
}

}  // namespace

bool ExcitationOptions::IsValid(std::string* error) const {
  return CheckSampling(*this, error) && CheckAlgorithms(*this, error) &&
         CheckBudgets(*this, error) && CheckContinuation(*this, error) &&
         CheckHopsAndThreads(*this, error);
}

double LogSoftConditionNumber(const Eigen::VectorXd& lambda, double p, Eigen::VectorXd* d_log) {
  if (lambda.size() == 0 || !(lambda.minCoeff() > 0.0)) {
    return std::numeric_limits<double>::infinity();
  }
  // log Σ exp(±p log λ_i) with the largest term factored out, and the softmax weights.
  const Eigen::ArrayXd l = lambda.array().log();
  const double top = l.maxCoeff(), bottom = l.minCoeff();
  const Eigen::ArrayXd e_plus = (p * (l - top)).exp(), e_minus = (-p * (l - bottom)).exp();
  const double s_plus = e_plus.sum(), s_minus = e_minus.sum();
  const double lse_plus = p * top + std::log(s_plus), lse_minus = -p * bottom + std::log(s_minus);
  if (d_log != nullptr) {
    *d_log = (0.5 * (e_plus / s_plus - e_minus / s_minus) / lambda.array()).matrix();
  }
  return 0.5 * (lse_plus + lse_minus) / p;
}

FourierTrajectory TrajectoryFromDesign(const ExcitationOptions& options,
                                       const Eigen::VectorXd& q_start, const Eigen::VectorXd& x) {
  if (!options.free_offsets) {
    return FourierTrajectory::FromFreeCoefficients(options.period, options.harmonics, q_start, x);
  }
  const Eigen::Index n = q_start.size();
  const Eigen::Index dim =
      FourierTrajectory::NumFreeCoefficients(static_cast<int>(n), options.harmonics);
  if (x.size() != dim + n) {
    throw Error(
        fmt::format("excitation: a free-offset design of {} joints and {} harmonics has "
                    "{} entries, got {}",
                    n, options.harmonics, dim + n, x.size()));
  }
  return FourierTrajectory::FromFreeCoefficients(options.period, options.harmonics, x.tail(n),
                                                 x.head(dim));
}

Eigen::VectorXd DesignVector(const ExcitationOptions& options, const FourierTrajectory& f) {
  if (!options.free_offsets) return f.FreeCoefficients();
  const Eigen::VectorXd c = f.FreeCoefficients();
  Eigen::VectorXd x(c.size() + f.dof());
  x << c, f.StartPosition();
  return x;
}

double EvaluateExcitationCriterion(ExcitationCriterion criterion,
                                   const FourierTrajectory& trajectory,
                                   const RegressorFunction& regressor, int samples) {
  Eigen::MatrixXd W = StackedRegressor(trajectory, regressor, samples);  // scaled in place
  if (W.rows() < W.cols()) return kSingular;
  if (criterion == ExcitationCriterion::kConditionNumber) {
    for (Eigen::Index j = 0; j < W.cols(); ++j) {
      const double norm = W.col(j).norm();
      if (!(norm > 0.0)) return kSingular;
      W.col(j) /= norm;
    }
    // cond(W) = sqrt(λ_max/λ_min) of WᵀW, an r × r eigenproblem instead of an SVD of the
    // (samples·rows) × r matrix (about 8× faster for Baxter's 700 × 58). Squaring loses the
    // small singular values of a nearly singular W, so below 1e-10 the SVD decides.
    const Eigen::MatrixXd G = W.transpose() * W;
    const Eigen::VectorXd lambda =
        Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(G, Eigen::EigenvaluesOnly).eigenvalues();
    const double lmin = lambda(0), lmax = lambda(lambda.size() - 1);
    if (lmax > 0.0 && lmin > 1e-10 * lmax) return std::sqrt(lmax / lmin);
    const Eigen::VectorXd sigma = Eigen::BDCSVD<Eigen::MatrixXd>(W).singularValues();
    const double cond = sigma(0) / sigma(sigma.size() - 1);
    return std::isfinite(cond) ? std::min(cond, kSingular) : kSingular;
  }
  const Eigen::VectorXd sigma = Eigen::BDCSVD<Eigen::MatrixXd>(W).singularValues();
  if (!(sigma(sigma.size() - 1) > 0.0)) return kSingular;
  // det(WᵀW / r) = Π σ_i² / r^p.
  return -(2.0 * sigma.array().log().sum() -
           static_cast<double>(W.cols()) * std::log(static_cast<double>(W.rows())));
}

InformationSpectrum ScaledInformationSpectrum(const FourierTrajectory& trajectory,
                                              const RegressorFunction& regressor, int samples) {
  Eigen::MatrixXd W = StackedRegressor(trajectory, regressor, samples);
  for (Eigen::Index j = 0; j < W.cols(); ++j) {
    const double norm = W.col(j).norm();
    if (!(norm > 0.0)) {
      throw Error(fmt::format("excitation: regressor column {} is zero along the trajectory", j));
    }
    W.col(j) /= norm;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(W.transpose() * W);
  return {eig.eigenvalues(), eig.eigenvectors()};
}

Eigen::VectorXd ExcitationConstraints(const FourierTrajectory& trajectory,
                                      const JointLimits& limits, int samples) {
  const TrajectorySamples s = trajectory.Sample(samples);
  const int n = trajectory.dof();
  Eigen::VectorXd c(4 * n);
  for (int i = 0; i < n; ++i) {
    const double range = limits.q_max(i) - limits.q_min(i);
    c(4 * i + 0) = (s.q.col(i).maxCoeff() - limits.q_max(i)) / range;
    c(4 * i + 1) = (limits.q_min(i) - s.q.col(i).minCoeff()) / range;
    c(4 * i + 2) = s.qd.col(i).cwiseAbs().maxCoeff() / limits.qd_max(i) - 1.0;
    c(4 * i + 3) = s.qdd.col(i).cwiseAbs().maxCoeff() / limits.qdd_max(i) - 1.0;
  }
  return c;
}

FourierTrajectory ScaleIntoLimits(const FourierTrajectory& trajectory,
                                  const Eigen::VectorXd& q_start, const JointLimits& limits,
                                  int samples, double margin, bool grow) {
  const TrajectorySamples s = trajectory.Sample(samples);
  double scale = std::numeric_limits<double>::infinity();
  for (int i = 0; i < trajectory.dof(); ++i) {
    scale = std::min(scale, JointScale(s, i, q_start(i), limits, 1.0 - margin));
  }
  if (!grow) scale = std::min(scale, 1.0);
  if (!std::isfinite(scale) || scale == 1.0) return trajectory;
  return {trajectory.period(), scale * trajectory.a(), scale * trajectory.b(), q_start};
}

FourierTrajectory RandomFeasibleTrajectory(const ExcitationOptions& options,
                                           const JointLimits& limits,
                                           const Eigen::VectorXd& q_start, std::mt19937* rng) {
  const int n = static_cast<int>(q_start.size());
  const int m = options.harmonics - 1;
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  Eigen::VectorXd start = q_start;
  if (options.free_offsets) {
    for (int i = 0; i < n; ++i) {
      start(i) = limits.q_min(i) + 0.5 * (unit(*rng) + 1.0) * (limits.q_max(i) - limits.q_min(i));
    }
  }
  Eigen::VectorXd x(FourierTrajectory::NumFreeCoefficients(n, options.harmonics));
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < 2 * m; ++j) x(2 * m * i + j) = limits.qd_max(i) * unit(*rng);
  }
  return ScaleIntoLimits(
      FourierTrajectory::FromFreeCoefficients(options.period, options.harmonics, start, x), start,
      limits, ConstraintSamples(options), 1e-3, /*grow=*/true);
}

FourierTrajectory PerturbDesign(const ExcitationOptions& options, const JointLimits& limits,
                                const Eigen::VectorXd& q_start, const FourierTrajectory& best,
                                std::mt19937* rng) {
  const int samples = ConstraintSamples(options);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const int n = best.dof(), m = 2 * (options.harmonics - 1);
  Eigen::VectorXd x = DesignVector(options, best);
  const TrajectorySamples s = best.Sample(samples);
  std::vector<int> joints(static_cast<size_t>(n));
  std::iota(joints.begin(), joints.end(), 0);
  if (options.hop_joints > 0 && options.hop_joints < n) {
    std::shuffle(joints.begin(), joints.end(), *rng);
    joints.resize(static_cast<size_t>(options.hop_joints));
    std::sort(joints.begin(), joints.end());
  }
  for (const int i : joints) {
    const double size = options.hop_size * x.segment(Eigen::Index{m} * i, m).cwiseAbs().maxCoeff();
    for (int j = 0; j < m; ++j) x(m * i + j) += size * unit(*rng);
    if (options.free_offsets) {
      const double swing = 0.5 * (s.q.col(i).maxCoeff() - s.q.col(i).minCoeff());
      const double margin = 1e-3 * (limits.q_max(i) - limits.q_min(i));
      double& q_s = x(m * n + i);
      q_s = std::clamp(q_s + options.hop_size * swing * unit(*rng), limits.q_min(i) + margin,
                       limits.q_max(i) - margin);
    }
  }
  return ScaleJointsIntoLimits(TrajectoryFromDesign(options, q_start, x), limits, samples, 1e-3);
}

std::string ExcitationSummary::Report(ExcitationCriterion criterion) const {
  std::string runs;
  if (!local_criteria.empty()) {
    runs = "  local runs:";
    for (const double v : local_criteria) runs += fmt::format(" {:.4g}", v);
    runs += "\n";
  }
  if (!hop_criteria.empty()) {
    runs += fmt::format("  basin hopping ({} hops):", hop_criteria.size());
    for (const double v : hop_criteria) runs += fmt::format(" {:.4g}", v);
    runs += fmt::format(" ({})\n", hop_result);
  }
  if (!polish_result.empty()) {
    runs += fmt::format("  polish of the best:         {:.6g} ({} {})\n", polish_criterion,
                        polish_algorithm, polish_result);
  }
  return fmt::format(
      "excitation: {} harmonics, T_f = {} s, {} joints, criterion {}\n"
      "  best of {} random feasible starts: {:.6g}\n"
      "  after global stage:         {:.6g} ({})\n"
      "  after local stage:          {:.6g} ({})\n"
      "{}"
      "  final:                      {:.6g}\n"
      "  max normalised constraint:  {:.3g} (<= 0: within limits)\n"
      "  improvement over the best random start: {:.4g}x\n"
      "  {} criterion evaluations, {:.2f} s\n",
      trajectory.harmonics(), trajectory.period(), trajectory.dof(),
      ExcitationCriterionToString(criterion), random_starts, start_criterion, global_criterion,
      global_result, local_criterion, local_result, runs, final_criterion, max_violation,
      criterion == ExcitationCriterion::kConditionNumber
          ? start_criterion / final_criterion
          : std::exp(start_criterion - final_criterion),
      evaluations, seconds);
}

double ExcitationCriterionGradient(const ExcitationOptions& options, const Eigen::VectorXd& q_start,
                                   const Eigen::VectorXd& x,
                                   const RegressorJacobianFunction& jacobian,
                                   Eigen::VectorXd* gradient, double power) {
  std::string error;
  if (!options.IsValid(&error)) throw Error("excitation options: " + error);
  if (power > 0.0 && options.criterion != ExcitationCriterion::kConditionNumber) {
    throw Error("excitation: a soft condition number power needs criterion 'cond'");
  }
  const TrajectoryBasis basis = MakeBasis(options, q_start, CriterionTimes(options));
  return CriterionAndGradient(options, q_start, basis, x, jacobian, power, gradient);
}

ExcitationSummary OptimizeExcitation(const ExcitationOptions& options, const JointLimits& limits,
                                     const Eigen::VectorXd& q_start,
                                     const RegressorFunction& regressor,
                                     const RegressorJacobianFunction* jacobian) {
  if (options.threads != 1) {
    throw Error(
        fmt::format("excitation: {} threads need one regressor per thread (OptimizeExcitation with "
                    "regressor factories)",
                    options.threads));
  }
  const RegressorFactory regressors = [&regressor] { return regressor; };
  const RegressorJacobianFactory jacobians = [jacobian] { return *jacobian; };
  return OptimizeExcitation(options, limits, q_start, regressors,
                            jacobian != nullptr ? &jacobians : nullptr);
}

namespace {

// Throws unless the options, the limits and the start position make a design problem.
void CheckDesignInputs(const ExcitationOptions& options, const JointLimits& limits,
                       const Eigen::VectorXd& q_start) {
  std::string error;
  if (!options.IsValid(&error)) throw Error("excitation options: " + error);
  const int n = static_cast<int>(q_start.size());
  if (!limits.IsValid(n, &error)) throw Error(error);
  for (int i = 0; i < n; ++i) {
    if (!(q_start(i) > limits.q_min(i) && q_start(i) < limits.q_max(i))) {
      throw Error(
          fmt::format("excitation: start position {} of joint {} is not strictly inside "
                      "[{}, {}]",
                      q_start(i), i, limits.q_min(i), limits.q_max(i)));
    }
  }
}

// One run of OptimizeExcitation: the per-thread problems, the bounds, the random generator and
// the best design so far. Run() goes through the stages in order: random starts, global stage,
// local runs, basin hopping, polish.
class ExcitationDesigner {
 public:
  ExcitationDesigner(const ExcitationOptions& options, const JointLimits& limits,
                     const Eigen::VectorXd& q_start, const RegressorFactory& regressor_factory,
                     const RegressorJacobianFactory* jacobian_factory,
                     const RegressorJacobianFactory* polish_jacobian_factory)
      : options_(options),
        limits_(limits),
        q_start_(q_start),
        polish_jacobian_factory_(polish_jacobian_factory),
        n_(static_cast<int>(q_start.size())),
        threads_(options.threads),
        dim_(DesignSize(options, n_)),
        rng_(options.seed) {
    MakeProblems(regressor_factory, jacobian_factory);
    MakeBounds();
  }
  ExcitationDesigner(const ExcitationDesigner&) = delete;
  ExcitationDesigner& operator=(const ExcitationDesigner&) = delete;

  ExcitationSummary Run(std::chrono::steady_clock::time_point t0) {
    rng_.seed(options_.seed);    // from the seed on every run
    nlopt_srand(options_.seed);  // ISRES draws from NLopt's own generator
    DrawRandomStarts();
    RunGlobalStage();
    summary_.global_criterion = best_value_;
    RunLocalStage();
    summary_.local_criterion = best_value_;
    RunBasinHopping();
    Polish();
    summary_.trajectory = best_;
    summary_.final_criterion = best_value_;
    summary_.max_violation =
        ExcitationConstraints(best_, limits_, problems_[0].constraint_samples * 4).maxCoeff();
    for (const DesignProblem& p : problems_) summary_.evaluations += p.evaluations;
    summary_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return summary_;
  }

 private:
  // One problem (callbacks with their own workspace, evaluation count, continuation power) per
  // thread; problems_[0] also serves the main thread between the parallel sections.
  void MakeProblems(const RegressorFactory& regressor_factory,
                    const RegressorJacobianFactory* jacobian_factory) {
    for (int t = 0; t < threads_; ++t) {
      regressors_.push_back(regressor_factory());
      if (jacobian_factory != nullptr) jacobians_.push_back((*jacobian_factory)());
    }
    const int constraint_samples = ConstraintSamples(options_);
    if (options_.formulation == ExcitationFormulation::kLinear) {
      linear_ = MakeLinearConstraints(options_, limits_, q_start_, constraint_samples);
      if (jacobian_factory != nullptr) {
        basis_ = MakeBasis(options_, q_start_, CriterionTimes(options_));
      }
    }
    problems_.resize(static_cast<size_t>(threads_));
    for (int t = 0; t < threads_; ++t) {
      DesignProblem& problem = problems_[static_cast<size_t>(t)];
      problem.options = &options_;
      problem.limits = &limits_;
      problem.q_start = &q_start_;
      problem.regressor = &regressors_[static_cast<size_t>(t)];
      problem.constraint_samples = constraint_samples;
      problem.scaled = options_.formulation == ExcitationFormulation::kScaled;
      if (options_.formulation == ExcitationFormulation::kLinear) {
        problem.linear = &linear_;
        if (jacobian_factory != nullptr) {
          problem.jacobian = &jacobians_[static_cast<size_t>(t)];
          problem.basis = basis_;
        }
      }
    }
  }

  // Coefficients within ±q̇_max of their joint; free offsets strictly inside the joint range.
  void MakeBounds() {
    lower_.resize(static_cast<size_t>(dim_));
    upper_.resize(static_cast<size_t>(dim_));
    const int m = options_.harmonics - 1;
    for (int i = 0; i < n_; ++i) {
      for (int j = 0; j < 2 * m; ++j) {
        lower_[2 * m * i + j] = -limits_.qd_max(i);
        upper_[2 * m * i + j] = limits_.qd_max(i);
      }
      if (options_.free_offsets) {
        // Strictly inside (0.1% of the range), so that scaling about q_s is defined.
        const double margin = 1e-3 * (limits_.q_max(i) - limits_.q_min(i));
        lower_[2 * m * n_ + i] = limits_.q_min(i) + margin;
        upper_[2 * m * n_ + i] = limits_.q_max(i) - margin;
      }
    }
  }

  double Evaluate(const FourierTrajectory& f) {
    ++problems_[0].evaluations;
    return EvaluateExcitationCriterion(options_.criterion, f, regressors_[0],
                                       options_.criterion_samples);
  }

  // Brings a stage's result back inside the limits (COBYLA and ISRES may end marginally out)
  // and 0.1% below them, which covers the peaks between the points of a grid with 160 points
  // per period of the highest harmonic (a sampled maximum is low by at most ~(π/160)²/2).
  FourierTrajectory Feasible(const std::vector<double>& x) const {
    const DesignProblem& problem = problems_[0];
    const FourierTrajectory f = problem.Trajectory(x.data(), static_cast<unsigned>(dim_));
    if (problem.scaled) return problem.ScaledOntoLimits(f);  // what the objective evaluated
    return ScaleIntoLimits(f, f.StartPosition(), limits_, problem.constraint_samples * 4, 1e-3);
  }

  // The feasible design of x, kept if it beats the best so far; returns its criterion.
  double Consider(const std::vector<double>& x) {
    const FourierTrajectory f = Feasible(x);
    const double value = Evaluate(f);
    if (value < best_value_) {
      best_value_ = value;
      best_ = f;
    }
    return value;
  }

  std::vector<double> DesignOf(const FourierTrajectory& f) const {
    const Eigen::VectorXd start = DesignVector(options_, f);
    return {start.data(), start.data() + dim_};  // the iterator-range constructor
  }

  void DrawRandomStarts() {
    for (int k = 0; k < options_.random_starts; ++k) {
      FourierTrajectory candidate = RandomFeasibleTrajectory(options_, limits_, q_start_, &rng_);
      const double value = Evaluate(candidate);
      starts_.emplace_back(value, candidate);
      if (value < best_value_) {
        best_value_ = value;
        best_ = candidate;
      }
    }
    std::stable_sort(starts_.begin(), starts_.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    summary_.start_criterion = best_value_;
    summary_.random_starts = options_.random_starts;
  }

  // One local run on thread t: the continuation stages on the soft condition number, then the
  // criterion.
  std::string LocalRun(int t, std::vector<double>* x, const std::vector<double>& powers) {
    const nlopt::algorithm local = NloptAlgorithm(options_.local_algorithm);
    DesignProblem* p = &problems_[static_cast<size_t>(t)];
    std::string result;
    for (const double power : powers) {
      p->power = power;
      result += RunStage(local, options_.local_evaluations, p, lower_, upper_, x) + "+";
    }
    p->power = 0.0;
    return result + RunStage(local, options_.local_evaluations, p, lower_, upper_, x);
  }

  // Local runs from `from` on the threads; then, in order, each result is considered and its
  // NLopt results appended to *results (comma-separated) and its criterion to *criteria.
  void LocalRuns(const std::vector<FourierTrajectory>& from, const std::vector<double>& powers,
                 std::string* results, std::vector<double>* criteria) {
    std::vector<std::vector<double>> x(from.size());
    std::vector<std::string> result(from.size());
    ParallelFor(static_cast<int>(from.size()), threads_, [&](int k, int t) {
      x[static_cast<size_t>(k)] = DesignOf(from[static_cast<size_t>(k)]);
      result[static_cast<size_t>(k)] = LocalRun(t, &x[static_cast<size_t>(k)], powers);
    });
    for (size_t k = 0; k < from.size(); ++k) {
      *results += (results->empty() ? "" : ",") + result[k];
      const double value = Consider(x[k]);
      if (criteria != nullptr) criteria->push_back(value);
    }
  }

  void RunGlobalStage() {
    if (options_.global_algorithm == GlobalStage::kIsres) {
      std::vector<double> x = DesignOf(best_);
      summary_.global_result = RunStage(nlopt::GN_ISRES, options_.global_evaluations,
                                        problems_.data(), lower_, upper_, &x);
      Consider(x);
    } else if (options_.global_algorithm == GlobalStage::kMultistart) {
      std::vector<FourierTrajectory> from = {best_};
      for (int k = 1; k < options_.multistart_points; ++k) {
        from.push_back(RandomFeasibleTrajectory(options_, limits_, q_start_, &rng_));
      }
      summary_.global_result = "";
      LocalRuns(from, options_.continuation, &summary_.global_result, nullptr);
    } else {
      summary_.global_result = "skipped";
    }
  }

  // The global result (or the best random start) first, then the next best random starts.
  void RunLocalStage() {
    if (options_.local_algorithm == LocalAlgorithm::kNone) {
      summary_.local_result = "skipped";
      return;
    }
    std::vector<FourierTrajectory> from = {best_};
    for (size_t k = 1; k < starts_.size() && static_cast<int>(from.size()) < options_.local_starts;
         ++k) {
      from.push_back(starts_[k].second);
    }
    summary_.local_result.clear();
    LocalRuns(from, options_.continuation, &summary_.local_result, &summary_.local_criteria);
  }

  void RunBasinHopping() {
    for (int k = 0; k < options_.hops; k += options_.hop_round) {
      // A round's perturbations are all drawn from the same best design, one after the other.
      std::vector<FourierTrajectory> from;
      for (int j = k; j < std::min(options_.hops, k + options_.hop_round); ++j) {
        from.push_back(PerturbDesign(options_, limits_, q_start_, best_, &rng_));
      }
      LocalRuns(from, options_.hop_continuation, &summary_.hop_result, &summary_.hop_criteria);
    }
  }

  // The best design so far, once more on the true criterion with its own budget (the local
  // runs' last stages mostly stop at their evaluation limit).
  void Polish() {
    const LocalAlgorithm polish_algorithm =
        options_.polish_algorithm.value_or(options_.local_algorithm);
    if (options_.polish_evaluations <= 0 || polish_algorithm == LocalAlgorithm::kNone) return;
    DesignProblem& problem = problems_[0];
    std::vector<double> x = DesignOf(best_);
    problem.power = 0.0;
    RegressorJacobianFunction polish_jacobian;
    // The local runs' set-up, restored after the polish.
    const bool local_scaled = problem.scaled;
    const LinearConstraints* local_linear = problem.linear;
    const RegressorJacobianFunction* local_jacobian = problem.jacobian;
    if (IsUnconstrainedAlgorithm(polish_algorithm)) {
      // A direct search of the exact criterion, every candidate scaled onto the limits (and
      // Feasible then scales the result as the objective did).
      problem.scaled = true;
      problem.linear = nullptr;
      problem.jacobian = nullptr;
    } else if (polish_jacobian_factory_ != nullptr && problem.jacobian != nullptr) {
      polish_jacobian = (*polish_jacobian_factory_)();
      problem.jacobian = &polish_jacobian;
    }
    summary_.polish_algorithm = LocalAlgorithmToString(polish_algorithm);
    summary_.polish_result = RunStage(NloptAlgorithm(polish_algorithm), options_.polish_evaluations,
                                      &problem, lower_, upper_, &x);
    summary_.polish_criterion = Consider(x);
    problem.scaled = local_scaled;
    problem.linear = local_linear;
    problem.jacobian = local_jacobian;  // polish_jacobian ends with this function
  }

  const ExcitationOptions& options_;
  const JointLimits& limits_;
  const Eigen::VectorXd& q_start_;
  const RegressorJacobianFactory* polish_jacobian_factory_;
  const int n_, threads_, dim_;
  std::vector<RegressorFunction> regressors_;
  std::vector<RegressorJacobianFunction> jacobians_;
  LinearConstraints linear_;
  TrajectoryBasis basis_;
  std::vector<DesignProblem> problems_;
  std::vector<double> lower_, upper_;
  std::mt19937 rng_;
  ExcitationSummary summary_;
  FourierTrajectory best_;
  double best_value_ = std::numeric_limits<double>::infinity();
  std::vector<std::pair<double, FourierTrajectory>> starts_;  // random starts, best first
};

}  // namespace

ExcitationSummary OptimizeExcitation(const ExcitationOptions& options, const JointLimits& limits,
                                     const Eigen::VectorXd& q_start,
                                     const RegressorFactory& regressor_factory,
                                     const RegressorJacobianFactory* jacobian_factory,
                                     const RegressorJacobianFactory* polish_jacobian_factory) {
  const auto t0 = std::chrono::steady_clock::now();
  CheckDesignInputs(options, limits, q_start);
  ExcitationDesigner designer(options, limits, q_start, regressor_factory, jacobian_factory,
                              polish_jacobian_factory);
  return designer.Run(t0);
}

}  // namespace dynid::ident
