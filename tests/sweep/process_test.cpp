// The sweep backends' child processes (src/sweep/process_internal.h): argv reaches the program
// as given (no shell parses it), the exit status and stdout come back, and a program that
// cannot be executed reads as exit 127 with the reason on the log.
#include "sweep/process_internal.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <fstream>
#include <sstream>
#include <string>

#include "common/temp_dir.h"

namespace dynid::sweep::internal {
namespace {

using ::testing::HasSubstr;

std::string ReadAll(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(ProcessTest, ArgumentsReachTheProgramUnparsed) {
  // Quotes, spaces, a dollar and a semicolon: a shell would split or expand them.
  const CapturedOutput r = RunCaptured({"printf", "%s|%s|%s", "a b", "'$HOME'", "x; echo no"});
  EXPECT_EQ(r.status, 0);
  EXPECT_EQ(r.out, "a b|'$HOME'|x; echo no");
}

TEST(ProcessTest, ExitCodeAndSignalAreReported) {
  EXPECT_EQ(RunCaptured({"sh", "-c", "exit 3"}).status, 3);
  EXPECT_EQ(RunCaptured({"sh", "-c", "kill -KILL $$"}).status, 128 + SIGKILL);
}

TEST(ProcessTest, StderrCanBeSilenced) {
  const CapturedOutput r = RunCaptured({"sh", "-c", "echo out; echo err >&2"}, true);
  EXPECT_EQ(r.status, 0);
  EXPECT_EQ(r.out, "out\n");
}

TEST(ProcessTest, MissingProgramExits127WithTheReasonOnTheLog) {
  test_support::TempDir dir("process");
  ProcessOptions o;
  o.log = std::filesystem::path(dir.path()) / "log.txt";
  o.stdin_from_null = true;
  const pid_t pid = StartProcess({"/nonexistent/dynid-no-such-program", "x"}, o);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 127);
  EXPECT_EQ(ReadAll(o.log),
            "cannot execute /nonexistent/dynid-no-such-program: No such file or directory\n");
}

TEST(ProcessTest, LogAppendsStdoutAndStderr) {
  test_support::TempDir dir("process");
  ProcessOptions o;
  o.log = std::filesystem::path(dir.path()) / "log.txt";
  for (int i = 0; i < 2; ++i) {
    const pid_t pid = StartProcess({"sh", "-c", "echo out; echo err >&2"}, o);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    EXPECT_EQ(WEXITSTATUS(status), 0);
  }
  EXPECT_EQ(ReadAll(o.log), "out\nerr\nout\nerr\n");
}

}  // namespace
}  // namespace dynid::sweep::internal
