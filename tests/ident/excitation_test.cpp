#include "dynid/ident/excitation.h"

#include <ceres/jet.h>
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <vector>

#include "common/central_difference.h"
#include "dynid/core/error.h"
#include "ident/excitation_internal.h"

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
// joint: the shape of an rbd base regressor with friction columns. Templated on the scalar so
// that ceres::Jet gives the exact regressor Jacobian.
template <typename T>
void TwoLinkRows(const Eigen::Matrix<T, 2, 1>& q, const Eigen::Matrix<T, 2, 1>& qd,
                 const Eigen::Matrix<T, 2, 1>& qdd, Eigen::Matrix<T, 2, 9>* out) {
  using std::cos;
  using std::sin;
  const double g = 9.81;
  const T c1 = cos(q(0)), c2 = cos(q(1)), s2 = sin(q(1)), c12 = cos(q(0) + q(1));
  auto sgn = [](const T& v) { return T(v > T(0) ? 1.0 : (v < T(0) ? -1.0 : 0.0)); };
  Eigen::Matrix<T, 2, 9>& rows = *out;
  rows.setConstant(T(0.0));
  rows(0, 0) = qdd(0);
  rows(0, 1) = c2 * (2.0 * qdd(0) + qdd(1)) - s2 * (qd(1) * qd(1) + 2.0 * qd(0) * qd(1));
  rows(0, 2) = qdd(1);
  rows(0, 3) = g * c1;
  rows(0, 4) = g * c12;
  rows(1, 1) = c2 * qdd(0) + s2 * qd(0) * qd(0);
  rows(1, 2) = qdd(0) + qdd(1);
  rows(1, 4) = g * c12;
  rows(0, 5) = sgn(qd(0));
  rows(0, 6) = qd(0);
  rows(1, 7) = sgn(qd(1));
  rows(1, 8) = qd(1);
}

// ∂rows/∂(q, q̇, q̈) of TwoLinkRows by forward-mode AD (one Jet of 6 derivatives).
void TwoLinkJacobian(const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                     const Eigen::VectorXd& qdd, Eigen::MatrixXd* rows,
                     std::vector<Eigen::MatrixXd>* d_rows) {
  using Jet = ceres::Jet<double, 6>;
  Eigen::Matrix<Jet, 2, 1> qj, qdj, qddj;
  for (int i = 0; i < 2; ++i) {
    qj(i) = Jet(q(i), i);
    qdj(i) = Jet(qd(i), 2 + i);
    qddj(i) = Jet(qdd(i), 4 + i);
  }
  Eigen::Matrix<Jet, 2, 9> r;
  TwoLinkRows(qj, qdj, qddj, &r);
  rows->resize(2, 9);
  d_rows->assign(6, Eigen::MatrixXd(2, 9));
  for (int a = 0; a < 2; ++a) {
    for (int b = 0; b < 9; ++b) {
      (*rows)(a, b) = r(a, b).a;
      for (int i = 0; i < 6; ++i) (*d_rows)[static_cast<size_t>(i)](a, b) = r(a, b).v(i);
    }
  }
}

void TwoLinkRegressor(const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                      const Eigen::VectorXd& qdd, Eigen::MatrixXd* rows) {
  Eigen::Matrix<double, 2, 9> r;
  TwoLinkRows<double>(q.head<2>(), qd.head<2>(), qdd.head<2>(), &r);
  *rows = r;
}

