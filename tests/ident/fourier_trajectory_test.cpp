#include "dynid/ident/fourier_trajectory.h"

#include <gtest/gtest.h>

#include <random>

#include "dynid/core/error.h"

namespace dynid::ident {
namespace {

// algorithms.md section 4 test vector (scipy 1.10): ω_f = 2π/10, a = [.4, −.4],
// b = [.2, −.1], q_s = 0.1.
TEST(FourierTrajectory, MatchesReferenceVector) {
  Eigen::MatrixXd a(1, 2), b(1, 2);
  a << 0.4, -0.4;
  b << 0.2, -0.1;
  const FourierTrajectory f(10.0, a, b, Eigen::VectorXd::Constant(1, 0.1));
  EXPECT_NEAR(f.q0()(0), 0.338732414637843, 1e-12);
  Eigen::VectorXd q, qd, qdd;
  f.Evaluate(0.0, &q, &qd, &qdd);
  EXPECT_NEAR(q(0), 0.1, 1e-12);
  EXPECT_NEAR(qd(0), 0.0, 1e-12);
  EXPECT_NEAR(qdd(0), 0.0, 1e-12);
  f.Evaluate(1.3, &q, &qd, &qdd);
  EXPECT_NEAR(q(0), 0.262231659798783, 1e-12);
  EXPECT_NEAR(qd(0), 0.344926102824656, 1e-12);
  EXPECT_NEAR(qdd(0), 0.412366367085883, 1e-12);
  // The same trajectory from its free coefficients [a_2, b_2].
  const FourierTrajectory g = FourierTrajectory::FromFreeCoefficients(
      10.0, 2, Eigen::VectorXd::Constant(1, 0.1), f.FreeCoefficients());
  EXPECT_EQ(g.a(), f.a());
  EXPECT_EQ(g.b(), f.b());
}

// Any free coefficients give rest at t = 0 and t = T_f at q_s, and q̇, q̈ are the derivatives
// of q (central differences, step 1e-5 s).
TEST(FourierTrajectory, FreeCoefficientsMeetBoundaryConditionsExactly) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int joints = 3, N = 5;
  Eigen::VectorXd x(FourierTrajectory::NumFreeCoefficients(joints, N));
  for (Eigen::Index j = 0; j < x.size(); ++j) x(j) = u(rng);
  Eigen::VectorXd q_s(3);
  q_s << 0.1, -0.5, 1.2;
  const FourierTrajectory f = FourierTrajectory::FromFreeCoefficients(8.0, N, q_s, x);
  EXPECT_EQ(f.FreeCoefficients(), x);
  Eigen::VectorXd q, qd, qdd;
  for (double t : {0.0, 8.0}) {
    f.Evaluate(t, &q, &qd, &qdd);
    EXPECT_LT((q - q_s).norm(), 1e-12) << t;
    EXPECT_LT(qd.norm(), 1e-12) << t;
    EXPECT_LT(qdd.norm(), 1e-12) << t;
  }
  Eigen::VectorXd qp, qm, qdp, qdm, tmp;
  const double h = 1e-5, t = 2.7;
  f.Evaluate(t, &q, &qd, &qdd);
  f.Evaluate(t + h, &qp, &qdp, &tmp);
  f.Evaluate(t - h, &qm, &qdm, &tmp);
  EXPECT_LT(((qp - qm) / (2 * h) - qd).norm(), 1e-8);
  EXPECT_LT(((qdp - qdm) / (2 * h) - qdd).norm(), 1e-8);
}

TEST(FourierTrajectory, SamplesAtRateIncludeBothEnds) {
  Eigen::MatrixXd a(1, 2), b(1, 2);
  a << 0.4, -0.4;
  b << 0.2, -0.1;
  const FourierTrajectory f(10.0, a, b, Eigen::VectorXd::Constant(1, 0.1));
  const TrajectorySamples s = f.SampleAtRate(100.0);
  ASSERT_EQ(s.t.size(), 1001);
  EXPECT_DOUBLE_EQ(s.t(1000), 10.0);
  EXPECT_NEAR(s.q(130, 0), 0.262231659798783, 1e-12);
  EXPECT_EQ(f.Sample(50).t.size(), 50);
}

TEST(FourierTrajectory, RejectsBadInput) {
  try {
    FourierTrajectory::FromFreeCoefficients(10.0, 1, Eigen::VectorXd::Zero(2),
                                            Eigen::VectorXd::Zero(0));
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "Fourier trajectory: need at least 2 harmonics to meet the boundary conditions, "
                 "got 1");
  }
  try {
    FourierTrajectory::FromFreeCoefficients(10.0, 3, Eigen::VectorXd::Zero(2),
                                            Eigen::VectorXd::Zero(7));
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "Fourier trajectory: 7 free coefficients given, 2 joints and 3 harmonics need 8");
  }
  try {
    FourierTrajectory(0.0, Eigen::MatrixXd::Zero(1, 2), Eigen::MatrixXd::Zero(1, 2),
                      Eigen::VectorXd::Zero(1));
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "Fourier trajectory: period must be positive, got 0");
  }
}

}  // namespace
}  // namespace dynid::ident
