// Runs the built `dynid` program (DYNID_CLI_PATH) for end-to-end tests of the command line.
#ifndef DYNID_TESTS_COMMON_CLI_H_
#define DYNID_TESTS_COMMON_CLI_H_

#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace dynid::test_support {

struct CliRun {
  int exit_code = -1;
  std::string out;  // stdout and stderr, interleaved as the program wrote them
};

// `args` is appended to the program path as a shell command line (quote paths yourself).
inline CliRun RunDynid(const std::string& args) {
  CliRun r;
  const std::string cmd = std::string("'") + DYNID_CLI_PATH + "' " + args + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  if (pipe == nullptr) return r;
  char buf[4096];
  std::size_t n;
  while ((n = fread(buf, 1, sizeof buf, pipe)) > 0) r.out.append(buf, n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

}  // namespace dynid::test_support

#endif  // DYNID_TESTS_COMMON_CLI_H_
