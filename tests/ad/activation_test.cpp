// Activation names: every enum value has the spelling configuration files use, and
// StringToActivation inverts ActivationToString exactly (case-sensitive, nothing else).
#include "dynid/ad/activation.h"

#include <string>

#include <gtest/gtest.h>

namespace dynid::ad {
namespace {

constexpr Activation kAll[] = {Activation::kLinear, Activation::kTanh, Activation::kSigmoid,
                               Activation::kRelu, Activation::kLeakyRelu};

TEST(ActivationTest, NamesAsConfigurationFilesSpellThem) {
  EXPECT_STREQ(ActivationToString(Activation::kLinear), "linear");
  EXPECT_STREQ(ActivationToString(Activation::kTanh), "tanh");
  EXPECT_STREQ(ActivationToString(Activation::kSigmoid), "sigmoid");
  EXPECT_STREQ(ActivationToString(Activation::kRelu), "relu");
  EXPECT_STREQ(ActivationToString(Activation::kLeakyRelu), "leaky_relu");
}

TEST(ActivationTest, StringToActivationInvertsToString) {
  for (Activation a : kAll) {
    Activation parsed = Activation::kLinear;
    if (a == Activation::kLinear) parsed = Activation::kTanh;  // must be overwritten
    ASSERT_TRUE(StringToActivation(ActivationToString(a), &parsed)) << ActivationToString(a);
    EXPECT_EQ(parsed, a);
  }
}

TEST(ActivationTest, OtherNamesAreRejectedAndLeaveTheOutput) {
  for (const std::string name :
       {"", "Tanh", "RELU", "leaky-relu", "leakyrelu", "softplus", " tanh", "tanh "}) {
    Activation a = Activation::kSigmoid;
    EXPECT_FALSE(StringToActivation(name, &a)) << "'" << name << "'";
    EXPECT_EQ(a, Activation::kSigmoid) << "'" << name << "'";
  }
}

}  // namespace
}  // namespace dynid::ad
