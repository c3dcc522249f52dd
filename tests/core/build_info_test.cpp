#include "dynid/core/build_info.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "dynid/core/version.h"

namespace dynid {
namespace {

TEST(BuildInfoTest, VersionMatchesProject) {
  EXPECT_EQ(VersionString(), DYNID_VERSION_STRING);
  EXPECT_NE(BuildInfo().find(VersionString()), std::string::npos);
}

// The program answers --version with the same line and exits 0.
TEST(BuildInfoTest, CliPrintsVersion) {
  std::string cmd = std::string(DYNID_CLI_PATH) + " --version";
  FILE* pipe = popen(cmd.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  char buffer[512];
  std::string out;
  while (fgets(buffer, sizeof buffer, pipe) != nullptr) out += buffer;
  int status = pclose(pipe);
  EXPECT_EQ(status, 0);
  EXPECT_NE(out.find("dynid " + VersionString()), std::string::npos) << out;
}

}  // namespace
}  // namespace dynid
