#include "dynid/ident/friction.h"

#include <gtest/gtest.h>

namespace dynid::ident {
namespace {

TEST(Sign, ModesFollowTheirDefinitions) {
  SignOptions exact;
  EXPECT_EQ(Sign(0.0, exact), 0.0);
  EXPECT_EQ(Sign(1e-9, exact), 1.0);
  EXPECT_EQ(Sign(-2.0, exact), -1.0);
  SignOptions band{SignMode::kDeadBand, 0.01};
  EXPECT_EQ(Sign(0.01, band), 0.0);
  EXPECT_EQ(Sign(-0.005, band), 0.0);
  EXPECT_EQ(Sign(-0.011, band), -1.0);
  SignOptions smooth{SignMode::kTanh, 0.1};
  EXPECT_DOUBLE_EQ(Sign(0.05, smooth), std::tanh(0.5));
  EXPECT_DOUBLE_EQ(Sign(-0.2, smooth), -std::tanh(2.0));
}

// e^{-|q̇/v_s|^δ} by hand: v_s = 0.1, δ = 2, q̇ = −0.2 → e^{−4}.
TEST(StribeckDecay, MatchesFormula) {
  EXPECT_DOUBLE_EQ(StribeckDecay(-0.2, 0.1, 2.0), std::exp(-4.0));
  EXPECT_EQ(StribeckDecay(0.0, 0.1, 0.5), 1.0);
}

TEST(Friction, NamesRoundTripAndUnknownNamesAreRejected) {
  FrictionKind kind = FrictionKind::kCoulombViscous;
  EXPECT_TRUE(StringToFrictionKind("stribeck", &kind));
  EXPECT_STREQ(FrictionKindToString(kind), "stribeck");
  EXPECT_FALSE(StringToFrictionKind("lugre", &kind));
  SignMode mode = SignMode::kExact;
  EXPECT_TRUE(StringToSignMode("dead_band", &mode));
  EXPECT_STREQ(SignModeToString(mode), "dead_band");
  EXPECT_FALSE(StringToSignMode("smooth", &mode));
}

TEST(SignOptions, RejectsNonPositiveEpsilon) {
  SignOptions options{SignMode::kTanh, 0.0};
  std::string error;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "sign epsilon must be positive and finite, got 0");
  options.mode = SignMode::kExact;
  EXPECT_TRUE(options.IsValid(&error));
}

}  // namespace
}  // namespace dynid::ident
