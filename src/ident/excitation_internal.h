// Internals of the excitation design (src/ident/excitation.cpp) that its tests check one by
// one: the design vector, the criterion and its gradient, the constraints, the scaling onto the
// limits and the random and basin-hopping candidates. Not part of the public API.
#ifndef DYNID_SRC_IDENT_EXCITATION_INTERNAL_H_
#define DYNID_SRC_IDENT_EXCITATION_INTERNAL_H_

#include <random>

#include <Eigen/Core>

#include "dynid/ident/excitation.h"
#include "dynid/ident/fourier_trajectory.h"

namespace dynid::ident {

// The smooth p-norm surrogate of cond(W̃) = sqrt(λ_max/λ_min) from the eigenvalues λ of the
// scaled information matrix W̃ᵀW̃: sqrt((Σλ_i^p)^{1/p} / (Σλ_i^{−p})^{−1/p}), which lies in
// [cond, r^{1/p} cond] for r eigenvalues. Returns its log; `d_log` (may be null) gets
// ∂ log/∂λ_i = (λ_i^{p−1}/Σλ^p − λ_i^{−p−1}/Σλ^{−p}) / 2 (computed in log space: λ^{±p}
// overflows for p = 64).
double LogSoftConditionNumber(const Eigen::VectorXd& lambda, double p, Eigen::VectorXd* d_log);

// Free-offset designs: q_s is the tail of the design vector. Returns the trajectory of design
// vector x (q_start is used unless options.free_offsets), and the design vector of a
// trajectory.
FourierTrajectory TrajectoryFromDesign(const ExcitationOptions& options,
                                       const Eigen::VectorXd& q_start, const Eigen::VectorXd& x);
Eigen::VectorXd DesignVector(const ExcitationOptions& options, const FourierTrajectory& f);

// Criterion of `trajectory` from `samples` regressor evaluations over one period; 1e20 when W
// is rank deficient.
double EvaluateExcitationCriterion(ExcitationCriterion criterion,
                                   const FourierTrajectory& trajectory,
                                   const RegressorFunction& regressor, int samples);

// 4·dof normalised constraints on `samples` points over one period, ≤ 0 when feasible:
// per joint (max q − q_max)/range, (q_min − min q)/range, max|q̇|/q̇_max − 1, max|q̈|/q̈_max − 1.
Eigen::VectorXd ExcitationConstraints(const FourierTrajectory& trajectory,
                                      const JointLimits& limits, int samples);

// Scales the motion about q_start (q − q_s, q̇ and q̈ are linear in the coefficients) by the
// largest s that keeps it within (1 − margin) of every limit on `samples` points; with
// grow = false s is capped at 1 (shrink only). q_start must lie strictly within the limits.
FourierTrajectory ScaleIntoLimits(const FourierTrajectory& trajectory,
                                  const Eigen::VectorXd& q_start, const JointLimits& limits,
                                  int samples, double margin = 1e-3, bool grow = false);

// Random coefficients, uniform in ±q̇_max,i, then scaled onto 99.9% of the limits about the
// start; with options.free_offsets the start is drawn first, uniform in (q_min, q_max), and
// q_start is not used.
FourierTrajectory RandomFeasibleTrajectory(const ExcitationOptions& options,
                                           const JointLimits& limits,
                                           const Eigen::VectorXd& q_start, std::mt19937* rng);

// A basin-hopping step from `best` (ExcitationOptions::hops): the free coefficients of every
// joint (of options.hop_joints joints drawn at random, if > 0) move by up to
// ±hop_size·max_j |x_ij| of that joint and, with free offsets, its start by up to
// ±hop_size·(half its swing), clamped 0.1% inside its range, uniformly; each joint is then
// scaled about its start onto 99.9% of its own limits where it exceeds them (on the
// constraint grid). Relative steps make hop_size independent of the robot's units and of how
// far the design is from its bounds.
FourierTrajectory PerturbDesign(const ExcitationOptions& options, const JointLimits& limits,
                                const Eigen::VectorXd& q_start, const FourierTrajectory& best,
                                std::mt19937* rng);

// The criterion (log cond when log_criterion, else as EvaluateExcitationCriterion) of the
// trajectory with free coefficients x, and its gradient with respect to x (may be null):
// with W̃ = W D⁻¹ (unit columns), ∂ log cond/∂W̃ = ũ₁ṽ₁ᵀ/σ₁ − ũ_r ṽ_rᵀ/σ_r, mapped through
// the column scaling and the chain rule ∂W/∂x = Σ_j ∂Y/∂(q_j, q̇_j, q̈_j) ∂(q_j, q̇_j, q̈_j)/∂x
// (the Fourier series is linear in x); −log det: ∂/∂W = −2 W (WᵀW)⁻¹. With power p > 0
// (criterion cond only) the criterion is the log soft condition number of that p
// (LogSoftConditionNumber; exp of it without log_criterion), with ∂/∂W̃ = Σ_i w_i 2 W̃ v_i v_iᵀ,
// w_i = ∂ log/∂λ_i. x is a design vector (TrajectoryFromDesign).
double ExcitationCriterionGradient(const ExcitationOptions& options, const Eigen::VectorXd& q_start,
                                   const Eigen::VectorXd& x,
                                   const RegressorJacobianFunction& jacobian,
                                   Eigen::VectorXd* gradient, double power = 0.0);

}  // namespace dynid::ident

#endif  // DYNID_SRC_IDENT_EXCITATION_INTERNAL_H_
