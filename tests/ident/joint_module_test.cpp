#include "dynid/ident/joint_module.h"

#include <gtest/gtest.h>

#include <cmath>

#include "dynid/core/error.h"
#include "test_signals.h"

namespace dynid::ident {
namespace {

using testing::GaussianNoise;
using testing::JointSignal;
using testing::SumOfSines;

JointModuleSamples MakeSamples(const JointModuleOptions& options, const Eigen::VectorXd& truth,
                               const JointSignal& s, double noise, unsigned seed) {
  JointModuleSamples samples{s.qd, s.qdd, PredictJointModule(options, truth, s.qd, s.qdd)};
  if (noise > 0.0) samples.tau += GaussianNoise(samples.tau.size(), noise, seed);
  return samples;
}

Eigen::VectorXd CoulombViscousTruth() {
  Eigen::VectorXd truth(4);  // I, f_c, f_v, offset
  truth << 0.05, 0.1, 0.02, 0.03;
  return truth;
}

Eigen::VectorXd StribeckTruth() {
  Eigen::VectorXd truth(6);  // I, f_c, f_s, f_v, v_s, delta
  truth << 0.05, 0.1, 0.15, 0.02, 0.05, 1.5;
  return truth;
}

// [model] kind: the two spellings of the configurations, and nothing else.
TEST(JointModule, ModelKindSpellings) {
  ModelKind kind = ModelKind::kSingleJoint;
  ASSERT_TRUE(StringToModelKind("chain", &kind));
  EXPECT_EQ(kind, ModelKind::kChain);
  EXPECT_STREQ(ModelKindToString(kind), "chain");
  ASSERT_TRUE(StringToModelKind("single_joint", &kind));
  EXPECT_EQ(kind, ModelKind::kSingleJoint);
  EXPECT_STREQ(ModelKindToString(kind), "single_joint");
  EXPECT_FALSE(StringToModelKind("Chain", &kind));
  EXPECT_EQ(kind, ModelKind::kSingleJoint);
}

TEST(JointModule, ParameterNamesFollowOptions) {
  JointModuleOptions options;
  EXPECT_EQ(JointModuleParameterNames(options), (std::vector<std::string>{"I", "f_c", "f_v"}));
  options.friction = FrictionKind::kStribeck;
  options.offset = true;
  EXPECT_EQ(JointModuleParameterNames(options),
            (std::vector<std::string>{"I", "f_c", "f_s", "f_v", "v_s", "delta", "offset"}));
}

// Ceres (started from zero) and Householder QR solve the same linear problem: estimates and
// standard errors (Ceres Covariance × σ² vs σ²(XᵀX)⁻¹) agree to 1e-8 relative.
TEST(JointModule, CeresAgreesWithQrOnTheLinearModel) {
  JointModuleOptions options;
  options.offset = true;
  const JointModuleSamples samples =
      MakeSamples(options, CoulombViscousTruth(), SumOfSines(20.0, 500.0), 0.01, 7);
  const JointModuleSummary summary = IdentifyJointModule(options, samples);
  ASSERT_TRUE(summary.has_least_squares);
  EXPECT_TRUE(summary.converged) << summary.ceres_report;
  for (Eigen::Index k = 0; k < 4; ++k) {
    EXPECT_NEAR(summary.values(k), summary.ls_values(k), 1e-8 * std::abs(summary.ls_values(k)))
        << summary.names[k];
    EXPECT_NEAR(summary.std_errors(k), summary.ls_std_errors(k), 1e-8 * summary.ls_std_errors(k))
        << summary.names[k];
  }
}

TEST(JointModule, RecoversCoulombViscousTruthWithoutNoise) {
  JointModuleOptions options;
  options.offset = true;
  const Eigen::VectorXd truth = CoulombViscousTruth();
  const JointModuleSummary summary =
      IdentifyJointModule(options, MakeSamples(options, truth, SumOfSines(20.0, 500.0), 0, 0));
  for (Eigen::Index k = 0; k < truth.size(); ++k) {
    EXPECT_NEAR(summary.values(k), truth(k), 1e-3 * std::abs(truth(k))) << summary.names[k];
  }
  EXPECT_NEAR(summary.fit.r2, 1.0, 1e-12);
}

// Nonlinear Stribeck: Ceres must move v_s, δ from the grid start (δ_0 = 2, truth 1.5).
TEST(JointModule, RecoversStribeckTruthWithoutNoise) {
  JointModuleOptions options;
  options.friction = FrictionKind::kStribeck;
  const Eigen::VectorXd truth = StribeckTruth();
  const JointModuleSummary summary =
      IdentifyJointModule(options, MakeSamples(options, truth, SumOfSines(20.0, 500.0), 0, 0));
  EXPECT_TRUE(summary.converged) << summary.ceres_report;
  for (Eigen::Index k = 0; k < truth.size(); ++k) {
    EXPECT_NEAR(summary.values(k), truth(k), 1e-3 * std::abs(truth(k))) << summary.names[k];
  }
}

// With noise σ = 0.01 the true values lie within the reported 3σ intervals. Over 20 seeds
// and 6 parameters (120 intervals) a correct covariance leaves about 0.3 outside; the normalised
// errors z = (θ̂ − θ)/se must also have a spread near 1 (a wrong scaling by √N or σ fails).
TEST(JointModule, StribeckTruthLiesWithinReportedIntervalsOverSeeds) {
  JointModuleOptions options;
  options.friction = FrictionKind::kStribeck;
  const Eigen::VectorXd truth = StribeckTruth();
  const JointSignal signal = SumOfSines(20.0, 250.0);
  int outside = 0;
  double sum_z2 = 0.0;
  const int seeds = 20;
  for (int seed = 1; seed <= seeds; ++seed) {
    const JointModuleSummary summary =
        IdentifyJointModule(options, MakeSamples(options, truth, signal, 0.01, seed));
    for (Eigen::Index k = 0; k < truth.size(); ++k) {
      const double z = (summary.values(k) - truth(k)) / summary.std_errors(k);
      sum_z2 += z * z;
      if (std::abs(z) > 3.0) ++outside;
    }
  }
  EXPECT_LE(outside, 2);
  const double rms_z = std::sqrt(sum_z2 / (seeds * truth.size()));
  EXPECT_GT(rms_z, 0.7);
  EXPECT_LT(rms_z, 1.3);
}

TEST(JointModule, ReportsValidationFit) {
  JointModuleOptions options;
  const Eigen::VectorXd truth = CoulombViscousTruth().head(3);
  const JointModuleSamples train = MakeSamples(options, truth, SumOfSines(10.0, 200.0), 0.01, 3);
  const JointModuleSamples valid =
      MakeSamples(options, truth, SumOfSines(10.0, 200.0, 0.7), 0.0, 0);
  const JointModuleSummary summary = IdentifyJointModule(options, train, &valid);
  ASSERT_TRUE(summary.has_validation);
  EXPECT_EQ(summary.validation.num_samples, 2000);
  // Noise-free validation torques: error comes from the estimate only, far below the noise.
  EXPECT_LT(summary.validation.rmse, 0.002);
  EXPECT_GT(summary.validation.r2, 0.9999);
  // Identification data carry σ = 0.01 noise: RMSE ≈ σ.
  EXPECT_NEAR(summary.fit.rmse, 0.01, 0.001);
  EXPECT_NE(summary.Report().find("validation:     N = 2000"), std::string::npos);
  EXPECT_NE(summary.Report().find("Ceres Solver Report"), std::string::npos);
}

// 2% of the samples carry 2 N·m outliers along sgn(q̇) (so they bias f_c by ~0.04 in OLS): the
// Huber fit stays near the truth.
TEST(JointModule, HuberLossResistsOutliers) {
  JointModuleOptions options;
  const Eigen::VectorXd truth = CoulombViscousTruth().head(3);
  JointModuleSamples samples = MakeSamples(options, truth, SumOfSines(10.0, 200.0), 0.005, 11);
  for (Eigen::Index i = 0; i < samples.tau.size(); i += 50)
    samples.tau(i) += 2.0 * Sign(samples.qd(i), {});
  const JointModuleSummary plain = IdentifyJointModule(options, samples);
  options.loss = LossKind::kHuber;
  options.loss_scale = 0.01;
  const JointModuleSummary robust = IdentifyJointModule(options, samples);
  EXPECT_GT(std::abs(plain.values(1) - truth(1)), 0.02);
  EXPECT_LT(std::abs(robust.values(1) - truth(1)), 0.002);
}

// Data generated with tanh(q̇/ε) friction are recovered exactly with the same option.
TEST(JointModule, TanhSignOptionIsUsedInTheModel) {
  JointModuleOptions options;
  options.sign = {SignMode::kTanh, 0.02};
  const Eigen::VectorXd truth = CoulombViscousTruth().head(3);
  const JointModuleSummary summary =
      IdentifyJointModule(options, MakeSamples(options, truth, SumOfSines(10.0, 200.0), 0, 0));
  EXPECT_NEAR(summary.values(1), truth(1), 1e-10);
  options.sign.mode = SignMode::kExact;
  const JointModuleSummary mismatched = IdentifyJointModule(
      options,
      MakeSamples({.sign = {SignMode::kTanh, 0.02}}, truth, SumOfSines(10.0, 200.0), 0, 0));
  EXPECT_GT(std::abs(mismatched.values(1) - truth(1)), 1e-4);
}

// The analytic Jacobian Ceres uses matches central differences of PredictJointModule
// (step 1e-6 relative; truncation and rounding keep the difference below ~1e-8 relative).
TEST(JointModule, StribeckJacobianMatchesCentralDifferences) {
  JointModuleOptions options;
  options.friction = FrictionKind::kStribeck;
  options.offset = true;
  Eigen::VectorXd theta(7);
  theta << 0.05, 0.1, 0.15, 0.02, 0.3, 1.5, -0.01;
  const JointSignal s = SumOfSines(2.0, 100.0);
  const Eigen::MatrixXd J = JointModuleJacobian(options, theta, s.qd, s.qdd);
  for (Eigen::Index k = 0; k < theta.size(); ++k) {
    const double h = 1e-6 * std::max(std::abs(theta(k)), 1e-3);
    Eigen::VectorXd plus = theta, minus = theta;
    plus(k) += h;
    minus(k) -= h;
    const Eigen::VectorXd numeric = (PredictJointModule(options, plus, s.qd, s.qdd) -
                                     PredictJointModule(options, minus, s.qd, s.qdd)) /
                                    (2.0 * h);
    EXPECT_LT((J.col(k) - numeric).norm(), 1e-7 * std::max(1.0, numeric.norm())) << k;
  }
}

TEST(JointModule, RejectsBadInput) {
  JointModuleOptions options;
  options.loss = LossKind::kCauchy;
  options.loss_scale = -1.0;
  std::string error;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "loss_scale must be positive, got -1");
  options = JointModuleOptions();
  options.max_iterations = 0;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "max_iterations must be at least 1, got 0");

  JointModuleSamples samples{Eigen::VectorXd::Ones(5), Eigen::VectorXd::Ones(4),
                             Eigen::VectorXd::Ones(5)};
  try {
    IdentifyJointModule(JointModuleOptions(), samples);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "identification samples: qd, qdd and tau have 5, 4 and 5 entries (must be equal)");
  }
  samples.qdd = Eigen::VectorXd::Ones(5);
  samples.tau(2) = NAN;
  try {
    IdentifyJointModule(JointModuleOptions(), samples);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "identification samples: sample 2 is not finite");
  }
  // Constant velocity: q̈ = 0 for every sample, so I is not identifiable.
  const JointSignal s = SumOfSines(2.0, 100.0);
  JointModuleSamples still{s.qd, Eigen::VectorXd::Zero(s.qd.size()), s.qd};
  try {
    IdentifyJointModule(JointModuleOptions(), still);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "least squares: regressor is rank deficient (rank 2 of 3 columns)");
  }
}

}  // namespace
}  // namespace dynid::ident