// The hand-written double version the templated one replaced, kept as a cross-check.
void TwoLinkRegressorDirect(const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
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

// The small design problem of the optimiser tests: 4 harmonics, no global stage, linear
// constraints, SLSQP on log cond from the best of 20 random starts.
ExcitationOptions TwoLinkSlsqpOptions() {
  ExcitationOptions options;
  options.harmonics = 4;
  options.global_algorithm = GlobalStage::kNone;
  options.formulation = ExcitationFormulation::kLinear;
  options.local_algorithm = LocalAlgorithm::kSlsqp;
  options.log_criterion = true;
  options.random_starts = 20;
  return options;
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
  options.global_algorithm = GlobalStage::kMultistart;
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

// The default stages (ISRES, then COBYLA) on `criterion` with half the default evaluation
// budgets, 4 harmonics and 10 random starts.
ExcitationOptions HalfBudget(ExcitationCriterion criterion) {
  ExcitationOptions options;
  options.criterion = criterion;
  options.harmonics = 4;
  options.global_evaluations = options.local_evaluations = 1500;
  options.random_starts = 10;
  return options;
}

// ISRES then COBYLA on the two-link base regressor with friction (9 parameters), for both
// criteria.
TEST(OptimizeExcitation, TwoLinkIsresThenCobylaImprovesBothCriteria) {
  for (ExcitationCriterion criterion :
       {ExcitationCriterion::kConditionNumber, ExcitationCriterion::kLogDet}) {
    const ExcitationOptions options = HalfBudget(criterion);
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

// Three harmonics, no global stage, one local algorithm with 300 evaluations from the best of
// `random_starts` random starts.
ExcitationOptions LocalStageOnly(LocalAlgorithm algorithm, int random_starts) {
  ExcitationOptions options;
  options.harmonics = 3;
  options.global_algorithm = GlobalStage::kNone;
  options.local_algorithm = algorithm;
  options.local_evaluations = 300;
  options.random_starts = random_starts;
  return options;
}

// The two-link design from q_s = 0.2 within Limits(2).
ExcitationSummary DesignTwoLink(const ExcitationOptions& options) {
  return OptimizeExcitation(options, Limits(2), Eigen::VectorXd::Constant(2, 0.2),
                            TwoLinkRegressor);
}

TEST(OptimizeExcitation, LdSlsqpWithFiniteDifferenceGradientsImproves) {
  const ExcitationOptions options = LocalStageOnly(LocalAlgorithm::kSlsqp, 5);
  const ExcitationSummary summary = DesignTwoLink(options);
  EXPECT_LT(summary.final_criterion, summary.start_criterion) << summary.Report(options.criterion);
  EXPECT_LE(ExcitationConstraints(summary.trajectory, Limits(2), 4000).maxCoeff(), 0.0);
}

// The unconstrained formulation: every candidate is scaled onto the limits, so the result is
// feasible and touches a limit; with three local starts the local stage reports three runs.
TEST(OptimizeExcitation, ScaledSubplexWithLocalStartsImprovesWithinLimits) {
  ExcitationOptions options = LocalStageOnly(LocalAlgorithm::kSbplx, 10);
  options.formulation = ExcitationFormulation::kScaled;
  options.log_criterion = true;
  options.local_starts = 3;
  const ExcitationSummary summary = DesignTwoLink(options);
  const std::string report = summary.Report(options.criterion);
  EXPECT_LT(summary.final_criterion, 0.9 * summary.start_criterion) << report;
  EXPECT_EQ(std::count(summary.local_result.begin(), summary.local_result.end(), ','), 2)
      << summary.local_result;
  const double worst = ExcitationConstraints(summary.trajectory, Limits(2), 4000).maxCoeff();
  EXPECT_LE(worst, 0.0) << report;
  EXPECT_GT(worst, -0.01) << report;  // on (99.9% of) a limit
}

// Linear per-point constraints without a regressor Jacobian: SLSQP with forward-difference
// criterion gradients and exact constraint gradients.
TEST(OptimizeExcitation, LinearConstraintsKeepTheDesignFeasible) {
  ExcitationOptions options = LocalStageOnly(LocalAlgorithm::kSlsqp, 5);
  options.formulation = ExcitationFormulation::kLinear;
  const ExcitationSummary summary = DesignTwoLink(options);
  EXPECT_LT(summary.final_criterion, summary.start_criterion) << summary.Report(options.criterion);
  EXPECT_LE(ExcitationConstraints(summary.trajectory, Limits(2), 4000).maxCoeff(), 0.0);
}

TEST(OptimizeExcitation, RejectsBadInput) {
  ExcitationOptions options;
  std::string error;
  // Names are parsed at the configuration boundary (LoadExciteConfig, excite_test.cpp); here
  // the combinations.
  options.local_algorithm = LocalAlgorithm::kBobyqa;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error,
            "local algorithm 'LN_BOBYQA' takes no constraints: it needs formulation 'scaled'");
  options.formulation = ExcitationFormulation::kScaled;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "global algorithm GN_ISRES needs formulation 'constrained'");
  options.global_algorithm = GlobalStage::kNone;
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

// The templated two-link regressor equals the hand-written one, and its Jet derivatives equal
// central differences of it (away from q̇ = 0, where the Coulomb columns jump).
TEST(TwoLinkTestRegressor, JacobianMatchesCentralDifferences) {
  Eigen::VectorXd q(2), qd(2), qdd(2);
  q << 0.3, -0.7;
  qd << 0.4, -1.1;
  qdd << -0.9, 2.0;
  Eigen::MatrixXd rows, direct;
  std::vector<Eigen::MatrixXd> d;
  TwoLinkJacobian(q, qd, qdd, &rows, &d);
  TwoLinkRegressorDirect(q, qd, qdd, &direct);
  EXPECT_LT((rows - direct).cwiseAbs().maxCoeff(), 1e-15);
  for (int i = 0; i < 6; ++i) {
    Eigen::VectorXd s(6), sp, sm;
    s << q, qd, qdd;
    const double h = 1e-6;
    sp = s;
    sm = s;
    sp(i) += h;
    sm(i) -= h;
    Eigen::MatrixXd rp, rm;
    TwoLinkRegressorDirect(sp.head(2), sp.segment(2, 2), sp.tail(2), &rp);
    TwoLinkRegressorDirect(sm.head(2), sm.segment(2, 2), sm.tail(2), &rm);
    EXPECT_LT((d[static_cast<size_t>(i)] - (rp - rm) / (2 * h)).cwiseAbs().maxCoeff(), 1e-8) << i;
  }
}

// Reference: numpy 1.24.2, sqrt((Σλ^p)^(1/p) / (Σλ^-p)^(-1/p)) for λ = [0.2, 0.25, 1, 2, 2.2]
// (/usr/bin/python3); cond = sqrt(2.2 / 0.2) = 3.3166247903554. The surrogate decreases towards
// cond as p grows and stays within [cond, 5^(1/p) cond].
TEST(LogSoftConditionNumber, ApproachesTheConditionNumberAsThePowerGrows) {
  Eigen::VectorXd lambda(5);
  lambda << 0.2, 0.25, 1.0, 2.0, 2.2;
  const double cond = 3.3166247903554;
  const double powers[3] = {4.0, 16.0, 64.0};
  const double reference[3] = {3.7070590168783384, 3.3399922284600785, 3.3166828659041125};
  double previous = 1e300;
  for (int k = 0; k < 3; ++k) {
    const double p = powers[k];
    Eigen::VectorXd d;
    const double soft = std::exp(LogSoftConditionNumber(lambda, p, &d));
    EXPECT_NEAR(soft, reference[k], 1e-13 * reference[k]) << p;
    EXPECT_GE(soft, cond);
    EXPECT_LE(soft, std::pow(5.0, 1.0 / p) * cond);
    EXPECT_LT(soft, previous);
    previous = soft;
    // ∂ log/∂λ_i against central differences.
    for (int i = 0; i < 5; ++i) {
      const double h = 1e-7;
      Eigen::VectorXd lp = lambda, lm = lambda;
      lp(i) += h;
      lm(i) -= h;
      const double fd =
          (LogSoftConditionNumber(lp, p, nullptr) - LogSoftConditionNumber(lm, p, nullptr)) /
          (2 * h);
      EXPECT_NEAR(d(i), fd, 1e-6 * d.cwiseAbs().maxCoeff()) << "p " << p << " i " << i;
    }
  }
  EXPECT_LT(previous / cond - 1.0, 2e-5);
  // p = 1000 would overflow λ^-p (0.2^-1000) without the log-space sums.
  EXPECT_NEAR(std::exp(LogSoftConditionNumber(lambda, 1000.0, nullptr)), cond, 1e-3 * cond);
  Eigen::VectorXd singular = lambda;
  singular(0) = 0.0;
  EXPECT_TRUE(std::isinf(LogSoftConditionNumber(singular, 4.0, nullptr)));
}

// The analytic gradient of the soft (p = 4, 16, 64) and the true log cond with respect to a
// free-offset design vector (coefficients and start position) against central differences of
// the same criterion, relative to the gradient's largest entry, on the two-link regressor.
TEST(ExcitationCriterionGradient, SoftAndTrueLogCondMatchCentralDifferences) {
  ExcitationOptions options;
  options.harmonics = 3;
  options.criterion_samples = 60;
  options.free_offsets = true;
  options.log_criterion = true;
  const JointLimits limits = Limits(2);
  const Eigen::VectorXd q_s = Eigen::VectorXd::Constant(2, 0.2);
  std::mt19937 rng(5);
  const Eigen::VectorXd x =
      DesignVector(options, RandomFeasibleTrajectory(options, limits, q_s, &rng));
  ASSERT_EQ(x.size(), 2 * 2 * 2 + 2);
  const RegressorJacobianFunction jacobian = TwoLinkJacobian;
  for (const double power : {0.0, 4.0, 16.0, 64.0}) {
    Eigen::VectorXd g;
    const double f = ExcitationCriterionGradient(options, q_s, x, jacobian, &g, power);
    if (power == 0.0) {
      const double cond =
          EvaluateExcitationCriterion(options.criterion, TrajectoryFromDesign(options, q_s, x),
                                      TwoLinkRegressor, options.criterion_samples);
      EXPECT_NEAR(f, std::log(cond), 1e-12);
    }
    ASSERT_EQ(g.size(), x.size());
    for (Eigen::Index m = 0; m < x.size(); ++m) {
      const double fd = test_support::CentralDifference(
          [&](const Eigen::VectorXd& at) {
            return ExcitationCriterionGradient(options, q_s, at, jacobian, nullptr, power);
          },
          x, m, 1e-6);
      EXPECT_NEAR(g(m), fd, 1e-6 * g.cwiseAbs().maxCoeff()) << "p " << power << " m " << m;
    }
  }
}

// Free offsets: every random start rests at its own start position, drawn inside the ranges
// (different per draw), at t = 0 and T_f, and lies on (99.9% of) the limits.
TEST(RandomFeasibleTrajectory, FreeOffsetsDrawTheStartInsideTheRanges) {
  ExcitationOptions options;
  options.harmonics = 4;
  options.free_offsets = true;
  const JointLimits limits = Limits(2);
  std::mt19937 rng(7);
  Eigen::VectorXd previous = Eigen::VectorXd::Constant(2, 0.2);
  for (int k = 0; k < 20; ++k) {
    const FourierTrajectory f =
        RandomFeasibleTrajectory(options, limits, Eigen::VectorXd::Constant(2, 0.2), &rng);
    const Eigen::VectorXd q_s = f.StartPosition();
    EXPECT_GT((q_s - previous).cwiseAbs().minCoeff(), 0.0);
    previous = q_s;
    EXPECT_TRUE((q_s.array() > limits.q_min.array()).all() &&
                (q_s.array() < limits.q_max.array()).all());
    for (const double t : {0.0, options.period}) {
      Eigen::VectorXd q, qd, qdd;
      f.Evaluate(t, &q, &qd, &qdd);
      EXPECT_LT((q - q_s).norm(), 1e-12);
      EXPECT_LT(qd.norm() + qdd.norm(), 1e-12);
    }
    // Scaled onto 99.9% of the limits on the constraint grid (40 N points per period); between
    // its points a peak of q̈ may stand out by up to ~(π/40)²/2 of its amplitude.
    const double worst = ExcitationConstraints(f, limits, 40 * options.harmonics).maxCoeff();
    EXPECT_LE(worst, 0.0);
    EXPECT_GT(worst, -2e-3);
    EXPECT_LT(ExcitationConstraints(f, limits, 4000).maxCoeff(), 3e-3);
    EXPECT_LT((DesignVector(options, f).tail(2) - q_s).norm(), 1e-15);
  }
}

// The small design problem: the two-link regressor with friction (9 parameters), 4 harmonics,
// linear constraints, SLSQP with the analytic gradient of log cond from the best 3 of 20
// random feasible starts; with free offsets the random starts draw the start position too.
// Each variant's improvement over its best random start is asserted with a margin below the
// value measured with this build (seed 1; GCC 12, NLopt 2.7.1): fixed start 1.589x (plain
// SLSQP, 4.524 → 2.847) and 1.712x (continuation p = 4, 16, 64, → 2.643); free offsets
// (best random start 4.458) 1.623x and 1.871x (→ 2.382). Continuation beats the plain runs.
TEST(OptimizeExcitation, TwoLinkContinuationAndFreeOffsetsImprove) {
  struct Variant {
    bool free_offsets;
    std::vector<double> continuation;
    double min_ratio;
  };
  const Variant variants[4] = {{false, {}, 1.55},
                               {false, {4.0, 16.0, 64.0}, 1.67},
                               {true, {}, 1.58},
                               {true, {4.0, 16.0, 64.0}, 1.82}};
  std::vector<double> ratios;
  const JointLimits limits = Limits(2);
  const RegressorJacobianFunction jacobian = TwoLinkJacobian;
  for (const Variant& v : variants) {
    ExcitationOptions options = TwoLinkSlsqpOptions();
    options.local_starts = 3;
    options.local_evaluations = 150;
    options.free_offsets = v.free_offsets;
    options.continuation = v.continuation;
    const ExcitationSummary summary = OptimizeExcitation(
        options, limits, Eigen::VectorXd::Constant(2, 0.2), TwoLinkRegressor, &jacobian);
    const std::string report = summary.Report(options.criterion);
    RecordProperty(fmt::format("ratio_{}_{}", v.free_offsets, v.continuation.size()),
                   fmt::format("{:.4f}", summary.start_criterion / summary.final_criterion));
    const double ratio = summary.start_criterion / summary.final_criterion;
    EXPECT_GT(ratio, v.min_ratio) << report;
    ratios.push_back(ratio);
    EXPECT_NEAR(summary.final_criterion,
                EvaluateExcitationCriterion(options.criterion, summary.trajectory, TwoLinkRegressor,
                                            options.criterion_samples),
                1e-12 * summary.final_criterion);
    EXPECT_LE(ExcitationConstraints(summary.trajectory, limits, 4000).maxCoeff(), 0.0) << report;
    const Eigen::VectorXd q_s = summary.trajectory.StartPosition();
    Eigen::VectorXd q, qd, qdd;
    summary.trajectory.Evaluate(options.period, &q, &qd, &qdd);
    EXPECT_LT((q - q_s).norm() + qd.norm() + qdd.norm(), 1e-12) << report;
    if (!v.free_offsets) {
      EXPECT_LT((q_s.array() - 0.2).abs().maxCoeff(), 1e-12);
    }
    // Three local runs, each of 1 + (continuation) stages.
    EXPECT_EQ(std::count(summary.local_result.begin(), summary.local_result.end(), ','), 2);
    EXPECT_EQ(std::count(summary.local_result.begin(), summary.local_result.end(), '+'),
              3 * static_cast<long>(v.continuation.size()));
  }
  ASSERT_EQ(ratios.size(), 4u);
  EXPECT_GT(ratios[1], 1.05 * ratios[0]);
  EXPECT_GT(ratios[3], 1.05 * ratios[2]);
}

// The polish run starts from the best local result on the true criterion: it is reported,
// the result is the better of the two, and with the local runs stopped early (10 evaluations)
// it improves on them.
TEST(OptimizeExcitation, PolishRefinesTheBestLocalResult) {
  ExcitationOptions options = TwoLinkSlsqpOptions();
  options.local_starts = 2;
  // Ten evaluations leave SLSQP far from converged whatever the build's rounding (at 30 an
  // ASan build's local run had already come within 0.2% of the polish's optimum).
  options.local_evaluations = 10;
  options.polish_evaluations = 300;
  const JointLimits limits = Limits(2);
  const RegressorJacobianFunction jacobian = TwoLinkJacobian;
  const ExcitationSummary summary = OptimizeExcitation(
      options, limits, Eigen::VectorXd::Constant(2, 0.2), TwoLinkRegressor, &jacobian);
  const std::string report = summary.Report(options.criterion);
  ASSERT_EQ(summary.local_criteria.size(), 2u);
  const double best_local =
      *std::min_element(summary.local_criteria.begin(), summary.local_criteria.end());
  EXPECT_FALSE(summary.polish_result.empty());
  EXPECT_NE(report.find("polish of the best:"), std::string::npos) << report;
  EXPECT_EQ(summary.final_criterion, std::min(best_local, summary.polish_criterion)) << report;
  EXPECT_LT(summary.polish_criterion, 0.99 * best_local) << report;
  EXPECT_LE(ExcitationConstraints(summary.trajectory, limits, 4000).maxCoeff(), 0.0) << report;

  // A polish Jacobian serves the polish run alone: made once, called only there (not at all
  // without a polish), and the local runs' own function there gives the result above.
  int made = 0, calls = 0;
  const RegressorFactory regressor = [] { return RegressorFunction(TwoLinkRegressor); };
  const RegressorJacobianFactory local = [] { return RegressorJacobianFunction(TwoLinkJacobian); };
  const RegressorJacobianFactory polish = [&made, &calls] {
    ++made;
    return RegressorJacobianFunction([&calls](const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                                              const Eigen::VectorXd& qdd, Eigen::MatrixXd* rows,
                                              std::vector<Eigen::MatrixXd>* d) {
      ++calls;
      TwoLinkJacobian(q, qd, qdd, rows, d);
    });
  };
  const Eigen::VectorXd q_s = Eigen::VectorXd::Constant(2, 0.2);
  const ExcitationSummary with_factory =
      OptimizeExcitation(options, limits, q_s, regressor, &local, &polish);
  EXPECT_EQ(made, 1);
  EXPECT_GT(calls, 0);
  EXPECT_EQ(calls % options.criterion_samples, 0);  // one call per sample and evaluation
  EXPECT_EQ(with_factory.polish_criterion, summary.polish_criterion);
  EXPECT_EQ(with_factory.final_criterion, summary.final_criterion);
  options.polish_evaluations = 0;
  made = calls = 0;
  OptimizeExcitation(options, limits, q_s, regressor, &local, &polish);
  EXPECT_EQ(made, 0);
  EXPECT_EQ(calls, 0);
}

// A direct-search polish (LN_SBPLX) of the exact criterion after converged SLSQP runs: the
// two-link regressor's Coulomb columns sgn q̇ make the sampled criterion jump where a velocity
// changes sign at a sample; the direct search, scaling every candidate onto the limits, steps
// across those edges and ends lower than an SLSQP polish of the same design (2.515 vs 2.589
// from 2.846 when written). It runs with the formulation "linear" of the local runs (no
// constraints reach SBPLX), calls no Jacobian, keeps the result within the limits and is
// reported with its algorithm.
TEST(OptimizeExcitation, DirectSearchPolishStepsAcrossCoulombEdges) {
  ExcitationOptions options = TwoLinkSlsqpOptions();
  options.local_starts = 2;
  options.local_evaluations = 1000;
  options.polish_evaluations = 1000;
  const JointLimits limits = Limits(2);
  const Eigen::VectorXd q_s = Eigen::VectorXd::Constant(2, 0.2);
  const RegressorFactory regressor = [] { return RegressorFunction(TwoLinkRegressor); };
  int calls = 0;
  const RegressorJacobianFactory jacobian = [&calls] {
    return RegressorJacobianFunction([&calls](const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                                              const Eigen::VectorXd& qdd, Eigen::MatrixXd* rows,
                                              std::vector<Eigen::MatrixXd>* d) {
      ++calls;
      TwoLinkJacobian(q, qd, qdd, rows, d);
    });
  };
  options.polish_evaluations = 0;
  OptimizeExcitation(options, limits, q_s, regressor, &jacobian, &jacobian);
  const int local_calls = calls;
  options.polish_evaluations = 1000;
  calls = 0;
  const ExcitationSummary slsqp =
      OptimizeExcitation(options, limits, q_s, regressor, &jacobian, &jacobian);
  const int slsqp_calls = calls;
  options.polish_algorithm = LocalAlgorithm::kSbplx;
  calls = 0;
  const ExcitationSummary sbplx =
      OptimizeExcitation(options, limits, q_s, regressor, &jacobian, &jacobian);
  const std::string report = sbplx.Report(options.criterion);
  RecordProperty("local", fmt::format("{:.6g}", sbplx.local_criterion));
  RecordProperty("slsqp_polish", fmt::format("{:.6g}", slsqp.polish_criterion));
  RecordProperty("sbplx_polish", fmt::format("{:.6g}", sbplx.polish_criterion));
  // The same local stage, then the polish runs apart.
  EXPECT_EQ(sbplx.local_criterion, slsqp.local_criterion);
  EXPECT_EQ(sbplx.local_criteria, slsqp.local_criteria);
  EXPECT_EQ(slsqp.polish_algorithm, "LD_SLSQP");
  EXPECT_EQ(sbplx.polish_algorithm, "LN_SBPLX");
  EXPECT_EQ(sbplx.polish_result, "MAXEVAL_REACHED") << report;
  EXPECT_NE(report.find("polish of the best:"), std::string::npos) << report;
  EXPECT_NE(report.find("(LN_SBPLX MAXEVAL_REACHED)"), std::string::npos) << report;
  EXPECT_LT(slsqp.polish_criterion, slsqp.local_criterion);
  EXPECT_LT(sbplx.polish_criterion, 0.99 * slsqp.polish_criterion)
      << slsqp.Report(options.criterion) << report;
  EXPECT_EQ(sbplx.final_criterion, sbplx.polish_criterion);
  EXPECT_NEAR(sbplx.final_criterion,
              EvaluateExcitationCriterion(options.criterion, sbplx.trajectory, TwoLinkRegressor,
                                          options.criterion_samples),
              1e-12 * sbplx.final_criterion);
  EXPECT_LE(ExcitationConstraints(sbplx.trajectory, limits, 4000).maxCoeff(), 0.0) << report;
  // The local runs call the Jacobian; the SLSQP polish does too, the direct search does not.
  EXPECT_GT(local_calls, 0);
  EXPECT_GT(slsqp_calls, local_calls);
  EXPECT_EQ(calls, local_calls);
}

// The polish algorithm is checked like the local one; a constrained one cannot polish the
// unconstrained formulation "scaled".
TEST(OptimizeExcitation, RejectsBadPolishAlgorithm) {
  ExcitationOptions options = TwoLinkSlsqpOptions();
  std::string error;
  options.polish_algorithm = LocalAlgorithm::kNone;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error,
            "polish algorithm 'none': leave polish_algorithm unset, or polish_evaluations 0");
  options.polish_algorithm = LocalAlgorithm::kBobyqa;
  EXPECT_TRUE(options.IsValid(&error)) << error;
  options.formulation = ExcitationFormulation::kScaled;
  options.local_algorithm = LocalAlgorithm::kSbplx;
  options.polish_algorithm = LocalAlgorithm::kCobyla;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error,
            "polish algorithm 'LN_COBYLA' takes constraints: with formulation 'scaled' use one of "
            "LN_BOBYQA, LN_SBPLX, LN_NELDERMEAD");
  options.polish_algorithm = LocalAlgorithm::kNelderMead;
  EXPECT_TRUE(options.IsValid(&error)) << error;
}

// The spectrum of the scaled information matrix gives the criterion (sqrt(λ_max/λ_min)), its
// eigenvalues sum to the number of columns (unit diagonal), its eigenvectors are orthonormal
// and are eigenvectors; a zero column is an error that names it.
TEST(ScaledInformationSpectrum, GivesTheConditionNumber) {
  ExcitationOptions options;
  options.harmonics = 4;
  const JointLimits limits = Limits(2);
  std::mt19937 rng(3);
  const FourierTrajectory f =
      RandomFeasibleTrajectory(options, limits, Eigen::VectorXd::Constant(2, 0.2), &rng);
  const InformationSpectrum spectrum = ScaledInformationSpectrum(f, TwoLinkRegressor, 60);
  const Eigen::Index r = spectrum.lambda.size();
  ASSERT_EQ(r, 9);
  EXPECT_NEAR(
      std::sqrt(spectrum.lambda(r - 1) / spectrum.lambda(0)),
      EvaluateExcitationCriterion(ExcitationCriterion::kConditionNumber, f, TwoLinkRegressor, 60),
      1e-9);
  EXPECT_NEAR(spectrum.lambda.sum(), 9.0, 1e-12);
  EXPECT_LT((spectrum.V.transpose() * spectrum.V - Eigen::MatrixXd::Identity(r, r)).norm(), 1e-12);
  for (Eigen::Index i = 1; i < r; ++i) EXPECT_LE(spectrum.lambda(i - 1), spectrum.lambda(i));
  const RegressorFunction zero_column = [](const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                                           const Eigen::VectorXd& qdd, Eigen::MatrixXd* rows) {
    TwoLinkRegressor(q, qd, qdd, rows);
    rows->col(4).setZero();
  };
  try {
    ScaledInformationSpectrum(f, zero_column, 60);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "excitation: regressor column 4 is zero along the trajectory");
  }
}

