#include "dynid/nn/gru_stability.h"

#include <gtest/gtest.h>

#include "dynid/ad/gradient_check.h"
#include "dynid/ad/ops.h"

namespace dynid::nn {
namespace {

// The test vector of algorithms.md section 1 (n_x = 2 units, n_u = 1 input; rows are units),
// in the stacked [z; r; h] layout.
void TestVector(Eigen::MatrixXd* W, Eigen::MatrixXd* U, Eigen::MatrixXd* b) {
  W->resize(6, 1);
  *W << .1, -.2, .3, .1, .5, -.4;
  U->resize(6, 2);
  *U << .2, -.1, .05, .1,  // z
      .1, .2, -.3, .1,     // r
      .4, -.2, .1, .3;     // h
  b->resize(6, 1);
  *b << -1, -.5, .2, -.1, .1, 0;
}

TEST(GruStabilityTest, ReferenceVector) {
  Eigen::MatrixXd W, U, b;
  TestVector(&W, &U, &b);
  GruStabilityBounds s = ComputeGruStability(W, U, b);
  EXPECT_NEAR(s.sigma_z, 0.802183888558582, 1e-14);
  EXPECT_NEAR(s.sigma_r, 0.689974481127613, 1e-14);
  EXPECT_NEAR(s.phi_h, 0.833654607012155, 1e-14);
  EXPECT_NEAR(s.nu_iss, -0.586015311323432, 1e-14);
  EXPECT_NEAR(s.nu_diss, 0.169196491819500, 1e-14);
}

// A saturated update gate (b_z raised by 40, as trained gates get): σ̄_z rounds to 1 in double,
// yet ν_δISS stays finite through 1/(1 − σ(a)) = 1 + e^a. Reference: the algorithms.md formula
// in 40-digit arithmetic (mpmath 1.2.1, inputs the same doubles).
TEST(GruStabilityTest, SaturatedUpdateGateGivesFiniteDeltaIss) {
  Eigen::MatrixXd W, U, b;
  TestVector(&W, &U, &b);
  b(0) += 40;
  b(1) += 40;
  GruStabilityBounds s = ComputeGruStability(W, U, b);
  EXPECT_EQ(s.sigma_z, 1.0);
  EXPECT_NEAR(s.nu_diss, 2.7862103500987227e16, 1e-12 * 2.7862103500987227e16);
}

TEST(GruStabilityTest, DifferentiableResidualMatchesAndHasCorrectGradient) {
  Eigen::MatrixXd W, U, b;
  TestVector(&W, &U, &b);
  for (bool diss : {false, true}) {
    ad::Tape<double> tape;
    ad::Var<double> nu =
        GruStabilityResidual(tape.Constant(W), tape.Constant(U), tape.Constant(b), diss);
    EXPECT_NEAR(nu.value()(0, 0), diss ? 0.169196491819500 : -0.586015311323432, 1e-14);
    ad::GradientCheckSummary s = ad::CheckGradients(
        [diss](ad::Tape<double>&, const std::vector<ad::Var<double>>& in) {
          return GruStabilityResidual(in[0], in[1], in[2], diss);
        },
        {W, U, b});
    EXPECT_TRUE(s.passed) << s.BriefReport();
  }
}

}  // namespace
}  // namespace dynid::nn
