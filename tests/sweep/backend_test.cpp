#include "dynid/sweep/backend.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/error_message.h"

namespace dynid::sweep {
namespace {

using test_support::ErrorMessage;
using ::testing::HasSubstr;

// --backend's spellings (dynid sweep run, dynid reproduce) read back to their values.
TEST(SweepBackendTest, SpellingsRoundTripAndUnknownOnesAreRefused) {
  for (SweepBackend b : {SweepBackend::kLocal, SweepBackend::kSlurm}) {
    EXPECT_EQ(StringToSweepBackend(SweepBackendToString(b)), b);
  }
  EXPECT_STREQ(SweepBackendToString(SweepBackend::kLocal), "local");
  EXPECT_STREQ(SweepBackendToString(SweepBackend::kSlurm), "slurm");
  EXPECT_EQ(ErrorMessage([] { StringToSweepBackend("lsf"); }),
            "--backend must be local or slurm, not 'lsf'");
  EXPECT_THAT(ErrorMessage([] { StringToSweepBackend("Slurm"); }), HasSubstr("not 'Slurm'"));
}

}  // namespace
}  // namespace dynid::sweep
