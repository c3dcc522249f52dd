#include "dynid/ident/excitation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "dynid/core/error.h"

namespace dynid::ident {
namespace {

// Coulomb–viscous single joint: τ = [q̈, sgn q̇, q̇]·[I, f_c, f_v].
void JointRegressor(const Eigen::VectorXd& /*q*/, const Eigen::VectorXd& qd,
                    const Eigen::VectorXd& qdd, Eigen::MatrixXd* rows) {
  rows->resize(1, 3);
  (*rows) << qdd(0), (qd(0) > 0 ? 1.0 : (qd(0) < 0 ? -1.0 : 0.0)), qd(0);
}

// Planar two-link arm in a vertical plane (Siciliano et al., Robotics, section 7.3.2): 5 base
// inertial parameters [a, b, d, m1 lc1 + m2 l1, m2 lc2] plus Coulomb and viscous friction per
// joint: the shape of an rbd base regressor with friction columns.
void TwoLinkRegressor(const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                      const Eigen::VectorXd& qdd, Eigen::MatrixXd* rows) {
  const double g = 9.81, c1 = std::cos(q(0)), c2 = std::cos(q(1)), s2 = std::sin(q(1));
  const double c12 = std::cos(q(0) + q(1));
  auto sgn = [](double v) { return v > 0 ? 1.0 : (v < 0 ? -1.0 : 0.0); };
  rows->setZero(2, 9);
  (*rows)(0, 0) = qdd(0);
  (*rows)(0, 1) = c2 * (2 * qdd(0) + qdd(1)) - s2 * (qd(1) * qd(1) + 2 * qd(0) * qd(1));
  (*rows)(0, 2) = qdd(1);
  (*rows)(0, 3) = g * c1;
  (*rows)(0, 4) = g * c12;
  (*rows)(1, 1) = c2 * qdd(0) + s2 * qd(0) * qd(0);
  (*rows)(1, 2) = qdd(0) + qdd(1);
  (*rows)(1, 4) = g * c12;
  (*rows)(0, 5) = sgn(qd(0));
  (*rows)(0, 6) = qd(0);
  (*rows)(1, 7) = sgn(qd(1));
  (*rows)(1, 8) = qd(1);
}

JointLimits Limits(int dof) {
  JointLimits limits;
  limits.q_min = Eigen::VectorXd::Constant(dof, -1.0);
  limits.q_max = Eigen::VectorXd::Constant(dof, 1.5);
  limits.qd_max = Eigen::VectorXd::Constant(dof, 1.5);
  limits.qdd_max = Eigen::VectorXd::Constant(dof, 3.0);
  return limits;
}

// Constant rows [[1, 0], [0, 2]]: the scaled columns are orthonormal (cond = 1) and
// WᵀW / rows = diag(1/2, 2), whose determinant is 1 (−log det = 0).
TEST(ExcitationCriterion, MatchesHandComputedValues) {
  const FourierTrajectory f(10.0, Eigen::MatrixXd::Zero(1, 2), Eigen::MatrixXd::Zero(1, 2),
                            Eigen::VectorXd::Zero(1));
  const RegressorFunction constant = [](const Eigen::VectorXd&, const Eigen::VectorXd&,
                                        const Eigen::VectorXd&, Eigen::MatrixXd* rows) {
    rows->resize(2, 2);
    (*rows) << 1, 0, 0, 2;
  };
  EXPECT_NEAR(EvaluateExcitationCriterion(ExcitationCriterion::kConditionNumber, f, constant, 10),
              1.0, 1e-14);
  EXPECT_NEAR(EvaluateExcitationCriterion(ExcitationCriterion::kLogDet, f, constant, 10), 0.0,
              1e-13);
  // Rows [1, 1]: rank 1, reported as 1e20.
  const RegressorFunction singular = [](const Eigen::VectorXd&, const Eigen::VectorXd&,
                                        const Eigen::VectorXd&,
                                        Eigen::MatrixXd* rows) { rows->setOnes(1, 2); };
  EXPECT_GE(EvaluateExcitationCriterion(ExcitationCriterion::kConditionNumber, f, singular, 10),
            1e15);
}

// Scaling a random trajectory onto the limits makes one constraint active at −margin·slack and
// keeps all others inside.
TEST(ScaleIntoLimits, PutsTheTrajectoryOnTheLimits) {
  ExcitationOptions options;
  std::mt19937 rng(3);
  const JointLimits limits = Limits(2);
  const Eigen::VectorXd q_s = Eigen::VectorXd::Constant(2, 0.2);
  const FourierTrajectory f = RandomFeasibleTrajectory(options, limits, q_s, &rng);
  const Eigen::VectorXd c = ExcitationConstraints(f, limits, 200);
  EXPECT_LE(c.maxCoeff(), 0.0);
  EXPECT_GT(c.maxCoeff(), -2e-3);  // margin 1e-3 of a slack of at most 1 (normalised)
  EXPECT_LT(f.FreeCoefficients().norm(), 1e3);
}

// Multistart COBYLA on the single-joint friction model: within limits on a dense grid (4000
// points, 20× the optimiser's), and the criterion is lower than the best random start.
TEST(OptimizeExcitation, SingleJointMultistartImprovesAndStaysWithinLimits) {
  ExcitationOptions options;
  options.global_algorithm = "multistart";
  options.multistart_points = 3;
  options.local_evaluations = 400;
  options.random_starts = 10;
  const JointLimits limits = Limits(1);
  const ExcitationSummary summary =
      OptimizeExcitation(options, limits, Eigen::VectorXd::Constant(1, 0.2), JointRegressor);
  EXPECT_LT(summary.final_criterion, 0.95 * summary.start_criterion)
      << summary.Report(options.criterion);
  EXPECT_LE(ExcitationConstraints(summary.trajectory, limits, 4000).maxCoeff(), 0.0);
  EXPECT_NEAR(summary.final_criterion,
              EvaluateExcitationCriterion(options.criterion, summary.trajectory, JointRegressor,
                                          options.criterion_samples),
              1e-12 * summary.final_criterion);
  Eigen::VectorXd q, qd, qdd;
  summary.trajectory.Evaluate(0.0, &q, &qd, &qdd);
  EXPECT_NEAR(q(0), 0.2, 1e-12);
  EXPECT_NEAR(qd.norm() + qdd.norm(), 0.0, 1e-12);
}

// ISRES then COBYLA on the two-link base regressor with friction (9 parameters), for both
// criteria.
TEST(OptimizeExcitation, TwoLinkIsresThenCobylaImprovesBothCriteria) {
  for (ExcitationCriterion criterion :
       {ExcitationCriterion::kConditionNumber, ExcitationCriterion::kLogDet}) {
    ExcitationOptions options;
    options.criterion = criterion;
    options.harmonics = 4;
    options.global_evaluations = 1500;
    options.local_evaluations = 1500;
    options.random_starts = 10;
    const JointLimits limits = Limits(2);
    const ExcitationSummary summary =
        OptimizeExcitation(options, limits, Eigen::VectorXd::Constant(2, 0.2), TwoLinkRegressor);
    const std::string report = summary.Report(criterion);
    if (criterion == ExcitationCriterion::kConditionNumber) {
      EXPECT_LT(summary.final_criterion, 0.8 * summary.start_criterion) << report;
    } else {
      EXPECT_LT(summary.final_criterion, summary.start_criterion - 0.5) << report;
    }
    EXPECT_LE(summary.global_criterion, summary.start_criterion);
    EXPECT_LE(summary.final_criterion, summary.global_criterion);
    EXPECT_LE(ExcitationConstraints(summary.trajectory, limits, 4000).maxCoeff(), 0.0) << report;
  }
}

TEST(OptimizeExcitation, LdSlsqpWithFiniteDifferenceGradientsImproves) {
  ExcitationOptions options;
  options.harmonics = 3;
  options.global_algorithm = "none";
  options.local_algorithm = "LD_SLSQP";
  options.local_evaluations = 300;
  options.random_starts = 5;
  const JointLimits limits = Limits(2);
  const ExcitationSummary summary =
      OptimizeExcitation(options, limits, Eigen::VectorXd::Constant(2, 0.2), TwoLinkRegressor);
  EXPECT_LT(summary.final_criterion, summary.start_criterion) << summary.Report(options.criterion);
  EXPECT_LE(ExcitationConstraints(summary.trajectory, limits, 4000).maxCoeff(), 0.0);
}

// The unconstrained formulation: every candidate is scaled onto the limits, so the result is
// feasible and touches a limit; with three local starts the local stage reports three runs.
TEST(OptimizeExcitation, ScaledSubplexWithLocalStartsImprovesWithinLimits) {
  ExcitationOptions options;
  options.harmonics = 3;
  options.global_algorithm = "none";
  options.formulation = "scaled";
  options.local_algorithm = "LN_SBPLX";
  options.log_criterion = true;
  options.local_starts = 3;
  options.local_evaluations = 300;
  options.random_starts = 10;
  const JointLimits limits = Limits(2);
  const ExcitationSummary summary =
      OptimizeExcitation(options, limits, Eigen::VectorXd::Constant(2, 0.2), TwoLinkRegressor);
  const std::string report = summary.Report(options.criterion);
  EXPECT_LT(summary.final_criterion, 0.9 * summary.start_criterion) << report;
  EXPECT_EQ(std::count(summary.local_result.begin(), summary.local_result.end(), ','), 2)
      << summary.local_result;
  const double worst = ExcitationConstraints(summary.trajectory, limits, 4000).maxCoeff();
  EXPECT_LE(worst, 0.0) << report;
  EXPECT_GT(worst, -0.01) << report;  // on (99.9% of) a limit
}

// Linear per-point constraints without a regressor Jacobian: SLSQP with forward-difference
// criterion gradients and exact constraint gradients.
TEST(OptimizeExcitation, LinearConstraintsKeepTheDesignFeasible) {
  ExcitationOptions options;
  options.harmonics = 3;
  options.global_algorithm = "none";
  options.formulation = "linear";
  options.local_algorithm = "LD_SLSQP";
  options.local_evaluations = 300;
  options.random_starts = 5;
  const JointLimits limits = Limits(2);
  const ExcitationSummary summary =
      OptimizeExcitation(options, limits, Eigen::VectorXd::Constant(2, 0.2), TwoLinkRegressor);
  EXPECT_LT(summary.final_criterion, summary.start_criterion) << summary.Report(options.criterion);
  EXPECT_LE(ExcitationConstraints(summary.trajectory, limits, 4000).maxCoeff(), 0.0);
}

TEST(OptimizeExcitation, RejectsBadInput) {
  ExcitationOptions options;
  options.global_algorithm = "GN_DIRECT";
  std::string error;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "global algorithm 'GN_DIRECT' is not one of GN_ISRES, multistart, none");
  options = ExcitationOptions();
  options.local_algorithm = "LN_PRAXIS";
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error,
            "local algorithm 'LN_PRAXIS' is not one of LN_COBYLA, LD_SLSQP, LD_MMA, LN_BOBYQA, "
            "LN_SBPLX, LN_NELDERMEAD, none");
  options.local_algorithm = "LN_BOBYQA";
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error,
            "local algorithm 'LN_BOBYQA' takes no constraints: it needs formulation 'scaled'");
  options.formulation = "penalty";
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "formulation 'penalty' is not one of constrained, linear, scaled");
  options.formulation = "scaled";
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "global algorithm GN_ISRES needs formulation 'constrained'");
  options.global_algorithm = "none";
  options.local_starts = 0;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "local_starts must be at least 1, got 0");
  options.local_starts = 1;
  options.criterion = ExcitationCriterion::kLogDet;
  options.log_criterion = true;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "log_criterion applies to criterion 'cond' only");
  options = ExcitationOptions();
  options.harmonics = 1;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "harmonics must be at least 2, got 1");
  try {
    OptimizeExcitation(ExcitationOptions(), Limits(1), Eigen::VectorXd::Constant(1, 1.5),
                       JointRegressor);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "excitation: start position 1.5 of joint 0 is not strictly inside "
                 "[-1, 1.5]");
  }
  JointLimits bad = Limits(1);
  bad.qd_max(0) = 0.0;
  try {
    OptimizeExcitation(ExcitationOptions(), bad, Eigen::VectorXd::Constant(1, 0.0), JointRegressor);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "joint limits of joint 0: need q_min < q_max and positive finite "
                 "qd_max, qdd_max (got -1, 1.5, 0, 3)");
  }
}

}  // namespace
}  // namespace dynid::ident