// A hop moves every joint (hop_joints = 0) or exactly hop_joints of them, by at most hop_size
// relative to the joint's own coefficients and swing, keeps the others bitwise, rests at both
// ends, and is scaled joint by joint into the limits.
TEST(PerturbDesign, MovesTheChosenJointsWithinTheirLimits) {
  ExcitationOptions options;
  options.harmonics = 4;
  options.free_offsets = true;
  options.hop_size = 0.3;
  const JointLimits limits = Limits(3);
  const Eigen::VectorXd q_s = Eigen::VectorXd::Constant(3, 0.2);
  std::mt19937 rng(11);
  const FourierTrajectory best = RandomFeasibleTrajectory(options, limits, q_s, &rng);
  const Eigen::VectorXd x0 = DesignVector(options, best);
  const int m = 2 * (options.harmonics - 1);
  const TrajectorySamples s0 = best.Sample(4000);
  for (const int hop_joints : {0, 1, 2}) {
    options.hop_joints = hop_joints;
    std::vector<int> moved_count(3, 0);
    for (int k = 0; k < 30; ++k) {
      const FourierTrajectory hop = PerturbDesign(options, limits, q_s, best, &rng);
      const Eigen::VectorXd x = DesignVector(options, hop);
      int moved = 0;
      for (int i = 0; i < 3; ++i) {
        const bool same =
            x.segment(m * i, m) == x0.segment(m * i, m) && x(3 * m + i) == x0(3 * m + i);
        if (same) continue;
        ++moved;
        ++moved_count[static_cast<size_t>(i)];
        const double swing = 0.5 * (s0.q.col(i).maxCoeff() - s0.q.col(i).minCoeff());
        EXPECT_LE(std::abs(x(3 * m + i) - x0(3 * m + i)), options.hop_size * swing + 1e-12);
        // Scaled down by some s ≤ 1 after the move: |x| ≤ |x0| + hop_size·max|x0|.
        const double largest = x0.segment(m * i, m).cwiseAbs().maxCoeff();
        EXPECT_LE(x.segment(m * i, m).cwiseAbs().maxCoeff(),
                  (1.0 + options.hop_size) * largest + 1e-12);
      }
      EXPECT_EQ(moved, hop_joints == 0 ? 3 : hop_joints);
      const Eigen::VectorXd c = ExcitationConstraints(hop, limits, 40 * options.harmonics);
      EXPECT_LE(c.maxCoeff(), 0.0);
      for (const double t : {0.0, options.period}) {
        Eigen::VectorXd q, qd, qdd;
        hop.Evaluate(t, &q, &qd, &qdd);
        EXPECT_LT((q - hop.StartPosition()).norm() + qd.norm() + qdd.norm(), 1e-12);
      }
    }
    // The joints are drawn at random: each one moves in some of the 30 hops.
    for (const int count : moved_count) EXPECT_GT(count, 0) << "hop_joints " << hop_joints;
  }
}

