// Child processes (include/dynid/core/process.h): argv reaches the program as given (no shell
// parses it), the exit status and stdout come back, and a program that cannot be executed
// reads as exit 127 with the reason on the log.
#include "dynid/core/process.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <fstream>
#include <sstream>
#include <string>

#include "common/temp_dir.h"

namespace dynid {
namespace {

using ::testing::HasSubstr;

std::string ReadLog(const std::filesystem::path& p) {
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
  EXPECT_EQ(ReadLog(o.log),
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
  EXPECT_EQ(ReadLog(o.log), "out\nerr\nout\nerr\n");
}

// The working folder is entered before the program runs (a study step's outputs land there);
// one that cannot be entered reads as exit 126.
TEST(ProcessTest, WorkingFolderAndWaitForExit) {
  test_support::TempDir dir("process");
  ProcessOptions o;
  o.cwd = dir.path();
  o.log = std::filesystem::path(dir.path()) / "log.txt";
  EXPECT_EQ(WaitForExit(StartProcess({"sh", "-c", "pwd -P; exit 4"}, o), "sh"), 4);
  EXPECT_EQ(ReadLog(o.log), std::filesystem::canonical(dir.path()).string() + "\n");
  o.cwd = std::filesystem::path(dir.path()) / "no-such-folder";
  EXPECT_EQ(WaitForExit(StartProcess({"sh", "-c", "exit 0"}, o), "sh"), 126);
  EXPECT_EQ(WaitForExit(StartProcess({"sh", "-c", "kill -TERM $$"}, {}), "sh"), 128 + SIGTERM);
}

}  // namespace
}  // namespace dynid
