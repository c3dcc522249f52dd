#include "dynid/core/build_info.h"

#include <gtest/gtest.h>

#include <string>

#include "common/cli.h"
#include "dynid/core/version.h"

namespace dynid {
namespace {

TEST(BuildInfoTest, VersionMatchesProject) {
  EXPECT_EQ(VersionString(), DYNID_VERSION_STRING);
  EXPECT_NE(BuildInfo().find(VersionString()), std::string::npos);
}

// The program answers --version with the same line and exits 0.
TEST(BuildInfoTest, CliPrintsVersion) {
  const test_support::CliRun r = test_support::RunDynid("--version");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("dynid " + VersionString()), std::string::npos) << r.out;
}

}  // namespace
}  // namespace dynid