// Basin hopping perturbs the best design and keeps a hop's result only if it is better: the
// hops are reported in order, the result is the best of the local runs and the hops, it stays
// within the limits, and on the two-link design (one local run, fixed start) the hops improve
// on the local run (measured with this build: 3.323 after the local run, 2.544 after 6 hops
// of size 0.2 in rounds of 2; asserted with a margin).
TEST(OptimizeExcitation, BasinHoppingImprovesOnTheLocalRun) {
  ExcitationOptions options = TwoLinkSlsqpOptions();
  options.local_starts = 1;
  options.local_evaluations = 150;
  options.hops = 6;
  options.hop_size = 0.2;
  const JointLimits limits = Limits(2);
  const RegressorJacobianFunction jacobian = TwoLinkJacobian;
  const ExcitationSummary summary = OptimizeExcitation(
      options, limits, Eigen::VectorXd::Constant(2, 0.2), TwoLinkRegressor, &jacobian);
  const std::string report = summary.Report(options.criterion);
  ASSERT_EQ(summary.local_criteria.size(), 1u);
  ASSERT_EQ(summary.hop_criteria.size(), 6u);
  EXPECT_EQ(std::count(summary.hop_result.begin(), summary.hop_result.end(), ','), 5);
  EXPECT_NE(report.find("basin hopping (6 hops):"), std::string::npos) << report;
  const double best_hop =
      *std::min_element(summary.hop_criteria.begin(), summary.hop_criteria.end());
  EXPECT_EQ(summary.final_criterion, std::min(summary.local_criteria[0], best_hop)) << report;
  // The report keeps the local stage's figure apart from the final one.
  EXPECT_EQ(summary.local_criterion, summary.local_criteria[0]);
  EXPECT_NE(
      report.find(fmt::format("  after local stage:          {:.6g} (", summary.local_criteria[0])),
      std::string::npos)
      << report;
  EXPECT_NE(
      report.find(fmt::format("  final:                      {:.6g}\n", summary.final_criterion)),
      std::string::npos)
      << report;
  EXPECT_NE(report.find(fmt::format("improvement over the best random start: {:.4g}x",
                                    summary.start_criterion / summary.final_criterion)),
            std::string::npos)
      << report;
  EXPECT_LT(summary.final_criterion, 0.85 * summary.local_criteria[0]) << report;
  EXPECT_NEAR(summary.final_criterion,
              EvaluateExcitationCriterion(options.criterion, summary.trajectory, TwoLinkRegressor,
                                          options.criterion_samples),
              1e-12 * summary.final_criterion);
  EXPECT_LE(ExcitationConstraints(summary.trajectory, limits, 4000).maxCoeff(), 0.0) << report;
  EXPECT_LT((summary.trajectory.StartPosition().array() - 0.2).abs().maxCoeff(), 1e-12);
  RecordProperty("local", fmt::format("{:.4f}", summary.local_criteria[0]));
  RecordProperty("final", fmt::format("{:.4f}", summary.final_criterion));
}

