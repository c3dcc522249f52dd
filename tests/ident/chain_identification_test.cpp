// Compiled once the rbd module is in the tree (it is developed in parallel; this file was
// tested against its branch): without rbd's headers the translation unit is empty.
#if __has_include("dynid/rbd/base_parameters.h")
#include "dynid/ident/chain_identification.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <random>

#include "common/central_difference.h"
#include "common/error_message.h"
#include "dynid/core/error.h"
#include "dynid/rbd/algorithms.h"
#include "dynid/rbd/data.h"
#include "dynid/rbd/urdf.h"
#include "ident/excitation_internal.h"

namespace dynid::ident {
namespace {

const std::string kUrdf = std::string(DYNID_SHARED_DIR) + "/robots/baxter/baxter.urdf";

// Baxter's left arm (7 joints) with Coulomb, viscous and offset columns per joint and a spring
// on left_s1: the model of the Baxter study's identification.
const ChainModel& BaxterLeftArm() {
  static const ChainModel model = [] {
    rbd::Model m = rbd::LoadUrdfChain(kUrdf, "left_arm_mount", "left_hand");
    rbd::RegressorOptions options;
    options.coulomb = options.viscous = options.offset = true;
    options.spring_joints = {"left_s1"};
    rbd::RegressorLayout layout(m, options);
    return ChainModel(std::move(m), std::move(layout));
  }();
  return model;
}

// Known friction/spring values on top of the URDF inertias.
Eigen::VectorXd TrueParameters(const ChainModel& c) {
  std::vector<std::pair<std::string, double>> values;
  const std::vector<std::string> joints = c.model.JointNames();
  for (size_t j = 0; j < joints.size(); ++j) {
    values.push_back({joints[j] + ".fc", 0.3 + 0.1 * j});
    values.push_back({joints[j] + ".fv", 0.5 - 0.05 * j});
    values.push_back({joints[j] + ".offset", j % 2 == 0 ? 0.2 : -0.1});
  }
  values.push_back({"left_s1.k", 12.0});
  return rbd::ParametersFromNames(c.layout, rbd::DefaultParameters(c.model, c.layout), values,
                                  "test");
}

// The URDF's position and velocity limits with |q̈| ≤ 3 rad/s².
JointLimits UrdfLimitsAndAcceleration3(const ChainModel& c) {
  const int n = c.nq();
  JointLimits limits;
  limits.q_min = c.model.LowerLimits();
  limits.q_max = c.model.UpperLimits();
  limits.qd_max.resize(n);
  for (int j = 0; j < n; ++j) limits.qd_max(j) = c.model.body(j).limits.velocity;
  limits.qdd_max = Eigen::VectorXd::Constant(n, 3.0);
  return limits;
}

// Random 5-harmonic, 10 s Fourier trajectories within the URDF position/velocity limits and
// |q̈| ≤ 3 rad/s², sampled at 50 Hz; torques from RNEA (an independent path from the regressor)
// plus friction, offset and spring, plus Gaussian noise of `noise` N·m.
ChainSamples Simulate(const ChainModel& c, unsigned seed, double noise) {
  const int n = c.nq();
  const JointLimits limits = UrdfLimitsAndAcceleration3(c);
  ExcitationOptions options;
  std::mt19937 rng(seed);
  const Eigen::VectorXd q_s = 0.5 * (limits.q_min + limits.q_max);
  const FourierTrajectory f = RandomFeasibleTrajectory(options, limits, q_s, &rng);
  const TrajectorySamples s = f.SampleAtRate(50.0);
  const Eigen::VectorXd pi = TrueParameters(c);
  rbd::Data data(c.model);
  ChainSamples out{s.q, s.qd, s.qdd, Eigen::MatrixXd(s.q.rows(), n)};
  std::normal_distribution<double> normal(0.0, 1.0);
  const int s1 = c.model.JointIndex("left_s1");
  for (Eigen::Index k = 0; k < s.q.rows(); ++k) {
    const Eigen::VectorXd q = s.q.row(k).transpose(), qd = s.qd.row(k).transpose(),
                          qdd = s.qdd.row(k).transpose();
    Eigen::VectorXd tau = rbd::Rnea(c.model, data, q, qd, qdd);
    for (int j = 0; j < n; ++j) {
      const std::string joint = c.model.JointNames()[static_cast<size_t>(j)];
      const double v = qd(j), sgn = v > 0 ? 1.0 : (v < 0 ? -1.0 : 0.0);
      tau(j) += pi(c.layout.Find(joint + ".fc")) * sgn + pi(c.layout.Find(joint + ".fv")) * v +
                pi(c.layout.Find(joint + ".offset"));
      if (noise > 0.0) tau(j) += noise * normal(rng);
    }
    tau(s1) += pi(c.layout.Find("left_s1.k")) * q(s1);
    out.tau.row(k) = tau.transpose();
  }
  return out;
}

// Two trajectories stacked (10 s each, 1002 samples).
ChainSamples SimulateTwo(const ChainModel& c, unsigned seed, double noise) {
  const ChainSamples a = Simulate(c, seed, noise), b = Simulate(c, seed + 1000, noise);
  auto stack = [](const Eigen::MatrixXd& x, const Eigen::MatrixXd& y) {
    Eigen::MatrixXd z(x.rows() + y.rows(), x.cols());
    z << x, y;
    return z;
  };
  return {stack(a.q, b.q), stack(a.qd, b.qd), stack(a.qdd, b.qdd), stack(a.tau, b.tau)};
}

TEST(ChainIdentification, NoiseFreeDataRecoverBaseParametersWithEverySolver) {
  const ChainModel& c = BaxterLeftArm();
  const Eigen::VectorXd truth = c.base.BaseFromFull(TrueParameters(c));
  const ChainSamples samples = SimulateTwo(c, 1, 0.0);
  for (ChainSolver solver : {ChainSolver::kOrdinary, ChainSolver::kWeighted, ChainSolver::kCeres}) {
    ChainIdentificationOptions options;
    options.solver = solver;
    const ChainIdentificationSummary s = IdentifyChain(c, options, samples);
    double worst = 0.0;
    for (Eigen::Index i = 0; i < truth.size(); ++i) {
      // 0.1% of the value, with a floor of 1e-9 of the largest for parameters near zero.
      const double tolerance = 1e-3 * std::abs(truth(i)) + 1e-9 * truth.cwiseAbs().maxCoeff();
      EXPECT_NEAR(s.values(i), truth(i), tolerance)
          << ChainSolverToString(solver) << " " << s.names[i] << " = " << s.descriptions[i];
      worst =
          std::max(worst, std::abs(s.values(i) - truth(i)) / std::max(std::abs(truth(i)), 1e-6));
    }
    RecordProperty(std::string("worst_relative_error_") + ChainSolverToString(solver),
                   fmt::format("{:.3g}", worst));
    EXPECT_GT(s.fit.r2, 1.0 - 1e-12);
  }
}

// With noise (σ = 0.05 N·m) the truth lies within the reported 3σ intervals: over 8 seeds and
// r base parameters a correct covariance leaves ~0.27% outside, and the normalised errors have
// a spread near 1.
TEST(ChainIdentification, NoisyTruthLiesWithinReportedIntervals) {
  const ChainModel& c = BaxterLeftArm();
  const Eigen::VectorXd truth = c.base.BaseFromFull(TrueParameters(c));
  for (ChainSolver solver : {ChainSolver::kOrdinary, ChainSolver::kWeighted}) {
    int outside = 0, total = 0;
    double sum_z2 = 0.0;
    for (unsigned seed = 1; seed <= 8; ++seed) {
      ChainIdentificationOptions options;
      options.solver = solver;
      const ChainIdentificationSummary s = IdentifyChain(c, options, SimulateTwo(c, seed, 0.05));
      for (Eigen::Index i = 0; i < truth.size(); ++i) {
        const double z = (s.values(i) - truth(i)) / s.std_errors(i);
        sum_z2 += z * z;
        outside += std::abs(z) > 3.0 ? 1 : 0;
        ++total;
      }
    }
    const double rms_z = std::sqrt(sum_z2 / total);
    RecordProperty(std::string("outside_3sigma_") + ChainSolverToString(solver),
                   fmt::format("{} of {}", outside, total));
    RecordProperty(std::string("rms_z_") + ChainSolverToString(solver), std::to_string(rms_z));
    EXPECT_LE(outside, std::max(3, total / 100)) << ChainSolverToString(solver);
    EXPECT_GT(rms_z, 0.8) << ChainSolverToString(solver);
    EXPECT_LT(rms_z, 1.2) << ChainSolverToString(solver);
  }
}

// Ceres through SuiteSparse (SPARSE_NORMAL_CHOLESKY forced) matches the QR solution.
TEST(ChainIdentification, CeresSparseAgreesWithOrdinaryLeastSquares) {
  const ChainModel& c = BaxterLeftArm();
  const ChainSamples samples = Simulate(c, 5, 0.05);
  ChainIdentificationOptions options;
  options.solver = ChainSolver::kOrdinary;
  const ChainIdentificationSummary ols = IdentifyChain(c, options, samples);
  options.solver = ChainSolver::kCeres;
  options.sparse_from_rows = 1;
  const ChainIdentificationSummary ceres = IdentifyChain(c, options, samples);
  EXPECT_NE(ceres.solver_report.find("CONVERGENCE"), std::string::npos) << ceres.solver_report;
  for (Eigen::Index i = 0; i < ols.values.size(); ++i) {
    EXPECT_NEAR(ceres.values(i), ols.values(i), 1e-6 * ols.std_errors(i)) << ols.names[i];
    EXPECT_NEAR(ceres.std_errors(i), ols.std_errors(i), 1e-6 * ols.std_errors(i)) << ols.names[i];
  }
  const nlohmann::json j = ceres.ToJson();
  EXPECT_EQ(j["parameters"].size(), static_cast<size_t>(c.num_base()));
  EXPECT_DOUBLE_EQ(j["parameters"]["base_0"]["value"].get<double>(), ceres.values(0));
}

// A poorly excited regressor: velocities and accelerations scaled down (RNEA gives the torque
// of any q, q̇, q̈), so the inertial columns are small against gravity, friction and the spring
// and cond(W) is large. Ceres factors the normal equations of its Jacobian; it solves in the
// QR-orthogonalised coordinates, so it still converges to the QR solution of ordinary least
// squares (on W itself the sparse Cholesky failed near convergence on a real Baxter fold).
TEST(ChainIdentification, CeresAgreesWithQrOnAnIllConditionedRegressor) {
  const ChainModel& c = BaxterLeftArm();
  constexpr double kSlow = 0.001;
  ChainSamples samples = SimulateTwo(c, 3, 0.0);
  samples.qd *= kSlow;
  samples.qdd *= kSlow * kSlow;
  std::mt19937 rng(11);
  std::normal_distribution<double> normal(0.0, 1.0);
  const Eigen::MatrixXd Y = StackBaseRegressor(c, samples.q, samples.qd, samples.qdd);
  const Eigen::VectorXd truth = c.base.BaseFromFull(TrueParameters(c));
  for (Eigen::Index k = 0; k < samples.q.rows(); ++k) {
    for (int j = 0; j < c.nq(); ++j) {
      samples.tau(k, j) = Y.row(k * c.nq() + j).dot(truth) + 0.01 * normal(rng);
    }
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> gram(Y.transpose() * Y);
  const double cond = std::sqrt(gram.eigenvalues().maxCoeff() / gram.eigenvalues().minCoeff());
  RecordProperty("cond_W", fmt::format("{:.3g}", cond));
  ASSERT_GT(cond, 1e5);
  ChainIdentificationOptions options;
  options.solver = ChainSolver::kOrdinary;
  const ChainIdentificationSummary ols = IdentifyChain(c, options, samples);
  options.solver = ChainSolver::kCeres;
  for (int sparse_from_rows : {1, 1000000}) {  // SPARSE_NORMAL_CHOLESKY, then DENSE_QR
    options.sparse_from_rows = sparse_from_rows;
    const ChainIdentificationSummary ceres = IdentifyChain(c, options, samples);
    EXPECT_NE(ceres.solver_report.find("CONVERGENCE"), std::string::npos) << ceres.solver_report;
    for (Eigen::Index i = 0; i < ols.values.size(); ++i) {
      EXPECT_NEAR(ceres.values(i), ols.values(i), 1e-6 * ols.std_errors(i))
          << sparse_from_rows << " " << ols.names[i];
      EXPECT_NEAR(ceres.std_errors(i), ols.std_errors(i), 1e-6 * ols.std_errors(i))
          << sparse_from_rows << " " << ols.names[i];
    }
  }
}

TEST(ChainIdentification, ValidationAndShapeErrors) {
  const ChainModel& c = BaxterLeftArm();
  const ChainSamples train = Simulate(c, 7, 0.0), valid = Simulate(c, 8, 0.0);
  const ChainIdentificationSummary s = IdentifyChain(c, {}, train, &valid);
  ASSERT_TRUE(s.has_validation);
  EXPECT_GT(s.validation.r2, 1.0 - 1e-10);
  ChainSamples bad = train;
  bad.tau.conservativeResize(bad.tau.rows(), 6);
  EXPECT_EQ(test_support::ErrorMessage([&] { (void)IdentifyChain(c, {}, bad); }),
            "identification samples: q, qd, qdd, tau must be samples × 7 (got "
            "501×7, 501×7, 501×7, 501×6)");
}

TEST(IsPhysicallyConsistent, ChecksMassAndInertiaAboutTheCom) {
  const ChainModel& c = BaxterLeftArm();
  const Eigen::VectorXd pi = c.model.InertialParameters();
  for (int b = 0; b < c.nq(); ++b) {
    std::string why;
    EXPECT_TRUE(IsPhysicallyConsistent(pi.segment<10>(10 * b), &why)) << b << ": " << why;
  }
  Eigen::Matrix<double, 10, 1> body = pi.segment<10>(0);
  body(0) = -1.0;
  std::string why;
  EXPECT_FALSE(IsPhysicallyConsistent(body, &why));
  EXPECT_EQ(why, "mass -1 is not positive");
  // A point mass of 1 kg at 1 m with I_O = 0.5·1: about the COM it is −0.5 along y and z.
  body << 1, 1, 0, 0, 0, 0, 0.5, 0, 0, 0.5;
  EXPECT_FALSE(IsPhysicallyConsistent(body, &why));
  EXPECT_EQ(why.substr(0, 46), "inertia about the COM is not positive definite");
}

// Forward-mode derivatives of the base regressor against central differences (states with
// |q̇| well away from 0, where sgn q̇ is locally constant).
TEST(BaseRegressorJacobianFunction, MatchesCentralDifferences) {
  const ChainModel& c = BaxterLeftArm();
  const int n = c.nq();
  const RegressorJacobianFunction jacobian = BaseRegressorJacobianFunction(c);
  const RegressorFunction regressor = BaseRegressorFunction(c);
  Eigen::VectorXd q(n), qd(n), qdd(n);
  q << 0.3, -0.4, 0.5, 1.0, -0.2, 0.6, 0.1;
  qd << 0.5, -0.7, 0.4, 0.9, -0.3, 0.8, -0.6;
  qdd << 1.0, -0.5, 0.7, -1.2, 0.4, 0.3, -0.8;
  Eigen::MatrixXd rows, plus, minus;
  std::vector<Eigen::MatrixXd> d;
  jacobian(q, qd, qdd, &rows, &d);
  regressor(q, qd, qdd, &plus);
  EXPECT_LT((rows - plus).cwiseAbs().maxCoeff(), 1e-12);
  ASSERT_EQ(d.size(), static_cast<size_t>(3 * n));
  const double h = 1e-6;
  double worst = 0.0;
  for (int k = 0; k < 3; ++k) {
    for (int j = 0; j < n; ++j) {
      Eigen::VectorXd* v = k == 0 ? &q : (k == 1 ? &qd : &qdd);
      (*v)(j) += h;
      regressor(q, qd, qdd, &plus);
      (*v)(j) -= 2 * h;
      regressor(q, qd, qdd, &minus);
      (*v)(j) += h;
      const Eigen::MatrixXd fd = (plus - minus) / (2 * h);
      worst = std::max(worst, (d[static_cast<size_t>(k * n + j)] - fd).cwiseAbs().maxCoeff() /
                                  (1.0 + fd.cwiseAbs().maxCoeff()));
    }
  }
  EXPECT_LT(worst, 1e-7);
}

// coulomb_smoothing ε: the Coulomb columns become tanh(q̇_j/ε) in row j with derivative
// (1 − tanh²)/ε (against central differences of tanh), every other entry stays that of the
// exact Jacobian; at rest the column is 0, as sgn 0.
TEST(BaseRegressorJacobianFunction, SmoothsTheCoulombColumns) {
  const ChainModel& c = BaxterLeftArm();
  const int n = c.nq();
  const double eps = 0.02;
  const RegressorJacobianFunction exact = BaseRegressorJacobianFunction(c);
  const RegressorJacobianFunction smooth = BaseRegressorJacobianFunction(c, eps);
  Eigen::VectorXd q(n), qd(n), qdd(n);
  q << 0.3, -0.4, 0.5, 1.0, -0.2, 0.6, 0.1;
  qd << 0.01, -0.7, 0.0, 0.9, -0.005, 0.8, -0.03;
  qdd << 1.0, -0.5, 0.7, -1.2, 0.4, 0.3, -0.8;
  Eigen::MatrixXd rows_exact, rows_smooth;
  std::vector<Eigen::MatrixXd> d_exact, d_smooth;
  exact(q, qd, qdd, &rows_exact, &d_exact);
  smooth(q, qd, qdd, &rows_smooth, &d_smooth);
  const std::vector<std::string> joints = c.model.JointNames();
  int changed = 0;
  Eigen::MatrixXd mask = Eigen::MatrixXd::Zero(n, c.num_base());  // 1 at the Coulomb entries
  for (int j = 0; j < n; ++j) {
    const auto it = std::find(c.base.names.begin(), c.base.names.end(), joints[j] + ".fc");
    ASSERT_NE(it, c.base.names.end()) << joints[j];
    const Eigen::Index col = it - c.base.names.begin();
    mask(j, col) = 1.0;
    EXPECT_NEAR(rows_smooth(j, col), std::tanh(qd(j) / eps), 1e-15) << joints[j];
    EXPECT_EQ(rows_exact(j, col), qd(j) > 0.0 ? 1.0 : (qd(j) < 0.0 ? -1.0 : 0.0));
    const double h = 1e-7;
    const double fd = (std::tanh((qd(j) + h) / eps) - std::tanh((qd(j) - h) / eps)) / (2 * h);
    EXPECT_NEAR(d_smooth[static_cast<size_t>(n + j)](j, col), fd, 1e-6 * (1.0 + std::abs(fd)));
    changed += rows_smooth(j, col) != rows_exact(j, col) ? 1 : 0;
  }
  // The three slow joints (|q̇| ≤ 0.03 = 1.5ε); at |q̇| ≥ 0.3, tanh(q̇/ε) rounds to ±1 exactly
  // and at rest both are 0.
  EXPECT_EQ(changed, 3);
  const Eigen::MatrixXd keep = Eigen::MatrixXd::Ones(n, c.num_base()) - mask;
  EXPECT_EQ((rows_smooth - rows_exact).cwiseProduct(keep).cwiseAbs().maxCoeff(), 0.0);
  for (int i = 0; i < 3 * n; ++i) {
    const Eigen::MatrixXd diff = d_smooth[static_cast<size_t>(i)] - d_exact[static_cast<size_t>(i)];
    const Eigen::MatrixXd off = i >= n && i < 2 * n ? diff.cwiseProduct(keep) : diff;
    EXPECT_EQ(off.cwiseAbs().maxCoeff(), 0.0) << i;
  }
  try {
    BaseRegressorJacobianFunction(c, -1.0);
    FAIL() << "no error for a negative smoothing";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "coulomb_smoothing must be finite and non-negative, got -1");
  }
}

// The analytic criterion gradient against central differences of the criterion, for cond,
// log cond and −log det, on the Baxter design's size (5 harmonics, 100 states) at a random
// feasible start (cond ≈ 1e2: at cond 1e4 the squared Gram matrix leaves the differences
// themselves with ~1e-3 noise).
TEST(ExcitationCriterionGradient, MatchesCentralDifferences) {
  const ChainModel& c = BaxterLeftArm();
  const RegressorJacobianFunction jacobian = BaseRegressorJacobianFunction(c);
  const RegressorFunction regressor = BaseRegressorFunction(c);
  const JointLimits limits = UrdfLimitsAndAcceleration3(c);
  ExcitationOptions options;
  const Eigen::VectorXd q_s = 0.5 * (limits.q_min + limits.q_max);
  auto criterion = [&](const ExcitationOptions& o, const Eigen::VectorXd& coefficients) {
    const double v = EvaluateExcitationCriterion(
        o.criterion,
        FourierTrajectory::FromFreeCoefficients(o.period, o.harmonics, q_s, coefficients),
        regressor, o.criterion_samples);
    return o.log_criterion ? std::log(v) : v;
  };
  // The best of 10 random feasible starts (cond 485 for this model and seed).
  std::mt19937 rng(1);
  Eigen::VectorXd x;
  double best = 1e300;
  for (int k = 0; k < 10; ++k) {
    const Eigen::VectorXd candidate =
        RandomFeasibleTrajectory(options, limits, q_s, &rng).FreeCoefficients();
    const double v = criterion(options, candidate);
    if (v < best) {
      best = v;
      x = candidate;
    }
  }
  EXPECT_LT(best, 1000.0);
  // Variant 3: the soft condition number of power 16 (log), the continuation's criterion.
  for (int variant = 0; variant < 4; ++variant) {
    options.criterion =
        variant == 2 ? ExcitationCriterion::kLogDet : ExcitationCriterion::kConditionNumber;
    options.log_criterion = variant == 1 || variant == 3;
    const double power = variant == 3 ? 16.0 : 0.0;
    auto value = [&](const Eigen::VectorXd& at) {
      return power > 0.0 ? ExcitationCriterionGradient(options, q_s, at, jacobian, nullptr, power)
                         : criterion(options, at);
    };
    Eigen::VectorXd g;
    const double f = ExcitationCriterionGradient(options, q_s, x, jacobian, &g, power);
    if (power == 0.0) {
      EXPECT_NEAR(f, criterion(options, x), 1e-10 * std::abs(f)) << "variant " << variant;
    } else {  // between log cond and log cond + log(parameters)/16
      EXPECT_GT(f, std::log(best));
      EXPECT_LT(f, std::log(best) + std::log(static_cast<double>(c.num_base())) / 16.0);
    }
    double worst = 0.0;
    for (Eigen::Index m = 0; m < x.size(); ++m) {
      const double fd = test_support::CentralDifference(value, x, m, 1e-6);
      worst =
          std::max(worst, std::abs(g(m) - fd) / (1e-3 * g.cwiseAbs().maxCoeff() + std::abs(fd)));
    }
    RecordProperty("worst_relative_gradient_error_" + std::to_string(variant),
                   std::to_string(worst));
    EXPECT_LT(worst, 1e-4) << "variant " << variant;
  }
}

// The closest full vector has the requested base parameters, stays at the prior when the
// prior already has them, and moves only along directions K sees (so a scaled-up prior
// direction the data cannot see is kept).
TEST(ClosestFullParameters, MeetsTheBaseParametersAndKeepsThePrior) {
  const ChainModel& c = BaxterLeftArm();
  const Eigen::VectorXd prior = rbd::DefaultParameters(c.model, c.layout);
  const Eigen::VectorXd scale = PriorScales(c.model, c.layout);
  EXPECT_DOUBLE_EQ(scale(0), prior(0));  // left_s0's mass
  EXPECT_DOUBLE_EQ(scale(c.layout.Find("left_s0.fc")), 1.0);
  const Eigen::VectorXd same =
      ClosestFullParameters(c.base, c.base.BaseFromFull(prior), prior, scale);
  EXPECT_LT((same - prior).norm(), 1e-12 * prior.norm());
  const Eigen::VectorXd target = c.base.BaseFromFull(TrueParameters(c));
  const Eigen::VectorXd pi = ClosestFullParameters(c.base, target, prior, scale);
  EXPECT_LT((c.base.BaseFromFull(pi) - target).norm(), 1e-10 * target.norm());
  // The torques of the full vector equal those of the base parameters.
  const ChainSamples s = Simulate(c, 3, 0.0);
  const Eigen::MatrixXd W = StackBaseRegressor(c, s.q, s.qd, s.qdd);
  rbd::Data data(c.model);
  Eigen::MatrixXd Y(c.nq(), c.layout.num_parameters());
  double worst = 0.0;
  for (Eigen::Index k = 0; k < s.q.rows(); k += 50) {
    rbd::Regressor(c.model, data, c.layout, s.q.row(k).transpose(), s.qd.row(k).transpose(),
                   s.qdd.row(k).transpose(), Y);
    worst =
        std::max(worst, (Y * pi - W.middleRows(k * c.nq(), c.nq()) * target).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 1e-8);
  EXPECT_EQ(test_support::ErrorMessage(
                [&] { (void)ClosestFullParameters(c.base, target, prior, -scale); }),
            "closest full parameters: 65 base, 92 prior and 92 positive scale values for 65 "
            "base of 92 parameters");
}

TEST(ParameterFileJson, NamesEveryColumn) {
  const ChainModel& c = BaxterLeftArm();
  const Eigen::VectorXd pi = TrueParameters(c);
  const nlohmann::json j = ParameterFileJson(c.layout, pi);
  EXPECT_EQ(j["parameters"].size(), 92u);
  EXPECT_DOUBLE_EQ(j["parameters"]["left_s1.k"]["value"].get<double>(), 12.0);
  EXPECT_DOUBLE_EQ(j["parameters"]["left_e0.mc_y"]["value"].get<double>(),
                   pi(c.layout.Find("left_e0.mc_y")));
}

// Writing the URDF's own parameters back gives the same model; an inconsistent body is left
// unchanged and named.
TEST(WriteBackInertials, RoundTripsAndRefusesInconsistentLinks) {
  std::ifstream in(kUrdf);
  const std::string xml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const ChainModel& c = BaxterLeftArm();
  Eigen::VectorXd pi = c.model.InertialParameters();
  pi(0) *= 1.1;   // heavier left_s0 body: its link absorbs the change
  pi(20) = -1.0;  // left_e0's body with a negative mass
  const UrdfWriteBack back = WriteBackInertials(xml, c.model, pi, kUrdf);
  ASSERT_EQ(back.warnings.size(), 1u);
  // The link's own mass: −1 minus the mass of the links welded to it (URDF values).
  const std::string prefix =
      "link 'left_upper_elbow' left unchanged: its identified parameters are not physically "
      "consistent (mass -";
  EXPECT_EQ(back.warnings[0].substr(0, prefix.size()), prefix);
  EXPECT_TRUE(back.warnings[0].ends_with(" is not positive)")) << back.warnings[0];
  EXPECT_EQ(back.updated.size(), 6u);
  const rbd::Model written = rbd::ParseUrdfChain(back.xml, "left_arm_mount", "left_hand");
  const Eigen::VectorXd out = written.InertialParameters(), urdf = c.model.InertialParameters();
  for (Eigen::Index i = 0; i < out.size(); ++i) {
    const double expected = (i >= 20 && i < 30) ? urdf(i) : pi(i);
    EXPECT_NEAR(out(i), expected, 1e-12 * (1.0 + std::abs(expected))) << i;
  }
}

// The consistent solver on data of a consistent truth (URDF inertias, known friction, noise
// 0.05 N·m): the base parameters agree with the weighted fit's within its standard errors, the
// cost of the constraint is nil, every identified link is consistent and the written URDF takes
// all seven, and f_c, f_v ≥ 0.
TEST(ChainIdentification, ConsistentSolverKeepsEveryLinkPhysical) {
  const ChainModel& c = BaxterLeftArm();
  std::ifstream in(kUrdf);
  const std::string xml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const ChainSamples samples = SimulateTwo(c, 3, 0.05);
  ChainIdentificationOptions options;
  const ChainIdentificationSummary wls = IdentifyChain(c, options, samples);
  options.solver = ChainSolver::kConsistent;
  options.fixed_inertial = WeldedInertials(xml, c.model, kUrdf);
  const ChainIdentificationSummary s = IdentifyChain(c, options, samples);
  EXPECT_NE(s.solver_report.find("consistent:"), std::string::npos) << s.solver_report;
  EXPECT_NE(s.solver_report.find(", converged"), std::string::npos) << s.solver_report;
  ASSERT_EQ(s.full_parameters.size(), c.layout.num_parameters());
  const Eigen::VectorXd truth = c.base.BaseFromFull(TrueParameters(c));
  int outside = 0;
  for (Eigen::Index i = 0; i < truth.size(); ++i) {
    outside += std::abs(s.values(i) - truth(i)) > 3.0 * wls.std_errors(i) ? 1 : 0;
  }
  EXPECT_LE(outside, 2) << "of " << truth.size();
  // The prior and the bounds cost a few χ² units over 7014 rows: RMSE within 0.5% of the fit
  // without them.
  EXPECT_LT(s.fit.rmse, wls.fit.rmse * 1.005) << s.solver_report;
  RecordProperty("report", s.solver_report);
  EXPECT_NEAR((c.base.K * s.full_parameters - s.values).cwiseAbs().maxCoeff(), 0.0, 1e-9);
  for (int k = 0; k < c.layout.num_parameters(); ++k) {
    const std::string& name = c.layout.names()[static_cast<size_t>(k)];
    if (name.ends_with(".fc") || name.ends_with(".fv")) {
      EXPECT_GE(s.full_parameters(k), 0.0) << name;
    }
  }
  const UrdfWriteBack back =
      WriteBackInertials(xml, c.model, s.full_parameters.head(c.layout.num_inertial()), kUrdf);
  EXPECT_TRUE(back.warnings.empty()) << back.warnings.front();
  EXPECT_EQ(back.updated.size(), 7u);
  options.prior_weight = 0.0;
  std::string error;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "prior_weight must be positive and finite, got 0");
}

// Where the data pull a body towards an impossible one (torques of the URDF arm minus a
// rotor-like −0.3 kg m² about s0, which no rigid body can give), the weighted fit's full vector
// leaves links inconsistent and the consistent fit none.
TEST(ChainIdentification, ConsistentSolverStaysPhysicalWhereTheDataAreNot) {
  const ChainModel& c = BaxterLeftArm();
  std::ifstream in(kUrdf);
  const std::string xml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ChainSamples samples = SimulateTwo(c, 4, 0.05);
  samples.tau.col(0) -= 0.3 * samples.qdd.col(0);
  ChainIdentificationOptions options;
  const ChainIdentificationSummary wls = IdentifyChain(c, options, samples);
  const Eigen::VectorXd closest =
      ClosestFullParameters(c.base, wls.values, rbd::DefaultParameters(c.model, c.layout),
                            PriorScales(c.model, c.layout));
  const UrdfWriteBack unconstrained =
      WriteBackInertials(xml, c.model, closest.head(c.layout.num_inertial()), kUrdf);
  EXPECT_FALSE(unconstrained.warnings.empty());
  options.solver = ChainSolver::kConsistent;
  options.fixed_inertial = WeldedInertials(xml, c.model, kUrdf);
  const ChainIdentificationSummary s = IdentifyChain(c, options, samples);
  const UrdfWriteBack back =
      WriteBackInertials(xml, c.model, s.full_parameters.head(c.layout.num_inertial()), kUrdf);
  EXPECT_TRUE(back.warnings.empty()) << back.warnings.front();
  EXPECT_EQ(back.updated.size(), 7u);
  // The constraint costs fit: more than nothing, far less than ignoring the −0.3 kg m².
  EXPECT_GT(s.fit.rmse, wls.fit.rmse);
  RecordProperty("rmse_wls", fmt::format("{:.6g}", wls.fit.rmse));
  RecordProperty("rmse_consistent", fmt::format("{:.6g}", s.fit.rmse));
}

}  // namespace
}  // namespace dynid::ident

#endif  // __has_include("dynid/rbd/base_parameters.h")
