// Runs the built `dynid` program (DYNID_CLI_PATH) for end-to-end tests of the command line.
#ifndef DYNID_TESTS_COMMON_CLI_H_
#define DYNID_TESTS_COMMON_CLI_H_

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

namespace dynid::test_support {

struct CliRun {
  int exit_code = -1;
  std::string out;  // stdout and stderr, interleaved as the program wrote them
};

// Runs `cmd` through the shell and collects its output and exit code.
inline CliRun RunShell(const std::string& cmd) {
  CliRun r;
  FILE* pipe = popen(cmd.c_str(), "r");
  if (pipe == nullptr) return r;
  char buf[4096];
  std::size_t n;
  while ((n = fread(buf, 1, sizeof buf, pipe)) > 0) r.out.append(buf, n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// `args` is appended to the program path as a shell command line (quote paths yourself).
inline CliRun RunDynid(const std::string& args) {
  return RunShell(std::string("'") + DYNID_CLI_PATH + "' " + args + " 2>&1");
}

// As RunDynid with the file-size limit (RLIMIT_FSIZE) set to `bytes` and SIGXFSZ ignored: a
// write past the limit fails with EFBIG, as a write to a full disk fails with ENOSPC. The
// fault injection of the "disk full" tests (no root, no tmpfs mount needed).
inline CliRun RunDynidOnFullDisk(long bytes, const std::string& args) {
  return RunShell("trap '' XFSZ; exec prlimit --fsize=" + std::to_string(bytes) + " '" +
                  DYNID_CLI_PATH + "' " + args + " 2>&1");
}

struct CliSplitRun {
  int exit_code = -1;
  std::string out;  // stdout alone
  std::string err;  // stderr alone
};

// As RunDynid, with stdout and stderr kept apart (for "--json prints one document" checks).
inline CliSplitRun RunDynidSplit(const std::string& args) {
  CliSplitRun r;
  char err_path[] = "/tmp/dynid_cli_stderr_XXXXXX";
  const int fd = mkstemp(err_path);
  if (fd < 0) return r;
  close(fd);
  const std::string cmd = std::string("'") + DYNID_CLI_PATH + "' " + args + " 2>'" + err_path + "'";
  FILE* pipe = popen(cmd.c_str(), "r");
  if (pipe != nullptr) {
    char buf[4096];
    std::size_t n;
    while ((n = fread(buf, 1, sizeof buf, pipe)) > 0) r.out.append(buf, n);
    const int status = pclose(pipe);
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  std::ifstream in(err_path);
  std::stringstream text;
  text << in.rdbuf();
  r.err = text.str();
  std::remove(err_path);
  return r;
}

}  // namespace dynid::test_support

#endif  // DYNID_TESTS_COMMON_CLI_H_