// Two threads run the local runs and each round's hops concurrently, each with its own
// callbacks from the factories; the result is the same as on one thread to the last bit, and
// the one-regressor overload refuses more than one thread.
TEST(OptimizeExcitation, TwoThreadsGiveTheOneThreadResult) {
  ExcitationOptions options = TwoLinkSlsqpOptions();
  options.global_algorithm = GlobalStage::kMultistart;
  options.multistart_points = 3;
  options.free_offsets = true;
  options.continuation = {4.0, 16.0};
  options.local_starts = 3;
  options.local_evaluations = 60;
  options.hops = 5;
  options.hop_size = 0.25;
  options.hop_continuation = {16.0};
  const JointLimits limits = Limits(2);
  std::atomic<int> regressors{0}, jacobians{0};
  const RegressorFactory regressor = [&regressors] {
    ++regressors;
    return RegressorFunction(TwoLinkRegressor);
  };
  const RegressorJacobianFactory jacobian = [&jacobians] {
    ++jacobians;
    return RegressorJacobianFunction(TwoLinkJacobian);
  };
  const Eigen::VectorXd q_s = Eigen::VectorXd::Constant(2, 0.2);
  const ExcitationSummary one = OptimizeExcitation(options, limits, q_s, regressor, &jacobian);
  EXPECT_EQ(regressors.load(), 1);
  EXPECT_EQ(jacobians.load(), 1);
  options.threads = 2;
  const ExcitationSummary two = OptimizeExcitation(options, limits, q_s, regressor, &jacobian);
  EXPECT_EQ(regressors.load(), 3);
  EXPECT_EQ(jacobians.load(), 3);
  EXPECT_EQ(one.final_criterion, two.final_criterion);
  EXPECT_EQ(one.local_criteria, two.local_criteria);
  ASSERT_EQ(two.hop_criteria.size(), 5u);
  EXPECT_EQ(one.hop_criteria, two.hop_criteria);
  EXPECT_EQ(one.global_result, two.global_result);
  EXPECT_EQ(one.local_result, two.local_result);
  EXPECT_EQ(one.hop_result, two.hop_result);
  EXPECT_EQ(one.evaluations, two.evaluations);
  EXPECT_EQ(DesignVector(options, one.trajectory), DesignVector(options, two.trajectory));
  EXPECT_LT(two.final_criterion, two.start_criterion);
  const RegressorJacobianFunction plain = TwoLinkJacobian;
  try {
    OptimizeExcitation(options, limits, q_s, TwoLinkRegressor, &plain);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "excitation: 2 threads need one regressor per thread (OptimizeExcitation with "
              "regressor factories)");
  }
}

