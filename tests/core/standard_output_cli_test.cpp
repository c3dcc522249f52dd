// The program's output to a full disk (apps/dynid/main.cpp): what CLI11 prints itself (--help,
// --version) fails as a command's output does, with exit 1 and one error line, not exit 0.
#include <gtest/gtest.h>

#include <string>

#include "common/cli.h"

namespace dynid {
namespace {

// stderr to the pipe, stdout to /dev/full (every write fails with ENOSPC).
test_support::CliRun RunDynidIntoFullDisk(const std::string& args) {
  return test_support::RunShell(std::string("'") + DYNID_CLI_PATH + "' " + args +
                                " 2>&1 >/dev/full");
}

constexpr const char* kError =
    "dynid: error: cannot write to standard output: No space left on device\n";

TEST(StandardOutputCliTest, HelpAndVersionIntoAFullDiskFail) {
  for (const char* args : {"--help", "--version", "identify --help", ""}) {
    const test_support::CliRun r = RunDynidIntoFullDisk(args);
    EXPECT_EQ(r.exit_code, 1) << "dynid " << args << "\n" << r.out;
    EXPECT_EQ(r.out, kError) << "dynid " << args;
  }
}

// To a writable stdout they still exit 0 (the check adds no failure of its own).
TEST(StandardOutputCliTest, HelpAndVersionExitZero) {
  for (const char* args : {"--help", "--version", "identify --help"}) {
    const test_support::CliRun r = test_support::RunShell(std::string("'") + DYNID_CLI_PATH + "' " +
                                                          args + " 2>&1 >/dev/null");
    EXPECT_EQ(r.exit_code, 0) << "dynid " << args << "\n" << r.out;
    EXPECT_EQ(r.out, "") << "dynid " << args;
  }
}

}  // namespace
}  // namespace dynid
