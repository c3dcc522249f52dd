// Child processes without a shell: the sweep's runs and Slurm commands (squeue, sbatch,
// scontrol) and the study steps of `dynid reproduce` start from an argv array, so that no path
// or user name is ever parsed by /bin/sh.
#ifndef DYNID_CORE_PROCESS_H_
#define DYNID_CORE_PROCESS_H_

#include <sys/types.h>

#include <filesystem>
#include <string>
#include <vector>

namespace dynid {

struct ProcessOptions {
  std::filesystem::path log;    // the child's stdout and stderr are appended here ("": ours)
  int stdout_fd = -1;           // the child's stdout (a pipe's or file's write end; -1: above)
  bool stderr_to_null = false;  // the child's stderr to /dev/null
  bool stdin_from_null = false;
  pid_t die_with = 0;       // the child is killed when this process ends (0: it outlives us)
  bool search_path = true;  // argv[0] without a '/' is looked up in PATH (else: the cwd's)
  // The child's working folder ("": ours); entered before the log is opened and argv[0] is
  // resolved. A folder that cannot be entered: the child exits with 126.
  std::filesystem::path cwd;
};

// Starts argv[0] (see search_path) with arguments `argv`, SIGINT and
// SIGTERM at their defaults. Throws Error when no process can be started; when the program
// cannot be executed the child says so on its stderr and exits with 127 (as a shell does).
pid_t StartProcess(const std::vector<std::string>& argv, const ProcessOptions& options);

// Waits for child `pid` (named `name` in errors) to end: its exit code, or 128 + the signal
// that killed it (as a shell reports it).
int WaitForExit(pid_t pid, const std::string& name);

struct CapturedOutput {
  int status = 0;  // the exit code, or 128 + the signal that killed the child
  std::string out;
};

// Runs argv to its end and returns its stdout; its stderr goes to ours (or to /dev/null).
CapturedOutput RunCaptured(const std::vector<std::string>& argv, bool stderr_to_null = false);

}  // namespace dynid

#endif  // DYNID_CORE_PROCESS_H_