TEST(OptimizeExcitation, RejectsBadHops) {
  ExcitationOptions options;
  std::string error;
  options.hops = -1;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "hops must be non-negative, got -1");
  options.hops = 3;
  options.hop_size = 0.0;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "hop_size must be in (0, 1], got 0");
  options.hop_size = 1.5;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "hop_size must be in (0, 1], got 1.5");
  options.hop_size = 0.1;
  options.local_algorithm = LocalAlgorithm::kNone;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "hops need a local algorithm");
  options.local_algorithm = LocalAlgorithm::kCobyla;
  options.hop_continuation = {0.5};
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "hop_continuation powers must be finite and at least 1, got 0.5");
  options.hop_continuation = {16.0};
  options.hop_joints = -1;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "hop_joints must be non-negative, got -1");
  options.hop_joints = 0;
  options.hop_round = 0;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "hop_round must be at least 1, got 0");
  options.hop_round = 2;
  options.threads = 0;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "threads must be in [1, 64], got 0");
  options.threads = 2;
  EXPECT_TRUE(options.IsValid(&error)) << error;
}

TEST(OptimizeExcitation, RejectsBadContinuation) {
  ExcitationOptions options;
  std::string error;
  options.polish_evaluations = -1;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "polish_evaluations must be non-negative, got -1");
  options.polish_evaluations = 0;
  options.continuation = {4.0, 0.5};
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "continuation powers must be finite and at least 1, got 0.5");
  options.continuation = {4.0};
  options.local_algorithm = LocalAlgorithm::kNone;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "continuation needs a local algorithm");
  options.local_algorithm = LocalAlgorithm::kCobyla;
  options.criterion = ExcitationCriterion::kLogDet;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "continuation applies to criterion 'cond' only");
  options = ExcitationOptions();
  options.free_offsets = true;
  try {
    TrajectoryFromDesign(options, Eigen::VectorXd::Zero(2), Eigen::VectorXd::Zero(16));
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "excitation: a free-offset design of 2 joints and 5 harmonics has 18 entries, "
                 "got 16");
  }
}

}  // namespace
}  // namespace dynid::ident
